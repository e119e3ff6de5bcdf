"""A stock ROS 2 Jazzy client that turns a running rigsim node's use_sim_time on and off
(rclpy's parameter services, what `ros2 param set NODE use_sim_time true` uses) and watches
the /clock subscriptions of the graph: which node each belongs to, before, after true and
3 s after false.

Usage: rclpy_sim_time.py NODE TIMEOUT_S
Prints one JSON object."""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node

from rclpy_peer import call


def clock_readers(node):
    return sorted(
        f"{i.node_namespace.rstrip('/')}/{i.node_name}"
        for i in node.get_subscriptions_info_by_topic("/clock")
    )


def until(node, pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        rclpy.spin_once(node, timeout_sec=0.1)
        if pred():
            return True
    return False


def set_sim_time(node, client, value):
    p = Parameter()
    p.name = "use_sim_time"
    p.value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    req = SetParameters.Request()
    req.parameters = [p]
    res = call(node, client, req)
    return None if res is None else [r.successful for r in res.results]


def main():
    target, timeout = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = Node("sim_time_peer")
    ns, name = target.rsplit("/", 1)
    out = {"found": False}
    out["found"] = until(
        node, lambda: (name, ns or "/") in node.get_node_names_and_namespaces(), timeout
    )
    # a moment for the node's endpoints to be discovered
    until(node, lambda: False, 2.0)
    out["before"] = clock_readers(node)
    client = node.create_client(SetParameters, f"{target}/set_parameters")
    out["set_true"] = set_sim_time(node, client, True)
    until(node, lambda: target in clock_readers(node), timeout)
    out["after_true"] = clock_readers(node)
    out["set_false"] = set_sim_time(node, client, False)
    # a moment for a change of the graph to show
    until(node, lambda: target not in clock_readers(node), 3.0)
    out["after_false"] = clock_readers(node)
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
