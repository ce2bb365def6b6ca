#include "device/sensor/iio_source.hpp"

#include "calib/mounting.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <optional>
#include <utility>

namespace inclino::device {

namespace {

// Opens dir/name for reading; -1 when it does not exist; throws on other errors.
int open_attr(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0 && errno != ENOENT) {
    throw SourceError(file.string() + ": cannot open: " + std::strerror(errno));
  }
  return fd;
}

// The attribute's text (sysfs: re-read from offset 0), trailing whitespace removed.
std::optional<std::string> read_attr(int fd, std::string& errno_text) {
  char buf[128];
  ssize_t n;
  do {
    n = ::pread(fd, buf, sizeof buf - 1, 0);
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    errno_text = std::strerror(errno);
    return std::nullopt;
  }
  std::string s(buf, static_cast<std::size_t>(n));
  while (!s.empty() &&
         (s.back() == '\n' || s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.pop_back();
  }
  return s;
}

std::optional<long long> parse_int(const std::string& s) {
  long long v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc{} || res.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<double> parse_double(const std::string& s) {
  double v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc{} || res.ptr != s.data() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

// Reads a number from the attribute file once, at open; nullopt when it does not exist.
std::optional<double> read_number_once(const std::filesystem::path& file) {
  const int fd = open_attr(file);
  if (fd < 0) return std::nullopt;
  std::string why;
  const auto text = read_attr(fd, why);
  ::close(fd);
  if (!text) throw SourceError(file.string() + ": read error: " + why);
  const auto v = parse_double(*text);
  if (!v) throw SourceError(file.string() + ": not a number: \"" + text->substr(0, 40) + "\"");
  return v;
}

struct Attribute {
  std::filesystem::path file;  // the file the value came from
  double value = 0;
};

Attribute require_positive(const std::filesystem::path& dir, const char* name, const char* fallback,
                           const char* what) {
  Attribute a{dir / name};
  auto v = read_number_once(a.file);
  if (!v && fallback != nullptr) {
    a.file = dir / fallback;
    v = read_number_once(a.file);
  }
  if (!v) throw SourceError((dir / name).string() + ": missing (" + what + ")");
  if (*v <= 0) {
    throw SourceError(a.file.string() + ": " + what + " must be positive, not " +
                      std::to_string(*v));
  }
  a.value = *v;
  return a;
}

// The text of a number for messages: "3000000", "0.5".
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// The full scale of a scan element type "[be|le]:[s|u]bits/storagebits[Xrepeat][>>shift]";
// nullopt when the text is not of that form.
std::optional<RawFullScale> parse_scan_type(const std::string& t) {
  if (t.size() < 6 || (t.compare(0, 3, "le:") != 0 && t.compare(0, 3, "be:") != 0))
    return std::nullopt;
  const char sign = t[3];
  if (sign != 's' && sign != 'u') return std::nullopt;
  const char* p = t.data() + 4;
  const char* end = t.data() + t.size();
  int bits = 0, storage = 0;
  auto r = std::from_chars(p, end, bits);
  if (r.ec != std::errc{} || r.ptr == end || *r.ptr != '/') return std::nullopt;
  r = std::from_chars(r.ptr + 1, end, storage);
  if (r.ec != std::errc{}) return std::nullopt;
  p = r.ptr;
  if (p != end && *p == 'X') {  // repeat count
    int repeat = 0;
    r = std::from_chars(p + 1, end, repeat);
    if (r.ec != std::errc{} || repeat < 1) return std::nullopt;
    p = r.ptr;
  }
  if (p != end) {  // >>shift
    int shift = 0;
    if (end - p < 3 || p[0] != '>' || p[1] != '>') return std::nullopt;
    r = std::from_chars(p + 2, end, shift);
    if (r.ec != std::errc{} || r.ptr != end || shift < 0) return std::nullopt;
  }
  if (bits < 1 || bits > 32 || storage < bits || storage > 64) return std::nullopt;
  return full_scale_of_bits(bits, sign == 's');
}

// The file and text of the first of `names` in `dir` that exists; nullopt when none does.
// Throws SourceError on a read error.
std::optional<std::pair<std::filesystem::path, std::string>> read_first(
    const std::filesystem::path& dir, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    const auto file = dir / name;
    const int fd = open_attr(file);
    if (fd < 0) continue;
    std::string why;
    const auto text = read_attr(fd, why);
    ::close(fd);
    if (!text) throw SourceError(file.string() + ": read error: " + why);
    return std::pair{file, *text};
  }
  return std::nullopt;
}

// The accelerometer's full scale from the first scan element type file that exists.
std::optional<RawFullScale> read_full_scale(const std::filesystem::path& dir) {
  const auto found =
      read_first(dir, {"scan_elements/in_accel_x_type", "scan_elements/in_accel_type",
                       "buffer0/in_accel_x_type", "buffer0/in_accel_type"});
  if (!found) return std::nullopt;
  const auto& [file, text] = *found;
  const auto fs = parse_scan_type(text);
  if (!fs) {
    throw SourceError(file.string() + ": not a scan element type ([be|le]:[s|u]bits/storage" +
                      "bits[>>shift]): \"" + text.substr(0, 40) + "\"");
  }
  return fs;
}

// The mapping code of the first mount matrix file that exists (0 without one); a matrix that is
// not one of the 48 signed axis permutations is refused, naming the file.
int read_mount_mapping(const std::filesystem::path& dir) {
  const auto found = read_first(dir, {"in_accel_mount_matrix", "mount_matrix", "in_mount_matrix"});
  if (!found) return 0;
  const auto& [file, text] = *found;
  const auto m = calib::parse_iio_mount_matrix(text);
  if (!m) {
    throw SourceError(file.string() + ": not a mount matrix (\"x1, y1, z1; x2, y2, z2; x3, y3, " +
                      "z3\", orthogonal): \"" + text.substr(0, 60) + "\"");
  }
  const auto code = calib::mapping_code(*m, 1e-3);
  if (!code) {
    throw SourceError(file.string() +
                      ": a mount matrix that is not a signed axis permutation is not supported "
                      "(use the mapping 0x2103:1 and the level teach 0x2103:2)");
  }
  return *code;
}

void close_fd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

IioSource::IioSource(std::filesystem::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir_, ec)) {
    throw SourceError(dir_.string() + ": not a directory (expected an IIO device folder)");
  }
  try {
    scale_m_s2_per_lsb_ =
        require_positive(dir_, "in_accel_scale", "in_accel_x_scale", "accelerometer scale").value;
    const auto rate = require_positive(dir_, "sampling_frequency", "in_accel_sampling_frequency",
                                       "sampling frequency");
    // The loop paces one read per period: a rate beyond its range would give a zero period.
    if (rate.value < kMinSampleRateHz || rate.value > kMaxSampleRateHz) {
      throw SourceError(rate.file.string() + ": sampling frequency " + number_text(rate.value) +
                        " Hz is outside " + number_text(kMinSampleRateHz) + ".." +
                        number_text(kMaxSampleRateHz) + " Hz (the range of --odr)");
    }
    odr_hz_ = rate.value;
    full_scale_ = read_full_scale(dir_);
    mount_mapping_ = read_mount_mapping(dir_);
    int* fds[] = {&fd_x_, &fd_y_, &fd_z_};
    const char* names[] = {"in_accel_x_raw", "in_accel_y_raw", "in_accel_z_raw"};
    for (int i = 0; i < 3; ++i) {
      *fds[i] = open_attr(dir_ / names[i]);
      if (*fds[i] < 0) throw SourceError((dir_ / names[i]).string() + ": missing");
    }
    if ((fd_temp_ = open_attr(dir_ / "in_temp_raw")) >= 0) {
      temp_kind_ = TempKind::kRaw;
      temp_scale_ = read_number_once(dir_ / "in_temp_scale").value_or(1.0);
      temp_offset_ = read_number_once(dir_ / "in_temp_offset").value_or(0.0);
    } else if ((fd_temp_ = open_attr(dir_ / "in_temp_input")) >= 0) {
      temp_kind_ = TempKind::kInput;
    }
    // Read once now, so a malformed raw file is reported at start rather than at every sample.
    RawSample probe;
    if (read(probe) != ReadStatus::kOk) throw SourceError(error_);
  } catch (...) {
    close_fd(fd_x_);
    close_fd(fd_y_);
    close_fd(fd_z_);
    close_fd(fd_temp_);
    throw;
  }
}

IioSource::~IioSource() {
  close_fd(fd_x_);
  close_fd(fd_y_);
  close_fd(fd_z_);
  close_fd(fd_temp_);
}

ReadStatus IioSource::read(RawSample& sample) {
  const int fds[] = {fd_x_, fd_y_, fd_z_};
  const char* names[] = {"in_accel_x_raw", "in_accel_y_raw", "in_accel_z_raw"};
  std::int32_t values[3] = {};
  std::string why;
  for (int i = 0; i < 3; ++i) {
    const auto text = read_attr(fds[i], why);
    if (!text) {
      error_ = (dir_ / names[i]).string() + ": read error: " + why;
      return ReadStatus::kError;
    }
    const auto v = parse_int(*text);
    if (!v || *v < std::numeric_limits<std::int32_t>::min() ||
        *v > std::numeric_limits<std::int32_t>::max()) {
      error_ = (dir_ / names[i]).string() + ": not an integer: \"" + text->substr(0, 40) + "\"";
      return ReadStatus::kError;
    }
    values[i] = static_cast<std::int32_t>(*v);
  }
  std::optional<double> temperature_c;
  if (temp_kind_ != TempKind::kNone) {
    const char* name = temp_kind_ == TempKind::kRaw ? "in_temp_raw" : "in_temp_input";
    const auto text = read_attr(fd_temp_, why);
    const auto v = text ? parse_double(*text) : std::nullopt;
    if (!v) {
      error_ = (dir_ / name).string() +
               (text ? ": not a number: \"" + text->substr(0, 40) + "\"" : ": read error: " + why);
      return ReadStatus::kError;
    }
    const double milli_c = temp_kind_ == TempKind::kRaw ? (*v + temp_offset_) * temp_scale_ : *v;
    temperature_c = milli_c / 1000.0;
  }
  sample.ax = values[0];
  sample.ay = values[1];
  sample.az = values[2];
  sample.temperature_c = temperature_c;
  error_.clear();
  return ReadStatus::kOk;
}

}  // namespace inclino::device
