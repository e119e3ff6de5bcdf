"""A stock ROS 2 Jazzy node that owns the clock: publishes rosgraph_msgs/Clock (best effort,
depth 1, as rclcpp's ClockQoS and `ros2 bag play --clock` do) from CLOCK_START_S on, 10 Hz,
advancing 0.1 s a tick, and records the /rosout lines of NODE with their stamps, the types on
/clock and NODE's use_sim_time.

Usage: rclpy_clock.py NODE CLOCK_START_S SECONDS"""
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Log
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock


def main():
    target, start_s, seconds = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = Node("jazzy_clock")
    clock_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
    pub = node.create_publisher(Clock, "/clock", clock_qos)
    base = target.rsplit("/", 1)[-1]
    out = {"rosout": [], "clock_types": None, "use_sim_time": None, "clock_published": [None, None]}

    def on_log(m):
        if m.name == base:
            out["rosout"].append({"stamp_s": m.stamp.sec + m.stamp.nanosec * 1e-9, "msg": m.msg})

    node.create_subscription(Log, "/rosout", on_log, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    t0 = time.time()
    tick = 0
    next_tick = t0
    while time.time() - t0 < seconds:
        if time.time() >= next_tick:
            sim = start_s + tick * 0.1
            msg = Clock()
            msg.clock.sec = int(sim)
            msg.clock.nanosec = int(round((sim - int(sim)) * 1e9))
            pub.publish(msg)
            if out["clock_published"][0] is None:
                out["clock_published"][0] = sim
            out["clock_published"][1] = sim
            tick += 1
            next_tick += 0.1
        rclpy.spin_once(node, timeout_sec=0.02)
        if out["clock_types"] is None and time.time() - t0 > 3.0:
            out["clock_types"] = dict(node.get_topic_names_and_types()).get("/clock")
            cli = node.create_client(GetParameters, f"{target}/get_parameters")
            if cli.wait_for_service(timeout_sec=5.0):
                req = GetParameters.Request()
                req.names = ["use_sim_time"]
                fut = cli.call_async(req)
                while not fut.done():
                    rclpy.spin_once(node, timeout_sec=0.02)
                out["use_sim_time"] = fut.result().values[0].bool_value
    print(json.dumps(out))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
