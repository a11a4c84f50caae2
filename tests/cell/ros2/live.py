"""A ROS 2 user's node (rclpy, on Fast DDS) against `twinpick twin --ros2`.

Run by tests/cell/ros2_live.rs with ROS_DOMAIN_ID set to the test's own. It waits for the
twin's camera, joints and clock, sends a joint trajectory on the trajectory controller's
topic and waits for the joints to arrive, then sends one past a joint limit and checks the
arm stays. Prints one JSON object with what it saw.
"""

import json
import math
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from builtin_interfaces.msg import Duration
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2
from std_msgs.msg import Bool, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

ARM = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
       "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
PIXELS = [(320, 240), (200, 150), (450, 330)]


def main():
    timeout_s = float(sys.argv[1])
    rclpy.init()
    node = Node("twinpick_user")
    got = {}
    arrivals = {}

    def keep(name):
        def callback(msg):
            got[name] = msg
            arrivals.setdefault(name, []).append(time.monotonic())
        return callback

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(CameraInfo, "/camera/color/camera_info", keep("color_info"),
                             qos_profile_sensor_data)
    node.create_subscription(Image, "/camera/color/image_raw", keep("color"),
                             qos_profile_sensor_data)
    node.create_subscription(Image, "/camera/depth/image_raw", keep("depth"),
                             qos_profile_sensor_data)
    node.create_subscription(PointCloud2, "/camera/depth_registered/points", keep("cloud"),
                             qos_profile_sensor_data)
    node.create_subscription(JointState, "/joint_states", keep("joints"), 10)
    node.create_subscription(Clock, "/clock", keep("clock"), 10)
    node.create_subscription(String, "/robot_description", keep("description"), latched)
    trajectories = node.create_publisher(
        JointTrajectory, "/scaled_joint_trajectory_controller/joint_trajectory", 10)
    gripper = node.create_publisher(Bool, "/gripper/command", 10)

    def spin_until(done, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not done():
            rclpy.spin_once(node, timeout_sec=0.02)
        return done()

    out = {}
    wanted = ["color_info", "color", "depth", "cloud", "joints", "clock", "description"]
    out["all_topics"] = spin_until(lambda: all(w in got for w in wanted), timeout_s)
    out["missing"] = [w for w in wanted if w not in got]
    if not out["all_topics"]:
        print(json.dumps(out))
        return

    def arm_now():
        msg = got["joints"]
        return [msg.position[msg.name.index(n)] for n in ARM]

    info, color, depth, cloud = got["color_info"], got["color"], got["depth"], got["cloud"]
    out["info"] = {"width": info.width, "height": info.height, "k": list(info.k),
                   "frame_id": info.header.frame_id}
    out["color"] = {"width": color.width, "height": color.height,
                    "encoding": color.encoding, "bytes": len(color.data)}
    out["depth"] = {"encoding": depth.encoding, "bytes": len(depth.data),
                    "mm": [int.from_bytes(bytes(depth.data[2 * (v * depth.width + u):][:2]), "little")
                           for u, v in PIXELS]}
    import struct
    z = []
    for u, v in PIXELS:
        at = v * cloud.row_step + u * cloud.point_step + 8
        z.append(struct.unpack("<f", bytes(cloud.data[at:at + 4]))[0])
    out["cloud"] = {"width": cloud.width, "height": cloud.height, "point_step": cloud.point_step,
                    "fields": [f.name for f in cloud.fields], "bytes": len(cloud.data),
                    "z": [None if math.isnan(v) else v for v in z]}
    out["clock"] = got["clock"].clock.sec + got["clock"].clock.nanosec * 1e-9
    out["description_has_tool0"] = 'name="tool0"' in got["description"].data

    # Receive rates over a few seconds of listening.
    for name in arrivals:
        arrivals[name] = []
    spin_until(lambda: False, 3.0)
    out["rates_hz"] = {name: (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else 0.0
                       for name, t in arrivals.items()}

    start = arm_now()
    goal = list(start)
    goal[0] += 0.2
    goal[5] -= 0.3
    msg = JointTrajectory()
    msg.joint_names = list(reversed(ARM))
    point = JointTrajectoryPoint()
    point.positions = list(reversed(goal))
    point.time_from_start = Duration(sec=2, nanosec=0)
    msg.points = [point]
    trajectories.publish(msg)
    arrived = spin_until(
        lambda: max(abs(a - b) for a, b in zip(arm_now(), goal)) < 1e-3, 30.0)
    out["start"] = start
    out["goal"] = goal
    out["arrived"] = arrived
    out["after_goal"] = arm_now()

    beyond = list(goal)
    beyond[1] = -7.0
    msg.joint_names = ARM
    point.positions = beyond
    msg.points = [point]
    trajectories.publish(msg)
    spin_until(lambda: False, 3.0)
    out["after_refused"] = arm_now()

    # The gripper closes on its command topic: its fingers turn in /joint_states.
    def fingers():
        msg = got["joints"]
        return [msg.position[i] for i, n in enumerate(msg.name) if n.startswith("finger_")]

    open_fingers = fingers()
    gripper.publish(Bool(data=True))
    out["gripper_closed"] = spin_until(
        lambda: max(abs(a - b) for a, b in zip(fingers(), open_fingers)) > 0.2, 30.0)
    out["fingers"] = {"open": open_fingers, "closed": fingers()}
    print(json.dumps(out), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
