"""A stock ROS 2 Jazzy client (rclpy's parameter services, what `ros2 param` uses) that
drives the running simulator: it lists the rig's parameters, asks for two invalid values
(each must be refused with a reason), switches the fault on, and watches the simulator's
new state and the diagnostic node's alarm follow.

Usage: rclpy_param.py NAMESPACE SIM_NODE FAULT TIMEOUT_S
Prints one JSON object."""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
from rcl_interfaces.srv import ListParameters, SetParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rigsim_msgs.msg import BearingAlarm, RigState

from rclpy_peer import call


def param(name, value):
    p = Parameter()
    p.name = name
    v = ParameterValue()
    if isinstance(value, str):
        v.type = ParameterType.PARAMETER_STRING
        v.string_value = value
    elif isinstance(value, float):
        v.type = ParameterType.PARAMETER_DOUBLE
        v.double_value = value
    else:
        v.type = ParameterType.PARAMETER_INTEGER
        v.integer_value = value
    p.value = v
    return p


def main():
    ns, sim_node, fault, timeout = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
    rclpy.init()
    node = Node("param_peer")
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )
    stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    out = {"names": [], "sets": [], "states": [], "alarms": [], "set_at": None, "parameter_events": []}

    def on_event(m):
        for p in m.changed_parameters:
            out["parameter_events"].append({"node": m.node, "name": p.name, "string": p.value.string_value})

    def on_state(m):
        out["states"].append({
            "cause": m.cause,
            "fault_kind": m.fault_kind,
            "valid_from_sample_index": m.valid_from_sample_index,
            "arrived": time.time(),
        })

    def on_alarm(m):
        out["alarms"].append({"verdict": m.verdict, "arrived": time.time(),
                              "window_end": m.window_first_sample_index + m.window_samples})

    node.create_subscription(RigState, f"{ns}/state", on_state, latched)
    node.create_subscription(BearingAlarm, f"{ns}/alarm", on_alarm, stream)
    node.create_subscription(ParameterEvent, "/parameter_events", on_event, stream)
    lister = node.create_client(ListParameters, f"{sim_node}/list_parameters")
    setter = node.create_client(SetParameters, f"{sim_node}/set_parameters")
    lst = call(node, lister, ListParameters.Request())
    if lst is not None:
        out["names"] = sorted(lst.result.names)
    # wait for the stream (and the diagnosis) to run before the change
    t0 = time.time()
    while time.time() - t0 < 3.0:
        rclpy.spin_once(node, timeout_sec=0.05)
    for name, value in [("rig.shaft_speed_hz", 90.0), ("fault.kind", "melted"), ("fault.kind", fault)]:
        req = SetParameters.Request()
        req.parameters = [param(name, value)]
        if name == "fault.kind" and value == fault:
            out["set_at"] = time.time()
        res = call(node, setter, req)
        r = res.results[0] if res is not None and res.results else None
        out["sets"].append({"name": name, "value": value,
                            "successful": None if r is None else r.successful,
                            "reason": None if r is None else r.reason})
    t0 = time.time()
    while time.time() - t0 < timeout:
        rclpy.spin_once(node, timeout_sec=0.05)
        if any(a["verdict"] == fault for a in out["alarms"]) and any(s["cause"] == "parameter" for s in out["states"]):
            break
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
