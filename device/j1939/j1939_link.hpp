// The device on SAE J1939: a J1939Node (device/j1939/j1939_node.hpp) on two kernel J1939
// sockets bound to the device's NAME (bus/j1939_socket.hpp: priority 6 for claims, requests,
// acknowledgements and DM1; priority 3 for SSI2 and SSI), fed from the same pipeline as the
// CANopen frames (Device::snapshot(): pitch and roll after the CiA 410 offsets, status, alarm
// bits) in a thread of its own.
//
// From the device's state (docs/j1939.md):
//   figure of merit: sensor fault -> error; store fault, factory calibration or motion ->
//     degraded; else fully functional
//   compensation: on while the temperature compensation 0x2102 is active, off otherwise, error
//     on a sensor fault
//   latency: the moving average's group delay (window - 1) / 2 samples at the sample rate
//   SSI: angles beyond its -64 .. 64.51 deg range are sent as the error indicator; pitch rate
//     not available (the device does not measure rates)
//   DM1: tilt alarm bits -> SPN 520192/520193 FMI 31; sensor fault -> SPN 520194 FMI 2
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "bus/j1939_socket.hpp"
#include "device/device.hpp"
#include "device/j1939/j1939_node.hpp"

namespace inclino::device {

class J1939Link {
 public:
  // Opens the sockets on `iface` (throws std::runtime_error naming what failed).
  J1939Link(Device& device, const std::string& iface, J1939NodeConfig config, double odr_hz);

  // Claims, then answers and sends until `stop`; returns when stopped.
  void run(const std::atomic<bool>& stop);

  // The values of the present sample in J1939's terms.
  J1939Values values() const;

 private:
  void carry_out(const std::vector<J1939Action>& actions);

  Device& device_;
  double odr_hz_;
  J1939Node node_;
  std::unique_ptr<bus::J1939Socket> control_, data_;  // priority 6, priority 3
};

// The NAME of `config` (0x2700:3/4, or the default with the serial as identity number).
std::uint64_t j1939_name_of(const DeviceConfig& config);

}  // namespace inclino::device
