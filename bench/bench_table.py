"""Reads benchmark output (files or stdin), collects its BENCH-ROW lines (bench/bench_rows.py)
and Google Benchmark JSON reports (--gbench FILE), and prints one Markdown table: figure,
reference, ratio, target. Used by ./scripts/bench; asserts nothing.

  /usr/bin/python3 bench/bench_table.py [--gbench pipeline.json] out1.txt out2.txt ..."""

import argparse
import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

TARGET_NS = 50.0  # the per-sample pipeline, ns per sample


def gbench_rows(path):
    """Rows from bench-pipeline_bench's JSON: Device::step per window against the 50 ns target."""
    with open(path) as f:
        report = json.load(f)
    rows = []
    by_name = {}
    for b in report["benchmarks"]:
        if b.get("run_type") == "aggregate" and b.get("aggregate_name") != "median":
            continue
        by_name[b["run_name"] if "run_name" in b else b["name"]] = b
    base = None
    for window in (1, 10, 100):
        b = by_name.get(f"BM_DeviceStep/window:{window}")
        if b is None:
            continue
        ns = b["cpu_time"]
        base = base or ns
        rows.append({"figure": f"per-sample device step, filter window {window}", "value": ns,
                     "unit": "ns CPU", "reference": "issue target 50 ns",
                     "reference_value": TARGET_NS, "ratio": ns / TARGET_NS,
                     "target": "<= 1.0", "met": ns <= TARGET_NS,
                     "note": f"{ns / base:.2f}x window 1"})
    return rows


def collect(paths):
    rows = []
    for p in paths:
        with open(p, errors="replace") as f:
            for line in f:
                i = line.find("BENCH-ROW ")
                if i >= 0:
                    rows.append(json.loads(line[i + len("BENCH-ROW "):]))
    return rows


def fmt(v, digits=3):
    if v is None:
        return ""
    if isinstance(v, (int, float)):
        return f"{v:.{digits}g}" if abs(v) < 1e6 else f"{v:.3e}"
    return str(v)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gbench", action="append", default=[])
    ap.add_argument("outputs", nargs="*")
    a = ap.parse_args()
    rows = collect(a.outputs)
    for g in a.gbench:
        rows += gbench_rows(g)
    u = os.uname()
    with open("/proc/loadavg") as f:
        load = " ".join(f.read().split()[:3])
    print(f"inclino benchmarks, {time.strftime('%Y-%m-%d')}: {platform.node()} "
          f"{os.cpu_count()} CPU(s), kernel {u.release}, load average at the end {load}")
    print()
    print("| figure | value | reference | reference value | ratio | target | met | note |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        met = {True: "yes", False: "no", None: ""}[r.get("met")]
        print(f"| {r['figure']} | {fmt(r['value'])} {r['unit']} | {r.get('reference', '')} | "
              f"{fmt(r.get('reference_value'))} | {fmt(r.get('ratio'))} | {r.get('target', '')} | "
              f"{met} | {r.get('note', '')} |")
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
