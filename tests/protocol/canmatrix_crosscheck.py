#!/usr/bin/python3
"""Cross-checks the C++ codecs against dbc/inclino.dbc read by an independent DBC parser.

Usage: canmatrix_crosscheck.py DBC PROTOCOL_TOOL

1. canmatrix (Debian's python3-canmatrix) loads the DBC without warnings or errors, and the
   DBC has the messages, cycle times, nodes and value tables of SPEC section 4.
2. C++ -> canmatrix: frames encoded by the C++ codecs decode in canmatrix to the physical values
   the C++ decoders give.
3. canmatrix -> C++: frames encoded by canmatrix from physical values (the E2E CRC computed here,
   independently) decode in C++ to the same values.
The network-wide messages (NMT 0x000, SYNC 0x080, LSS 0x7E5/0x7E4) are checked the same way, with
the signal sets compared exactly. SYNC has DLC 1 in the DBC and DLC 0 on the bus when it carries
no counter: canmatrix's Frame.decode() refuses any length but the DLC (DecodingFrameLength, checked
here), so a 0-byte SYNC is decoded as truncated, keeping the signals wholly inside the received
bytes (none), which is what cantools' decode_message(..., allow_truncated=True) does.
Exit status 0 when everything matches; the mismatches are printed otherwise.
"""
import json
import pathlib
import struct
import subprocess
import sys
from decimal import Decimal

import canmatrix

from dbc_load import load_dbc  # tests/protocol/dbc_load.py

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from e2e_crc import crc8_j1850, e2e_crc  # noqa: E402

NODE = 1
failures = []
# Network-wide messages: (COB-ID, DLC, transmitter); the same for every node.
NETWORK = {
    "Nmt": (0x000, 2, "Gateway"), "Sync": (0x080, 1, "Gateway"),
    "LssRequest": (0x7E5, 8, "Gateway"), "LssResponse": (0x7E4, 8, "Inclino"),
}
# Messages whose frames may be shorter than the DBC's DLC (SYNC without counter).
TRUNCATABLE = {"Sync"}
# CiA 305 command specifiers written out from the standard's service list (not from the DBC).
LSS_REQUESTS = {0x04, 0x11, 0x13, 0x15, 0x17, 0x40, 0x41, 0x42, 0x43, 0x46, 0x47, 0x48, 0x49,
                0x4A, 0x4B, 0x4C, 0x51, 0x5A, 0x5B, 0x5C, 0x5D, 0x5E}
LSS_RESPONSES = {0x11, 0x13, 0x17, 0x44, 0x4F, 0x50, 0x5A, 0x5B, 0x5C, 0x5D, 0x5E}


def fail(text):
    failures.append(text)
    if len(failures) <= 40:
        print("FAIL:", text)


def check_structure(db):
    expected = {
        "Tilt": (0x180, 8, 10), "Accel": (0x280, 8, 100), "Raw": (0x380, 8, 10),
        "Alarm": (0x480, 8, 0), "SdoRequest": (0x600, 8, 0), "SdoResponse": (0x580, 8, 0),
        "Heartbeat": (0x700, 1, 1000), "Emcy": (0x080, 8, 0),
    }
    names = {f.name for f in db.frames}
    if names != set(expected) | set(NETWORK):
        fail("messages %s != %s" % (sorted(names), sorted(set(expected) | set(NETWORK))))
    for name, (ident, dlc, sender) in NETWORK.items():
        f = db.frame_by_name(name)
        if f is None:
            continue
        if f.arbitration_id.id != ident or f.arbitration_id.extended:
            fail("%s id 0x%X" % (name, f.arbitration_id.id))
        if f.size != dlc:
            fail("%s dlc %d" % (name, f.size))
        if f.transmitters != [sender]:
            fail("%s transmitters %s" % (name, f.transmitters))
        if f.cycle_time != 0 or not f.comment:
            fail("%s cycle %d / comment %r" % (name, f.cycle_time, f.comment))
    nmt = db.frame_by_name("Nmt")
    if nmt is not None and nmt.signal_by_name("Command").values != {
            0x01: "Start remote node", 0x02: "Stop remote node", 0x80: "Enter pre-operational",
            0x81: "Reset node", 0x82: "Reset communication"}:
        fail("Nmt.Command values %s" % nmt.signal_by_name("Command").values)
    for name, commands in (("LssRequest", LSS_REQUESTS), ("LssResponse", LSS_RESPONSES)):
        f = db.frame_by_name(name)
        if f is None:
            continue
        if not f.is_multiplexed or f.is_complex_multiplexed:
            fail("%s is not simply multiplexed" % name)
        mux = f.signal_by_name("Command")
        if mux is None or not mux.is_multiplexer or (mux.start_bit, mux.size) != (0, 8):
            fail("%s has no byte-0 multiplexer Command" % name)
        elif set(mux.values) != commands:
            fail("%s commands %s" % (name, sorted(mux.values)))
        for sig in f.signals:
            if not sig.is_multiplexer and sig.mux_val not in commands:
                fail("%s.%s under unknown command %s" % (name, sig.name, sig.mux_val))
    for name, (base, dlc, cycle) in expected.items():
        f = db.frame_by_name(name)
        if f is None:
            continue
        if f.arbitration_id.id != base + NODE or f.arbitration_id.extended:
            fail("%s id 0x%X" % (name, f.arbitration_id.id))
        if f.size != dlc:
            fail("%s dlc %d" % (name, f.size))
        if f.cycle_time != cycle:
            fail("%s cycle %d != %d" % (name, f.cycle_time, cycle))
        if not f.comment:
            fail("%s has no comment" % name)
    tilt = db.frame_by_name("Tilt")
    for sig, unit in (("Pitch", "deg"), ("Roll", "deg"), ("Status", ""), ("Counter", ""),
                      ("CRC", "")):
        s = tilt.signal_by_name(sig)
        if s is None:
            fail("Tilt has no signal %s" % sig)
        elif s.unit != unit:
            fail("Tilt.%s unit %r" % (sig, s.unit))
    for msg, sig in (("Tilt", "Status"), ("Heartbeat", "NmtState"), ("SdoRequest", "Command"),
                     ("SdoResponse", "Command"), ("Alarm", "AlarmBits"), ("Emcy", "ErrorCode"),
                     ("SdoResponse", "AbortCode"), ("SdoRequest", "DownloadObject")):
        s = db.frame_by_name(msg).signal_by_name(sig)
        if s is None or not s.values:
            fail("%s.%s has no value table" % (msg, sig))
    if db.frame_by_name("Heartbeat").signal_by_name("NmtState").values.get(5) != "Operational":
        fail("NMT state 5 is not Operational")
    for msg in ("SdoRequest", "SdoResponse"):
        f = db.frame_by_name(msg)
        if not f.is_complex_multiplexed:
            fail("%s is not multiplexed" % msg)
    if sorted(e.name for e in db.ecus) != ["Gateway", "Inclino"]:
        fail("nodes %s" % [e.name for e in db.ecus])


def parse_line(line):
    """'(t) iface ID#HEX' -> (id, bytes)."""
    frame = line.split()[2]
    ident, data = frame.split("#")
    return int(ident, 16), bytes.fromhex(data)


def close(a, b):
    return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(b)))


def decode(frame, data):
    """canmatrix's decode; a frame shorter than its DLC (only TRUNCATABLE messages) keeps the
    signals wholly inside the received bytes, after checking that canmatrix refuses it."""
    if len(data) == frame.size or frame.name not in TRUNCATABLE or len(data) > frame.size:
        return frame.decode(data)
    try:
        frame.decode(data)
        fail("canmatrix decoded %s of %d bytes (DLC %d)" % (frame.name, len(data), frame.size))
    except canmatrix.canmatrix.DecodingFrameLength:
        pass
    decoded = frame.decode(bytes(data) + bytes(frame.size - len(data)))
    return {k: v for k, v in decoded.items()
            if v.signal.start_bit + v.signal.size <= 8 * len(data)}


def cpp_to_canmatrix(db, tool):
    out = subprocess.run([tool, "samples"], check=True, capture_output=True, text=True).stdout
    count = 0
    seen = {}
    for text in out.splitlines():
        sample = json.loads(text)
        ident, data = parse_line(sample["line"])
        frame = db.frame_by_id(canmatrix.ArbitrationId(ident))
        expected = sample["signals"]
        if "error" in expected:
            fail("C++ refused its own frame %s: %s" % (sample["line"], expected["error"]))
            continue
        if frame is None or frame.name != sample["message"]:
            fail("no DBC message %s for %s" % (sample["message"], sample["line"]))
            continue
        seen.setdefault(frame.name, set()).add(data[0] if data and frame.is_multiplexed
                                               else len(data))
        try:
            decoded = {k: v.phys_value for k, v in decode(frame, data).items()}
        except Exception as e:  # noqa: BLE001 - any canmatrix refusal is a failure
            fail("canmatrix refused %s %s: %r" % (frame.name, sample["line"], e))
            continue
        if set(decoded) != set(expected):
            fail("%s %s: canmatrix signals %s, C++ %s"
                 % (frame.name, sample["line"], sorted(decoded), sorted(expected)))
            continue
        for name, value in expected.items():
            if not close(decoded[name], value):
                fail("%s.%s %s: canmatrix %s, C++ %s"
                     % (frame.name, name, sample["line"], decoded[name], value))
        count += 1
    # Every network-wide service appears among the C++ samples.
    for name, want in (("LssRequest", LSS_REQUESTS), ("LssResponse", LSS_RESPONSES),
                       ("Sync", {0, 1}), ("Nmt", {2})):
        if seen.get(name, set()) != want:
            fail("C++ samples of %s cover %s, not %s" % (name, sorted(seen.get(name, ())),
                                                        sorted(want)))
    return count


def encode(frame, phys):
    """canmatrix encodes physical values: its phys2raw per signal, then its packer (encode() for
    plain frames; signals_to_bytes() for the SDO frames, whose extended multiplexing encode()
    refuses)."""
    raw = {name: frame.signal_by_name(name).phys2raw(value) for name, value in phys.items()}
    if not frame.is_complex_multiplexed:
        return bytes(frame.encode(raw))
    return bytes(frame.signals_to_bytes(raw))


def protect(frame, phys):
    """Encodes a Tilt/Alarm/Raw frame, then fills its CRC (computed here, not by C++)."""
    phys = dict(phys, CRC=0)
    data = encode(frame, phys)
    ident = frame.arbitration_id.id
    phys["CRC"] = e2e_crc(ident, data[:7])
    return encode(frame, phys), phys


def canmatrix_cases(db):
    """(message, data, physical values) built by canmatrix."""
    cases = []
    tilt, alarm = db.frame_by_name("Tilt"), db.frame_by_name("Alarm")
    raws = sorted(set(list(range(-18000, 18001, 173)) + [-18000, -1, 0, 1, 17999, 18000]))
    for i, raw in enumerate(raws):
        p = Decimal(raw) / 100
        r = Decimal(-raw // 2) / 100
        data, phys = protect(tilt, {"Pitch": p, "Roll": r, "Status": i % 128, "Counter": i % 15})
        cases.append(("Tilt", tilt, data, phys))
        data, phys = protect(alarm, {"AlarmPitch": r, "AlarmRoll": p, "AlarmBits": i % 4,
                                     "Counter": (i * 7) % 15})
        cases.append(("Alarm", alarm, data, phys))
    accel = db.frame_by_name("Accel")
    for raw in list(range(-32767, 32768, 1111)) + [32767]:
        g = Decimal(raw) / 10000
        cases.append(("Accel", accel, None, {"Ax": g, "Ay": -g, "Az": Decimal(raw // 3) / 10000,
                                             "Temperature": Decimal(raw) / 100}))
    rawf = db.frame_by_name("Raw")
    for v in list(range(-32768, 32768, 4093)) + [32767]:
        data, phys = protect(rawf, {"RawX": v, "RawY": -v - 1, "RawZ": v // 2,
                                    "SampleCounter": v & 0xFF})
        cases.append(("Raw", rawf, data, phys))
    hb = db.frame_by_name("Heartbeat")
    for state in (0, 4, 5, 127):
        cases.append(("Heartbeat", hb, None, {"NmtState": state}))
    emcy = db.frame_by_name("Emcy")
    for code in (0, 0x5000, 0x6300, 0x8110):
        cases.append(("Emcy", emcy, None, {"ErrorCode": code, "ErrorRegister": 0x21,
                                           "ManufacturerData": 0x0102030405}))
    req, rsp = db.frame_by_name("SdoRequest"), db.frame_by_name("SdoResponse")
    for frame, data_mux, base_cs in ((req, "DownloadObject", 0x23), (rsp, "UploadObject", 0x43)):
        for (mux, _) in sorted(frame.signal_by_name(data_mux).values.items()):
            sigs = [s for s in frame.signals
                    if s.muxer_for_signal == data_mux and s.multiplexer_value_in_range(mux)]
            if len(sigs) != 1:
                fail("%s object %d has %d data signals" % (frame.name, mux, len(sigs)))
                continue
            s = sigs[0]
            cs = base_cs | ((4 - s.size // 8) << 2)
            for frac in (Decimal(0), Decimal(1) / 3, Decimal(1)):
                if s.is_float:
                    v = Decimal(struct.unpack("<f", struct.pack("<f", float(s.min + (s.max - s.min) * frac)))[0])
                else:
                    raw = int((s.min + (s.max - s.min) * frac) / s.factor)
                    v = Decimal(raw) * s.factor
                cases.append((frame.name, frame, None, {"Command": cs, data_mux: mux, s.name: v}))
        cases.append((frame.name, frame, None, {"Command": 0x80, "AbortObject": 0x012100,
                                                "AbortCode": 0x06090030}))
    cases.append(("SdoRequest", req, None, {"Command": 0x40, "UploadObject": 0x1017}))
    cases.append(("SdoResponse", rsp, None, {"Command": 0x60, "DownloadObject": 0x052400}))
    cases += network_cases(db)
    return [(m, data if data is not None else encode(f, phys), phys, f) for m, f, data, phys in cases]


def network_cases(db):
    """NMT, SYNC and every LSS service, encoded by canmatrix from physical values within the
    ranges the C++ parsers accept (CiA 301 / CiA 305)."""
    cases = []
    nmt = db.frame_by_name("Nmt")
    for cs in (0x01, 0x02, 0x80, 0x81, 0x82):
        for node in (0, 1, 99, 127):
            cases.append(("Nmt", nmt, None, {"Command": cs, "NodeId": node}))
    sync = db.frame_by_name("Sync")
    for counter in (1, 2, 120, 240):
        cases.append(("Sync", sync, None, {"SyncCounter": counter}))
    # No counter: canmatrix's encoding cut to the bytes holding the given signals (none).
    cases.append(("Sync", sync, encode(sync, {})[:0], {}))
    # Per LSS field, values inside what the C++ parsers accept.
    limits = {"Mode": (0, 1), "BitChecked": (0, 31), "LssSub": (0, 3), "LssNext": (0, 3)}
    for name in ("LssRequest", "LssResponse"):
        f = db.frame_by_name(name)
        for cs in sorted(f.signal_by_name("Command").values):
            sigs = [g for g in f.signals if not g.is_multiplexer and g.mux_val == cs]
            for k in range(3):
                phys = {"Command": cs}
                for g in sigs:
                    lo, hi = limits.get(g.name, (0, 2 ** g.size - 1))
                    phys[g.name] = (lo, (lo + hi) // 3 + k, hi)[k]
                cases.append((name, f, None, phys))
            if cs == 0x51:
                cases.append((name, f, None, {"Command": cs, "IdNumber": 0, "BitChecked": 0x80,
                                              "LssSub": 0, "LssNext": 0}))
    return cases


def canmatrix_to_cpp(db, tool):
    cases = canmatrix_cases(db)
    lines = []
    for message, data, _, frame in cases:
        lines.append("%s (0.000000) vcan0 %03X#%s" % (message, frame.arbitration_id.id, data.hex().upper()))
    out = subprocess.run([tool, "decode"], input="\n".join(lines) + "\n", check=True,
                         capture_output=True, text=True).stdout.splitlines()
    if len(out) != len(cases):
        fail("C++ decoded %d of %d frames" % (len(out), len(cases)))
        return 0
    for (message, data, phys, _), text in zip(cases, out):
        got = json.loads(text)["signals"]
        if "error" in got:
            fail("C++ refused %s %s: %s" % (message, data.hex(), got["error"]))
            continue
        if message in NETWORK and set(got) != set(phys):
            fail("%s %s: C++ signals %s, canmatrix %s" % (message, data.hex(), sorted(got),
                                                          sorted(phys)))
        for name, value in phys.items():
            if name not in got:
                fail("%s %s: C++ has no %s" % (message, data.hex(), name))
            elif not close(got[name], value):
                fail("%s.%s %s: C++ %s, canmatrix input %s" % (message, name, data.hex(), got[name], value))
    return len(cases)


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    dbc, tool = sys.argv[1], sys.argv[2]
    if crc8_j1850(b"123456789") != 0x4B:
        fail("Python CRC-8 check value")
    db = load_dbc(dbc, fail)
    check_structure(db)
    n1 = cpp_to_canmatrix(db, tool)
    n2 = canmatrix_to_cpp(db, tool)
    print("C++ -> canmatrix: %d frames; canmatrix -> C++: %d frames; %d failures"
          % (n1, n2, len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
