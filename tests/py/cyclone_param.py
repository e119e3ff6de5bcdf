"""An independent DDS peer: Eclipse Cyclone DDS (PyPI cyclonedds) as a client of the
simulator's get_parameters service at the DDS level. It writes plain requests on the service's
request topic (the payload of the RPC-over-DDS enhanced mapping, which rigsim serves) and reads
the replies on its reply topic, with the types written here from rcl_interfaces. A reply for
N unknown names is 8 + 48 N bytes with the reply's related sample identity as inline QoS;
over one datagram it goes out as DATA_FRAG fragments.

Usage: cyclone_param.py SIM_NODE NAMES (counts, comma-separated)
Prints one JSON object: {"steps": [[what, number of values or null], ...]}: a small request,
then for each count the large one and a small one."""
import json
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class GetParameters_Request_(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    names: t.sequence[str]


@dataclass
class ParameterValue_(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: t.uint8
    bool_value: bool
    integer_value: t.int64
    double_value: t.float64
    string_value: str
    byte_array_value: t.sequence[t.uint8]
    bool_array_value: t.sequence[bool]
    integer_array_value: t.sequence[t.int64]
    double_array_value: t.sequence[t.float64]
    string_array_value: t.sequence[str]


@dataclass
class GetParameters_Response_(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    values: t.sequence[ParameterValue_]


def main():
    sim_node, counts = sys.argv[1], [int(n) for n in sys.argv[2].split(",")]
    dp = DomainParticipant(0)
    # the services' QoS of rmw (reliable, volatile, keep last 10)
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10), Policy.Durability.Volatile)
    writer = DataWriter(dp, Topic(dp, f"rq{sim_node}/get_parametersRequest", GetParameters_Request_), qos=qos)
    reader = DataReader(dp, Topic(dp, f"rr{sim_node}/get_parametersReply", GetParameters_Response_), qos=qos)

    def ask(request_names, wait):
        writer.write(GetParameters_Request_(names=request_names))
        end = time.time() + wait
        while time.time() < end:
            for s in reader.take(N=10):
                if isinstance(s, GetParameters_Response_):
                    return len(s.values)
            time.sleep(0.02)
        return None

    steps = []
    # the first request once the server is matched (discovery takes a moment)
    t0 = time.time()
    first = None
    while first is None and time.time() - t0 < 10.0:
        first = ask(["fault.kind"], 1.0)
    steps.append(["small", first])
    # replies to the unanswered first tries may still come: let them, and drop them
    time.sleep(1.0)
    reader.take(N=100)
    for n in counts:
        steps.append([f"get {n}", ask([f"p{i:05}" for i in range(n)], 6.0)])
        steps.append([f"small after {n}", ask(["fault.kind"], 6.0)])
    print(json.dumps({"steps": steps}))


if __name__ == "__main__":
    main()
