"""Reads a bag written by `twinpick run --mcap` with the MCAP project's own readers (the `mcap`
and `mcap-ros2-support` packages from the Python registry), decoding every message by the
schema the bag carries. Prints one JSON object: each topic's type and message count, the
static transforms' frames, and writes the first colour image's and depth image's bytes to
the files given.

    python3 read_bag.py BAG FIRST_COLOR.bin FIRST_DEPTH.bin
"""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main():
    bag, color_out, depth_out = sys.argv[1:4]
    topics = {}
    first = {}
    last_log_time = 0
    ordered = True
    with open(bag, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        profile = reader.get_header().profile
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
            entry = topics.setdefault(channel.topic, {"type": schema.name, "count": 0,
                                                      "encoding": channel.message_encoding})
            entry["count"] += 1
            first.setdefault(channel.topic, msg)
            if channel.topic == "/clock":
                ordered = ordered and message.log_time >= last_log_time
                last_log_time = message.log_time
    color = first["/camera/color/image_raw"]
    depth = first["/camera/depth/image_raw"]
    with open(color_out, "wb") as f:
        f.write(bytes(color.data))
    with open(depth_out, "wb") as f:
        f.write(bytes(depth.data))
    cloud = first["/camera/depth_registered/points"]
    print(json.dumps({
        "profile": profile,
        "topics": topics,
        "clock_in_order": ordered,
        "static_frames": [(t.header.frame_id, t.child_frame_id)
                          for t in first["/tf_static"].transforms],
        "joint_names": list(first["/joint_states"].name),
        "truth_frames": [t.child_frame_id for t in first["/twin/ground_truth"].transforms],
        "color": {"width": color.width, "height": color.height, "encoding": color.encoding},
        "depth": {"encoding": depth.encoding, "step": depth.step},
        "cloud": {"width": cloud.width, "height": cloud.height, "point_step": cloud.point_step,
                  "fields": [f.name for f in cloud.fields]},
        "description_bytes": len(first["/robot_description"].data),
    }))


if __name__ == "__main__":
    main()
