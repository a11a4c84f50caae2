#!/usr/bin/env python3
"""A model's accuracy on a twin-rendered set, by the pose the objects rest in.

    cargo run -q -- classify --json $(find SET -name '*_crop.png' | sort) | python3 scripts/accuracy_by_pose.py SET

Reads `twinpick classify --json` on stdin; SET is a folder `twinpick dataset synth` wrote, whose
manifest.json names each video number's pose (crops are INSTANCE_VIDEO_FRAME_crop.png, and the
family is the instance's name without its number).
"""

import collections
import json
import re
import sys

CROP = re.compile(r"(?P<family>.+)_\d+_(?P<video>\d+)_\d+_crop\.png$")


def main(set_dir: str) -> None:
    with open(f"{set_dir}/manifest.json") as f:
        videos = json.load(f).get("videos", {})
    if not videos:
        sys.exit(f"{set_dir}/manifest.json: no `videos` (a set from before poses were rendered)")
    tally = collections.defaultdict(lambda: [0, 0])
    try:
        results = json.load(sys.stdin)
    except json.JSONDecodeError as e:
        sys.exit(f"stdin: expected the JSON array `twinpick classify --json` prints ({e})")
    for result in results:
        name = result["crop"].rsplit("/", 1)[-1]
        m = CROP.match(name)
        if m is None:
            sys.exit(f"{result['crop']}: expected INSTANCE_VIDEO_FRAME_crop.png")
        counts = tally[videos.get(m["video"], f"video {m['video']}")]
        counts[0] += result["label"] == m["family"]
        counts[1] += 1
    for pose, (right, n) in sorted(tally.items()):
        print(f"{pose}: {right} of {n}, {100 * right / n:.1f} %")
    right = sum(c[0] for c in tally.values())
    n = sum(c[1] for c in tally.values())
    print(f"all: {right} of {n}, {100 * right / n:.1f} %")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
