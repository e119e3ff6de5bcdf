"""A stock ROS 2 Jazzy client (rclpy's parameter services) that asks the running simulator
for replies larger than one UDP datagram, and for a small one after each: the large reply
(and every later one) goes out as DATA_FRAG fragments with the reply's inline QoS.

1. get_parameters for NAMES unknown names (a reply of 48 bytes a name);
2. get_parameters for one name;
3. set_parameters with a string of VALUE_BYTES bytes (a request over one datagram, refused);
4. get_parameters for one name.

Usage: rclpy_large_reply.py SIM_NODE NAMES VALUE_BYTES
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
    sim_node, names, value_bytes = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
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

    got("large get", ask(node, getter, GetParameters.Request(names=[f"p{i:05}" for i in range(names)])))
    got("small get", ask(node, getter, GetParameters.Request(names=["fault.kind"])))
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
