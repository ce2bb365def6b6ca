#!/usr/bin/python3
"""can_relay.py IFACE: the CAN channel of the node-canopen master in these tests.

A line bridge between a SocketCAN interface (python-can) and the master's node process:
  stdout: "ready" once the socket is open, then one line per received frame,
          "<id hex> <data hex, or - when empty> <kernel timestamp s>"
  stdin:  one line per frame to send, "<id hex> <data hex, or ->", or "lss-slaves N" (below);
          EOF ends the relay.
Own frames are not echoed (receive_own_messages=False), as on a real controller.

LSS answers (0x7E4, CiA 305): on a real bus, identical answers that several LSS slaves send to
one request at the same instant are one frame (the bits are the same, arbitration cannot tell
them apart, every slave sees its own frame go through). vcan delivers each copy, late by each
slave process's scheduling (over 100 ms apart in the emulated VM), and the master would take a
late copy as the answer to its next request. So the relay does what the bus does: an 0x7E4
frame identical to the one forwarded less than INCLINO_LSS_MERGE_MS ms (default 300) before is
one frame with it and is dropped, and the master's next LSS request (0x7E5) is held back until
that window has passed, so that every copy inside the window belongs to the same request. The
control line "lss-slaves N" (from the test, which knows how many unconfigured slaves it runs)
ends the hold as soon as N copies have come: no slave is left to answer late.

Sources: CiA 305 v3.0 (LSS protocol, COB-IDs 0x7E5 master->slave, 0x7E4 slave->master),
ISO 11898-1 (identical frames sent at once are one frame on the bus), python-can's socketcan
interface documentation."""

import os
import sys
import threading
import time

import can

LSS_ANSWER, LSS_REQUEST = 0x7E4, 0x7E5
MERGE_S = float(os.environ.get("INCLINO_LSS_MERGE_MS", "300")) / 1000.0

out_lock = threading.Lock()
lss_cv = threading.Condition()
last_answer = None  # (data, monotonic time) of the last forwarded 0x7E4
copies = 0  # copies of last_answer received (the forwarded one included)
lss_slaves = 0  # the answering slaves there can be at most; 0: unknown, the window decides
merged = 0
max_skew_s = 0.0  # the largest gap between an answer and a copy merged into it


def emit(line):
    with out_lock:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


def reader(bus, stop):
    global last_answer, merged, max_skew_s, copies
    while not stop.is_set():
        msg = bus.recv(timeout=0.2)
        if msg is None or msg.is_error_frame or msg.is_remote_frame:
            continue
        data = bytes(msg.data)
        if msg.arbitration_id == LSS_ANSWER:
            now = time.monotonic()
            with lss_cv:
                if last_answer and last_answer[0] == data and now - last_answer[1] < MERGE_S:
                    merged += 1
                    copies += 1
                    max_skew_s = max(max_skew_s, now - last_answer[1])
                    lss_cv.notify_all()
                    continue  # the same answer from another slave: one frame on a real bus
                last_answer = (data, now)
                copies = 1
                lss_cv.notify_all()
        emit(f"{msg.arbitration_id:03x} {data.hex() or '-'} {msg.timestamp:.6f}")


def hold_for_answers():
    """Waits until the answers to the previous LSS request are all in (see the top)."""
    global last_answer
    with lss_cv:
        while last_answer is not None:
            left_s = last_answer[1] + MERGE_S - time.monotonic()
            if left_s <= 0 or (lss_slaves and copies >= lss_slaves):
                break
            lss_cv.wait(left_s)
        last_answer = None


def main():
    global lss_slaves
    iface = sys.argv[1] if len(sys.argv) > 1 else "vcan0"
    bus = can.Bus(interface="socketcan", channel=iface, receive_own_messages=False)
    stop = threading.Event()
    t = threading.Thread(target=reader, args=(bus, stop), daemon=True)
    t.start()
    emit("ready")
    try:
        for line in sys.stdin:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "lss-slaves":
                with lss_cv:
                    lss_slaves = int(parts[1])
                continue
            can_id = int(parts[0], 16)
            data = b"" if len(parts) < 2 or parts[1] == "-" else bytes.fromhex(parts[1])
            if can_id == LSS_REQUEST:
                hold_for_answers()
            try:
                bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
            except can.CanError as e:  # the master's SDO/LSS timeout reports the lost frame
                sys.stderr.write(f"can_relay: send of {can_id:03x} failed: {e}\n")
    finally:
        stop.set()
        t.join(timeout=1)
        bus.shutdown()
        sys.stderr.write(f"can_relay: {merged} identical LSS answers merged, largest skew "
                         f"{max_skew_s * 1000:.1f} ms (window {MERGE_S * 1000:.0f} ms)\n")


if __name__ == "__main__":
    main()
