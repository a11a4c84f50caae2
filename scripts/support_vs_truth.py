#!/usr/bin/env python3
"""Support-plane centre against ground truth on the reference harness's synthetic scenes.

For every object of ../shared/bench's scenes (`./run_all.sh scenes` writes them and their truth),
runs `twinpick perceive` with the scene's ROI and prints, in the table plane, the distance from
the true footprint centre to the support centre and to the plain centroid.
Usage: python3 scripts/support_vs_truth.py [SCENES_DIR]   (after `cargo build`)
"""
import json, math, os, subprocess, sys, tempfile

scenes = sys.argv[1] if len(sys.argv) > 1 else os.path.expanduser("~/.cache/twinpick-bench/out/scenes")
target = os.environ.get("CARGO_TARGET_DIR", os.path.join(os.path.dirname(__file__), "..", "target"))
exe = os.path.join(target, "debug", "twinpick")


def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


worst = []
for i in range(3):
    truth = json.load(open(f"{scenes}/scene{i}_gt.json"))
    lo, hi = truth["roi_cam"]["min"], truth["roi_cam"]["max"]
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as cfg:
        cfg.write(f"[roi]\ncenter_m = {[(a + b) / 2 for a, b in zip(lo, hi)]}\nsize_m = {[b - a for a, b in zip(lo, hi)]}\n")
    out = json.loads(subprocess.check_output([exe, "perceive", f"{scenes}/scene{i}.pcd", "--config", cfg.name, "--json"]))
    os.unlink(cfg.name)
    n, d = truth["table_plane_cam"][:3], truth["table_plane_cam"][3]

    def on_plane(p):
        s = sum(a * b for a, b in zip(n, p)) + d
        return [p[k] - s * n[k] for k in range(3)]

    for obj in truth["objects"]:
        foot = on_plane(obj["centroid_cam"])
        seen = obj["visible_centroid_cam"] or obj["centroid_cam"]
        found = min(out["objects"], key=lambda o: dist(o["centroid"], seen))
        e_support = 1000 * dist(on_plane(found["support_center"]), foot)
        e_centroid = 1000 * dist(on_plane(found["centroid"]), foot)
        worst.append(e_support)
        print(f"scene{i} {obj['name']:7s} support centre {e_support:5.1f} mm   centroid {e_centroid:5.1f} mm   [{found['support_method']}]")
print(f"worst support-centre error: {max(worst):.1f} mm over {len(worst)} objects")
