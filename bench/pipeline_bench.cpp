// bench-pipeline_bench: ns per sample through inclino-device's per-sample path.
//
// What the sampling thread does per sample (Device::step, device/device.cpp), timed as a whole:
//
//   read   RawSample from the source (here: a ring of pre-drawn sim samples in memory)
//   lock   the state mutex (uncontended: no CAN or Modbus thread runs)
//   Pipeline::process (device/sensor/pipeline.hpp):
//          r = thermal compensation (0x2102 slopes active, temperature varying)
//          a = R ([r 1] XM)          XM = X with the mapping M folded in (exact for the drawn
//                                    sim part), R a taught 0.6 deg rotation
//          moving average over `window` samples (0x2002), stillness detector
//          pitch/roll (full mode, calib::fast_atan2), CiA 410 offsets, wrap, tilt alarm (limits
//          10 deg, debounce)
//   SensorCheck::update (stuck, zero, saturation, |g|), status bits, session watchdog
//   PdoPublisher::on_sample: Tilt with its E2E counter and CRC-8 every sample (10 ms timer at
//          100 Hz), Accel every 10th sample, Alarm on every change; heartbeat and EMCY polls
//
// with --can none: the frames are built, not queued or sent (a CAN send is a syscall, I/O, not
// in this figure). The rows beside it time parts of that chain alone: the Pipeline with the Tilt
// encode (the chain the issue names), the Pipeline alone, the Tilt encode alone, and the sim's
// own sample draw (what --sensor sim adds per sample; a real sensor's read is I/O). The Pipeline
// alone also runs at window 1000 (the 0x2002 maximum): the moving average keeps a running sum and
// re-sums the window once per cycle, O(window) once every `window` samples, so O(1) per sample.
//
// Inputs: the part of sim seed 42 with the device's drift figures; the rig sweeps pitch +-20 deg
// (crossing the 10 deg alarm limit) and roll +-8 deg, temperature 15..35 degC, noise on, 4096
// samples replayed in a ring, the time advancing 10 ms per sample. Target: <= 50 ns per
// sample; printed beside the figure, not asserted.
//
// Run: build/bin/bench-pipeline_bench   (any --benchmark_* flag; --benchmark_min_time=0.01 quick)
#include <benchmark/benchmark.h>
#include <fmt/core.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "calib/model.hpp"
#include "calib/thermal.hpp"
#include "device/device.hpp"
#include "device/sensor/pipeline.hpp"
#include "device/sensor/sensor_check.hpp"
#include "device/sensor/sim_source.hpp"
#include "protocol/e2e.hpp"
#include "protocol/frames.hpp"
#include "sim/sensor.hpp"

namespace {

using namespace inclino;

constexpr std::uint64_t kSeed = 42;
constexpr std::size_t kRingSamples = 4096;
constexpr std::int64_t kPeriodUs = 10'000;  // 100 Hz
constexpr double kTargetNs = 50.0;
const std::vector<std::int64_t> kWindows = {1, 10, 100};

// The device's simulated part (device/main.cpp device_sim_config): drift within the LIS3DH figures.
sim::SimConfig device_sim_config() {
  sim::SimConfig c;
  c.max_offset_drift_mg_per_c = 0.5;
  c.max_sensitivity_drift_per_c = 1e-4;
  return c;
}

// The drawn part's exact X at 25 degC and the thermal slopes fitted from its X at 45 degC, as the
// device stores them (0x2100, 0x2102); the mounting a small taught rotation.
device::DeviceConfig calibrated_config(std::uint16_t window) {
  sim::SimSensor sensor = sim::SimSensor::from_seed(kSeed, device_sim_config());
  sensor.set_temperature_c(25.0);
  const calib::Matrix43 X1 = sensor.exact_calibration();
  sensor.set_temperature_c(45.0);
  const calib::Matrix43 X2 = sensor.exact_calibration();
  const calib::ThermalFit fit = calib::fit_thermal(X1, 25.0, X2, 45.0);
  if (!fit.ok) fmt::print(stderr, "thermal fit refused ({}): compensation off\n", fit.reason);

  device::DeviceConfig c;
  const calib::Params12 p = calib::to_params(X1);
  for (std::size_t i = 0; i < p.size(); ++i) c.calibration[i] = static_cast<float>(p[i]);
  c.user_calibration = true;
  c.thermal.reference_cdegc = 2500;
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    c.thermal.offset_ulsb_per_c[k] =
        static_cast<std::int32_t>(std::lround(fit.model.offset_lsb_per_c(i) * 1e6));
    c.thermal.gain_ppb_per_c[k] =
        static_cast<std::int32_t>(std::lround(fit.model.gain_per_c(i) * 1e9));
  }
  c.mounting.rotation_urad = {8000, -6000, 3000};  // ~0.6 deg
  c.filter_window = window;
  c.serial_number = device::sim_serial(kSeed);
  return c;
}

// kRingSamples raw samples of the drawn part on a moving rig at a varying temperature.
std::vector<device::RawSample> draw_samples() {
  sim::SimSensor sensor = sim::SimSensor::from_seed(kSeed, device_sim_config());
  std::vector<device::RawSample> out(kRingSamples);
  for (std::size_t i = 0; i < kRingSamples; ++i) {
    const double phase = 2 * std::numbers::pi * static_cast<double>(i) / kRingSamples;
    sensor.set_rig(20.0 * std::sin(phase), 8.0 * std::sin(3 * phase));
    const double temperature_c = 25.0 + 10.0 * std::sin(2 * phase);
    sensor.set_temperature_c(temperature_c);
    const auto raw = sensor.sample_raw(i);
    out[i] = {raw[0], raw[1], raw[2], temperature_c};
  }
  return out;
}

const std::vector<device::RawSample>& samples() {
  static const std::vector<device::RawSample> s = draw_samples();
  return s;
}

// A sensor source replaying the ring from memory: the read costs a copy, no I/O.
class RingSource : public device::SensorSource {
 public:
  device::ReadStatus read(device::RawSample& sample) override {
    sample = samples()[index_++ % kRingSamples];
    return device::ReadStatus::kOk;
  }
  double sensitivity_g_per_lsb() const override { return 1e-3; }
  double odr_hz() const override { return 100.0; }
  const std::string& error() const override { return error_; }
  std::string describe() const override { return "ring"; }

 private:
  std::size_t index_ = 0;
  std::string error_;
};

// Device::step with --can none: the whole per-sample path.
void BM_DeviceStep(benchmark::State& state) {
  device::DeviceSetup setup;
  setup.config = calibrated_config(static_cast<std::uint16_t>(state.range(0)));
  setup.source = std::make_unique<RingSource>();
  setup.sensor_limits.full_scale = device::full_scale_of_bits(sim::SimConfig{}.bits);
  device::Device dev(std::move(setup), nullptr);
  std::int64_t now_us = 0;
  for (std::size_t i = 0; i < kRingSamples; ++i) dev.step(now_us += kPeriodUs);  // warm: filled
  if (dev.nmt_state() != protocol::NmtState::kOperational) {
    state.SkipWithError("device not operational: no PDOs would be built");
    return;
  }
  for (auto _ : state) {
    dev.step(now_us += kPeriodUs);
    benchmark::ClobberMemory();
  }
  const device::Snapshot snap = dev.snapshot();
  benchmark::DoNotOptimize(snap);
  state.counters["status"] = snap.status;  // 0x01 user calibration, 0x02 alarm, 0x08 motion
  state.SetItemsProcessed(state.iterations());
}

// Pipeline::process and the Tilt frame (counter, CRC): the chain the issue names.
void BM_PipelineTilt(benchmark::State& state) {
  device::Pipeline pipeline;
  pipeline.configure(calibrated_config(static_cast<std::uint16_t>(state.range(0))));
  const auto& s = samples();
  std::int64_t now_us = 0;
  std::size_t i = 0;
  std::uint8_t counter = 0;
  for (auto _ : state) {
    const device::Outputs out = pipeline.process(s[i++ % kRingSamples], now_us += kPeriodUs);
    protocol::Tilt tilt;
    tilt.pitch_deg = out.pitch_deg;
    tilt.roll_deg = out.roll_deg;
    tilt.status = static_cast<std::uint8_t>((out.alarm_bits ? protocol::kStatusTiltAlarm : 0) |
                                            (out.motion ? protocol::kStatusMotion : 0));
    tilt.counter = counter;
    protocol::CanFrame frame = protocol::encode_tilt(1, tilt);
    counter = protocol::next_counter(counter);
    benchmark::DoNotOptimize(frame);
  }
  state.SetItemsProcessed(state.iterations());
}

// Pipeline::process alone.
void BM_Pipeline(benchmark::State& state) {
  device::Pipeline pipeline;
  pipeline.configure(calibrated_config(static_cast<std::uint16_t>(state.range(0))));
  const auto& s = samples();
  std::int64_t now_us = 0;
  std::size_t i = 0;
  for (auto _ : state) {
    device::Outputs out = pipeline.process(s[i++ % kRingSamples], now_us += kPeriodUs);
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

// encode_tilt alone (scaling, saturation, counter, CRC-8 over ID and 7 bytes).
void BM_EncodeTilt(benchmark::State& state) {
  std::vector<protocol::Tilt> tilts(kRingSamples);
  for (std::size_t i = 0; i < kRingSamples; ++i) {
    tilts[i].pitch_deg = 20.0 * std::sin(0.001 * static_cast<double>(i));
    tilts[i].roll_deg = -8.0 * std::cos(0.003 * static_cast<double>(i));
    tilts[i].status = static_cast<std::uint8_t>(i & 0x0B);
  }
  std::size_t i = 0;
  std::uint8_t counter = 0;
  for (auto _ : state) {
    protocol::Tilt t = tilts[i++ % kRingSamples];
    t.counter = counter;
    protocol::CanFrame frame = protocol::encode_tilt(1, t);
    counter = protocol::next_counter(counter);
    benchmark::DoNotOptimize(frame);
  }
  state.SetItemsProcessed(state.iterations());
}

// SimSource::read: what --sensor sim adds per sample (noise, quantization; not the product's).
void BM_SimSourceRead(benchmark::State& state) {
  device::SimSource source(sim::SimSensor::from_seed(kSeed, device_sim_config()));
  source.set_rig(12.5, -3.0);
  device::RawSample sample;
  for (auto _ : state) {
    benchmark::DoNotOptimize(source.read(sample));
    benchmark::DoNotOptimize(sample);
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_DeviceStep)->ArgName("window")->Arg(1)->Arg(10)->Arg(100);
BENCHMARK(BM_PipelineTilt)->ArgName("window")->Arg(1)->Arg(10)->Arg(100);
// 1000, the most 0x2002 takes: whether the per-sample cost grows with the window at all.
BENCHMARK(BM_Pipeline)->ArgName("window")->Arg(1)->Arg(10)->Arg(100)->Arg(1000);
BENCHMARK(BM_EncodeTilt);
BENCHMARK(BM_SimSourceRead);

// The console output as usual, and each benchmark's CPU ns per iteration kept for the summary
// (the median aggregate when --benchmark_repetitions asks for several).
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (r.run_type == Run::RT_Aggregate && !median) continue;
      const std::string name = r.run_name.str();
      if (median || !ns_.count(name)) ns_[name] = r.GetAdjustedCPUTime();
    }
  }
  // CPU ns per iteration of `name` ("BM_DeviceStep/window:10"); NaN when it did not run.
  double ns(const std::string& name) const {
    const auto it = ns_.find(name);
    return it == ns_.end() ? std::nan("") : it->second;
  }

 private:
  std::map<std::string, double> ns_;
};

void print_summary(const SummaryReporter& r) {
  const auto w = [](const char* bm, std::int64_t window) {
    return fmt::format("{}/window:{}", bm, window);
  };
  fmt::print("\n== Per-sample pipeline: CPU ns per sample (target <= {:.0f} ns, not asserted)\n",
             kTargetNs);
  fmt::print("{:>6} | {:>11} | {:>9} | {:>10} | {:>15} | {:>8} | {:>15}\n", "window", "device step",
             "/ target", "vs win 1", "pipeline + Tilt", "vs win 1", "pipeline alone");
  const double step1 = r.ns(w("BM_DeviceStep", 1));
  const double chain1 = r.ns(w("BM_PipelineTilt", 1));
  for (const std::int64_t window : kWindows) {
    const double step = r.ns(w("BM_DeviceStep", window));
    const double chain = r.ns(w("BM_PipelineTilt", window));
    fmt::print(
        "{:>6} | {:>8.1f} ns | {:>8.2f}x | {:>9.3f}x | {:>12.1f} ns | {:>7.3f}x | {:>12.1f} ns\n",
        window, step, step / kTargetNs, step / step1, chain, chain / chain1,
        r.ns(w("BM_Pipeline", window)));
  }
  fmt::print(
      "Tilt encode alone (E2E counter + CRC-8): {:.1f} ns; sim sample draw (--sensor sim "
      "only, not in the rows): {:.1f} ns\n",
      r.ns("BM_EncodeTilt"), r.ns("BM_SimSourceRead"));
  fmt::print(
      "device step = Device::step with --can none (read, lock, pipeline, sensor check, "
      "PDO scheduler with Tilt every sample, Accel every 10th; no CAN send)\n");
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  print_summary(reporter);
  benchmark::Shutdown();
  return 0;
}
