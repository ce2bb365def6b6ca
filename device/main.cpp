// inclino-device: the inclinometer's sensor loop, publishing on SocketCAN and Modbus RTU.
#include <openssl/rand.h>
#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "app/exit_code.hpp"
#include "app/version.hpp"
#include "bus/socketcan.hpp"
#include "calib/model.hpp"
#include "calib/mounting.hpp"
#include "device/device.hpp"
#include "device/sensor/iio_source.hpp"
#include "device/j1939/j1939_link.hpp"
#include "device/modbus/modbus_server.hpp"
#include "device/store/param_store.hpp"
#include "device/sensor/sensor_check.hpp"
#include "device/sensor/sim_source.hpp"
#include "device/sensor/sources.hpp"
#include "device/canopen/tx_trace.hpp"
#include "protocol/j1939.hpp"
#include "protocol/modbus_map.hpp"
#include "protocol/object_dictionary.hpp"
#include "sim/sensor.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) {
  g_stop = true;
}

void log_line(const std::string& line) {
  std::fprintf(stderr, "inclino-device: %s\n", line.c_str());
  std::fflush(stderr);
}

// The device's simulated part: SPEC section 8's errors plus temperature drift within the LIS3DH
// figures (offset +-0.5 mg/degC, sensitivity +-0.01 %/degC), so that 0x5F00:3 moves its readings
// as a real part's (issue 12; docs/thermal.md).
inclino::sim::SimConfig device_sim_config() {
  inclino::sim::SimConfig c;
  c.max_offset_drift_mg_per_c = 0.5;
  c.max_sensitivity_drift_per_c = 1e-4;
  return c;
}

nlohmann::json sim_truth(std::uint64_t seed) {
  const auto sensor = inclino::sim::SimSensor::from_seed(seed, device_sim_config());
  nlohmann::json j;
  j["seed"] = seed;
  for (const auto& [name, value] : inclino::sim::error_fields(sensor.errors()))
    j["errors"][name] = value;
  const auto X = sensor.exact_calibration();
  for (int r = 0; r < 4; ++r) j["X"].push_back({X(r, 0), X(r, 1), X(r, 2)});
  const auto p = inclino::calib::to_params(X);
  for (std::size_t i = 0; i < p.size(); ++i)
    j["params"][std::string(inclino::calib::param_name(i))] = p[i];
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace inclino;
  CLI::App app{
      "inclino-device: the inclino sensor loop. Reads a 3-axis accelerometer, applies the stored\n"
      "AN4508 calibration, computes pitch and roll, raises tilt alarms, and publishes them on CAN\n"
      "(a CiA 301/410 CANopen node: NMT, TPDOs with CRC and alive counter, SYNC, SDO, EMCY, LSS)\n"
      "and as Modbus RTU registers.\n"
      "Examples:\n"
      "  inclino-device --can vcan0 --node 1 --sensor sim --sim-seed 7 --store "
      "/var/lib/inclino.store \\\n"
      "                 --secret-file /etc/inclino/secret.hex\n"
      "  inclino-device --can none --sensor iio:/sys/bus/iio/devices/iio:device0 --store s.store "
      "\\\n"
      "                 --modbus-rtu /dev/ttyUSB0 --modbus-baud 19200 --modbus-parity E\n"
      "  inclino-device --can can0 --node unconfigured --serial 1001 --sensor sim --store s.store\n"
      "  inclino-device --can vcan0 --node 1 --sensor sim --odr 1000 --store s.store --trace-tx "
      "tx.log\n"
      "                 (tx.log: each frame sent as a candump -L line, stamped with its sample's\n"
      "                 CLOCK_REALTIME read time; log2asc and canplayer read it)\n"
      "  inclino-device --check-store /var/lib/inclino.store\n"
      "  inclino-device --print-sim-truth --sim-seed 7\n"
      "Exit status: 0 clean stop, 1 runtime failure, 2 bad command line or unusable input."};
  app.set_version_flag("--version", kDeviceVersion);
  std::string can_iface = "none";
  std::string node_arg;
  std::uint32_t serial = 0;
  std::string sensor = "sim";
  std::uint64_t sim_seed = 1;
  double sim_pitch = 0, sim_roll = 0;
  std::string sim_mount = "+x+y+z";
  std::string protocol_arg, j1939_name_arg;
  int j1939_address = -1;
  std::string store_path, secret_file, check_store;
  std::string modbus_dev;
  unsigned modbus_baud = 0;
  std::string modbus_parity;
  int modbus_slave = 0;
  bool print_truth = false;
  std::string trace_tx;
  double odr_hz = 100;
  device::SensorCheckLimits sensor_limits;
  double accel_fault_ms = static_cast<double>(sensor_limits.magnitude_fault_us) / 1000.0;
  double saturation_fault_ms = static_cast<double>(sensor_limits.saturation_fault_us) / 1000.0;
  app.add_option("--can", can_iface, "CAN interface (vcan0, can0) or 'none'");
  app.add_option("--node", node_arg,
                 "CANopen node ID 1..127, or 'unconfigured' (LSS only, until a master assigns "
                 "one); default: stored, factory 1");
  app.add_option("--serial", serial,
                 "serial number (0x1018:4, LSS, J1939 identity); default: stored, else derived "
                 "from --sim-seed for the simulator, else drawn at random and stored with the "
                 "next store")
      ->check(CLI::Range(1u, 0xFFFFFFFFu));
  app.add_option("--sensor", sensor, "sim | iio:DIR | replay:FILE");
  app.add_option("--protocol", protocol_arg,
                 "canopen | j1939 | both: the protocols on CAN (default: stored 0x2700:1, factory "
                 "canopen); j1939 leaves SDO (and LSS) of CANopen")
      ->check(CLI::IsMember({"canopen", "j1939", "both"}));
  app.add_option("--j1939-name", j1939_name_arg,
                 "J1939 NAME, 16 hex digits (default: stored 0x2700:3/4, else the default NAME "
                 "with the serial as identity number)");
  app.add_option("--j1939-address", j1939_address,
                 "preferred J1939 source address (default: stored 0x2700:2, factory 128)")
      ->check(CLI::Range(0, 253));
  app.add_option("--sim-seed", sim_seed, "draws the simulated device's errors");
  app.add_option("--sim-pitch", sim_pitch, "initial rig pitch, deg");
  app.add_option("--sim-roll", sim_roll, "initial rig roll, deg");
  app.add_option("--sim-mount", sim_mount,
                 "how the simulated sensor sits in the housing, a mapping name such as +x+y-z "
                 "(Z reversed) or +y-x+z (turned 90 deg); default +x+y+z");
  app.add_option("--odr", odr_hz, "sample rate (ODR) of the simulator and of replay sources, Hz")
      ->check(CLI::Range(device::kMinSampleRateHz, device::kMaxSampleRateHz));
  // Sensor plausibility (device/sensor/sensor_check.hpp): beyond these the sensor is at fault.
  app.add_option("--accel-min-g", sensor_limits.min_g,
                 "lowest plausible |g| at rest; below it for --accel-fault-ms: fault (default "
                 "0.85)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--accel-max-g", sensor_limits.max_g,
                 "highest plausible |g| at rest; above it for --accel-fault-ms: fault (default "
                 "1.15)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--accel-fault-ms", accel_fault_ms,
                 "|g| outside --accel-min-g..--accel-max-g for longer than this is a sensor "
                 "fault, shorter is motion (free fall, shocks), ms (default 1000)")
      ->check(CLI::Range(0.0, 3'600'000.0));
  app.add_option("--saturation-fault-ms", saturation_fault_ms,
                 "an axis at its full-scale limit for longer than this is a sensor fault, ms "
                 "(default 1000)")
      ->check(CLI::Range(0.0, 3'600'000.0));
  app.add_option("--stuck-samples", sensor_limits.stuck_samples,
                 "this many identical raw samples in a row are a stuck sensor (default 50)")
      ->check(CLI::Range(2, 1'000'000));
  app.add_option("--store", store_path, "parameter store file");
  app.add_option("--secret-file", secret_file, "security secret: 16..64 bytes as hex on one line");
  app.add_option("--modbus-rtu", modbus_dev, "serial device for the Modbus RTU slave");
  std::vector<unsigned> modbus_rates;
  for (const auto& rate : protocol::kModbusBauds) modbus_rates.push_back(rate.baud);
  app.add_option("--modbus-baud", modbus_baud, "baud rate (default: stored, factory 19200)")
      ->check(CLI::IsMember(modbus_rates));
  app.add_option("--modbus-parity", modbus_parity, "N, E or O (default: stored, factory E)")
      ->check(CLI::IsMember({"N", "E", "O"}));
  app.add_option("--modbus-slave", modbus_slave,
                 "slave address 1..247 (default: stored, factory 1)")
      ->check(CLI::Range(1, 247));
  app.add_option("--trace-tx", trace_tx,
                 "debug: write every CAN frame sent to FILE as a candump -L line, stamped with the "
                 "CLOCK_REALTIME time its sample was read (frames without a sample: the send "
                 "time); buffered, written out when 64 KiB fill and at exit (not J1939 frames)")
      ->option_text("FILE");
  app.add_option("--check-store", check_store, "validate a store file, print it as JSON, exit 0/1");
  app.add_flag("--print-sim-truth", print_truth,
               "print the drawn sim sensor's errors and the X that calibrates it, as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }

  if (print_truth) {
    std::cout << sim_truth(sim_seed).dump(2) << "\n";
    return inclino::kExitOk;
  }
  if (!check_store.empty()) return device::check_store_main(check_store, std::cout);
  if (store_path.empty()) {
    log_line("--store FILE is required");
    return inclino::kExitUsage;
  }

  const auto loaded = device::ParamStore(store_path).load();
  log_line(loaded.summary());
  // The command line's settings, which win over the store's at start-up and at each reset node.
  std::optional<std::uint8_t> node_override;
  if (!node_arg.empty()) {
    int node = 0;
    if (node_arg == "unconfigured") {
      node = device::kNodeUnconfigured;
    } else {
      try {
        std::size_t used = 0;
        node = std::stoi(node_arg, &used, 0);
        if (used != node_arg.size() || node < 1 || node > 127) throw std::out_of_range("node");
      } catch (const std::exception&) {
        log_line("--node: " + node_arg + " is not 1..127 or 'unconfigured'");
        return inclino::kExitUsage;
      }
    }
    node_override = static_cast<std::uint8_t>(node);
  }
  std::optional<std::uint64_t> j1939_name;
  if (!j1939_name_arg.empty()) {
    const auto name = protocol::j1939::parse_name_hex(j1939_name_arg);
    if (!name) {
      log_line("--j1939-name: " + j1939_name_arg + " is not 16 hex digits");
      return inclino::kExitUsage;
    }
    j1939_name = protocol::j1939::encode_name(*name);
  }
  const auto apply_command_line = [&](device::DeviceConfig& c) {
    if (node_override) c.node_id = *node_override;
    if (!protocol_arg.empty())
      c.j1939.protocol = protocol_arg == "canopen" ? 0 : protocol_arg == "j1939" ? 1 : 2;
    if (j1939_name) {
      c.j1939.name_low = static_cast<std::uint32_t>(*j1939_name);
      c.j1939.name_high = static_cast<std::uint32_t>(*j1939_name >> 32);
    }
    if (j1939_address >= 0) c.j1939.address = static_cast<std::uint8_t>(j1939_address);
    if (modbus_baud != 0) c.modbus_baud = modbus_baud;
    if (!modbus_parity.empty()) c.modbus_parity = static_cast<device::Parity>(modbus_parity[0]);
    if (modbus_slave != 0) c.modbus_slave = static_cast<std::uint8_t>(modbus_slave);
  };

  device::DeviceSetup setup;
  setup.store_path = store_path;
  setup.log = log_line;
  sensor_limits.magnitude_fault_us = std::llround(accel_fault_ms * 1000.0);
  sensor_limits.saturation_fault_us = std::llround(saturation_fault_ms * 1000.0);
  if (const auto problem = device::limits_problem(sensor_limits); !problem.empty()) {
    log_line("--accel-min-g/--accel-max-g: " + problem);  // the only pair the ranges leave open
    return inclino::kExitUsage;
  }
  if (!secret_file.empty()) {
    try {
      setup.secret = crypto::load_secret_file(secret_file);
    } catch (const std::exception& e) {
      log_line(e.what());
      return inclino::kExitUsage;
    }
  }

  try {
    if (sensor == "sim") {
      device::use_sim_source(setup, sim::SimSensor::from_seed(sim_seed, device_sim_config()),
                             odr_hz);
      const auto mount = calib::parse_mapping(sim_mount);
      if (!mount) {
        log_line("--sim-mount: " + sim_mount + " is not one of the 48 mappings (e.g. +x+y-z)");
        return inclino::kExitUsage;
      }
      setup.sim->set_mount(*mount);
      if (!setup.sim->set_rig(sim_pitch, sim_roll)) {
        log_line("--sim-pitch/--sim-roll: not a possible orientation (sin^2 p + sin^2 r > 1)");
        return inclino::kExitUsage;
      }
      // The simulated part's range (sim/sensor.hpp: [-2^(bits-1), 2^(bits-1) - 1]).
      sensor_limits.full_scale = device::full_scale_of_bits(sim::SimConfig{}.bits);
    } else {
      setup.source = device::open_source(sensor, odr_hz);
      // IIO: the scan element type's range, when the folder has one; a replay has none.
      if (const auto* iio = dynamic_cast<const device::IioSource*>(setup.source.get()))
        sensor_limits.full_scale = iio->full_scale();
      // Factory calibration: this part's nominal sensitivity on the diagonal.
      const auto g = static_cast<float>(setup.source->sensitivity_g_per_lsb());
      setup.factory.calibration = {0, g, 0, 0, 0, 0, g, 0, 0, 0, 0, g};
    }
  } catch (const std::exception& e) {
    log_line(e.what());
    return inclino::kExitUsage;
  }

  setup.sensor_limits = sensor_limits;

  // The boot path, at start-up and at each NMT reset node: the store (the factory configuration
  // where it holds no valid file), then the command line.
  const device::DeviceConfig factory = setup.factory;
  const auto boot_config = [&](const device::LoadResult& stored) {
    auto boot = device::boot_config_of(stored, factory);
    apply_command_line(boot.config);
    return boot;
  };
  device::use_boot_config(setup, boot_config(loaded));
  setup.canopen = setup.config.j1939.protocol != 1;
  // The unit's serial: the command line, the store, the simulator's seed, or a random draw.
  if (serial != 0) {
    setup.config.serial_number = serial;
  } else if (setup.config.serial_number == 0) {
    if (sensor == "sim") {
      setup.config.serial_number = device::sim_serial(sim_seed);
    } else {
      std::uint32_t drawn = 0;
      while (drawn == 0 &&
             RAND_bytes(reinterpret_cast<unsigned char*>(&drawn), sizeof drawn) == 1) {
      }
      setup.config.serial_number = drawn;
    }
  }

  std::unique_ptr<bus::SocketCan> can;
  if (can_iface != "none") {
    try {
      can = std::make_unique<bus::SocketCan>(can_iface);
    } catch (const std::exception& e) {
      log_line(e.what());
      return inclino::kExitFailed;
    }
  }

  // Declared before the device, so that it outlives it and is flushed after the last frame.
  std::unique_ptr<device::TxTrace> tx_trace;
  if (!trace_tx.empty()) {
    if (!can) {
      log_line("--trace-tx needs --can IFACE (with --can none nothing is sent)");
      return inclino::kExitUsage;
    }
    try {
      tx_trace = std::make_unique<device::TxTrace>(trace_tx, can_iface);
    } catch (const std::exception& e) {
      log_line(e.what());
      return inclino::kExitUsage;
    }
    setup.tx_trace = tx_trace.get();
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const double setup_odr_hz = setup.source ? setup.source->odr_hz() : odr_hz;
  device::Device dev(std::move(setup), can.get());
  std::unique_ptr<device::ModbusServer> modbus;
  if (!modbus_dev.empty()) {
    try {
      modbus = std::make_unique<device::ModbusServer>(dev, modbus_dev);
      modbus->start();
    } catch (const std::exception& e) {
      log_line(e.what());
      return inclino::kExitFailed;
    }
  }
  // J1939 (0x2700:1 = 1 or 2) on the same interface, through the kernel's J1939 stack.
  std::unique_ptr<device::J1939Link> j1939_link;
  if (dev.config().j1939.protocol != 0 && can_iface != "none") {
    const auto cfg = dev.config();
    device::J1939NodeConfig jc;
    jc.name = device::j1939_name_of(cfg);
    jc.preferred_address = cfg.j1939.address;
    jc.ssi2_period_ms = cfg.j1939.ssi2_period_ms;
    jc.ssi_period_ms = cfg.j1939.ssi_period_ms;
    jc.software_id = {std::string(protocol::od::kSoftwareVersion.entry().text)};
    jc.make = "INC";
    jc.model = std::string(protocol::od::kDeviceName.entry().text);
    jc.serial = std::to_string(cfg.serial_number);
    jc.unit = "1";
    try {
      j1939_link = std::make_unique<device::J1939Link>(dev, can_iface, jc, setup_odr_hz);
    } catch (const std::exception& e) {
      log_line(e.what());
      return inclino::kExitFailed;
    }
    log_line("J1939: NAME " + protocol::j1939::to_hex(jc.name) + ", preferred address " +
             std::to_string(jc.preferred_address));
  }
  std::thread j1939_thread;
  if (j1939_link) j1939_thread = std::thread([&] { j1939_link->run(g_stop); });
  const std::string node_text =
      dev.node() == device::kNodeUnconfigured ? "unconfigured (LSS)" : std::to_string(dev.node());
  log_line("running: node " + node_text + ", serial " + std::to_string(dev.config().serial_number) +
           " on " + can_iface + (modbus_dev.empty() ? "" : ", Modbus RTU on " + modbus_dev));
  // A reset node reloads through the boot path above; the device keeps its node-ID and serial.
  dev.run(g_stop, [&](device::ResetRequest request, std::int64_t now_us) {
    device::answer_reset(
        dev, request, [&] { return boot_config(device::ParamStore(store_path).load()); }, now_us);
  });
  if (j1939_thread.joinable()) j1939_thread.join();
  if (modbus) modbus->stop();
  const auto& c = dev.counters();
  log_line("stopped: malformed frames " + std::to_string(c.rx_malformed.load()) + ", SDO aborts " +
           std::to_string(c.sdo_aborts.load()) + ", Modbus exceptions " +
           std::to_string(c.modbus_exceptions.load()) + ", CAN send errors " +
           std::to_string(c.tx_errors.load()) + ", store failures " +
           std::to_string(c.store_failures.load()) + ", bad keys " +
           std::to_string(c.bad_keys.load()));
  if (tx_trace && !tx_trace->flush()) {
    log_line("--trace-tx " + trace_tx + ": write failed, the trace is incomplete");
    return inclino::kExitFailed;
  }
  return inclino::kExitOk;
}
