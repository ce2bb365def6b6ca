"""Calibration overhead: `calibrate --rig sim` wall time minus the six capture times, split into
its steps, from result.json's "timings" that the gateway writes.

Run (from the repository root, after a build; vcan through the project's VM):
  scripts/with-vcan /usr/bin/python3 bench/calibrate_bench.py [--runs N] [--seconds S] [--quick]
Starts one simulated inclino-device on vcan0, calibrates it N times (default 3) and prints, per
step, the median over the runs. Targets of the issue: everything but the settling <= 1.5 s;
settling <= 0.5 s per face. Prints figures; asserts nothing (exit 1 only when a run fails).
INCLINO_BIN_DIR overrides build/bin."""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402
from vcan_lib import lib  # noqa: E402  (starts devices, writes secrets)

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--runs", type=int, default=3)
ap.add_argument("--seconds", default="3", help="capture time per face, s (calibrate --seconds)")
ap.add_argument("--verify", default="30:-20,-45:15", help="calibrate --verify (or none)")
ap.add_argument("--quick", action="store_true", help="one run, 2 s faces (a smoke run)")
args = ap.parse_args()
if args.quick:
    args.runs, args.seconds = 1, "2"
gateway = os.path.join(os.environ["INCLINO_BIN_DIR"], "inclino-gateway")

bus = lib.bus(filters=[{"can_id": 0x700, "can_mask": 0x780}])
dev = lib.Device(node=5, seed=11)
dev.start(bus)
runs = []
try:
    for i in range(args.runs):
        out = tempfile.mkdtemp(prefix="inclino-calbench-")
        p = subprocess.run([gateway, "calibrate", "--can", "vcan0", "--node", "5", "--secret-file",
                            dev.secret_file, "--rig", "sim", "--seconds", args.seconds,
                            "--verify", args.verify, "--out", out],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            sys.exit(f"calibrate failed ({p.returncode}): {p.stderr[-2000:]}")
        with open(os.path.join(out, "result.json")) as f:
            runs.append(json.load(f)["timings"])
finally:
    dev.stop()


def med(values):
    return statistics.median(values) / 1000.0


faces = [f for t in runs for f in t["faces"]]
steps = ["find_ms", "unlock_ms", "solve_ms", "write_ms", "commit_ms", "compensation_ms",
         "certificate_ms", "store_ms"]
rows = []
for s in steps:
    rows.append((s[:-3], med([t.get(s, 0) for t in runs])))
per_run_faces = [t["faces"] for t in runs]
rig = med([sum(f["rig_ms"] for f in fs) for fs in per_run_faces])
check = med([sum(f["check_ms"] for f in fs) for fs in per_run_faces])
rows += [("rig moves (6)", rig), ("Raw-window checks (6)", check)]
overhead = sum(v for _, v in rows)
settle = [f["settle_ms"] / 1000.0 for f in faces]
odr_hz = 100.0  # the sim's default ODR: the device's own clock for the settling in samples
settle_dev = [f["settle_samples"] / odr_hz for f in faces]
capture = [f["capture_ms"] / 1000.0 for f in faces]
total = med([t["total_ms"] for t in runs])
verify = med([t.get("verify_positions_ms", 0) for t in runs])

print(f"calibrate --rig sim --seconds {args.seconds} --verify {args.verify}: {args.runs} run(s), "
      f"medians; {os.uname().release} (under scripts/with-vcan: QEMU TCG)")
print(f"{'step':28} {'s':>8}")
for name, v in rows:
    print(f"{name:28} {v:8.3f}")
print(f"{'= overhead (all but capture, settling, verification)':28} {overhead:8.3f}   target <= 1.5 s "
      f"({'met' if overhead <= 1.5 else 'missed'})")
print(f"settling per face: median {statistics.median(settle):.3f} s, max {max(settle):.3f} s over "
      f"{len(settle)} faces   target <= 0.5 s ({'met' if max(settle) <= 0.5 else 'missed'})")
print(f"  in the device's time (samples / 100 Hz): median {statistics.median(settle_dev):.3f} s, "
      f"max {max(settle_dev):.3f} s (wall time stretches when the emulated device falls behind)")
print(f"capture per face: median {statistics.median(capture):.3f} s (asked {args.seconds} s)")
print(f"verification positions: {verify:.3f} s (settling and 10 snapshots each)")
print(f"total wall time: {total:.3f} s; six captures {sum(capture) / args.runs:.3f} s of it")
row("calibrate --rig sim overhead (all but capture, settling, verification)", overhead, "s",
    "issue target 1.5 s", 1.5, overhead / 1.5, "<= 1", overhead <= 1.5,
    f"find {rows[0][1]:.2f} s, unlock {rows[1][1]:.2f} s")
row("calibrate settling per face, max (device time)", max(settle_dev), "s", "issue target 0.5 s",
    0.5, max(settle_dev) / 0.5, "<= 1", max(settle_dev) <= 0.5,
    f"wall time: median {statistics.median(settle):.2f} s, max {max(settle):.2f} s")
