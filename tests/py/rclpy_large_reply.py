"""A stock ROS 2 Jazzy client (rclpy's parameter services) that asks the running simulator
for replies near and over the size of one UDP datagram, and for a small one after each: a
reply carries its related sample identity as inline QoS, and one over the datagram goes out
as DATA_FRAG fragments.

1. for each N of NAMES: get_parameters for N unknown names (a reply of 8 + 48 N bytes), then
   get_parameters for one name;
2. set_parameters with a string of VALUE_BYTES bytes (a request over one datagram, refused);
3. get_parameters for one name.

Usage: rclpy_large_reply.py SIM_NODE NAMES VALUE_BYTES (NAMES: counts, comma-separated)
Prints one JSON object: {"steps": [...]} with what each reply held (None if none came)."""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node

from rclpy_peer import call


def ask(node, client, request, wait=6.0):
    """One request, no retry (a retry would ride the same reliable reply stream)."""
    fut = client.call_async(request)
    t0 = time.time()
    while not fut.done() and time.time() - t0 < wait:
        rclpy.spin_once(node, timeout_sec=0.05)
    return fut.result() if fut.done() else None


def main():
    sim_node, value_bytes = sys.argv[1], int(sys.argv[3])
    counts = [int(n) for n in sys.argv[2].split(",")]
    rclpy.init()
    node = Node("large_reply_peer")
    getter = node.create_client(GetParameters, f"{sim_node}/get_parameters")
    setter = node.create_client(SetParameters, f"{sim_node}/set_parameters")
    steps = []

    def got(what, res):
        steps.append({"what": what, "values": None if res is None else len(res.values)})

    # both reply paths matched before the large requests (the set is refused: nothing changes)
    got("warm-up get", call(node, getter, GetParameters.Request(names=["fault.kind"])))
    p = Parameter(name="fault.kind")
    p.value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="melted")
    call(node, setter, SetParameters.Request(parameters=[p]))

    for n in counts:
        got(f"get {n}", ask(node, getter, GetParameters.Request(names=[f"p{i:05}" for i in range(n)])))
        got(f"small get after {n}", ask(node, getter, GetParameters.Request(names=["fault.kind"])))
    p.value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="x" * value_bytes)
    res = ask(node, setter, SetParameters.Request(parameters=[p]))
    r = res.results[0] if res is not None and res.results else None
    steps.append({
        "what": "oversized set",
        "successful": None if r is None else r.successful,
        "reason": None if r is None else r.reason,
    })
    got("small get after the set", ask(node, getter, GetParameters.Request(names=["fault.kind"])))
    print(json.dumps({"steps": steps}))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
