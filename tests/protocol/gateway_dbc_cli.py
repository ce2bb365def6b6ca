#!/usr/bin/python3
"""Checks `inclino-gateway dbc|eds`: help text, node range, --out, other nodes' IDs.
Usage: gateway_dbc_cli.py GATEWAY"""
import os
import subprocess
import sys
import tempfile

gateway = sys.argv[1]
failures = []


def run(*args):
    return subprocess.run([gateway, *args], capture_output=True, text=True)


def expect(cond, text):
    if not cond:
        failures.append(text)
        print("FAIL:", text)


for cmd in ("dbc", "eds"):
    r = run(cmd, "--help")
    expect(r.returncode == 0 and "Examples" in r.stdout and "--node" in r.stdout
           and "--out" in r.stdout, "%s --help" % cmd)
    for bad in ("0", "128", "x"):
        expect(run(cmd, "--node", bad).returncode == 2, "%s --node %s must exit 2" % (cmd, bad))
    out = run(cmd, "--node", "5")
    expect(out.returncode == 0 and out.stdout, "%s --node 5" % cmd)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "out.txt")
        r = run(cmd, "--node", "5", "--out", path)
        expect(r.returncode == 0 and r.stdout == "", "%s --out exit/stdout" % cmd)
        with open(path) as f:
            expect(f.read() == out.stdout, "%s --out differs from stdout" % cmd)
        r = run(cmd, "--out", os.path.join(tmp, "missing", "x"))
        expect(r.returncode == 3, "%s --out to a missing folder must exit 3" % cmd)

dbc5 = run("dbc", "--node", "5").stdout
for line in ("BO_ 389 Tilt: 8 Inclino", "BO_ 645 Accel: 8 Inclino", "BO_ 901 Raw: 8 Inclino",
             "BO_ 1157 Alarm: 8 Inclino", "BO_ 1541 SdoRequest: 8 Gateway",
             "BO_ 1413 SdoResponse: 8 Inclino", "BO_ 1797 Heartbeat: 1 Inclino",
             "BO_ 133 Emcy: 8 Inclino"):
    expect(line in dbc5, "node 5 DBC lacks %r" % line)
expect(run("dbc").stdout == run("dbc", "--node", "1").stdout, "default node is 1")
eds7 = run("eds", "--node", "7").stdout
# Node-relative values are that node's numbers: 0x1800:1 = 0x180 + 7.
expect("NodeID=0x07" in eds7 and "[1800sub1]" in eds7 and
       "DefaultValue=0x00000187" in eds7.split("[1800sub1]")[1].split("[")[0], "node 7 EDS")
print("%d failures" % len(failures))
sys.exit(1 if failures else 0)
