// SocketCAN raw socket, and what it reports about the bus.
//
// Error message frames (can_id has CAN_ERR_FLAG 0x20000000; class bits in can_id, details in
// data[], always 8 bytes) and how they become bus events:
//
//   class in can_id           data[1] (CAN_ERR_CRTL)        state before        -> events
//   CAN_ERR_RESTARTED 0x100   -                             any                 kBusOffRecovered
//   CAN_ERR_CRTL 0x004        RX_PASSIVE 0x10|TX_PASSIVE 0x20  error active     kErrorPassive
//                                                           bus off             kBusOffRecovered,
//                                                                               kErrorPassive
//                             ACTIVE 0x40, or only          error passive       kErrorActive
//                             RX_WARNING 0x04/TX_WARNING 0x08  bus off          kBusOffRecovered
//                             RX_OVERFLOW 0x01              any                 kRxOverrun (lost 0)
//   CAN_ERR_BUSOFF 0x040      -                             not bus off         kBusOff
//
// Within one frame: RESTARTED, then the CRTL state bits, then RX_OVERFLOW, then BUSOFF. A state
// already held gives nothing (drivers send one frame per change: dev.c can_change_state). The
// socket subscribes to CRTL|BUSOFF|RESTARTED only (never CAN_ERR_BUSERROR, which may flood).
// af_can hands a frame with CAN_ERR_FLAG to error-mask subscribers only, when
// (can_id & err_mask) != 0 (af_can.c can_rcv_filter, RX_ERR list); ordinary receivers never
// see it, and receive() would skip one anyway.
//
// Socket receive queue drops: with SO_RXQ_OVFL each received skb carries a SOL_SOCKET cmsg with
// the socket's total drop count (sk_drops) at the time it was queued (absent while 0). A count
// larger than the last one seen means (count - last) frames were lost: kRxOverrun. The loss is
// therefore noticed with the next frame that gets through.
//
// Sources: Linux Documentation/networking/can.rst ("Network Problem Notifications", "RAW
// socket option CAN_RAW_ERR_FILTER"); include/uapi/linux/can/error.h; net/can/af_can.c
// (can_rcv_filter); drivers/net/can/dev/dev.c (can_change_state, can_restart); commit
// 3b885787ea41 "net: Generalize socket rx gap / receive queue overflow cmsg" (SO_RXQ_OVFL);
// CANopenLinux CO_error.c (how a CANopen stack reads these frames).
#include "bus/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace inclino::bus {

const char* to_string(BusStatus status) {
  switch (status) {
    case BusStatus::kOk:
      return "ok";
    case BusStatus::kTimeout:
      return "timeout";
    case BusStatus::kClosed:
      return "closed";
    case BusStatus::kIo:
      return "i/o error";
    case BusStatus::kEvent:
      return "bus event";
  }
  return "?";
}

const char* to_string(BusEventKind kind) {
  switch (kind) {
    case BusEventKind::kRxOverrun:
      return "rx overrun";
    case BusEventKind::kErrorPassive:
      return "error passive";
    case BusEventKind::kErrorActive:
      return "error active";
    case BusEventKind::kBusOff:
      return "bus off";
    case BusEventKind::kBusOffRecovered:
      return "recovered from bus off";
  }
  return "?";
}

std::vector<BusEvent> ErrorFrameDecoder::decode(std::uint32_t can_id,
                                                const std::array<std::uint8_t, 8>& data,
                                                std::int64_t time_us) {
  std::vector<BusEvent> out;
  if ((can_id & CAN_ERR_FLAG) == 0) return out;
  auto emit = [&](BusEventKind kind) { out.push_back(BusEvent{kind, 0, time_us}); };
  if (can_id & CAN_ERR_RESTARTED) {
    emit(BusEventKind::kBusOffRecovered);
    state_ = State::kErrorActive;
  }
  if (can_id & CAN_ERR_CRTL) {
    const std::uint8_t crtl = data[1];
    const bool passive = (crtl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    const bool below_passive =
        !passive &&
        (crtl & (CAN_ERR_CRTL_ACTIVE | CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING));
    if (passive || below_passive) {
      if (state_ == State::kBusOff) {
        emit(BusEventKind::kBusOffRecovered);
        state_ = State::kErrorActive;
      }
      if (passive && state_ == State::kErrorActive) {
        emit(BusEventKind::kErrorPassive);
        state_ = State::kErrorPassive;
      } else if (below_passive && state_ == State::kErrorPassive) {
        emit(BusEventKind::kErrorActive);
        state_ = State::kErrorActive;
      }
    }
    if (crtl & CAN_ERR_CRTL_RX_OVERFLOW) emit(BusEventKind::kRxOverrun);
  }
  if ((can_id & CAN_ERR_BUSOFF) && state_ != State::kBusOff) {
    emit(BusEventKind::kBusOff);
    state_ = State::kBusOff;
  }
  return out;
}

SocketCan::SocketCan(const std::string& iface) : iface_(iface) {
  if (iface.size() >= IFNAMSIZ) throw std::runtime_error("CAN interface name too long: " + iface);
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0)
    throw std::runtime_error("cannot open a CAN socket for " + iface + ": " + std::strerror(errno) +
                             " (no SocketCAN in this kernel? run through scripts/with-vcan)");
  const unsigned index = if_nametoindex(iface.c_str());
  if (index == 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("no CAN interface " + iface + ": " + std::strerror(err));
  }
  const int on = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof on);
  ::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on);  // drop count with each frame
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("cannot bind to " + iface + ": " + std::strerror(err));
  }
}

SocketCan::~SocketCan() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCan::receive_own(bool on) {
  const int value = on ? 1 : 0;
  ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &value, sizeof value);
}

BusStatus SocketCan::send(const CanFrame& frame) {
  can_frame raw{};
  raw.can_id =
      frame.extended ? ((frame.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame.id & CAN_SFF_MASK);
  if (frame.rtr) raw.can_id |= CAN_RTR_FLAG;
  raw.len = frame.dlc > 8 ? 8 : frame.dlc;
  std::memcpy(raw.data, frame.data.data(), raw.len);
  // ENOBUFS: the interface queue is full (no ACK on the bus, bus off). POLLOUT does not wait for
  // room on a CAN_RAW socket, so retry a few times 1 ms apart, then give the frame up.
  for (int attempt = 0;; ++attempt) {
    const ssize_t n = ::send(fd_, &raw, sizeof raw, MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(sizeof raw)) return BusStatus::kOk;
    if (n < 0 && errno == EINTR) continue;
    const int err = errno;
    if (n < 0 && (err == ENOBUFS || err == EAGAIN) && attempt < 3) {
      ::usleep(1000);
      continue;
    }
    set_error(iface_ + ": write: " + std::strerror(err));
    return BusStatus::kIo;
  }
}

BusStatus SocketCan::report_events(bool on) {
  const can_err_mask_t mask = on ? (CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED) : 0;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) < 0) {
    set_error(iface_ + ": CAN_RAW_ERR_FILTER: " + std::strerror(errno));
    return BusStatus::kIo;
  }
  events_on_ = on;
  if (!on) {
    std::lock_guard lock(event_mutex_);
    events_.clear();
  }
  return BusStatus::kOk;
}

void SocketCan::queue_event(const BusEvent& event) {
  // Bounded: a caller that never takes events loses the oldest; overruns in a row add up.
  constexpr std::size_t kMaxEvents = 64;
  std::lock_guard lock(event_mutex_);
  if (event.kind == BusEventKind::kRxOverrun && !events_.empty() &&
      events_.back().kind == BusEventKind::kRxOverrun) {
    events_.back().lost_frames += event.lost_frames;
    return;
  }
  if (events_.size() >= kMaxEvents) events_.pop_front();
  events_.push_back(event);
}

std::optional<BusEvent> SocketCan::take_event() {
  std::lock_guard lock(event_mutex_);
  if (events_.empty()) return std::nullopt;
  BusEvent e = events_.front();
  events_.pop_front();
  return e;
}

void SocketCan::set_error(std::string text) {
  std::lock_guard lock(error_mutex_);
  last_error_ = std::move(text);
}

std::string SocketCan::last_error() const {
  std::lock_guard lock(error_mutex_);
  return last_error_;
}

BusStatus SocketCan::receive(RxFrame& out, int timeout_ms) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms > 0 ? timeout_ms : 0);
  pollfd p{fd_, POLLIN, 0};
  for (bool first = true;; first = false) {
    // Frames that are skipped (error frames giving no event, CAN FD) do not extend the wait.
    int wait_ms = timeout_ms;
    if (timeout_ms > 0 && !first) {
      const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
      wait_ms = left.count() > 0 ? static_cast<int>(left.count()) : 0;
    }
    const int r = ::poll(&p, 1, wait_ms);
    if (r == 0) return BusStatus::kTimeout;
    if (r < 0) {
      if (errno == EINTR) return BusStatus::kTimeout;
      set_error(iface_ + ": poll: " + std::strerror(errno));
      return BusStatus::kIo;
    }
    can_frame raw{};
    iovec iov{&raw, sizeof raw};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(std::uint32_t))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, 0);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      set_error(iface_ + ": recvmsg: " + std::strerror(errno));
      return BusStatus::kIo;
    }
    std::int64_t time_us = 0;
    std::uint32_t drops = 0;
    bool have_drops = false;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET) continue;
      if (c->cmsg_type == SO_TIMESTAMP) {
        timeval tv{};
        std::memcpy(&tv, CMSG_DATA(c), sizeof tv);
        time_us = static_cast<std::int64_t>(tv.tv_sec) * 1000000 + tv.tv_usec;
      } else if (c->cmsg_type == SO_RXQ_OVFL) {
        std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
        have_drops = true;
      }
    }
    if (time_us == 0) {
      timeval tv{};
      ::gettimeofday(&tv, nullptr);
      time_us = static_cast<std::int64_t>(tv.tv_sec) * 1000000 + tv.tv_usec;
    }
    if (have_drops && drops != rx_dropped_.load()) {
      const std::uint32_t lost = drops - rx_dropped_.load();  // modulo 2^32, as the kernel's
      rx_dropped_ = drops;
      if (events_on_) queue_event(BusEvent{BusEventKind::kRxOverrun, lost, time_us});
    }
    if (n != static_cast<ssize_t>(sizeof raw)) continue;  // CAN FD or short read: not ours
    if (raw.can_id & CAN_ERR_FLAG) {
      if (!events_on_) continue;
      std::array<std::uint8_t, 8> data{};
      std::memcpy(data.data(), raw.data, data.size());
      const auto events = decoder_.decode(raw.can_id, data, time_us);
      for (const auto& e : events) queue_event(e);
      if (events.empty()) continue;
      return BusStatus::kEvent;
    }
    out.frame = CanFrame{};
    out.frame.extended = (raw.can_id & CAN_EFF_FLAG) != 0;
    out.frame.rtr = (raw.can_id & CAN_RTR_FLAG) != 0;
    out.frame.id = raw.can_id & (out.frame.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    out.frame.dlc = raw.len > 8 ? 8 : raw.len;
    std::memcpy(out.frame.data.data(), raw.data, out.frame.dlc);
    out.time_us = time_us;
    return BusStatus::kOk;
  }
}

BusStatus SocketCan::set_filters(const std::vector<CanFilter>& filters) {
  std::vector<can_filter> raw;
  raw.reserve(filters.size());
  for (const auto& f : filters) {
    const bool ext = f.id > CAN_SFF_MASK || f.mask > CAN_SFF_MASK;
    can_filter k{};
    k.can_id = ext ? (f.id | CAN_EFF_FLAG) : f.id;
    // Match the EFF flag too, so an 11-bit filter never passes a 29-bit frame.
    k.can_mask = f.mask | CAN_EFF_FLAG;
    raw.push_back(k);
  }
  const void* data = raw.empty() ? nullptr : raw.data();
  int rc;
  if (raw.empty()) {
    can_filter all{0, 0};
    rc = ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, &all, sizeof all);
  } else {
    rc = ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, data,
                      static_cast<socklen_t>(raw.size() * sizeof(can_filter)));
  }
  if (rc < 0) {
    set_error(iface_ + ": CAN_RAW_FILTER: " + std::strerror(errno));
    return BusStatus::kIo;
  }
  return BusStatus::kOk;
}

}  // namespace inclino::bus
