"""Sample-to-wire latency of inclino-device on vcan: the listener's kernel receive timestamp
minus the time the sample in the frame was read.

Run (from the repository root, after a build):
    scripts/with-vcan /usr/bin/python3 bench/latency_bench.py [--bin-dir DIR] [--frames N]
    [--quick]
The binaries come from --bin-dir, else $INCLINO_BIN_DIR, else build/bin.

Per case: inclino-device on vcan0 with `--trace-tx FILE` (each frame it sends as a candump -L
line stamped with the CLOCK_REALTIME time its sample was read) and a python-can listener on the
Tilt identifier 0x181. python-can 4.1's socketcan bus sets SO_TIMESTAMPNS and takes each
frame's time from the kernel's receive timestamp in the recvmsg ancillary data (CLOCK_REALTIME,
checked below with getsockopt), not from when Python reads the frame. The received frames are
matched to the trace's 0x181 lines by their data, in order (the E2E counter 0..14, the CRC and
the angles tell neighbours apart; a frame is looked for among the next 256 lines). Latency =
receive timestamp - sample time, p50, p99 and max over N frames, at 100 Hz (Tilt 10 ms) and
1 kHz (Tilt 1 ms, set over SDO 0x1800:5). Both clocks are the same kernel's CLOCK_REALTIME.
Under scripts/with-vcan on a kernel without vcan this runs in a QEMU TCG VM: the figures
include the emulation. Prints figures; exits 1 only when no frame matched."""

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import can

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402

from vcan_lib import lib  # noqa: E402  (its SDO client)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # asm-generic/socket.h

# (name, ODR Hz, Tilt event timer ms or None for the default 10 ms)
CASES = [("100 Hz ODR, Tilt 10 ms", 100, None), ("1 kHz ODR, Tilt 1 ms", 1000, 1)]


def sdo_write_u16(iface, node, index, sub, value, timeout_s=5.0):
    """Expedited SDO download of 2 bytes by the vcan tests' python-can client (raises unless
    confirmed)."""
    lib.Sdo(None, node, timeout_s=timeout_s, iface=iface).write(index, sub, value, 2)


def read_trace(path, can_id):
    """[(time_us, data bytes)] of the trace's lines with identifier can_id (candump -L)."""
    out = []
    want = f"{can_id:03X}"
    with open(path) as f:
        for line in f:
            stamp, _iface, frame = line.split()
            ident, data = frame.split("#")
            if ident != want:
                continue
            secs, micros = stamp.strip("()").split(".")
            out.append((int(secs) * 1_000_000 + int(micros), bytes.fromhex(data)))
    return out


def match(received, trace, window=256):
    """Latencies in us of the received (time_ns, data) matched in order to trace lines."""
    lat, j, unmatched = [], 0, 0
    for t_ns, data in received:
        for k in range(j, min(j + window, len(trace))):
            if trace[k][1] == data:
                lat.append(t_ns / 1000.0 - trace[k][0])
                j = k + 1
                break
        else:
            unmatched += 1
    return lat, unmatched


def pct(sorted_values, p):
    return sorted_values[min(len(sorted_values) - 1, int(p / 100 * len(sorted_values)))]


def run_case(bin_dir, name, odr_hz, tilt_ms, frames, iface):
    work = tempfile.mkdtemp()
    trace_path = os.path.join(work, "tx.log")
    bus = can.Bus(interface="socketcan", channel=iface,
                  can_filters=[{"can_id": 0x181, "can_mask": 0x7FF}])
    assert bus.socket.getsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS) == 1, "no kernel timestamps"
    for opt in (getattr(socket, "SO_RCVBUFFORCE", 33), socket.SO_RCVBUF):
        try:  # room for a few seconds of frames should the listener fall behind
            bus.socket.setsockopt(socket.SOL_SOCKET, opt, 8 << 20)
            break
        except OSError:
            continue
    dev = subprocess.Popen([os.path.join(bin_dir, "inclino-device"), "--can", iface, "--node",
                            "1", "--sensor", "sim", "--odr", str(odr_hz), "--store",
                            os.path.join(work, "s.store"), "--trace-tx", trace_path],
                           stderr=subprocess.DEVNULL)
    received = []
    try:
        if bus.recv(timeout=20) is None:
            raise RuntimeError("no Tilt frame in 20 s")
        if tilt_ms is not None:
            sdo_write_u16(iface, 1, 0x1800, 5, tilt_ms)
        deadline = time.monotonic() + 60 + frames * (tilt_ms or 10) / 1000 * 3
        while len(received) < frames and time.monotonic() < deadline:
            m = bus.recv(timeout=2)
            if m is not None:
                received.append((round(m.timestamp * 1e9), bytes(m.data)))
    finally:
        dev.send_signal(signal.SIGTERM)  # a clean stop writes the trace out
        dev.wait()
        bus.shutdown()
    trace = read_trace(trace_path, 0x181)
    lat, unmatched = match(received, trace)
    lat.sort()
    period_ms = tilt_ms or 10
    steady = received[10:]  # after the SDO write took effect
    dts = [(b[0] - a[0]) / 1e6 for a, b in zip(steady, steady[1:])]
    jitter = sorted(abs(d - period_ms) for d in dts) or [float("nan")]
    return {"period_ms": period_ms, "mean_dt": sum(dts) / len(dts) if dts else float("nan"),
            "jit50": pct(jitter, 50), "jit99": pct(jitter, 99), "jitmax": jitter[-1],"name": name, "received": len(received), "trace": len(trace), "matched": len(lat),
            "unmatched": unmatched, "p50": pct(lat, 50) if lat else float("nan"),
            "p99": pct(lat, 99) if lat else float("nan"), "max": lat[-1] if lat else float("nan"),
            "min": lat[0] if lat else float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin-dir", default=os.environ.get("INCLINO_BIN_DIR",
                                                        os.path.join(ROOT, "build", "bin")))
    ap.add_argument("--frames", type=int, default=10_000, help="Tilt frames per case")
    ap.add_argument("--quick", action="store_true", help="200 frames per case (a smoke run)")
    ap.add_argument("--iface", default="vcan0")
    a = ap.parse_args()
    frames = 200 if a.quick else a.frames
    results = [run_case(a.bin_dir, name, odr, tilt, frames, a.iface) for name, odr, tilt in CASES]
    print("Sample-to-wire latency: listener kernel receive timestamp (SO_TIMESTAMPNS) - sample "
          "read time (--trace-tx), us")
    print(f"{'case':24} {'frames':>7} {'matched':>8} {'min':>8} {'p50':>8} {'p99':>8} {'max':>9}")
    for r in results:
        print(f"{r['name']:24} {r['received']:7d} {r['matched']:8d} {r['min']:8.1f} {r['p50']:8.1f}"
              f" {r['p99']:8.1f} {r['max']:9.1f}")
        if r["unmatched"]:
            print(f"  {r['unmatched']} received frame(s) not found in the trace")
    for r in results:
        row(f"sample-to-wire latency, {r['name']}, p50", r["p50"], "us", "", None, None, "", None,
            f"p99 {r['p99']:.0f} us, max {r['max']:.0f} us over {r['matched']} frames")
    print("Tilt period from the same receive timestamps, ms")
    for r in results:
        print(f"{r['name']:24} mean {r['mean_dt']:.4f} (nominal {r['period_ms']}); "
              f"|dt - nominal| median {r['jit50']:.3f}, p99 {r['jit99']:.3f}, max {r['jitmax']:.3f}")
    u = os.uname()
    print(f"kernel {u.release}, {os.cpu_count()} CPU(s); under scripts/with-vcan without host vcan "
          f"this is a QEMU TCG guest: the latency includes the emulation")
    return 0 if all(r["matched"] > 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
