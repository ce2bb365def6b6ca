// The simulated sensor of SPEC §8 as a sensor source, with its rig: the orientation and the
// temperature that object 0x5F00 sets while the sampling thread reads. The rig is this source's
// property; the device only forwards 0x5F00 to it. The rig moves the housing; the sensor sits in
// it with a mounting mapping M (a_housing = M a_sensor, calib/mounting.hpp; identity unless
// set), so the sensor feels M^T g_housing: what a board fitted with an axis reversed reads.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <mutex>
#include <string>

#include "device/sensor/sensor_source.hpp"
#include "sim/sensor.hpp"

namespace inclino::device {

class SimSource : public SensorSource {
 public:
  SimSource(sim::SimSensor sensor, double odr_hz = 100.0);

  ReadStatus read(RawSample& sample) override;
  double sensitivity_g_per_lsb() const override;
  double odr_hz() const override { return odr_hz_; }
  const std::string& error() const override { return error_; }
  std::string describe() const override { return "sim"; }

  // How the simulated sensor sits in the housing: mapping code 0..47 (the rig's present
  // orientation is kept).
  void set_mount(int mapping_code);
  // Moves the rig (full-mode angles, SPEC §8); false and unchanged when sin²p + sin²r > 1.
  bool set_rig(double pitch_deg, double roll_deg);
  double rig_pitch_deg() const;
  double rig_roll_deg() const;
  void set_temperature_c(double temperature_c);
  double temperature_c() const;

 private:
  mutable std::mutex mutex_;  // the CAN thread moves the rig while the sampling thread reads
  sim::SimSensor sensor_;
  double odr_hz_;
  double pitch_deg_ = 0, roll_deg_ = 0;
  Eigen::Matrix3d mount_ = Eigen::Matrix3d::Identity();
  std::uint64_t index_ = 0;
  std::string error_;
};

// A serial number for the simulated unit of `seed`: an invertible mix of its low 32 bits, so
// distinct seeds below 2^32 give distinct serials (the one seed that mixes to 0 gets
// 0x494E434C instead, which may repeat another's); never 0.
std::uint32_t sim_serial(std::uint64_t seed);

}  // namespace inclino::device
