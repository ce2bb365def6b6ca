// Raw samples replayed from a CSV file. Header: ax,ay,az in any order among other columns;
// `position` (the solver's CSV of SPEC §5) and unknown columns are ignored; an optional
// `temp_c` column gives the temperature in degrees Celsius (an empty cell: none). Values are raw
// LSB integers. Blank lines and lines starting with '#' are skipped; CRLF is accepted. The whole
// file is parsed when opened, so a malformed line is reported at start, by its line number.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "device/sensor/iio_source.hpp"  // SourceError
#include "device/sensor/sensor_source.hpp"

namespace inclino::device {

struct ReplayOptions {
  double odr_hz = 100.0;                 // the rate the loop replays at
  double sensitivity_g_per_lsb = 0.001;  // nominal; the CSV does not say (LIS3DH-class: 1 mg)
  bool loop = false;                     // at the end: start over (true) or report kEnd
};

class ReplaySource final : public SensorSource {
 public:
  // Reads and parses `csv`; throws SourceError naming the file and line.
  explicit ReplaySource(std::filesystem::path csv, ReplayOptions options = {});

  ReadStatus read(RawSample& sample) override;
  double sensitivity_g_per_lsb() const override { return options_.sensitivity_g_per_lsb; }
  double odr_hz() const override { return options_.odr_hz; }
  const std::string& error() const override { return error_; }
  std::string describe() const override { return "replay:" + path_.string(); }

  // Number of samples in the file.
  std::size_t size() const { return samples_.size(); }
  // How many times the replay started over (loop mode).
  std::size_t wraps() const { return wraps_; }

 private:
  std::filesystem::path path_;
  ReplayOptions options_;
  std::vector<RawSample> samples_;
  std::size_t next_ = 0;
  std::size_t wraps_ = 0;
  std::string error_;
};

}  // namespace inclino::device
