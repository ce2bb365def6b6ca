"""The vcan benchmarks' common start: the tests' library (tests/device_vcan/inclino_test_lib.py:
devices, their SDO client, secrets, bus helpers), with INCLINO_SOURCE_DIR and INCLINO_BIN_DIR
defaulting to this checkout and its build/bin. `from vcan_lib import ROOT, lib`."""

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("INCLINO_SOURCE_DIR", ROOT)
os.environ.setdefault("INCLINO_BIN_DIR", os.path.join(ROOT, "build", "bin"))
sys.path.insert(0, os.path.join(ROOT, "tests", "device_vcan"))
import inclino_test_lib as lib  # noqa: E402,F401
