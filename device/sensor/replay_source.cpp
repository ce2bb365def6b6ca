#include "device/sensor/replay_source.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string_view>

namespace inclino::device {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  for (;;) {
    const auto comma = line.find(',');
    cells.push_back(trim(line.substr(0, comma)));
    if (comma == std::string_view::npos) return cells;
    line.remove_prefix(comma + 1);
  }
}

std::optional<double> parse_double(std::string_view s) {
  double v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc{} || res.ptr != s.data() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

// An integer LSB value; "12", "-3", and integral decimals such as "12.0" are accepted.
std::optional<std::int32_t> parse_lsb(std::string_view s) {
  const auto v = parse_double(s);
  if (!v || *v != std::floor(*v) || *v < std::numeric_limits<std::int32_t>::min() ||
      *v > std::numeric_limits<std::int32_t>::max()) {
    return std::nullopt;
  }
  return static_cast<std::int32_t>(*v);
}

}  // namespace

ReplaySource::ReplaySource(std::filesystem::path csv, ReplayOptions options)
    : path_(std::move(csv)), options_(options) {
  const std::string file = path_.string();
  if (!(options_.odr_hz > 0) || !std::isfinite(options_.odr_hz)) {
    throw SourceError(file + ": replay rate must be positive");
  }
  if (!(options_.sensitivity_g_per_lsb > 0)) {
    throw SourceError(file + ": replay sensitivity must be positive");
  }
  std::ifstream in(path_);
  if (!in) throw SourceError(file + ": cannot open");

  std::string line;
  std::size_t line_no = 0;
  int col_ax = -1, col_ay = -1, col_az = -1, col_temp = -1;
  std::size_t columns = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++line_no;
    const auto text = trim(line);
    if (text.empty() || text.front() == '#') continue;
    const auto cells = split(text);
    const std::string where = file + ":" + std::to_string(line_no) + ": ";
    if (!have_header) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        int* col = cells[i] == "ax"       ? &col_ax
                   : cells[i] == "ay"     ? &col_ay
                   : cells[i] == "az"     ? &col_az
                   : cells[i] == "temp_c" ? &col_temp
                                          : nullptr;
        if (col == nullptr) continue;
        if (*col >= 0) throw SourceError(where + "column " + std::string(cells[i]) + " twice");
        *col = static_cast<int>(i);
      }
      if (col_ax < 0 || col_ay < 0 || col_az < 0) {
        throw SourceError(where + "header must name the columns ax, ay and az (found \"" +
                          std::string(text.substr(0, 80)) + "\")");
      }
      columns = cells.size();
      have_header = true;
      continue;
    }
    if (cells.size() != columns) {
      throw SourceError(where + std::to_string(cells.size()) + " cells, the header has " +
                        std::to_string(columns));
    }
    RawSample s;
    const std::pair<int, std::int32_t*> axes[] = {
        {col_ax, &s.ax}, {col_ay, &s.ay}, {col_az, &s.az}};
    for (const auto& [col, dst] : axes) {
      const auto v = parse_lsb(cells[static_cast<std::size_t>(col)]);
      if (!v) {
        throw SourceError(where + "not an integer LSB value: \"" +
                          std::string(cells[static_cast<std::size_t>(col)].substr(0, 40)) + "\"");
      }
      *dst = *v;
    }
    if (col_temp >= 0 && !cells[static_cast<std::size_t>(col_temp)].empty()) {
      const auto t = parse_double(cells[static_cast<std::size_t>(col_temp)]);
      if (!t) {
        throw SourceError(where + "temp_c is not a number: \"" +
                          std::string(cells[static_cast<std::size_t>(col_temp)].substr(0, 40)) +
                          "\"");
      }
      s.temperature_c = *t;
    }
    samples_.push_back(s);
  }
  if (in.bad()) throw SourceError(file + ": read error");
  if (!have_header) throw SourceError(file + ": empty (no header line)");
  if (samples_.empty()) throw SourceError(file + ": no samples after the header");
}

ReadStatus ReplaySource::read(RawSample& sample) {
  if (next_ == samples_.size()) {
    if (!options_.loop) {
      error_.clear();
      return ReadStatus::kEnd;
    }
    next_ = 0;
    ++wraps_;
  }
  sample = samples_[next_++];
  error_.clear();
  return ReadStatus::kOk;
}

}  // namespace inclino::device
