"""Scale: bus load, monitor CPU and decode throughput against the number of inclino-device nodes.

Run (from the repository root, after a build):
    scripts/with-vcan /usr/bin/python3 bench/scale_bench.py [--bin-dir DIR] [--counts 1,8,16,32]
    [--seconds S] [--quick]
The binaries come from --bin-dir, else $INCLINO_BIN_DIR, else build/bin.

Per node count N, in one run: N inclino-device processes on vcan0 (simulated sensor, each its own
--store, --node 1..N, --sim-seed n; default periods: Tilt 10 ms, Accel 100 ms, heartbeat 1000 ms),
all streaming before the window opens. In the window (--seconds, default 10): a `candump -L -d -r
8MiB vcan0` capture (the frames the kernel dropped for it are printed), `inclino-gateway monitor
--can vcan0 --json` (it watches every node in one process: one socket, one loop; its CPU is utime +
stime from /proc/PID/stat per wall second), the devices' CPU the same way, and the interface's
tx_packets (every frame sent, the kernel's count). After it: `inclino-gateway decode --log CAPTURE
--stats --json` gives frames/s, bit/s (worst-case stuffing and none, docs/benchmarks-scale.md) and
each node's Tilt rate and E2E lost frames; `decode --json` of the capture is timed for the
throughput. Prints one table; asserts nothing (exit 1 only when a count's capture holds no frame).
vcan has no bit rate: the load is computed from the frames, not measured on a wire. Under
scripts/with-vcan on a kernel without vcan this runs in a 2-vCPU QEMU TCG guest: CPU figures
include the emulation."""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import can

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402
from vcan_lib import lib  # noqa: E402  (candump with a large buffer, its drop count)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TICK = os.sysconf("SC_CLK_TCK")
IFACE = "vcan0"
TILT_HZ = 100.0  # default Tilt period 10 ms (0x1800:5)


def cpu_s(pid):
    """utime + stime of the whole process (every thread), seconds; 0 once it has gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except FileNotFoundError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / TICK


def tx_packets(iface):
    with open(f"/sys/class/net/{iface}/statistics/tx_packets") as f:
        return int(f.read())


def wait_all_tilt(nodes, timeout_s, procs):
    """Returns once a Tilt frame of every node has been heard; raises after timeout_s."""
    want = {0x180 + n for n in nodes}
    with can.Bus(interface="socketcan", channel=IFACE,
                 can_filters=[{"can_id": 0x180, "can_mask": 0x780}]) as bus:
        deadline = time.monotonic() + timeout_s
        while want:
            left = deadline - time.monotonic()
            if left <= 0:
                raise RuntimeError(f"no Tilt frame from nodes {sorted(i - 0x180 for i in want)} "
                                   f"within {timeout_s} s")
            m = bus.recv(timeout=min(left, 0.5))
            if m is not None:
                want.discard(m.arbitration_id)
            dead = [p.args[4] for p in procs if p.poll() is not None]
            if dead:
                raise RuntimeError(f"inclino-device of node(s) {dead} exited")


def stop(proc, sig=signal.SIGTERM):
    if proc is not None and proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run_count(bin_dir, n, seconds, warm_s, work, min_frames=200_000):
    gw = os.path.join(bin_dir, "inclino-gateway")
    dev_bin = os.path.join(bin_dir, "inclino-device")
    devs = []
    cap = mon = None
    capture = os.path.join(work, f"capture-{n}.log")
    mon_out = os.path.join(work, f"monitor-{n}.jsonl")
    try:
        for node in range(1, n + 1):
            d = os.path.join(work, f"dev{node}")
            os.makedirs(d, exist_ok=True)
            devs.append(subprocess.Popen(
                [dev_bin, "--can", IFACE, "--node", str(node), "--sensor", "sim", "--sim-seed",
                 str(node), "--store", os.path.join(d, "params.store")],
                stdout=subprocess.DEVNULL, stderr=open(os.path.join(d, "device.log"), "wb")))
        wait_all_tilt(range(1, n + 1), 60 + 5 * n, devs)
        time.sleep(warm_s)  # every stream at its period before the window opens
        with open(capture, "wb") as cf, open(mon_out, "wb") as mf:
            cap = lib.candump(cf, IFACE)
            mon = subprocess.Popen([gw, "monitor", "--can", IFACE, "--json"], stdout=mf,
                                   stderr=subprocess.DEVNULL)
            time.sleep(0.5)  # both sockets open (not a synchronisation of what is measured)
            t0, tx0 = time.monotonic(), tx_packets(IFACE)
            m0, d0 = cpu_s(mon.pid), sum(cpu_s(p.pid) for p in devs)
            time.sleep(seconds)  # the measurement window
            t1, tx1 = time.monotonic(), tx_packets(IFACE)
            m1, d1 = cpu_s(mon.pid), sum(cpu_s(p.pid) for p in devs)
            stop(cap, signal.SIGINT)
            stop(mon, signal.SIGINT)
    finally:
        stop(cap, signal.SIGINT)
        stop(mon, signal.SIGINT)
        for p in devs:
            stop(p)
    wall = t1 - t0
    dump_dropped = lib.strip_dropcount(capture)
    st = json.loads(subprocess.run([gw, "decode", "--log", capture, "--stats", "--json"],
                                   check=True, capture_output=True, text=True).stdout)
    # Throughput: the capture repeated to >= 200,000 frames (a 10 s capture alone decodes in
    # less time than the process takes to start under TCG; the seams are E2E repeats or gaps,
    # decoded like any frame).
    copies = max(1, -(-min_frames // max(1, st["frames"])))
    big = os.path.join(work, f"capture-{n}-x{copies}.log")
    with open(capture, "rb") as f:
        body = f.read()
    with open(big, "wb") as f:
        for _ in range(copies):
            f.write(body)
    t = time.perf_counter()
    subprocess.run([gw, "decode", "--log", big, "--json", "--out", os.devnull], check=True,
                   stderr=subprocess.DEVNULL)
    decode_s = time.perf_counter() - t
    os.remove(big)
    tilt = [s for s in st["streams"] if s["frame"] == "Tilt"]
    rates = [s["frames_per_s"] or 0.0 for s in tilt]
    mon_lost = {}
    with open(mon_out) as f:
        for line in f:
            try:
                j = json.loads(line)
            except ValueError:
                continue
            mon_lost[j["node"]] = j["e2e"]["lost"]  # cumulative: the last report counts
    load = {b["bit_rate"]: b for b in st["bus_load_percent"]}
    return {
        "n": n, "wall": wall, "frames": st["frames"], "fps": st["frames_per_s"] or 0.0,
        "bps_worst": st["bits_per_s_worst"] or 0.0, "bps_nominal": st["bits_per_s_nominal"] or 0.0,
        "load250": load[250000], "load500": load[500000],
        "tilt_nodes": len(tilt), "tilt_min": min(rates, default=0.0),
        "tilt_mean": sum(rates) / len(rates) if rates else 0.0,
        "lost": sum(s.get("lost", 0) for s in st["streams"]),
        "tx_fps": (tx1 - tx0) / wall, "mon_cpu": (m1 - m0) / wall, "dev_cpu": (d1 - d0) / wall,
        "mon_lost": sum(mon_lost.values()), "decode_s": decode_s,
        "decode_fps": copies * st["frames"] / decode_s if decode_s > 0 else 0.0,
        "copies": copies, "dump_dropped": dump_dropped,
    }


# Worst-case and nominal bits of a classic data frame (protocol/bus_load.hpp; Davis et al.
# 2007): standard id 8n + 47 (+ floor((34 + 8n - 1) / 4) stuff bits at worst).
def std_bits(n, worst):
    return 8 * n + 47 + ((34 + 8 * n - 1) // 4 if worst else 0)


def node_bits_per_s(worst):
    """One node at the default periods: Tilt 100/s and Accel 10/s (8 bytes), heartbeat 1/s (1)."""
    return 110 * std_bits(8, worst) + std_bits(1, worst)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin-dir", default=os.environ.get("INCLINO_BIN_DIR",
                                                        os.path.join(ROOT, "build", "bin")))
    ap.add_argument("--counts", default="1,8,16,32", help="node counts, comma-separated")
    ap.add_argument("--seconds", type=float, default=10.0, help="capture window per count")
    ap.add_argument("--quick", action="store_true", help="1 and 2 nodes, 2 s windows (smoke run)")
    a = ap.parse_args()
    counts = [1, 2] if a.quick else [int(c) for c in a.counts.split(",")]
    seconds, warm = (2.0, 0.5) if a.quick else (a.seconds, 2.0)
    work = tempfile.mkdtemp(prefix="scale_bench_")
    results = []
    try:
        for n in counts:
            r = run_count(a.bin_dir, n, seconds, warm, work, 0 if a.quick else 200_000)
            results.append(r)
            print(f"{n} nodes: {r['frames']} frames captured in {r['wall']:.1f} s "
                  f"({r['dump_dropped']} dropped for candump)", file=sys.stderr)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"Scale on {IFACE}, default periods (Tilt 10 ms, Accel 100 ms, heartbeat 1000 ms), "
          f"{seconds:.0f} s capture per count. Load = bit/s of every frame on the bus, worst-case "
          "stuffing / none, in % of the bit rate (vcan has none: computed).")
    print("| nodes | frames/s (kernel tx) | bit/s worst / nominal | load 250 kbit/s worst / nominal "
          "| load 500 kbit/s worst / nominal | Tilt/s per node min / mean (100) | lost (E2E, "
          "capture) | monitor CPU | monitor lost | devices CPU | decode frames/s (x bus) | computed "
          "at the default periods: bit/s worst, load 250 / 500 kbit/s worst (nominal) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in results:
        l2, l5 = r["load250"], r["load500"]
        x_bus = r["decode_fps"] / r["fps"] if r["fps"] else 0.0
        print(f"| {r['n']} | {r['fps']:.1f} ({r['tx_fps']:.1f}) | {r['bps_worst']:.0f} / "
              f"{r['bps_nominal']:.0f} | {l2['worst'] or 0:.1f} % / {l2['nominal'] or 0:.1f} % | "
              f"{l5['worst'] or 0:.1f} % / {l5['nominal'] or 0:.1f} % | {r['tilt_min']:.1f} / "
              f"{r['tilt_mean']:.1f} ({r['tilt_nodes']} nodes) | {r['lost']} | "
              f"{100 * r['mon_cpu']:.1f} % | {r['mon_lost']} | {100 * r['dev_cpu']:.0f} % | "
              f"{r['decode_fps']:,.0f} ({x_bus:.0f}x) | {r['n'] * node_bits_per_s(True)} bit/s, "
              f"{r['n'] * node_bits_per_s(True) / 2500:.1f} % ({r['n'] * node_bits_per_s(False) / 2500:.1f} %) / "
              f"{r['n'] * node_bits_per_s(True) / 5000:.1f} % ({r['n'] * node_bits_per_s(False) / 5000:.1f} %) |")
    for r in results:
        l2 = r["load250"]
        row(f"bus with {r['n']} simulated nodes, default periods", r["fps"], "frames/s",
            "250 kbit/s bus, worst-case stuffing", None, None, "", None,
            f"{l2['worst'] or 0:.1f} % of 250 kbit/s; monitor CPU {100 * r['mon_cpu']:.1f} %; "
            f"E2E lost {r['lost']}; decode {r['decode_fps']:,.0f} frames/s; "
            f"{r['dump_dropped']} frames dropped for candump")
    print("CPU: utime + stime per wall second, % of one vCPU (devices: all N together). decode: "
          "`decode --json` of the capture repeated to >= 200,000 frames, process start included; x "
          "bus = its frames/s over the capture's frames/s. Computed: N x (110 x 135 + 65) bit/s "
          "worst, N x (110 x 111 + 55) nominal (Tilt 100/s, Accel 10/s, heartbeat 1/s).")
    with open("/proc/loadavg") as f:
        print("load average after the run: " + " ".join(f.read().split()[:3]))
    u = os.uname()
    print(f"kernel {u.release}, {os.cpu_count()} CPU(s)")
    return 0 if all(r["frames"] > 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
