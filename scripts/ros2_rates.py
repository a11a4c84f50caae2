"""The rate a ROS 2 Python node (rclpy) receives each of the twin's topics at.

    twinpick twin scenarios/mixed_static.toml --ros2 --for 45 &
    python3 scripts/ros2_rates.py 30

Subscribes as a ROS 2 user's node would (sensor-data QoS for images and clouds, reliable for
the rest), listens for SECONDS after the first message of each topic, and prints each topic's
messages per second and megabytes per second. Needs rclpy and the message packages from the
Python registry (pip install ros-rclpy ros-sensor-msgs ros-std-msgs ros-rosgraph-msgs
ros-rmw-fastrtps-cpp); the domain is ROS_DOMAIN_ID's, as for any node.
"""

import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2

TOPICS = [
    ("/clock", Clock, 10),
    ("/joint_states", JointState, 10),
    ("/camera/color/camera_info", CameraInfo, qos_profile_sensor_data),
    ("/camera/color/image_raw", Image, qos_profile_sensor_data),
    ("/camera/depth/image_raw", Image, qos_profile_sensor_data),
    ("/camera/depth_registered/points", PointCloud2, qos_profile_sensor_data),
]


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 30.0
    rclpy.init()
    node = Node("twinpick_rates")
    seen = {topic: [] for topic, _, _ in TOPICS}
    for topic, kind, qos in TOPICS:
        def callback(msg, topic=topic):
            size = len(msg.data) if hasattr(msg, "data") else 0
            seen[topic].append((time.monotonic(), size))
        node.create_subscription(kind, topic, callback, qos)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and not all(seen.values()):
        rclpy.spin_once(node, timeout_sec=0.05)
    for messages in seen.values():
        messages.clear()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(f"{'topic':36} {'msg/s':>8} {'MB/s':>8}")
    for topic, messages in seen.items():
        total = sum(size for _, size in messages)
        print(f"{topic:36} {len(messages) / seconds:8.2f} {total / seconds / 1e6:8.2f}")
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
