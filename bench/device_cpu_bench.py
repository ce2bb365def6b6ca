"""Device CPU per frame: inclino-device beside can-utils cangen sending the same frame rate.

Run (from the repository root, after a build):
    scripts/with-vcan /usr/bin/python3 bench/device_cpu_bench.py [--bin-dir DIR] [--seconds S]
    [--quick]
The binaries come from --bin-dir, else $INCLINO_BIN_DIR, else build/bin.

Per case, in one run: inclino-device on vcan0 (simulated sensor at --odr, the Tilt event timer
0x1800:5 set over SDO where the case asks for it) and, at the same time, `cangen IFACE -g GAP
-I 181 -L 8 -D i` on vcan1 (a second interface of the same kernel, so that a listener can count
each stream apart: both send 0x181). For each: CPU seconds per wall second from
/proc/PID/stat (utime + stime, all threads), frames per second from the interface's tx_packets
counter (exact; a python-can listener's count is printed beside it), and CPU per frame; then the ratio device / cangen. The device's CPU includes sampling at the
ODR whether or not a frame goes out. The last case repeats the one before with --trace-tx (what
the latency bench runs with): its cost. Prints figures; asserts nothing (exit 1 only when a stream
sent no frame at all). Under scripts/with-vcan on a kernel without vcan this runs in a QEMU TCG
VM: absolute times include the emulation; the ratio is the figure."""

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time

import can

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402

from vcan_lib import lib  # noqa: E402  (its SDO client)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TICK = os.sysconf("SC_CLK_TCK")

# (name, ODR Hz, Tilt event timer ms or None for the default 10 ms, cangen gap ms, --trace-tx)
CASES = [
    ("100 Hz ODR, default periods (Tilt 10 ms, Accel 100 ms)", 100, None, 10, False),
    ("1 kHz ODR, default periods (Tilt 10 ms, Accel 100 ms)", 1000, None, 10, False),
    ("1 kHz ODR, Tilt 1 ms (0x1800:5 = 1), Accel 100 ms", 1000, 1, 1, False),
    ("1 kHz ODR, Tilt 1 ms, with --trace-tx", 1000, 1, 1, True),
]


def cpu_s(pid):
    """utime + stime of the whole process (every thread), seconds."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def tx_packets(iface):
    """Frames the interface has sent so far (the kernel's counter: every sender on it)."""
    with open(f"/sys/class/net/{iface}/statistics/tx_packets") as f:
        return int(f.read())


def sdo_write_u16(iface, node, index, sub, value, timeout_s=5.0):
    """Expedited SDO download of 2 bytes by the vcan tests' python-can client (raises unless
    confirmed)."""
    lib.Sdo(None, node, timeout_s=timeout_s, iface=iface).write(index, sub, value, 2)


class Counter(threading.Thread):
    """Counts the frames on `iface` for which keep(msg) holds, until stop is set."""

    def __init__(self, iface, keep, filters=None):
        super().__init__(daemon=True)
        self.bus = can.Bus(interface="socketcan", channel=iface, can_filters=filters)
        self.keep, self.count, self.stop = keep, 0, threading.Event()
        self.first = threading.Event()

    def run(self):
        while not self.stop.is_set():
            m = self.bus.recv(timeout=0.2)
            if m is not None and self.keep(m):
                self.count += 1
                self.first.set()

    def close(self):
        self.stop.set()
        self.join()
        self.bus.shutdown()


def run_case(bin_dir, name, odr_hz, tilt_ms, gap_ms, trace, seconds, warm_s, iface,
             cangen_iface):
    work = tempfile.mkdtemp()
    extra = ["--trace-tx", os.path.join(work, "tx.log")] if trace else []
    # Everything node 1 sends (Tilt 0x181, Accel 0x281, heartbeat 0x701, SDO replies, EMCY).
    dev_count = Counter(iface, lambda m: m.arbitration_id & 0x7F == 1 and m.arbitration_id != 0x601)
    gen_count = Counter(cangen_iface, lambda m: True,
                        filters=[{"can_id": 0x181, "can_mask": 0x7FF}])
    dev_count.start()
    gen_count.start()
    dev = subprocess.Popen([os.path.join(bin_dir, "inclino-device"), "--can", iface, "--node",
                            "1", "--sensor", "sim", "--odr", str(odr_hz), "--store",
                            os.path.join(work, "s.store"), *extra], stderr=subprocess.DEVNULL)
    gen = None
    try:
        if not dev_count.first.wait(20):
            raise RuntimeError("inclino-device sent nothing in 20 s")
        if tilt_ms is not None:
            sdo_write_u16(iface, 1, 0x1800, 5, tilt_ms)
        gen = subprocess.Popen(["cangen", cangen_iface, "-g", str(gap_ms), "-I", "181", "-L",
                                "8", "-D", "i"])
        if not gen_count.first.wait(20):
            raise RuntimeError("cangen sent nothing in 20 s")
        time.sleep(warm_s)  # both streams at their rate before the window opens
        def snap():
            return (time.monotonic(), cpu_s(dev.pid), cpu_s(gen.pid), tx_packets(iface),
                    tx_packets(cangen_iface), dev_count.count, gen_count.count)
        s0 = snap()
        time.sleep(seconds)  # the measurement window (not a synchronisation)
        s1 = snap()
    finally:
        for p in (gen, dev):
            if p is not None:
                p.terminate()
                p.wait()
        dev_count.close()
        gen_count.close()
    d = [b - a for a, b in zip(s0, s1)]
    wall = d[0]
    r = {"name": name, "wall": wall, "dev_cpu": d[1] / wall, "gen_cpu": d[2] / wall,
         "dev_fps": d[3] / wall, "gen_fps": d[4] / wall,
         "dev_heard": d[5] / wall, "gen_heard": d[6] / wall}
    r["dev_us"] = 1e6 * r["dev_cpu"] / r["dev_fps"] if r["dev_fps"] else float("nan")
    r["gen_us"] = 1e6 * r["gen_cpu"] / r["gen_fps"] if r["gen_fps"] else float("nan")
    r["ratio"] = r["dev_us"] / r["gen_us"] if r["gen_us"] else float("inf")
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin-dir", default=os.environ.get("INCLINO_BIN_DIR",
                                                        os.path.join(ROOT, "build", "bin")))
    ap.add_argument("--seconds", type=float, default=20.0, help="measurement window per case")
    ap.add_argument("--quick", action="store_true", help="2 s windows (a smoke run)")
    ap.add_argument("--iface", default="vcan0")
    ap.add_argument("--cangen-iface", default="vcan1")
    a = ap.parse_args()
    seconds, warm = (2.0, 0.5) if a.quick else (a.seconds, 2.0)
    results = [run_case(a.bin_dir, name, odr, tilt, gap, trace, seconds, warm, a.iface,
                        a.cangen_iface) for name, odr, tilt, gap, trace in CASES]
    print(f"Device CPU per frame ({seconds:.0f} s per case; CPU = utime+stime per wall second, "
          f"% of one core)")
    print(f"{'case':58} {'dev fr/s':>9} {'dev CPU':>8} {'us/frame':>9} | {'cangen fr/s':>11} "
          f"{'CPU':>6} {'us/frame':>9} | {'ratio':>6}")
    for r in results:
        print(f"{r['name']:58} {r['dev_fps']:9.1f} {100 * r['dev_cpu']:7.2f}% {r['dev_us']:9.1f} |"
              f" {r['gen_fps']:11.1f} {100 * r['gen_cpu']:5.2f}% {r['gen_us']:9.1f} |"
              f" {r['ratio']:5.2f}x")
    for r, (_, odr, tilt, _, _) in zip(results, CASES):
        # 1 kHz with the default 10 ms Tilt: ten samples a frame, not the per-frame case.
        judged = not (odr > 100 and tilt is None)
        row(f"device CPU per frame, {r['name']}", r["dev_us"], "us CPU",
            "cangen at the same frame rate", r["gen_us"], r["ratio"], "<= 2" if judged else "",
            r["ratio"] <= 2 if judged else None,
            f"{r['dev_fps']:.0f} frames/s" + ("" if judged else f", {odr} samples/s"))
    print("frames/s: the interface's tx_packets (device on vcan0, cangen on vcan1); a python-can "
          "listener on each heard:")
    for r in results:
        print(f"  {r['name']:56} device {r['dev_heard']:8.1f}/s, cangen {r['gen_heard']:8.1f}/s")
    print("target: device / cangen <= 2x per frame (printed, not asserted)")
    with open("/proc/loadavg") as f:
        print("load average during the run: " + " ".join(f.read().split()[:3]))
    u = os.uname()
    print(f"kernel {u.release}, {os.cpu_count()} CPU(s); under scripts/with-vcan without host vcan "
          f"this is a QEMU TCG guest: the absolute figures include the emulation")
    return 0 if all(r["dev_fps"] > 0 and r["gen_fps"] > 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
