// The CAN bus load of a calibration batch (`calibrate --nodes`), and the session settings that
// keep it under a limit (sixteen units on one 250 kbit/s bus at <= 70 %).
//
// Per unit, in frames/s (every frame 11-bit, bits from protocol/bus_load.hpp, worst-case
// stuffing; an 8-byte frame is 135 bits, the 1-byte heartbeat 65):
//   Raw        odr_hz / raw_divider                     8 bytes   (0x2200:5)
//   Tilt       1000 / tilt_period_ms  unless paused     8 bytes   (0x2200:6 bit 0)
//   Accel      1000 / accel_period_ms unless paused     8 bytes   (0x2200:6 bit 1)
//   heartbeat  1000 / heartbeat_ms                      1 byte
//   SDO        keep-alive 2/s + 20 per face end        8 bytes   (close the Raw window 2, its
//              48-byte report segmented 16: initiate 2 + 7 segments x 2, the temperature 2,
//              read halfway through the capture and counted with its end)
//   bits/s = units * sum(rate_i * bits_i),   load % = 100 * bits/s / bit rate
// The units turn together, so the busiest second holds every unit's face end (ceil(1 /
// capture_s) of them): its SDO is 2 + 20 * ceil(1 / capture_s) frames a unit; over a whole face
// the mean is 2 + 20 / capture_s. The plan must fit the busiest second; the SDO budget of the
// batch (gateway/master/sdo_budget.hpp) holds every second to the limit whatever the units send.
// The Alarm TPDO (on change only: at most 2 frames a unit in a second, at a table turn) and EMCY
// are left out here; the SDO budget keeps 3 frames a unit in reserve for them and for a stream's
// frame at a window's edge.
//
// The plan: a batch of more than one unit pauses Tilt and Accel (nobody reads them on a fixture);
// the Raw divider is the smallest 1..100 that keeps the load at or under the limit and whose
// streams leave at least half of the limit (kMinSdoShare) to SDO; when none leaves that much,
// the smallest that fits. The SDO of a batch comes in bursts, all units at once (every face end,
// the rig's moves, the writes and commits after the last face): with the streams taking
// nearly all of the limit the SDO budget makes those bursts wait a second, and the table with
// them (sixteen units at 250 kbit/s: divider 2 leaves 66 kbit/s, divider 3 102 kbit/s; measured
// on 2026-12-18, bench/batch_bench.py: 20.6-21.3 s at 2, 20.1 s at 3).
#pragma once

namespace inclino::gateway {

// The share of the load limit the plan leaves to SDO beside the streams, when it can.
inline constexpr double kMinSdoShare = 0.5;

struct BusPlanInput {
  int units = 1;
  double bit_rate_bps = 250'000;
  double max_load_percent = 70;
  double odr_hz = 100;   // the devices' sample rate (0x2001 default)
  double capture_s = 5;  // --seconds
  double tilt_period_ms = 10, accel_period_ms = 100, heartbeat_ms = 1000;  // the OD defaults
};

struct BusPlan {
  int raw_divider = 1;  // 0x2200:5
  bool quiet = false;   // 0x2200:6 = 3 (Tilt and Accel paused)
  double raw_hz = 0;    // odr_hz / raw_divider
  // The busiest second, the whole bus (all units): what the limit is checked against.
  double frames_per_s = 0, bits_per_s = 0, load_percent = 0;
  double mean_load_percent = 0;  // the face ends spread over the capture
  double stream_bits_per_s = 0;  // of that, the continuous streams (no SDO)
  bool fits = false;  // load_percent <= max_load_percent (false: even divider 100 is over)
};

// One unit's continuous streams in its session: Raw every raw_divider-th sample, Tilt and Accel
// when on, the heartbeat; bit/s at worst-case stuffing (what the SDO budget counts).
double unit_stream_bits_per_s(const BusPlanInput& in, int raw_divider, bool tilt_on, bool accel_on);
// The bus all `in.units` units put on the wire with this divider (clamped to >= 1), paused or not.
BusPlan bus_of(const BusPlanInput& in, int raw_divider, bool quiet);
// The plan for `in` (see the top of this file).
BusPlan plan_bus(const BusPlanInput& in);

}  // namespace inclino::gateway
