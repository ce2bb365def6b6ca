"""inclino-gateway calibrate against real inclino-device processes on vcan0: three drawn
devices calibrated with --rig sim and then checked at 20 random orientations, the same capture
solved offline from the kept log, a 1 deg fixture error (refused naming a pair), a sensor
mounted with Z reversed calibrated at two temperatures and checked at -20 degC, verification
positions placed 1 deg off (refused, nothing kept), a wrong secret, a gateway killed mid-capture,
and operator mode with a knock during a capture and a face shown twice.

Every wait is for an event (a frame matching a predicate, a count of frames, a progress line of
the gateway), with a generous timeout that only fails the test; absence of a frame is judged
between two events (heartbeats). Secret files are written 0600 (lib.write_secret)."""

import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import unittest
import zlib

sys.path.insert(0, os.path.dirname(__file__))
import inclino_test_lib as lib  # noqa: E402

import canmatrix.formats  # noqa: E402

GATEWAY = os.path.join(lib.BIN, "inclino-gateway")
OUT = os.path.join(os.path.dirname(lib.BIN), "tmp", "calibrate-test")
SECONDS = "2"
FILTER_WINDOW = 10  # samples of the moving average (0x2002 default)


def dbc_for(node):
    text = subprocess.run([GATEWAY, "dbc", "--node", str(node)], check=True,
                          capture_output=True, text=True).stdout
    path = os.path.join(tempfile.mkdtemp(), f"node{node}.dbc")
    with open(path, "w") as f:
        f.write(text)
    return canmatrix.formats.loadp_flat(path)


def calibrate(dev, *extra, out=None, secret_file=None):
    # --sdo-timeout-ms 5000: three emulated devices unlocked at once in the TCG guest (beside
    # another test) answered the seed read after more than the default 1 s in one CI run.
    args = [GATEWAY, "calibrate", "--can", "vcan0", "--node", str(dev.node), "--secret-file",
            secret_file or dev.secret_file, "--seconds", SECONDS, "--sdo-timeout-ms", "5000",
            "--json", *extra]
    if out:
        args += ["--out", out]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


# The record 0x2101:9..15 as node-canopen reads it (canopen/sdo_read.js), by result.json's keys.
RECORD_ENTRIES = [("temperature_cdegc", "0x2101:9:INTEGER16"),
                  ("residual_rms_ug", "0x2101:10:UNSIGNED16"),
                  ("residual_max_ug", "0x2101:11:UNSIGNED16"),
                  ("capture_crc", "0x2101:12:UNSIGNED32"),
                  ("gateway_version", "0x2101:13:VISIBLE_STRING"),
                  ("station", "0x2101:14:VISIBLE_STRING"),
                  ("operator", "0x2101:15:VISIBLE_STRING")]


def read_record_with_node_canopen(node):
    """The record of `node` read by the independent CANopen master, {result.json key: value}."""
    script = os.path.join(os.path.dirname(__file__), "canopen", "sdo_read.js")
    done = subprocess.run([os.environ.get("INCLINO_NODE", "node"), script, str(node),
                           *[spec for _, spec in RECORD_ENTRIES]],
                          capture_output=True, text=True, timeout=180)
    if done.returncode != 0:
        raise AssertionError(f"sdo_read.js: {done.stderr[-2000:]}")
    values = json.loads(done.stdout.strip().splitlines()[-1])
    return {key: values[spec.rsplit(":", 1)[0]] for key, spec in RECORD_ENTRIES}


def calibrate_until_capturing(dev):
    """A `calibrate --rig sim` run, returned once its progress shows a capture under way."""
    p = calibrate(dev, "--rig", "sim")
    for line in p.stderr:
        if "capturing" in line:
            break
    return p


class CalibrateTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.bus = lib.bus("vcan0")
        os.makedirs(OUT, exist_ok=True)

    @classmethod
    def tearDownClass(cls):
        cls.bus.shutdown()

    def start(self, node, seed, **kw):
        dev = lib.Device(node=node, seed=seed, **kw)
        dev.start(self.bus)
        self.addCleanup(dev.stop)
        return dev

    def crc(self, node):
        return lib.Sdo(self.bus, node).read(0x2100, 13)

    def take_per_node(self, devs, count, timeout_s=60.0):
        """The next `count` Tilt frames of each device, {node: [frames]}."""
        try:
            return lib.take_per_node(self.bus, [d.node for d in devs], count, timeout_s)
        except TimeoutError as e:
            self.fail(str(e))

    def next_frame(self, can_id):
        """The next frame with `can_id`."""
        return lib.take_id(self.bus, can_id, 1)[0]

    def between_heartbeats(self, node):
        """Every frame from now until two heartbeats of `node` later (one whole period)."""
        is_beat = lambda m: m.arbitration_id == 0x700 + node  # noqa: E731
        frames = lib.until(self.bus, is_beat, timeout_s=10, what=f"heartbeat of node {node}")
        frames += lib.until(self.bus, is_beat, timeout_s=10, what=f"heartbeat of node {node}",
                            fresh=False)
        return frames

    def test_three_devices_then_20_orientations_within_0_05_deg(self):
        devs = [self.start(node, 100 + node) for node in (1, 2, 3)]
        # A station name long enough for a segmented download, an operator of 4 bytes (expedited).
        procs = [calibrate(d, "--rig", "sim", "--station", f"EOL-3 fixture A, seat {d.node}",
                           "--operator", "qa-7", out=os.path.join(OUT, f"node{d.node}"))
                 for d in devs]
        results = []
        for d, p in zip(devs, procs):
            out, err = p.communicate(timeout=240)
            self.assertEqual(p.returncode, 0, err[-2000:])
            self.assertIn("[6/6]", err)  # the progress was shown
            results.append(json.loads(out))
        for r in results:
            self.assertTrue(r["ok"])
            after = max(abs(v) for row in r["residuals"] for v in row["residual_after_mg"])
            before = max(abs(v) for row in r["residuals"] for v in row["residual_before_mg"])
            print(f"node {r['node']}: residual before {before:.1f} mg, after {after:.3f} mg")
            self.assertLess(after, 1.0)
            self.assertGreater(before, 5 * after)
            for name in ("capture.log", "result.json", "report.html", "report.svg"):
                self.assertTrue(os.path.getsize(os.path.join(OUT, f"node{r['node']}", name)) > 0)
        dbcs = {d.node: dbc_for(d.node) for d in devs}
        sdos = {d.node: lib.Sdo(self.bus, d.node) for d in devs}
        worst = 0.0
        for pitch, roll in lib.random_orientations(20, 60, seed=7):
            for d in devs:
                sdos[d.node].write_float(0x5F00, 2, 0.0)
                sdos[d.node].write_float(0x5F00, 1, pitch)
                sdos[d.node].write_float(0x5F00, 2, roll)
            # The writes are confirmed: after FILTER_WINDOW more samples each node shows only
            # the new orientation; then 100 frames (1 s) of each.
            frames = self.take_per_node(devs, FILTER_WINDOW + 100)
            for d in devs:
                mine = [lib.decode(dbcs[d.node], m) for m in frames[d.node][FILTER_WINDOW:]]
                ep = statistics.mean(x["Pitch"] for x in mine) - pitch
                er = statistics.mean(x["Roll"] for x in mine) - roll
                worst = max(worst, abs(ep), abs(er))
                self.assertLess(abs(ep), 0.05, f"node {d.node} at ({pitch:.2f}, {roll:.2f})")
                self.assertLess(abs(er), 0.05, f"node {d.node} at ({pitch:.2f}, {roll:.2f})")
        print(f"worst 1 s mean error over 3 devices x 20 orientations: {worst:.4f} deg")
        # The kept log solves offline to the same parameters as the live run.
        for r in results:
            log = os.path.join(OUT, f"node{r['node']}", "capture.log")
            solved = subprocess.run([GATEWAY, "solve", "--log", log, "--seconds", SECONDS,
                                     "--json"], capture_output=True, text=True)
            self.assertEqual(solved.returncode, 0, solved.stderr)
            offline = json.loads(solved.stdout)["params"]
            for name, live in r["params"].items():
                self.assertAlmostEqual(offline[name], live, delta=abs(live) * 1e-6 + 1e-12, msg=name)
        self.check_records(devs, results)

    def check_records(self, devs, results):
        """The record in result.json is the run's own figures (capture.log's CRC-32 by zlib, the
        capture's temperature, the fit's residuals, the options, --version); node 1's, read by
        node-canopen after a restart (so from the store), is the same."""
        version = subprocess.run([GATEWAY, "--version"], check=True, capture_output=True,
                                 text=True).stdout.strip()
        for r in results:
            with open(os.path.join(OUT, f"node{r['node']}", "capture.log"), "rb") as f:
                crc = zlib.crc32(f.read())
            after = [abs(v) for row in r["residuals"] for v in row["residual_after_mg"]]
            want = {"temperature_cdegc": round(r["capture"]["temperature_c"] * 100),
                    "residual_rms_ug": round(r["quality"]["rms_residual_mg"] * 1000),
                    "residual_max_ug": round(max(after) * 1000),
                    "capture_crc": f"0x{crc:08X}",
                    "gateway_version": version,
                    "station": f"EOL-3 fixture A, seat {r['node']}",
                    "operator": "qa-7"}
            self.assertEqual(r["record"], want, f"node {r['node']}")
        devs[0].stop()
        devs[0].start(self.bus)
        got = read_record_with_node_canopen(devs[0].node)
        want = dict(results[0]["record"])
        want["capture_crc"] = int(want["capture_crc"], 16)
        self.assertEqual(got, want)
        print(f"node 1's record over SDO after a restart: {got}")

    def test_a_pre_operational_node_is_started_then_calibrated(self):
        dev = self.start(4, 44)
        sdo = lib.Sdo(self.bus, 4)
        sdo.unlock(dev.secret)
        sdo.write(0x1F80, 0, 4, 4)  # bit 2: wait in pre-operational for an NMT start
        sdo.write(0x1010, 1, 0x65766173, 4)
        del sdo
        dev.stop()
        dev.start(self.bus)  # boots from the store: pre-operational
        # Over a whole heartbeat period (1 s: 100 Tilt frames if it were operational) no Tilt,
        # and the heartbeats say pre-operational (0x7F).
        frames = self.between_heartbeats(4)
        self.assertEqual([m for m in frames if m.arbitration_id == 0x184], [],
                         "Tilt flowed in pre-operational")
        self.assertEqual([m.data[0] for m in frames if m.arbitration_id == 0x704], [0x7F, 0x7F])
        p = calibrate(dev, "--rig", "sim")
        out, err = p.communicate(timeout=240)
        self.assertEqual(p.returncode, 0, err[-2000:])
        self.assertIn("was pre-operational; started it (NMT start)", err)
        self.assertTrue(json.loads(out)["ok"])
        self.assertEqual(len(lib.take_id(self.bus, 0x184, 20)), 20)  # operational: Tilt flows

    def test_rig_error_1_deg_is_refused_naming_a_pair(self):
        # Every face 1 deg off in a random direction: a pair reads |d+ + d-| (0..2 deg) against
        # the 0.5 deg default (calib/placement.hpp); nothing is written.
        dev = self.start(5, 205)
        before = self.crc(5)
        p = calibrate(dev, "--rig", "sim", "--rig-error", "1", out=os.path.join(OUT, "rig-error"))
        out, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 1, err[-2000:])
        r = json.loads(out)
        self.assertEqual(r["failed_step"], "fitness")
        self.assertRegex(err, r"[xyz]_down/[xyz]_up: pair placement \d+\.\d+ deg exceeds 0\.5 deg")
        pairs = {q["pair"]: q["angle_deg"] for q in r["placement"]}
        print(f"--rig-error 1: pair estimates {pairs}, certificate {r['certificate']}")
        self.assertGreater(max(pairs.values()), 0.5)
        self.assertLess(max(pairs.values()), 2.1)  # at most |d+| + |d-| = 2 deg, plus noise
        self.assertGreater(r["certificate"]["p95_deg"], 0.0)
        self.assertEqual(r["rig"]["error_deg"], 1.0)
        self.assertTrue(os.path.exists(os.path.join(OUT, "rig-error", "report.html")))
        self.assertEqual(self.crc(5), before)
        # A limit above 2 deg accepts the same capture (solved offline from its log: the limit is
        # the only difference), with its larger residual.
        log = os.path.join(OUT, "rig-error", "capture.log")
        args = [GATEWAY, "solve", "--log", log, "--seconds", SECONDS, "--json"]
        refused = subprocess.run(args, capture_output=True, text=True, timeout=60)
        self.assertEqual(refused.returncode, 1, refused.stderr[-2000:])  # the live verdict again
        p = subprocess.run(args + ["--max-placement-deg", "2.5"], capture_output=True, text=True,
                           timeout=60)
        self.assertEqual(p.returncode, 0, p.stderr[-2000:])
        rms = json.loads(p.stdout)["quality"]["rms_residual_mg"]
        print(f"--rig-error 1, solve --max-placement-deg 2.5: rms residual {rms:.2f} mg")
        # A perfect rig gives 2.6-2.8 mg (the sim's sample noise: the three-device test's
        # result.json files); 1 deg faces about 10 mg.
        self.assertGreater(rms, 5.0)

    def mean_tilt(self, dev, dbc, pitch, roll, temperature):
        """The 1 s mean (pitch, roll) of `dev`'s Tilt frames with the rig at pitch, roll and
        temperature, after the moving average has flushed."""
        sdo = lib.Sdo(self.bus, dev.node)
        sdo.write_float(0x5F00, 3, temperature)
        sdo.write_float(0x5F00, 2, 0.0)
        sdo.write_float(0x5F00, 1, pitch)
        sdo.write_float(0x5F00, 2, roll)
        frames = self.take_per_node([dev], FILTER_WINDOW + 100)[dev.node][FILTER_WINDOW:]
        mine = [lib.decode(dbc, m) for m in frames]
        return statistics.mean(x["Pitch"] for x in mine), statistics.mean(x["Roll"] for x in mine)

    def test_mounted_reversed_two_temperatures_and_a_failed_verification(self):
        # Node 11: its sensor sits with Z reversed (+x+y-z, mapping 4), told so in 0x2103:1; the
        # faces are captured at 25 and at 60 degC and the verification positions run at 60 degC
        # with the compensation just written. Node 12, at the same time: its verification
        # positions are placed 1 deg off (a bumped block): refused, nothing kept.
        mounted = self.start(11, 211, extra=("--sim-mount", "+x+y-z"))
        bumped = self.start(12, 212)
        sdo11, sdo12 = lib.Sdo(self.bus, 11), lib.Sdo(self.bus, 12)
        sdo11.unlock(mounted.secret)
        sdo11.write(0x2103, 1, 4, 1)
        self.assertEqual(sdo11.read(0x2103, 6), 4)  # the mapping in use
        before12 = {k: sdo12.read(0x2101 if k < 8 else 0x2102, k if k < 8 else k - 7)
                    for k in range(1, 15)}
        crc12 = self.crc(12)
        p11 = calibrate(mounted, "--rig", "sim", "--temperature", "25", "--second-temperature", "60",
                        out=os.path.join(OUT, "trust11"))
        p12 = calibrate(bumped, "--rig", "sim", "--rig-verify-error", "1")
        out11, err11 = p11.communicate(timeout=300)
        out12, err12 = p12.communicate(timeout=300)
        self.assertEqual(p11.returncode, 0, err11[-3000:])
        r11 = json.loads(out11)
        self.assertEqual(r11["mounting"]["name"], "+x+y-z")
        # Placed on housing z_down, the sensor lay on z_up.
        first = {q["position"]: q["sensor_face"] for q in r11["rig"]["placements"] if q["round"] == 1}
        self.assertEqual(first["z_down"], "z_up")
        # The slopes against the simulated part's truth (1 mg/LSB nominal, s = 1 + error).
        truth = json.loads(subprocess.run([lib.DEVICE, "--print-sim-truth", "--sim-seed", "211"],
                                          check=True, capture_output=True, text=True).stdout)
        e = truth["errors"]
        th = r11["thermal"]
        for i, a in enumerate("xyz"):
            want = e[f"offset_drift_{a}_mg_per_c"] * (1 + e[f"sensitivity_error_{a}_pct"] / 100)
            self.assertAlmostEqual(th["offset_lsb_per_c"][i], want, delta=0.02, msg=a)
            self.assertAlmostEqual(th["gain_ppm_per_c"][i], e[f"sensitivity_drift_{a}_ppm_per_c"],
                                   delta=10, msg=a)
        print(f"node 11 slopes {th['offset_lsb_per_c']} LSB/degC, {th['gain_ppm_per_c']} ppm/degC")
        for v in r11["verification"]:
            self.assertTrue(v["pass"], v)
        # What the device holds: the certificate it was given, the compensation referred to
        # the first faces' temperature, both describing the stored calibration.
        self.assertEqual([sdo11.read(0x2101, k) for k in range(1, 7)], r11["certificate_od"])
        self.assertEqual(sdo11.read(0x2101, 7), r11["crc32"])
        comp = [sdo11.read(0x2102, k) for k in range(1, 8)]
        self.assertEqual(comp[0], 2500)
        self.assertEqual([c - (1 << 32) if c >= 1 << 31 else c for c in comp[1:]],
                         r11["compensation"][1:])
        # At -20 degC the compensated device reads within 0.05 deg; with the slopes zeroed
        # the same part is off by the drift (tenths of a degree for ~0.5 mg/degC over 45 degC).
        dbc = dbc_for(11)
        worst_with = worst_without = 0.0
        for pitch, roll in ((20, -10), (-35, 25)):
            mp, mr = self.mean_tilt(mounted, dbc, pitch, roll, -20.0)
            worst_with = max(worst_with, abs(mp - pitch), abs(mr - roll))
        sdo11.unlock(mounted.secret)
        for k in range(2, 8):
            sdo11.write(0x2102, k, 0, 4)
        for pitch, roll in ((20, -10), (-35, 25)):
            mp, mr = self.mean_tilt(mounted, dbc, pitch, roll, -20.0)
            worst_without = max(worst_without, abs(mp - pitch), abs(mr - roll))
        print(f"node 11 at -20 degC: worst error {worst_with:.4f} deg compensated, "
              f"{worst_without:.3f} deg without")
        self.assertLess(worst_with, 0.05)
        self.assertGreater(worst_without, 0.2)

        self.assertEqual(p12.returncode, 1, err12[-3000:])
        r12 = json.loads(out12)
        self.assertEqual(r12["failed_step"], "verify positions")
        self.assertFalse(all(v["pass"] for v in r12["verification"]))
        self.assertGreater(max(v["error_deg"] for v in r12["verification"]), 0.5)
        self.assertIn("the device keeps its previous parameters", err12)
        # The committed calibration was undone by the session's end: CRC, certificate and
        # compensation as before.
        self.assertEqual(self.crc(12), crc12)
        self.assertEqual({k: sdo12.read(0x2101 if k < 8 else 0x2102, k if k < 8 else k - 7)
                          for k in range(1, 15)}, before12)

    def test_wrong_secret_is_refused_and_nothing_is_written(self):
        dev = self.start(6, 206)
        before = self.crc(6)
        bad = os.path.join(dev.dir, "wrong.hex")
        lib.write_secret(bad, os.urandom(32))
        p = calibrate(dev, "--rig", "sim", secret_file=bad)
        out, err = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 1, err)
        self.assertIn("unlock", err)
        self.assertEqual(json.loads(out)["failed_step"], "unlock")
        self.assertEqual(self.crc(6), before)

    def test_gateway_killed_mid_capture_device_times_out_and_keeps_its_parameters(self):
        dev = self.start(7, 207)
        before = self.crc(7)
        p = calibrate_until_capturing(dev)
        p.kill()
        p.wait()
        killed = time.time()
        # The device ends the session by itself (no keep-alive meanwhile): awaited as the first
        # Tilt frame without status bit 4; the last Raw frame before it, by the kernel's receive
        # timestamps (the queue may hold a backlog), is when the stream stopped.
        frames = lib.until(self.bus, lambda m: m.arbitration_id == 0x187 and not m.data[4] & 0x10,
                           timeout_s=30, what="Tilt frame of node 7 without a session")
        raws = [m.timestamp for m in frames if m.arbitration_id == 0x380 + 7]
        ended_after = (raws[-1] if raws else killed) - killed
        print(f"session ended {ended_after:.2f} s after the gateway was killed")
        # 5 s after the gateway's last SDO request, which came up to 1 s (its keep-alive
        # period) before the kill.
        self.assertGreater(ended_after, 3.5)
        self.assertLess(ended_after, 7.0)
        self.assertFalse(self.next_frame(0x187).data[4] & 0x10, "status bit 4: no session")
        self.assertEqual(self.crc(7), before)
        self.assertIn("gateway silent", dev.log_text())

    def test_ctrl_c_mid_capture_stops_the_session_and_writes_nothing(self):
        dev = self.start(9, 209)
        before = self.crc(9)
        p = calibrate_until_capturing(dev)
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
        self.assertEqual(p.returncode, 130, err)
        self.assertEqual(json.loads(out)["failed_step"], "capture")
        # The gateway stopped the session itself before it exited: from the next Tilt frame on
        # no bit 4, and no Raw frame over a whole heartbeat period (100 Raw frames in a session).
        self.assertFalse(self.next_frame(0x189).data[4] & 0x10, "status bit 4: no session")
        frames = self.between_heartbeats(9)
        self.assertEqual([m for m in frames if m.arbitration_id == 0x389], [])
        self.assertFalse(any(m.data[4] & 0x10 for m in frames if m.arbitration_id == 0x189))
        self.assertEqual(self.crc(9), before)

    def test_params_and_monitor(self):
        dev = self.start(10, 210)
        gw = [GATEWAY, "params"]
        listed = json.loads(subprocess.run(gw + ["list", "--json"], check=True,
                                           capture_output=True, text=True).stdout)
        self.assertIn("alarm_pitch_limit", [e["name"] for e in listed])
        bus_args = ["--can", "vcan0", "--node", "10"]
        # A protected entry without the secret: a usage error, nothing sent.
        r = subprocess.run(gw + ["set", "alarm_pitch_limit", "12.5", *bus_args], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2, r.stderr)
        r = subprocess.run(gw + ["set", "alarm_pitch_limit", "1250", *bus_args, "--secret-file",
                                 dev.secret_file, "--store"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        got = json.loads(subprocess.run(gw + ["get", "0x2400:1", *bus_args, "--json"], check=True,
                                        capture_output=True, text=True).stdout)
        self.assertEqual(got["value"], 1250)
        self.assertEqual(lib.Sdo(self.bus, 10).read(0x2300, 3), 0, "relocked after the set")
        r = subprocess.run(gw + ["set", "angle_mode", "7", *bus_args], capture_output=True, text=True)
        self.assertEqual(r.returncode, 2)  # out of range, refused before the bus
        mon = subprocess.run([GATEWAY, "monitor", "--can", "vcan0", "--node", "10", "--json",
                              "--count", "2", "--interval-ms", "500"],
                             capture_output=True, text=True, timeout=20)
        self.assertEqual(mon.returncode, 0, mon.stderr)
        last = json.loads(mon.stdout.strip().splitlines()[-1])
        self.assertEqual(last["node"], 10)
        self.assertAlmostEqual(last["rate_hz"], 100, delta=15)
        self.assertEqual(last["e2e"]["crc"] + last["e2e"]["lost"] + last["e2e"]["repeated"], 0)

    def test_operator_mode_knock_restarts_and_a_face_shown_twice_is_refused(self):
        dev = self.start(8, 208)
        sdo = lib.Sdo(self.bus, 8)
        p = subprocess.Popen([GATEWAY, "calibrate", "--can", "vcan0", "--node", "8",
                              "--secret-file", dev.secret_file, "--seconds", SECONDS, "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        faces = [("z_down", 0, 0), ("z_up", 180, 0), ("y_down", 0, 90), ("y_up", 0, -90),
                 ("x_down", -90, 0), ("x_up", 90, 0)]
        todo = list(faces)
        knocked = refused_seen = shown_twice = False
        lines = []
        verified = []

        def place(pitch, roll):
            sdo.write_float(0x5F00, 2, 0.0)
            sdo.write_float(0x5F00, 1, pitch)
            sdo.write_float(0x5F00, 2, roll)

        current = None
        for line in p.stderr:
            lines.append(line)
            verify = re.search(r"place the device at pitch (-?[\d.]+), roll (-?[\d.]+) deg", line)
            if verify:
                # The operator's verification positions (default: flat, then the 45 deg block).
                place(float(verify.group(1)), float(verify.group(2)))
                verified.append((float(verify.group(1)), float(verify.group(2))))
            elif "place the device" in line:
                if current == "z_down" and not shown_twice:
                    # The operator shows z_down again: refused, then goes on.
                    shown_twice = True
                    place(0, 0)
                    continue
                name, pitch, roll = todo.pop(0)
                current = name
                place(pitch, roll)
            elif "refused" in line and not refused_seen:
                refused_seen = True
                name, pitch, roll = todo.pop(0)
                current = name
                place(pitch, roll)
            elif current == "z_down" and "capturing" in line and " 25%" in line and not knocked:
                knocked = True  # a knock during the capture: 8 deg for 10 samples
                sdo.write_float(0x5F00, 1, 8.0)
                lib.take_id(self.bus, 0x388, 10)  # 10 Raw samples taken while knocked
                sdo.write_float(0x5F00, 1, 0.0)
        out, _ = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 0, "".join(lines[-30:]))
        r = json.loads(out)
        self.assertTrue(knocked and refused_seen, "".join(lines[-30:]))
        self.assertGreaterEqual(r["capture"]["restarts"], 1)
        self.assertTrue(r["ok"])
        self.assertEqual(verified, [(0.0, 0.0), (45.0, 0.0)])
        self.assertEqual([(v["pitch_deg"], v["roll_deg"]) for v in r["verification"]], verified)
        self.assertTrue(all(v["pass"] for v in r["verification"]), r["verification"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
