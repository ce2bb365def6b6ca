"""End-of-line batch: `calibrate --nodes` of 1, 4 and 16 simulated units on one vcan bus:
wall time (target: 16 units <= 1.2x one unit), the bus load the batch put on the wire, frames lost,
and every unit's calibrated error at 20 random orientations.

Run (from the repository root, after a build; vcan through the project's VM):
  scripts/with-vcan /usr/bin/python3 bench/batch_bench.py [--units 1,4,16] [--seconds S]
      [--orientations N] [--quick]
Per batch size: N inclino-device processes (nodes 10.., one secret), then twice
`inclino-gateway calibrate --nodes 10-.. --rig sim --seconds S --bitrate 250000
--sdo-timeout-ms 5000`: first alone (the wall time and where it goes), then with
`candump -L -d -r 8MiB vcan0` capturing the bus (its load; the frames the kernel dropped for
candump are counted and printed: the load is whole only when that count is 0; candump's CPU
in the guest grows with the frame rate, so it would slow the larger batches' emulated devices
more)
(the bus plan of gateway/calibrate/bus_plan.hpp: Tilt and Accel paused, Raw every n-th sample's mean).
The bus load comes from that capture through `inclino-gateway decode --stats` (worst-case
stuffing, 250 kbit/s): the mean over the batch and the busiest second while every unit was in its
session (see load_of), also without the sim rig's own SDO writes to 0x5F00 (a real fixture
turns mechanically and sends nothing). Frames lost are the
units' own counts (result.json: Raw frames lost or corrupt). Then every unit's sim rig is moved
to the same random orientations (seed 7, within +-60 deg) over SDO and the mean of 100 of its
Tilt frames (decoded by hand: int16 LE 0.01 deg, bytes 0-1 pitch, 2-3 roll) is compared with
the rig's angles, beside the largest predicted p95 upper bound of the units' certificates
(0x2101:3). Prints figures and BENCH-ROW lines; exit 1 only when a batch fails.
INCLINO_BIN_DIR overrides build/bin."""

import argparse
import json
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402
from vcan_lib import lib  # noqa: E402  (starts devices, SDO, secrets)

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--units", default="1,4,16", help="batch sizes, comma-separated")
ap.add_argument("--seconds", default="2", help="capture time per face, s (calibrate --seconds)")
ap.add_argument("--orientations", type=int, default=20)
ap.add_argument("--quick", action="store_true", help="1 and 2 units, 3 orientations (smoke run)")
ap.add_argument("--keep", metavar="DIR",
                help="keep each batch's --out folder, its bus log and the gateway's stderr in "
                     "DIR/batch-N (under scripts/with-vcan DIR must be writable there: build/, "
                     "the host's 9p mount, where sixteen units' reports take longer than on the "
                     "guest's tmpfs: 0.45 against 0.08 s on 2026-12-18)")
args = ap.parse_args()
if args.quick:
    args.units, args.orientations = "1,2", 3
sizes = [int(x) for x in args.units.split(",")]
gateway = os.path.join(os.environ["INCLINO_BIN_DIR"], "inclino-gateway")
FILTER_WINDOW = 10  # samples of the moving average (0x2002 default)


def sim_rig_sdo(line):
    """A frame of the sim rig's own SDO traffic: an expedited request to, or its answer from,
    0x5F00 (the simulated table; a real fixture turns mechanically and sends nothing). candump -L
    data bytes 1-2 are the index, little-endian: "005F"."""
    frame = line.split()[2]
    cid, data = frame.split("#")
    return 0x580 <= int(cid, 16) <= 0x67F and data[2:6].upper() == "005F"


def load_of(log_path, nodes):
    """(mean load %, busiest second's load %, the same without the sim rig's SDO) at 250 kbit/s,
    worst-case stuffing, by decode: the mean over the whole capture, the busiest whole second
    while every unit was in its session (from the last unit's first Raw frame to the first unit's
    last; after its store a unit's Tilt runs at its default 100 Hz again, which is the bus of
    normal operation, not the batch's)."""
    def stats(path):
        p = subprocess.run([gateway, "decode", "--log", path, "--stats", "--json"],
                           capture_output=True, text=True, check=True)
        s = next(json.loads(x) for x in p.stdout.splitlines() if '"type":"stats"' in x)
        return next(b["worst"] for b in s["bus_load_percent"] if b["bit_rate"] == 250000)
    with open(log_path) as f:
        lines = [(float(x[1:x.index(")")]), x) for x in f]
    raw_ids = {f"{0x380 + n:03X}" for n in nodes}
    raw = {}
    for t, x in lines:
        cid = x.split()[2].split("#")[0]
        if cid in raw_ids:
            raw.setdefault(cid, []).append(t)
    begin = max(v[0] for v in raw.values())
    end = min(v[-1] for v in raw.values())
    busiest = [0.0, 0.0]
    busiest_frames = []
    sec = begin
    while sec + 1.0 <= end:
        chunk = [x for t, x in lines if sec <= t <= sec + 1.0]
        for k, frames in enumerate((chunk, [x for x in chunk if not sim_rig_sdo(x)])):
            with tempfile.NamedTemporaryFile("w", suffix=".log", delete=False) as f:
                # decode's span is the slice's first to last frame (just under 1 s: the load
                # read is at most a frame period high).
                f.writelines(frames)
                path = f.name
            load = (stats(path) or 0.0) if len(frames) > 1 else 0.0
            if load > busiest[k]:
                busiest[k] = load
                if k == 1:
                    busiest_frames = frames
            os.unlink(path)
        sec += 1.0
    return stats(log_path), busiest[0], busiest[1], composition(busiest_frames)


def composition(frames):
    """What a second's frames were: {kind: count}, kind by COB-ID (CiA 301 predefined
    connection set) and, for an SDO request or answer that names one, its object index."""
    kinds = {}
    for x in frames:
        cid, data = x.split()[2].split("#")
        c = int(cid, 16)
        base = c & 0x780
        if base == 0x380:
            kind = "Raw (TPDO3)"
        elif base in (0x180, 0x280):
            kind = "Tilt/Accel TPDO"
        elif base in (0x580, 0x600):
            cs = int(data[0:2], 16) >> 5 if data else -1
            # initiate requests, their answers and aborts name the index; segments do not
            named = (base == 0x600 and cs in (1, 2, 4)) or (base == 0x580 and cs in (2, 3, 4))
            kind = f"SDO {data[4:6]}{data[2:4]}".upper() if named else "SDO segment"
        elif base == 0x480:
            kind = "Alarm TPDO"
        elif base == 0x700:
            kind = "heartbeat"
        elif base == 0x080:
            kind = "EMCY"
        else:
            kind = f"other {cid}"
        kinds[kind] = kinds.get(kind, 0) + 1
    return kinds


def tilt_error(bus_, devs, orientations):
    """{node: max |error| deg} over the orientations (pitch and roll)."""
    sdos = {d.node: lib.Sdo(bus_, d.node) for d in devs}
    worst = {d.node: 0.0 for d in devs}
    for pitch, roll in orientations:
        for d in devs:
            sdos[d.node].write_float(0x5F00, 2, 0.0)
            sdos[d.node].write_float(0x5F00, 1, pitch)
            sdos[d.node].write_float(0x5F00, 2, roll)
        # The writes are confirmed: after FILTER_WINDOW more samples each shows only the new
        # orientation; then 100 frames (1 s) of each.
        frames = lib.take_per_node(bus_, [d.node for d in devs], FILTER_WINDOW + 100, 120)
        for d in devs:
            tilt = [struct.unpack_from("<hh", bytes(m.data)) for m in frames[d.node][FILTER_WINDOW:]]
            ep = statistics.mean(t[0] for t in tilt) / 100 - pitch
            er = statistics.mean(t[1] for t in tilt) / 100 - roll
            worst[d.node] = max(worst[d.node], abs(ep), abs(er))
    return worst


def unit_steps(result):
    """{step: ms} of one unit's result.json: its timings' top-level steps (the barrier's wait
    `table_wait_ms` apart from the step it interrupts), summed over the faces the rig move, the
    settling, the capture and the face-end check (`face_*`, parts of capture_ms), and the time
    its SDO requests waited for the batch's budget (parts of every step)."""
    timings = result["timings"]
    steps = {k: v for k, v in timings.items() if k.endswith("_ms")}
    for part in ("rig_ms", "settle_ms", "capture_ms", "check_ms"):
        steps["face_" + part] = sum(f[part] for f in timings.get("faces", []))
    steps["sdo_budget_wait_ms"] = result.get("bus", {}).get("sdo_budget_wait_ms", 0)
    return steps


def print_turns(results):
    """The table's turns of each larger batch: when the units came (ms after the batch's start),
    the first, the median and the last, and which unit was last: the one the batch waited for."""
    for r in results:
        if r["units"] < 2:
            continue
        print(f"table turns of {r['units']}: arrived ms (first / median / last, last node)")
        for k, turn in enumerate(zip(*r["turns"].values())):
            at = sorted((t["arrived_ms"], node) for node, t in zip(r["turns"], turn))
            print(f"  {k + 1} {turn[0]['step']:<20} {at[0][0]:6d} / {at[len(at) // 2][0]:6d} / "
                  f"{at[-1][0]:6d} (node {at[-1][1]})")


def print_steps(results):
    """Where the time goes: per step, one unit's ms beside the median and the slowest unit of
    each larger batch, and the wall time outside the units' runs (gateway start, reports)."""
    keys = []
    for r in results:
        for s in r["steps"]:
            keys += [k for k in s if k not in keys]
    head = "".join(f" {str(r['units']) + ' med':>9} {str(r['units']) + ' max':>9}"
                   for r in results)
    print(f"{'step (ms)':<28}{head}")
    for k in keys:
        cells = ""
        for r in results:
            v = [s.get(k, 0) for s in r["steps"]]
            cells += f" {statistics.median(v):9.0f} {max(v):9.0f}"
        print(f"{k:<28}{cells}")
    cells = "".join(f" {'':>9} {(r['wall_s'] - max(r['durations'])) * 1000:9.0f}"
                    for r in results)
    print(f"{'wall - slowest unit':<28}{cells}")
    for k in results[0]["outside_ms"]:
        cells = "".join(f" {'':>9} {r['outside_ms'][k]:9.0f}" for r in results)
        print(f"{'  ' + k:<28}{cells}")


def cpu_s(pid):
    """CPU seconds (user + system) process `pid` has used so far (/proc/PID/stat fields 14, 15)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def calibrate(devs, n, name, capture):
    """One `calibrate --nodes` of devs (exits on failure): (CompletedProcess, wall s, guest CPU
    s by process, launch and exit times, and when `capture` (the candump log's path, the frames
    the kernel dropped for candump))."""
    if args.keep:
        out = os.path.join(args.keep, name)
        os.makedirs(out, exist_ok=True)
    else:
        out = tempfile.mkdtemp(prefix=f"inclino-{name}-")
    dump_path = os.path.join(out, "bus.log")
    dump = None
    with open(dump_path, "wb") as dump_file:
        if capture:
            dump = lib.candump(dump_file)  # 8 MiB buffer; drops reported (inclino_test_lib)
        gateway_children_before = sum(os.times()[2:4])
        devices_before = sum(cpu_s(d.proc.pid) for d in devs)
        dump_before = cpu_s(dump.pid) if dump else 0.0
        t0 = time.monotonic()
        launched_s = time.time()
        gw = subprocess.Popen([gateway, "calibrate", "--can", "vcan0", "--nodes",
                               f"10-{9 + n}", "--secret-file", devs[0].secret_file, "--rig",
                               "sim", "--seconds", args.seconds, "--bitrate", "250000",
                               "--out", out, "--json", "--sdo-timeout-ms", "5000"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        stdout, stderr = gw.communicate()
        wall = time.monotonic() - t0
        exited_s = time.time()
        # The guest's CPU over the batch, by process: the gateway's from its rusage.
        cpu = {"devices": sum(cpu_s(d.proc.pid) for d in devs) - devices_before,
               "candump": cpu_s(dump.pid) - dump_before if dump else 0.0,
               "gateway": sum(os.times()[2:4]) - gateway_children_before}
        if dump:
            dump.terminate()
            dump.wait(timeout=10)
    dropped = lib.strip_dropcount(dump_path) if dump else 0
    with open(os.path.join(out, "calibrate.stderr"), "w") as f:
        f.write(stderr)
    if gw.returncode != 0:
        try:
            why = {u["node"]: (u["failed_step"], u["error"])
                   for u in json.loads(stdout)["units"] if not u["ok"]}
        except (ValueError, KeyError):
            why = stderr[-3000:]
        sys.exit(f"batch of {n} failed ({gw.returncode}): {why}")
    p = subprocess.CompletedProcess(gw.args, gw.returncode, stdout, stderr)
    return p, wall, cpu, launched_s, exited_s, (dump_path, dropped) if capture else None


def run_batch(n):
    secret = os.urandom(32)
    bus_ = lib.bus("vcan0")
    devs = []
    try:
        for i in range(n):
            d = lib.Device(node=10 + i, seed=600 + i)
            lib.write_secret(d.secret_file, secret)
            d.secret = secret
            d.start(bus_)
            devs.append(d)
        # Run 1, the timing: nothing else in the guest. Run 2, the same batch again with
        # candump capturing the bus for its load: candump takes a CPU share of the two vCPUs
        # that grows with the frame rate (see the CPU lines), which would slow the emulated
        # devices and the gateway of the larger batches more than the smaller ones.
        p, wall, cpu, launched_s, exited_s, _ = calibrate(devs, n, f"batch-{n}", False)
        p2, wall2, cpu2, _, _, (dump_path, dropped) = calibrate(devs, n, f"batch-{n}-captured",
                                                                True)
        batch = json.loads(p.stdout)
        lost = sum(u["result"]["capture"]["raw_lost"] + u["result"]["capture"]["raw_corrupt"]
                   for b in (batch, json.loads(p2.stdout)) for u in b["units"])
        mean_load, busiest, busiest_no_rig, busiest_kinds = load_of(dump_path,
                                                                    [d.node for d in devs])
        errors = tilt_error(bus_, devs, lib.random_orientations(args.orientations, 60, seed=7))
        return {"units": n, "wall_s": wall, "plan": batch["options"]["bus_plan"], "lost": lost,
                "mean_load": mean_load, "busiest_load": busiest,
                "busiest_no_rig": busiest_no_rig, "busiest_kinds": busiest_kinds, "cpu": cpu,
                "candump_dropped": dropped,
                "wall_captured_s": wall2, "cpu_captured": cpu2,
                "errors": errors,
                "durations": [u["result"]["duration_s"] for u in batch["units"]],
                "steps": [unit_steps(u["result"]) for u in batch["units"]],
                "turns": {u["node"]: u["result"]["timings"].get("turns", [])
                          for u in batch["units"]},
                # the wall time outside the units' runs: the gateway's start to the batch's
                # start, the batch's span beyond its slowest unit (threads starting, each unit's
                # report after its total_ms), the batch files and the exit
                "outside_ms": {
                    "process start": (batch["started_at_s"] - launched_s) * 1000,
                    "batch beyond slowest unit":
                        (batch["finished_at_s"] - batch["started_at_s"]
                         - max(u["result"]["duration_s"] for u in batch["units"])) * 1000,
                    "batch files, exit": (exited_s - batch["finished_at_s"]) * 1000},
                "p95_high": max(u["certificate_p95_high_deg"] or 0 for u in batch["units"]),
                # each unit's error against its own certificate: part-to-part spread apart
                "vs_own_cert": max(errors[u["node"]] / u["certificate_p95_high_deg"]
                                   for u in batch["units"] if u["certificate_p95_high_deg"])}
    finally:
        for d in devs:
            d.stop()
        bus_.shutdown()


results = [run_batch(n) for n in sizes]
print(f"calibrate --nodes, --rig sim --seconds {args.seconds} --bitrate 250000, default "
      f"--verify; {os.uname().release} (under scripts/with-vcan: QEMU TCG)")
print(f"{'units':>5} {'wall s':>7} {'vs 1':>6} {'captured':>8} {'divider':>7} {'plan %':>7} {'mean %':>7} "
      f"{'busiest s %':>11} {'w/o rig %':>9} {'lost':>5} {'error max deg':>13} {'median':>7} "
      f"{'cert p95+':>9} {'err/own p95+':>12} {'dump lost':>9}")
one = results[0]["wall_s"]
for r in results:
    e = list(r["errors"].values())
    print(f"{r['units']:5d} {r['wall_s']:7.1f} {r['wall_s'] / one:6.2f} "
          f"{r['wall_captured_s']:8.1f} "
          f"{r['plan']['raw_divider']:7d} {r['plan']['load_percent']:7.1f} {r['mean_load']:7.1f} "
          f"{r['busiest_load']:11.1f} {r['busiest_no_rig']:9.1f} {r['lost']:5d} {max(e):13.4f} "
          f"{statistics.median(e):7.4f} "
          f"{r['p95_high']:9.4f} {r['vs_own_cert']:12.2f} {r['candump_dropped']:9d}")
print_steps(results)
print_turns(results)
for r in results:
    for what, c, w in (("", r["cpu"], r["wall_s"]),
                       (" (captured)", r["cpu_captured"], r["wall_captured_s"])):
        print(f"guest CPU during the batch of {r['units']}{what}: devices {c['devices']:.1f} s, "
              f"gateway {c['gateway']:.1f} s, candump {c['candump']:.1f} s = "
              f"{100 * sum(c.values()) / (os.cpu_count() * w):.0f} % of {os.cpu_count()} vCPUs "
              f"x {w:.1f} s")
for r in results:
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(r["busiest_kinds"].items(),
                                                     key=lambda kv: -kv[1]))
    print(f"busiest second of {r['units']} (w/o rig), frames: {kinds}")
for r in results:
    e = list(r["errors"].values())
    ratio = r["wall_s"] / one
    row(f"batch of {r['units']}: wall time", r["wall_s"], "s", "one unit", one, ratio,
        "<= 1.2 (16 units)" if r["units"] == 16 else "",
        (ratio <= 1.2) if r["units"] == 16 else None,
        f"Raw every {r['plan']['raw_divider']}. sample; busiest second in session "
        f"{r['busiest_load']:.1f} % "
        f"of 250 kbit/s ({r['busiest_no_rig']:.1f} % without the sim rig's SDO; plan "
        f"{r['plan']['load_percent']:.1f} %); {r['lost']} Raw frames lost; "
        f"{r['wall_captured_s']:.1f} s ({r['wall_captured_s'] / results[0]['wall_captured_s']:.2f}"
        f"x) with candump capturing ({r['candump_dropped']} frames dropped for candump)")
    row(f"batch of {r['units']}: calibrated error at {args.orientations} orientations, worst unit",
        max(e), "deg", "the units' largest certificate p95 (upper bound)", r["p95_high"],
        max(e) / r["p95_high"] if r["p95_high"] else None, "", None,
        f"median unit {statistics.median(e):.4f} deg; largest error / the unit's own p95 upper "
        f"bound {r['vs_own_cert']:.2f}")
