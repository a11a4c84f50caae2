"""Seconds from starting `twinpick twin` to ur_rtde's first accepted control connection (the
dashboard checked, RTDE set up, the control script sent, read, checked and running), over a
few starts. Run from the repository root after a build (pip install ur-rtde):

    cargo build && python3 scripts/twin_startup.py [STARTS] [cb3|e-series]
"""

import subprocess
import sys
import time

import rtde_control

starts = int(sys.argv[1]) if len(sys.argv) > 1 else 3
controller = sys.argv[2] if len(sys.argv) > 2 else "cb3"
for _ in range(starts):
    t0 = time.monotonic()
    twin = subprocess.Popen(
        [
            "target/debug/twinpick",
            "twin",
            "scenarios/empty_belt.toml",
            "--controller",
            controller,
            "--for",
            "30",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    while True:
        try:
            control = rtde_control.RTDEControlInterface("127.0.0.1")
            break
        except RuntimeError:
            time.sleep(0.05)
    print(f"{time.monotonic() - t0:.2f} s")
    control.stopScript()
    control.disconnect()
    twin.kill()
    twin.wait()
    time.sleep(1.0)
