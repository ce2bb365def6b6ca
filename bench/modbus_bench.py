"""Modbus RTU request-to-response time: inclino-device's slave beside pymodbus's serial server.

The request: FC 04, read 10 input registers from address 0 of slave 1 (8 bytes on the wire; the
response 25 bytes: slave, FC, byte count, 20 data bytes, CRC). Each server answers on its own
socat pty pair. A pty has no baud pacing, so what is measured is the server's own turnaround:

  turnaround = time.perf_counter_ns() after the read that completes the 25-byte response
               - time.perf_counter_ns() just before os.write() of the 8-byte request

(one process, this script's own minimal RTU client: CRC-16/MODBUS, one request in flight; each
response is checked: length, slave, FC, byte count, CRC). The figure at a baud rate adds the wire
time a real line would take:

  wire limit = (8 + 25) characters x 11 bits / baud + 3.5 characters x 11 bits / baud
               (request, response, and the t3.5 silence that ends the request; 11 bits a
               character: the device's line with parity N is 8N2, its factory 8E1 is also 11,
               Modbus over Serial Line v1.02 section 2.5.1)
  figure     = turnaround + wire limit;   ratio = figure / wire limit   (<= 1.1)

Above 19200 baud the serial-line spec fixes t3.5 at 1.75 ms; the limit here uses 3.5 characters at
the baud rate instead (0.33 ms at 115200), the stricter reference. A third server, a canned
responder (reads 8 bytes, writes a fixed 25-byte answer, in its own Python process), shows the
floor of the pty and this client. All six servers (three at two baud rates) run at once and are
asked round robin, so every row sees the same machine load. Prints one table; asserts nothing
(exit 0 unless a server could not be started).

Run (repository root, after a build):
  /usr/bin/python3 bench/modbus_bench.py [--requests N] [--device build/bin/inclino-device]
  /usr/bin/python3 bench/modbus_bench.py --quick      # 20 requests each: the CTest smoke run
"""

import argparse
import os
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import termios
import time
import tty

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_rows import row  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SLAVE = 1
COUNT = 10
BITS_PER_CHAR = 11
REQUEST_BYTES = 8
RESPONSE_BYTES = 5 + 2 * COUNT
BAUDS = (19200, 115200)
READY_S = 15.0       # a server must answer within this after its start
TIMEOUT_S = 1.0      # one request's response timeout


def crc16_modbus(data):
    """CRC-16/MODBUS: poly 0xA001 reflected, init 0xFFFF; check(b'123456789') = 0x4B37."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def frame(pdu):
    """An RTU frame: pdu (slave first) and its CRC, low byte first."""
    return pdu + struct.pack("<H", crc16_modbus(pdu))


REQUEST = frame(struct.pack(">BBHH", SLAVE, 4, 0, COUNT))
assert crc16_modbus(b"123456789") == 0x4B37 and len(REQUEST) == REQUEST_BYTES


def wire_limit_s(baud):
    """Request + response on the wire and the t3.5 silence between them, seconds."""
    return (REQUEST_BYTES + RESPONSE_BYTES + 3.5) * BITS_PER_CHAR / baud


class PtyPair:
    """socat pty,raw,echo=0,link=A pty,raw,echo=0,link=B; ready once both links exist."""

    def __init__(self, work, name):
        self.a = os.path.join(work, name + "-a")
        self.b = os.path.join(work, name + "-b")
        self.proc = subprocess.Popen(["socat", f"pty,raw,echo=0,link={self.a}",
                                      f"pty,raw,echo=0,link={self.b}"], stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 10
        while not (os.path.exists(self.a) and os.path.exists(self.b)):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("socat did not create the pty pair")
            time.sleep(0.01)  # polling for socat's links; no timing depends on it

    def close(self):
        self.proc.terminate()
        self.proc.wait()


class Client:
    """A minimal RTU master on one pty end: one request in flight, timed with perf_counter_ns."""

    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd)
        termios.tcflush(self.fd, termios.TCIOFLUSH)

    def exchange(self, timeout_s=TIMEOUT_S):
        """(turnaround ns, response bytes) of one request; ns None on a timeout."""
        got = b""
        t0 = time.perf_counter_ns()
        os.write(self.fd, REQUEST)
        deadline = t0 + int(timeout_s * 1e9)
        while len(got) < RESPONSE_BYTES:
            left_s = (deadline - time.perf_counter_ns()) / 1e9
            if left_s <= 0 or not select.select([self.fd], [], [], left_s)[0]:
                return None, got
            got += os.read(self.fd, 256)
            if len(got) >= 5 and got[1] & 0x80:  # an exception response is 5 bytes
                break
        t1 = time.perf_counter_ns()
        return t1 - t0, got

    def drain(self):
        termios.tcflush(self.fd, termios.TCIFLUSH)

    def close(self):
        os.close(self.fd)


def response_ok(r):
    return (len(r) == RESPONSE_BYTES and r[0] == SLAVE and r[1] == 4 and r[2] == 2 * COUNT
            and struct.unpack("<H", r[-2:])[0] == crc16_modbus(r[:-2]))


def wait_ready(client, proc):
    """Requests until one is answered correctly; False when the server died or stayed silent."""
    deadline = time.monotonic() + READY_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return False
        ns, r = client.exchange(timeout_s=0.2)
        if ns is not None and response_ok(r):
            return True
        client.drain()
    return False


def percentile(sorted_values, q):
    """Nearest rank on sorted values (as bench/bench_stats.hpp)."""
    i = min(len(sorted_values) - 1, int(q * (len(sorted_values) - 1) + 0.5))
    return sorted_values[i]


def measure(clients, n):
    """n timed exchanges per client after 20 untimed, round robin over the clients so that every
    row sees the same machine load: per client (sorted turnarounds in us, bad responses,
    timeouts)."""
    for _ in range(20):
        for c in clients:
            c.exchange()
    results = [([], 0, 0) for _ in clients]
    for _ in range(n):
        for k, c in enumerate(clients):
            times_us, bad, timeouts = results[k]
            ns, r = c.exchange()
            if ns is None:
                results[k] = (times_us, bad, timeouts + 1)
                c.drain()
            elif not response_ok(r):
                results[k] = (times_us, bad + 1, timeouts)
                c.drain()
            else:
                times_us.append(ns / 1000)
    return [(sorted(t), bad, timeouts) for t, bad, timeouts in results]


# --- the servers ---------------------------------------------------------------------------------

def start_device(exe, pty, baud, work):
    store = os.path.join(work, f"device-{baud}.store")
    return subprocess.Popen([exe, "--can", "none", "--sensor", "sim", "--store", store,
                             "--modbus-rtu", pty.a, "--modbus-baud", str(baud),
                             "--modbus-parity", "N"], stderr=subprocess.DEVNULL)


def start_helper(mode, pty, baud):
    return subprocess.Popen([sys.executable, os.path.abspath(__file__), mode, pty.a, str(baud)],
                            stderr=subprocess.DEVNULL)


def serve_pymodbus(port, baud):
    """pymodbus's RTU serial server (Debian's pymodbus) with 100 input registers."""
    from pymodbus.datastore import (ModbusSequentialDataBlock, ModbusServerContext,
                                    ModbusSlaveContext)
    from pymodbus.server import StartSerialServer
    from pymodbus.transaction import ModbusRtuFramer
    block = ModbusSequentialDataBlock(0, list(range(1000, 1100)))
    slave = ModbusSlaveContext(ir=block, di=block, co=block, hr=block)
    StartSerialServer(context=ModbusServerContext(slaves=slave, single=True),
                      framer=ModbusRtuFramer, port=port, baudrate=baud, parity="N",
                      stopbits=2, bytesize=8)


def serve_canned(port, _baud):
    """Reads 8 bytes, writes a fixed valid response: the floor of the pty and the client."""
    fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    answer = frame(bytes([SLAVE, 4, 2 * COUNT]) + bytes(2 * COUNT))
    got = b""
    while True:
        chunk = os.read(fd, 256)
        if not chunk:
            return
        got += chunk
        while len(got) >= REQUEST_BYTES:
            got = got[REQUEST_BYTES:]
            os.write(fd, answer)


# --- the run -------------------------------------------------------------------------------------

def run_all(servers, n, work):
    """Every server at every baud on its own pty pair, all started first, then measured round
    robin: result rows, and whether one did not start."""
    started = []  # (name, baud, pty, proc, client)
    rows, failed = [], False
    try:
        for baud in BAUDS:
            for name, start in servers:
                pty = PtyPair(work, f"{name.split()[0]}-{baud}")
                proc = start(pty, baud)
                started.append((name, baud, pty, proc, Client(pty.b)))
        ready = []
        for name, baud, _pty, proc, client in started:
            if wait_ready(client, proc):
                ready.append((name, baud, client))
            else:
                failed = True
                print(f"{name} at {baud} baud: no valid response within {READY_S:.0f} s",
                      file=sys.stderr)
        results = measure([c for _, _, c in ready], n)
        rows = [(name, baud, *r) for (name, baud, _), r in zip(ready, results)]
    finally:
        for _name, _baud, pty, proc, client in started:
            client.close()
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            pty.close()
    return rows, failed


def print_table(rows, n):
    print(f"== Modbus turnaround: FC 04, 10 input registers ({REQUEST_BYTES} + {RESPONSE_BYTES} "
          f"bytes), {n} requests per row, {BITS_PER_CHAR} bits/char (8N2 = 8E1 = 11)")
    print("turnaround: perf_counter_ns before os.write(request) to after the read completing the "
          "response, on a pty (no baud pacing); rows asked round robin")
    print("figure = turnaround + wire limit; wire limit = (8 + 25 + 3.5 t3.5) chars x 11 bits / baud")
    head = (f"{'server':<16} {'baud':>6} | {'turnaround us p50':>17} {'p99':>8} {'max':>8} | "
            f"{'wire limit ms':>13} | {'figure ms p50':>13} {'p99':>7} | {'ratio p50':>9} "
            f"{'p99':>6} | {'bad':>3} {'t/o':>3}")
    print(head)
    print("-" * len(head))
    for name, baud, t, bad, timeouts in rows:
        limit_ms = wire_limit_s(baud) * 1000
        if not t:
            print(f"{name:<16} {baud:>6} | no valid responses | {limit_ms:>13.3f} | {bad:>3} "
                  f"{timeouts:>3}")
            continue
        p50, p99, mx = percentile(t, 0.5), percentile(t, 0.99), t[-1]
        f50, f99 = limit_ms + p50 / 1000, limit_ms + p99 / 1000
        print(f"{name:<16} {baud:>6} | {p50:>17.1f} {p99:>8.1f} {mx:>8.1f} | {limit_ms:>13.3f} | "
              f"{f50:>13.3f} {f99:>7.3f} | {f50 / limit_ms:>8.3f}x {f99 / limit_ms:>5.3f}x | "
              f"{bad:>3} {timeouts:>3}")
        row(f"Modbus FC 04 x10 request to response, {name}, {baud} baud, p50", f50, "ms",
            "wire time of request + response", limit_ms, f50 / limit_ms, "<= 1.1",
            f50 / limit_ms <= 1.1, f"p99 {f99 / limit_ms:.3f}x")
    load = os.getloadavg()
    print(f"target: ratio <= 1.1, not asserted; load average {load[0]:.2f} "
          f"{load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} CPUs; {time.strftime('%Y-%m-%d')}")


def main():
    if len(sys.argv) == 4 and sys.argv[1] in ("--serve-pymodbus", "--serve-canned"):
        serve = serve_pymodbus if sys.argv[1] == "--serve-pymodbus" else serve_canned
        serve(sys.argv[2], int(sys.argv[3]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=1000, help="timed requests per row")
    ap.add_argument("--quick", action="store_true", help="20 requests per row (smoke run)")
    ap.add_argument("--device", default=os.path.join(ROOT, "build", "bin", "inclino-device"))
    args = ap.parse_args()
    n = 20 if args.quick else args.requests
    if shutil.which("socat") is None or not os.access(args.device, os.X_OK):
        print(f"needs socat and {args.device}", file=sys.stderr)
        return 2
    work = tempfile.mkdtemp(prefix="inclino-modbus-bench-")
    servers = [
        ("inclino-device", lambda pty, baud: start_device(args.device, pty, baud, work)),
        ("pymodbus 3.0", lambda pty, baud: start_helper("--serve-pymodbus", pty, baud)),
        ("canned (floor)", lambda pty, baud: start_helper("--serve-canned", pty, baud)),
    ]
    try:
        rows, failed = run_all(servers, n, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print_table(rows, n)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
