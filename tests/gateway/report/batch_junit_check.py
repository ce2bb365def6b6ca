#!/usr/bin/python3
"""The batch report's JUnit XML read by an independent reader (junitparser, Debian's
python3-junitparser), with batch.json and batch.html beside it.

Writes seven result.json files shaped like calibrate's (gateway/cli/cmd_calibrate.cpp): stored,
refused at several steps, and with no verdict; runs batch_report_tool (tests/gateway) on them
under a hostile station name, and checks counts, the failure/error mapping (docs/batch.md),
names, times, properties and escaping. The expected outcome of each unit is written here by
hand, not computed.

usage: batch_junit_check.py BATCH_REPORT_TOOL WORK_DIR
"""
import datetime
import html.parser
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

from junitparser import Error, Failure, JUnitXml, Properties

STATION = "Line 3 & <A> \"q\" 's' \x07 Pr\u00fcf]]>"
STATION_READ = STATION.replace("\x07", "\ufffd")  # XML 1.0 cannot hold U+0007
OPERATOR = "J. O'Neil <qa>"
STARTED, FINISHED = 1797496967.25, 1797497003.75  # 2026-12-17T08:42:47 UTC, 36.5 s
SVG = "<svg xmlns='http://www.w3.org/2000/svg' width='10' height='10'><rect width='1' height='1'/></svg>"
FITNESS_ERROR = ("the calibration is refused:\n  - face misplaced: x_down/x_up: pair placement "
                 "0.79 deg exceeds 0.5 deg\n  - motion: z_up & <x>")


def stored(node, serial, crc, duration_s):
    return {"node": node, "ok": True,
            "identity": {"device_type": 410, "serial": serial, "revision": 131072},
            "certificate": {"p95_deg": 0.0123, "p95_high_deg": 0.0456, "sigma_deg": 0.006},
            "verification": [{"error_deg": 0.004, "pass": True}, {"error_deg": 0.0093, "pass": True}],
            "crc32": crc, "duration_s": duration_s}


def failed(node, step, error, timings, serial=None, **extra):
    r = {"node": node, "ok": False, "failed_step": step, "error": error, "timings": timings}
    if serial is not None:
        r["identity"] = {"device_type": 410, "serial": serial, "revision": 131072}
    r.update(extra)
    return r


# (result, has report.svg, expected outcome, expected time s)
UNITS = [
    (stored(10, 1001, 0x12345678, 24.344), True, "passed", 24.344),
    (stored(11, 1002, 0xCAFEF00D, 24.1), True, "passed", 24.1),
    (failed(3, "fitness", FITNESS_ERROR,
            {"find_ms": 200, "unlock_ms": 100, "capture_ms": 15000, "solve_ms": 5,
             "faces": [{"capture_ms": 2000}]}, serial=1003,
            certificate={"p95_deg": 1.138, "p95_high_deg": 1.79}), True, "failure", 15.305),
    (failed(12, "find node", "no heartbeat from node 12", {}), False, "error", 0.0),
    (failed(13, "verify positions", "a verification position reads 0.200 deg off, over its "
            "limit: not stored", {"find_ms": 100, "capture_ms": 9000, "verify_positions_ms": 900},
            serial=1005, verification=[{"error_deg": 0.2, "pass": False}]), True, "failure", 10.0),
    (failed(14, "commit", "0x2100:14: no SDO response from node 14 within 1000 ms",
            {"total_ms": 12500}, serial=1006), False, "error", 12.5),
    (failed(15, "capture y_up", "face refused 3 times: 3 Raw frames lost", {"capture_ms": 4000},
            serial=1007), False, "failure", 4.0),
]


def fail(why):
    print("FAIL:", why)
    sys.exit(1)


def check(cond, why):
    if not cond:
        fail(why)


def main():
    tool, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    paths = []
    for result, has_svg, _, _ in UNITS:
        d = os.path.join(work, "node%d" % result["node"])
        os.makedirs(d)
        with open(os.path.join(d, "result.json"), "w") as f:
            json.dump(result, f, indent=2)
        if has_svg:
            with open(os.path.join(d, "report.svg"), "w") as f:
                f.write(SVG + "\n")
        paths.append(os.path.join(d, "result.json"))
    out = os.path.join(work, "out")
    subprocess.run([tool, "--out", out, "--station", STATION, "--operator", OPERATOR,
                    "--version", "inclino-gateway 0.1.0", "--started", repr(STARTED),
                    "--finished", repr(FINISHED), "--option", "seconds=5",
                    "--option", "verify=30:-20,-45:15"] + paths, check=True)
    expected = sorted(UNITS, key=lambda u: u[0]["node"])
    n_fail = sum(1 for u in UNITS if u[2] == "failure")
    n_err = sum(1 for u in UNITS if u[2] == "error")

    # --- JUnit XML: a strict XML parser first, then junitparser ---
    xml_path = os.path.join(out, "batch-junit.xml")
    root = ET.parse(xml_path).getroot()
    check(root.tag == "testsuites", "root is <%s>" % root.tag)
    xml = JUnitXml.fromfile(xml_path)
    check((xml.tests, xml.failures, xml.errors) == (7, n_fail, n_err),
          "<testsuites> counts %s" % ((xml.tests, xml.failures, xml.errors),))
    suites = list(xml)
    check(len(suites) == 1, "%d test suites" % len(suites))
    suite = suites[0]
    check((suite.tests, suite.failures, suite.errors, suite.skipped) == (7, n_fail, n_err, 0),
          "suite counts %s" % ((suite.tests, suite.failures, suite.errors, suite.skipped),))
    check(abs(suite.time - (FINISHED - STARTED)) < 1e-6, "suite time %r" % suite.time)
    stamp = datetime.datetime.fromtimestamp(int(STARTED), datetime.timezone.utc)
    check(suite.timestamp == stamp.strftime("%Y-%m-%dT%H:%M:%S"), "timestamp %r" % suite.timestamp)
    check(suite.hostname == STATION_READ, "hostname %r" % suite.hostname)
    props = {p.name: p.value for p in suite.properties()}
    check(props.get("station") == STATION_READ, "station property %r" % props.get("station"))
    check(props.get("operator") == OPERATOR, "operator property %r" % props.get("operator"))
    check(props.get("option.verify") == "30:-20,-45:15", "options %r" % props)
    cases = list(suite)
    check(len(cases) == 7, "%d test cases" % len(cases))
    for case, (result, _, outcome, time_s) in zip(cases, expected):
        node = result["node"]
        serial = result.get("identity", {}).get("serial", "unknown")
        check(case.name == "node %d serial %s" % (node, serial), "case name %r" % case.name)
        check(case.classname == "inclino.calibrate", "classname %r" % case.classname)
        check(abs(case.time - time_s) < 1e-6, "node %d time %r, want %r" % (node, case.time, time_s))
        res = case.result
        res = res if isinstance(res, list) else ([res] if res else [])
        if outcome == "passed":
            check(res == [], "node %d passed but has %r" % (node, res))
        else:
            kind = Failure if outcome == "failure" else Error
            check(len(res) == 1 and type(res[0]) is kind,
                  "node %d: %r, want one %s" % (node, res, kind.__name__))
            check(res[0].type == result["failed_step"], "node %d type %r" % (node, res[0].type))
            check(res[0].text == result["error"], "node %d text %r" % (node, res[0].text))
            check(res[0].message.startswith(result["failed_step"] + ": ") and
                  "\n" not in res[0].message, "node %d message %r" % (node, res[0].message))
        cprops = {p.name: p.value for p in case.child(Properties)}
        check(cprops.get("node") == str(node), "node %d properties %r" % (node, cprops))
        if "crc32" in result:
            check(cprops.get("crc32") == "0x%08X" % result["crc32"], "crc %r" % cprops)
        if "identity" in result:
            check(cprops.get("serial") == str(serial), "serial %r" % cprops)
        check(case.system_out.startswith("node %d, serial %s: " % (node, serial)),
              "node %d system-out %r" % (node, case.system_out))
    fitness = cases[0].result
    fitness = fitness[0] if isinstance(fitness, list) else fitness
    check(fitness.message == "fitness: " + " ".join(FITNESS_ERROR.split()),
          "fitness message %r" % fitness.message)

    # --- batch.json ---
    with open(os.path.join(out, "batch.json")) as f:
        batch = json.load(f)
    check(batch["counts"] == {"units": 7, "passed": 2, "failed": 5, "refused": n_fail,
                              "errors": n_err}, "counts %r" % batch["counts"])
    check(batch["station"] == STATION, "batch.json station %r" % batch["station"])
    check([u["node"] for u in batch["units"]] == [u[0]["node"] for u in expected], "order")
    want = {"passed": "passed", "failure": "refused", "error": "error"}
    for u, (result, _, outcome, _) in zip(batch["units"], expected):
        check(u["outcome"] == want[outcome], "node %d outcome %r" % (u["node"], u["outcome"]))
        check(u["result"] == result, "node %d: the full result" % u["node"])

    # --- batch.html: every plot inline, nothing external, the station as text ---
    class Page(html.parser.HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.svgs, self.external, self.text = 0, [], []

        def handle_starttag(self, tag, attrs):
            self.svgs += tag == "svg"
            for k, v in attrs:
                if k in ("src", "href") and v and not v.startswith("#"):
                    self.external.append((tag, k, v))
            if tag in ("script", "link", "iframe", "img"):
                self.external.append((tag,))

        def handle_data(self, data):
            self.text.append(data)

    page = Page()
    with open(os.path.join(out, "batch.html"), encoding="utf-8") as f:
        page.feed(f.read())
    n_svg = sum(1 for u in UNITS if u[1])
    check(page.svgs == n_svg, "%d inline SVGs, want %d" % (page.svgs, n_svg))
    check(page.external == [], "external resources %r" % page.external)
    check(STATION_READ in "".join(page.text), "station not in the page text")
    print("ok: %d test cases (%d failures, %d errors) read back by junitparser" %
          (len(cases), n_fail, n_err))


if __name__ == "__main__":
    main()
