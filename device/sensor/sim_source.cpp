#include "device/sensor/sim_source.hpp"

#include "calib/mounting.hpp"
#include "sim/rig.hpp"

namespace inclino::device {

SimSource::SimSource(sim::SimSensor sensor, double odr_hz)
    : sensor_(std::move(sensor)), odr_hz_(odr_hz) {}

ReadStatus SimSource::read(RawSample& sample) {
  std::lock_guard lock(mutex_);
  const auto raw = sensor_.sample_raw(index_++);
  sample.ax = raw[0];
  sample.ay = raw[1];
  sample.az = raw[2];
  sample.temperature_c = sensor_.temperature_c();
  return ReadStatus::kOk;
}

double SimSource::sensitivity_g_per_lsb() const {
  return 1.0 / sensor_.config().nominal_lsb_per_g;
}

void SimSource::set_mount(int mapping_code) {
  std::lock_guard lock(mutex_);
  mount_ = calib::mapping_matrix(mapping_code);
  if (const auto g = sim::rig_gravity(pitch_deg_, roll_deg_))
    sensor_.set_gravity(mount_.transpose() * *g);
}

bool SimSource::set_rig(double pitch_deg, double roll_deg) {
  std::lock_guard lock(mutex_);
  const auto g = sim::rig_gravity(pitch_deg, roll_deg);
  if (!g) return false;
  sensor_.set_gravity(mount_.transpose() * *g);
  pitch_deg_ = pitch_deg;
  roll_deg_ = roll_deg;
  return true;
}

double SimSource::rig_pitch_deg() const {
  std::lock_guard lock(mutex_);
  return pitch_deg_;
}

double SimSource::rig_roll_deg() const {
  std::lock_guard lock(mutex_);
  return roll_deg_;
}

void SimSource::set_temperature_c(double temperature_c) {
  std::lock_guard lock(mutex_);
  sensor_.set_temperature_c(temperature_c);
}

double SimSource::temperature_c() const {
  std::lock_guard lock(mutex_);
  return sensor_.temperature_c();
}

std::uint32_t sim_serial(std::uint64_t seed) {
  // An invertible 32-bit mix (odd multipliers, xor-shifts) of the seed's low bits.
  auto x = static_cast<std::uint32_t>(seed);
  x ^= x >> 16;
  x *= 0x7FEB352Du;
  x ^= x >> 15;
  x *= 0x846CA68Bu;
  x ^= x >> 16;
  return x == 0 ? 0x494E434Cu : x;  // "INCL" for the one seed that maps to 0
}

}  // namespace inclino::device
