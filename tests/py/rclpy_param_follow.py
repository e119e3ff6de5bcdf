"""A stock ROS 2 Jazzy client (rclpy) that watches one parameter of the running simulator
while the rig's [[event]] timeline changes it: it asks get_parameters for KEY every 0.25 s
for SECONDS and listens on /parameter_events.

Usage: rclpy_param_follow.py SIM_NODE KEY SECONDS
Prints one JSON object: {"values": [[t_s, value], ...], "parameter_events": [...]}, the
string value of KEY (None where no reply came)."""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from rclpy_peer import call


def main():
    sim_node, key, seconds = sys.argv[1], sys.argv[2], float(sys.argv[3])
    rclpy.init()
    node = Node("param_follow_peer")
    out = {"values": [], "parameter_events": []}

    def on_event(m):
        for p in m.changed_parameters:
            out["parameter_events"].append({"node": m.node, "name": p.name, "string": p.value.string_value})

    stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    node.create_subscription(ParameterEvent, "/parameter_events", on_event, stream)
    getter = node.create_client(GetParameters, f"{sim_node}/get_parameters")
    t0 = time.time()
    while time.time() - t0 < seconds:
        res = call(node, getter, GetParameters.Request(names=[key]))
        value = res.values[0].string_value if res is not None and res.values else None
        out["values"].append([round(time.time() - t0, 3), value])
        t1 = time.time()
        while time.time() - t1 < 0.25:
            rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
