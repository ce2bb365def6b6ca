#include "device/sensor/sources.hpp"

#include <stdexcept>

#include "device/sensor/iio_source.hpp"
#include "device/sensor/replay_source.hpp"

namespace inclino::device {

std::unique_ptr<SensorSource> open_source(const std::string& spec, double odr_hz) {
  if (spec.rfind("iio:", 0) == 0) return std::make_unique<IioSource>(spec.substr(4));
  if (spec.rfind("replay:", 0) == 0) {
    ReplayOptions options;
    options.odr_hz = odr_hz;
    options.loop = true;
    return std::make_unique<ReplaySource>(spec.substr(7), options);
  }
  throw std::runtime_error("--sensor " + spec + ": expected sim, iio:DIR or replay:FILE");
}

}  // namespace inclino::device
