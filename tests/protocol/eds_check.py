#!/usr/bin/python3
"""Checks an EDS written by `inclino-gateway eds --node N` against CiA 306 and the OD table.

Usage: eds_check.py GATEWAY PROTOCOL_TOOL
Reads the EDS with Python's configparser the way CANopen tools read it (sections [XXXX] and
[XXXXsubY], keys case-sensitive) and checks the three object lists, every object section, data
types, access types, limits, record sizes, and that every OD table entry is there with its type
and access. Exit status 0 when all holds.
"""
import configparser
import json
import re
import subprocess
import sys

failures = []
TYPES = {0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A}
VISIBLE_STRING = 0x09
OCTET_STRING = 0x0A  # CiA 301 Table 44
ACCESS = {"ro", "wo", "rw", "rwr", "rww", "const"}


def fail(text):
    failures.append(text)
    print("FAIL:", text)


def value(text, node):
    text = text.strip()
    if text.startswith("$NODEID+"):
        return node + int(text[len("$NODEID+"):], 0)
    try:
        return int(text, 0)
    except ValueError:
        return float(text)


def check(eds_text, node, od):
    eds = configparser.RawConfigParser(inline_comment_prefixes=(";",))
    eds.optionxform = str
    eds.read_string(eds_text)
    for section in ("FileInfo", "DeviceInfo", "MandatoryObjects", "OptionalObjects",
                    "ManufacturerObjects", "DummyUsage", "DeviceComissioning"):
        if not eds.has_section(section):
            fail("no [%s]" % section)
    if eds.get("FileInfo", "EDSVersion", fallback="") != "4.0":
        fail("EDSVersion")
    if int(eds.get("DeviceComissioning", "NodeID"), 0) != node:
        fail("NodeID")
    listed = []
    for section in ("MandatoryObjects", "OptionalObjects", "ManufacturerObjects"):
        n = int(eds.get(section, "SupportedObjects"), 0)
        keys = [k for k in eds.options(section) if k != "SupportedObjects"]
        if len(keys) != n:
            fail("[%s] SupportedObjects=%d but %d entries" % (section, n, len(keys)))
        for i in range(1, n + 1):
            listed.append(int(eds.get(section, str(i)), 0))
    mandatory = [int(eds.get("MandatoryObjects", k), 0)
                 for k in eds.options("MandatoryObjects") if k != "SupportedObjects"]
    if sorted(mandatory) != [0x1000, 0x1001, 0x1018]:
        fail("mandatory objects %s" % [hex(m) for m in mandatory])
    objects = [int(s, 16) for s in eds.sections() if re.fullmatch(r"[0-9A-F]{4}", s)]
    if sorted(listed) != sorted(objects) or len(set(listed)) != len(listed):
        fail("object lists %s != sections %s" % (sorted(listed), sorted(objects)))

    found = {}
    for index in objects:
        sec = "%04X" % index
        otype = int(eds.get(sec, "ObjectType", fallback="0x7"), 0)
        if otype == 0x7:
            found[(index, 0)] = sec
        elif otype == 0x9:
            subs = [s for s in eds.sections() if re.fullmatch(sec + r"sub[0-9A-F]+", s)]
            if int(eds.get(sec, "SubNumber"), 0) != len(subs):
                fail("%s SubNumber != %d" % (sec, len(subs)))
            numbers = [int(s[len(sec) + 3:], 16) for s in subs]
            # CiA 301: 0x1003 sub 0 counts the errors held (0 at start); elsewhere sub 0 is the
            # highest subindex.
            want0 = 0 if index == 0x1003 else max(numbers)
            if value(eds.get(sec + "sub0", "DefaultValue"), node) != want0:
                fail("%s sub0 is %s, not %d" % (sec, eds.get(sec + "sub0", "DefaultValue"), want0))
            for s, n in zip(subs, numbers):
                found[(index, n)] = s
        else:
            fail("%s ObjectType %d" % (sec, otype))
    for (index, sub), sec in found.items():
        dt = int(eds.get(sec, "DataType"), 0)
        if dt not in TYPES:
            fail("%s DataType %s" % (sec, dt))
        if eds.get(sec, "AccessType") not in ACCESS:
            fail("%s AccessType" % sec)
        if eds.get(sec, "PDOMapping", fallback="0") not in ("0", "1"):
            fail("%s PDOMapping" % sec)
        if dt == VISIBLE_STRING:
            # A constant (0x1008..0x100A) or the record's texts (rw, empty until a calibration
            # writes them); CiA 306 limits are for numbers: none on either.
            access = eds.get(sec, "AccessType")
            if eds.has_option(sec, "LowLimit") or access not in ("const", "rw"):
                fail("%s: a VISIBLE_STRING here is a constant or rw text without limits" % sec)
            if access == "rw" and eds.get(sec, "DefaultValue") != "":
                fail("%s: a rw VISIBLE_STRING here starts empty" % sec)
            continue
        if dt == OCTET_STRING:
            # The seed, key and Raw window are made at run time: no default, no limits.
            if eds.has_option(sec, "LowLimit") or eds.get(sec, "DefaultValue") != "":
                fail("%s: an OCTET_STRING here has no default and no limits" % sec)
            continue
        default = value(eds.get(sec, "DefaultValue"), node)
        if eds.has_option(sec, "LowLimit"):
            lo, hi = value(eds.get(sec, "LowLimit"), node), value(eds.get(sec, "HighLimit"), node)
            if not lo <= default <= hi:
                fail("%s default %s outside %s..%s" % (sec, default, lo, hi))
    for e in od:
        key = (e["index"], e["sub"])
        if key not in found:
            fail("OD entry 0x%04X:%d missing from the EDS" % key)
            continue
        sec = found[key]
        if int(eds.get(sec, "DataType"), 0) != e["type"]:
            fail("%s DataType" % sec)
        if eds.get(sec, "AccessType") != e["access"]:
            fail("%s AccessType" % sec)
        if eds.get(sec, "ParameterName") != e["name"]:
            fail("%s ParameterName" % sec)
        if e["type"] == OCTET_STRING:
            continue
        if e["type"] == VISIBLE_STRING:
            if eds.get(sec, "DefaultValue") != e["text"]:
                fail("%s DefaultValue %r != %r" % (sec, eds.get(sec, "DefaultValue"), e["text"]))
            continue
        want = e["default"] + (node if e["node_relative"] else 0)
        got = value(eds.get(sec, "DefaultValue"), node)
        if abs(got - want) > 1e-6 * max(1, abs(want)):
            fail("%s DefaultValue %s != %s" % (sec, got, want))
    if len(found) != len(od):
        fail("EDS has %d entries, the OD %d" % (len(found), len(od)))
    if value(eds.get("1000", "DefaultValue"), node) != 0x19A:
        fail("0x1000 is not 0x0000019A")


def main():
    if len(sys.argv) != 3:
        print(__doc__)
        return 2
    gateway, tool = sys.argv[1], sys.argv[2]
    od = [json.loads(line) for line in
          subprocess.run([tool, "od"], check=True, capture_output=True, text=True).stdout.splitlines()]
    for node in (1, 42, 127):
        text = subprocess.run([gateway, "eds", "--node", str(node)], check=True,
                              capture_output=True, text=True).stdout
        check(text, node, od)
    print("EDS checked for nodes 1, 42, 127 against %d OD entries: %d failures" % (len(od), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
