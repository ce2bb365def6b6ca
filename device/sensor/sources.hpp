// --sensor SPEC: "iio:DIR" (device/sensor/iio_source.hpp) or "replay:FILE" (device/sensor/replay_source.hpp).
// The simulated sensor ("sim") is owned by the Device itself, so that 0x5F00 can move it.
#pragma once

#include <memory>
#include <string>

#include "device/sensor/sensor_source.hpp"

namespace inclino::device {

// Opens the source named by `spec`; replay plays at odr_hz and starts over at the end. Throws
// std::runtime_error (naming the folder or file) when it cannot.
std::unique_ptr<SensorSource> open_source(const std::string& spec, double odr_hz);

}  // namespace inclino::device
