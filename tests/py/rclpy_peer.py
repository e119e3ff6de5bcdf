"""A stock ROS 2 Jazzy node (rclpy, rmw_fastrtps_cpp, rigsim_msgs built by colcon) that
watches rigsim as a user's node would: the graph, every accel and tacho block, the latched
state as a late joiner, alarms, /diagnostics, /rosout and the simulator's parameters.

Usage: rclpy_peer.py NAMESPACE BLOCKS TIMEOUT_S [SIM_NODE]
(with PEER_READY_FILE set, that file is created once the subscriptions exist)
Prints one JSON object when BLOCKS accel blocks arrived or TIMEOUT_S passed."""
import json
import os
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rigsim_msgs.msg import AccelBlock, BearingAlarm, RigState, TachoBlock


def main():
    ns, want, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    sim_node = sys.argv[4] if len(sys.argv) > 4 else None
    rclpy.init()
    node = Node("jazzy_peer")
    stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )
    out = {
        "accel": {"count": 0, "first": None, "gaps": 0, "lengths": [], "stamp_errors_ns": 0, "frames": []},
        "tacho": {"count": 0, "pulses": 0},
        "state": None,
        "alarms": [],
        "diagnostics": 0,
        "rosout": [],
        "parameters": {},
    }
    nxt = {"accel": None}

    def on_accel(m):
        a = out["accel"]
        if a["first"] is None:
            a["first"] = m.first_sample_index
        elif m.first_sample_index != nxt["accel"]:
            a["gaps"] += 1
        nxt["accel"] = m.first_sample_index + len(m.samples)
        a["count"] += 1
        if len(m.samples) not in a["lengths"]:
            a["lengths"].append(len(m.samples))
        if m.header.frame_id not in a["frames"]:
            a["frames"].append(m.header.frame_id)
        # stamps are the anchor plus index / rate: consecutive blocks differ by exactly that
        stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if a["count"] == 1:
            nxt["anchor"] = stamp - round(m.first_sample_index / m.sample_rate_hz * 1e9)
        else:
            expect = nxt["anchor"] + round(m.first_sample_index / m.sample_rate_hz * 1e9)
            a["stamp_errors_ns"] = max(a["stamp_errors_ns"], abs(stamp - expect))

    def on_tacho(m):
        out["tacho"]["count"] += 1
        out["tacho"]["pulses"] += len(m.pulse_sample_positions)

    def on_state(m):
        out["state"] = {"fault_kind": m.fault_kind, "shaft_speed_hz": m.shaft_speed_hz, "seed": m.seed}

    def on_alarm(m):
        out["alarms"].append({"level": m.level, "verdict": m.verdict, "message": m.message})

    def on_diag(m):
        out["diagnostics"] += 1

    def on_rosout(m):
        if m.name.startswith(("rigsim", ns.strip("/"))):
            out["rosout"].append({"name": m.name, "level": m.level, "msg": m.msg})

    node.create_subscription(AccelBlock, f"{ns}/accel", on_accel, stream)
    node.create_subscription(TachoBlock, f"{ns}/tacho", on_tacho, stream)
    node.create_subscription(BearingAlarm, f"{ns}/alarm", on_alarm, stream)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, stream)
    node.create_subscription(Log, "/rosout", on_rosout, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    # the parameter clients exist from the start, so that their reply paths are matched long
    # before the requests (the simulator runs only a few seconds)
    clients = None
    if sim_node:
        clients = (
            node.create_client(ListParameters, f"{sim_node}/list_parameters"),
            node.create_client(GetParameters, f"{sim_node}/get_parameters"),
        )
    ready = os.environ.get("PEER_READY_FILE")
    if ready:
        for _ in range(10):
            rclpy.spin_once(node, timeout_sec=0.05)
        open(ready, "w").close()
    state_sub = None
    t0 = time.time()
    graph = {}
    while time.time() - t0 < timeout and out["accel"]["count"] < want:
        rclpy.spin_once(node, timeout_sec=0.05)
        # join the latched state late, after a second of stream; ask for the parameters
        # while the simulator surely still runs
        if state_sub is None and out["accel"]["count"] >= 10:
            state_sub = node.create_subscription(RigState, f"{ns}/state", on_state, latched)
            if clients:
                out["parameters"] = parameters(node, clients)
        # the graph once half the stream is in, so that late nodes are found too
        if out["accel"]["count"] >= max(10, want // 2) and not graph:
            graph["nodes"] = sorted(f"{n_ns.rstrip('/')}/{n}" for n, n_ns in node.get_node_names_and_namespaces())
            graph["topics"] = {t: types for t, types in node.get_topic_names_and_types()}
            graph["endpoints"] = {}

            def endpoints(t, no_mangle=False):
                return [
                    {
                        "node": f"{i.node_namespace.rstrip('/')}/{i.node_name}",
                        "type": i.topic_type,
                        "hash": str(i.topic_type_hash),
                        "reliability": i.qos_profile.reliability.name,
                        "durability": i.qos_profile.durability.name,
                    }
                    for i in node.get_publishers_info_by_topic(t, no_mangle)
                    + node.get_subscriptions_info_by_topic(t, no_mangle)
                ]

            # every topic, and the DDS topics of every service of the rigsim nodes
            for t in graph["topics"]:
                graph["endpoints"][t] = endpoints(t)
            graph["services"] = {}
            for n, n_ns in node.get_node_names_and_namespaces():
                if not n.startswith("rigsim"):
                    continue
                for svc, _ in node.get_service_names_and_types_by_node(n, n_ns):
                    graph["services"][svc] = endpoints(f"rq{svc}Request", True) + endpoints(
                        f"rr{svc}Reply", True
                    )
    # a little longer for the latched state, the last alarms and /rosout
    t1 = time.time()
    while time.time() - t1 < 1.5:
        rclpy.spin_once(node, timeout_sec=0.05)
    out["graph"] = graph
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()


def call(node, client, request):
    if not client.wait_for_service(timeout_sec=5.0):
        return None
    # a request sent the moment the service is found can lose its reply while the reply
    # path is still being matched (as with any DDS service): ask again, three times at most
    for _ in range(3):
        fut = client.call_async(request)
        t0 = time.time()
        while not fut.done() and time.time() - t0 < 2.0:
            rclpy.spin_once(node, timeout_sec=0.05)
        if fut.done():
            return fut.result()
    return None


def parameters(node, clients):
    list_client, get_client = clients
    lst = call(node, list_client, ListParameters.Request())
    if lst is None:
        return {"error": "list_parameters: no reply"}
    names = list(lst.result.names)
    req = GetParameters.Request()
    req.names = names
    got = call(node, get_client, req)
    if got is None:
        return {"names": names, "error": "get_parameters: no reply"}
    values = {}
    for n, v in zip(names, got.values):
        values[n] = {"type": v.type, "bool": v.bool_value, "int": v.integer_value, "double": v.double_value, "string": v.string_value}
    return {"names": names, "values": values}


if __name__ == "__main__":
    main()
