#!/usr/bin/python3
"""Cross-checks the C++ J1939 codecs against dbc/inclino-j1939.dbc read by canmatrix.

Usage: j1939_canmatrix_check.py DBC J1939_TOOL

1. canmatrix (Debian's python3-canmatrix) loads the DBC without warnings, the database is
   ProtocolType J1939, every message is a J1939PG with the extended identifier below (priority,
   PGN, source address 128 written out here from J1939-21, not taken from the C++), and the SPNs
   of SSI2 and SSI are those of J1939-71 (written out here).
2. C++ -> canmatrix: payloads encoded by the C++ encoders (j1939_tool samples) decode in canmatrix
   to the physical values given to the encoder within half an LSB, and to the raw values expected
   for the not-available, error and status fields.
Exit status 0 when everything matches; the mismatches are printed otherwise.
"""
import json
import subprocess
import sys

import canmatrix

from dbc_load import load_dbc  # tests/protocol/dbc_load.py

SA = 128
TOOL_SA = 249
failures = []


def fail(text):
    failures.append(text)
    if len(failures) <= 40:
        print("FAIL:", text)


def ident(priority, pgn, source, destination=255):
    """29-bit identifier (J1939-21): priority, EDP/DP, PF, PS (destination for PF < 240), SA."""
    pf = (pgn >> 8) & 0xFF
    ps = destination if pf < 240 else pgn & 0xFF
    return priority << 26 | (pgn & 0x30000) << 8 | pf << 16 | ps << 8 | source


# message: (29-bit id, DLC, transmitter, cycle ms)
EXPECTED = {
    "SSI2": (ident(3, 0xF029, SA), 8, "Inclino", 10),
    "SSI": (ident(3, 0xF013, SA), 8, "Inclino", 10),
    "DM1": (ident(6, 0xFECA, SA), 8, "Inclino", 1000),
    "Request": (ident(6, 0xEA00, TOOL_SA, SA), 3, "Gateway", 0),
    "Acknowledgement": (ident(6, 0xE800, SA, 255), 8, "Inclino", 0),
    "AddressClaimed": (ident(6, 0xEE00, SA, 255), 8, "Inclino", 0),
}
# J1939-71 SPNs of the slope sensor PGNs (docs/j1939.md gives the sources).
SPNS = {
    "SSI2": {"PitchAngleExtRange": 4976, "RollAngleExtRange": 4977,
             "PitchAngleExtRangeCompensation": 4978, "PitchAngleExtRangeFigureOfMerit": 4979,
             "RollAngleExtRangeCompensation": 4980, "RollAngleExtRangeFigureOfMerit": 4981,
             "RollPitchExtRangeLatency": 4982},
    "SSI": {"PitchAngle": 3318, "RollAngle": 3319, "PitchRate": 3322,
            "PitchAngleFigureOfMerit": 3323, "RollAngleFigureOfMerit": 3324,
            "PitchRateFigureOfMerit": 3325, "PitchAndRollCompensated": 3326,
            "RollPitchLatency": 3327},
}
TWO_BIT = {"Compensation": {0: "Off", 1: "On", 2: "Error", 3: "Not available"},
           "FigureOfMerit": {0: "Fully functional", 1: "Degraded", 2: "Error",
                             3: "Not available"},
           "Compensated": {0: "Off", 1: "On", 2: "Error", 3: "Not available"}}


def check_structure(db):
    if db.attributes.get("ProtocolType") != "J1939":
        fail("ProtocolType %r" % db.attributes.get("ProtocolType"))
    names = {f.name for f in db.frames}
    if names != set(EXPECTED):
        fail("messages %s != %s" % (sorted(names), sorted(EXPECTED)))
    for name, (can_id, dlc, sender, cycle) in EXPECTED.items():
        f = db.frame_by_name(name)
        if f is None:
            continue
        if f.arbitration_id.id != can_id or not f.arbitration_id.extended:
            fail("%s id 0x%X != 0x%X" % (name, f.arbitration_id.id, can_id))
        if not f.is_j1939 or f.attributes.get("VFrameFormat") != "J1939PG":
            fail("%s is not a J1939PG" % name)
        if f.size != dlc or f.transmitters != [sender] or f.cycle_time != cycle:
            fail("%s dlc %d transmitters %s cycle %d" % (name, f.size, f.transmitters,
                                                          f.cycle_time))
        if not f.comment:
            fail("%s has no comment" % name)
        for sig in f.signals:
            if not sig.comment:
                fail("%s.%s has no comment" % (name, sig.name))
            for kind, table in TWO_BIT.items():
                if sig.size == 2 and kind in sig.name and sig.values != table:
                    fail("%s.%s values %s" % (name, sig.name, sig.values))
    for msg, spns in SPNS.items():
        f = db.frame_by_name(msg)
        if f is None:
            continue
        for sig, spn in spns.items():
            s = f.signal_by_name(sig)
            if s is None:
                fail("%s has no signal %s" % (msg, sig))
            elif int(s.attributes.get("SPN", 0)) != spn:
                fail("%s.%s SPN %s != %d" % (msg, sig, s.attributes.get("SPN"), spn))
    ssi2 = db.frame_by_name("SSI2")
    if ssi2 is not None:
        pitch = ssi2.signal_by_name("PitchAngleExtRange")
        if pitch.values.get(0xFFFFFF) != "Not available" or pitch.values.get(0xFE0000) != "Error":
            fail("SSI2 pitch value table %s" % pitch.values)
    if db.ecu_by_name("Inclino") is None or \
            int(db.ecu_by_name("Inclino").attributes.get("NmStationAddress", -1)) != SA:
        fail("Inclino NmStationAddress")


def check_samples(db, tool):
    out = subprocess.run([tool, "samples"], check=True, capture_output=True, text=True).stdout
    count = 0
    for text in out.splitlines():
        sample = json.loads(text)
        frame = db.frame_by_id(canmatrix.ArbitrationId(sample["id"], extended=True))
        if frame is None or frame.name != sample["message"]:
            fail("no DBC message %s for id 0x%X" % (sample["message"], sample["id"]))
            continue
        data = bytes.fromhex(sample["data"])
        decoded = frame.decode(data)
        for sig, want in sample["signals"].items():
            got = decoded.get(sig)
            if got is None:
                fail("%s has no decoded signal %s" % (frame.name, sig))
                continue
            if "raw" in want:
                if int(got.raw_value) != want["raw"]:
                    fail("%s %s.%s raw %s != %d" % (sample["data"], frame.name, sig,
                                                   got.raw_value, want["raw"]))
            elif abs(float(got.phys_value) - want["phys"]) > want["tol"] + 1e-12:
                fail("%s %s.%s %s != %r +- %g" % (sample["data"], frame.name, sig, got.phys_value,
                                                 want["phys"], want["tol"]))
            count += 1
    if count < 100:
        fail("only %d signal values checked" % count)
    print("%d signal values of %d frames checked" % (count, len(out.splitlines())))


def main():
    db = load_dbc(sys.argv[1], fail)
    check_structure(db)
    check_samples(db, sys.argv[2])
    print("%d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
