"""Listens to a `twinpick run --ros2` as a ROS 2 user's node would (rclpy on Fast DDS), until
the clock, the joints and a colour image have each arrived or the timeout passes. Prints one
JSON object: how many of each came and the last clock.

    python3 listen_run.py TIMEOUT_S
"""

import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState


def main():
    timeout_s = float(sys.argv[1])
    rclpy.init()
    node = Node("twinpick_run_listener")
    counts = {"clock": 0, "joints": 0, "color": 0}
    last = {}

    def count(name):
        def callback(msg):
            counts[name] += 1
            last[name] = msg
        return callback

    node.create_subscription(Clock, "/clock", count("clock"), 10)
    node.create_subscription(JointState, "/joint_states", count("joints"), 10)
    node.create_subscription(Image, "/camera/color/image_raw", count("color"),
                             qos_profile_sensor_data)
    print("listening", flush=True)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not all(v >= 3 for v in counts.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    clock = last.get("clock")
    print(json.dumps({
        "counts": counts,
        "clock": clock.clock.sec + clock.clock.nanosec * 1e-9 if clock else None,
        "color_bytes": len(last["color"].data) if "color" in last else 0,
    }), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
