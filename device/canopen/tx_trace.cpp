#include "device/canopen/tx_trace.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "protocol/candump.hpp"

namespace inclino::device {

TxTrace::TxTrace(const std::string& path, std::string iface, std::size_t buffer_bytes)
    : path_(path), iface_(std::move(iface)), buffer_bytes_(buffer_bytes) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("--trace-tx " + path + ": " + std::strerror(errno));
  buffer_.reserve(buffer_bytes_ + 128);
}

TxTrace::~TxTrace() {
  flush();
  if (fd_ >= 0) ::close(fd_);
}

void TxTrace::record(const protocol::CanFrame& frame, std::int64_t time_us) {
  const std::string line = protocol::format_candump({time_us, iface_, frame});
  std::lock_guard lock(mutex_);
  ++lines_;
  if (failed_) return;
  buffer_ += line;
  buffer_ += '\n';
  if (buffer_.size() >= buffer_bytes_) write_out_locked();
}

bool TxTrace::flush() {
  std::lock_guard lock(mutex_);
  return write_out_locked();
}

std::uint64_t TxTrace::lines() const {
  std::lock_guard lock(mutex_);
  return lines_;
}

bool TxTrace::write_out_locked() {
  std::size_t done = 0;
  while (!failed_ && done < buffer_.size()) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, buffer_.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      failed_ = true;
    else
      done += static_cast<std::size_t>(n);
  }
  buffer_.clear();
  return !failed_;
}

std::int64_t realtime_now_us() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

}  // namespace inclino::device
