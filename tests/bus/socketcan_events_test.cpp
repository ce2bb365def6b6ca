// Bus events from a real kernel SocketCAN stack (label vcan: run through scripts/with-vcan).
//
// vcan has no controller, so a second raw socket plays the driver: it sends frames with
// CAN_ERR_FLAG, which af_can loops back to the other sockets on vcan0 and hands to error-mask
// subscribers only (net/can/af_can.c can_rcv_filter; can.rst: a raw socket "only receives valid
// data frames (=> no error message frames)" until CAN_RAW_ERR_FILTER is set). The first test
// checks that rule on the kernel itself, the others that SocketCan decodes the frames into
// events and never hands them out as frames, and that receive queue drops (SO_RXQ_OVFL) are
// counted. Constants written out from include/uapi/linux/can/error.h:
//   CAN_ERR_FLAG 0x20000000; CRTL 0x004, BUSOFF 0x040, RESTARTED 0x100;
//   data[1]: RX_OVERFLOW 0x01, RX_PASSIVE 0x10, ACTIVE 0x40.
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <optional>
#include <stdexcept>

#include "bus/socketcan.hpp"

namespace inclino::bus {
namespace {

constexpr std::uint32_t kErrCrtl = 0x20000004;
constexpr std::uint32_t kErrBusOff = 0x20000040;
constexpr std::uint32_t kErrRestarted = 0x20000100;

// A plain raw socket on vcan0, without SocketCan's decoding.
class RawSocket {
 public:
  RawSocket() {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) throw std::runtime_error("socket");
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = static_cast<int>(if_nametoindex("vcan0"));
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0)
      throw std::runtime_error("bind");
  }
  ~RawSocket() { ::close(fd_); }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;

  void set_err_mask(std::uint32_t mask) {
    ASSERT_EQ(::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask), 0);
  }
  void send(std::uint32_t can_id, std::uint8_t len, std::uint8_t data1 = 0) {
    can_frame f{};
    f.can_id = can_id;
    f.len = len;
    f.data[1] = data1;
    ASSERT_EQ(::write(fd_, &f, sizeof f), static_cast<ssize_t>(sizeof f)) << std::strerror(errno);
  }
  std::optional<can_frame> receive(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) != 1) return std::nullopt;
    can_frame f{};
    if (::read(fd_, &f, sizeof f) != static_cast<ssize_t>(sizeof f)) return std::nullopt;
    return f;
  }

 private:
  int fd_ = -1;
};

TEST(KernelErrorFrames, GoToErrorMaskSubscribersOnly) {
  RawSocket driver;
  RawSocket plain;        // no error mask: the default
  RawSocket crtl;         // subscribed to CAN_ERR_CRTL
  RawSocket busoff_only;  // subscribed to CAN_ERR_BUSOFF: another class
  crtl.set_err_mask(0x004);
  busoff_only.set_err_mask(0x040);
  driver.send(kErrCrtl, 8, 0x10);
  driver.send(0x181, 1);
  auto f = crtl.receive(1000);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->can_id, 0x20000004u);
  EXPECT_EQ(f->len, 8);
  EXPECT_EQ(f->data[1], 0x10);
  f = crtl.receive(1000);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->can_id, 0x181u);
  for (RawSocket* s : {&plain, &busoff_only}) {
    f = s->receive(1000);
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->can_id, 0x181u);  // the error frame never came
    EXPECT_FALSE(s->receive(100).has_value());
  }
}

CanFrame frame(std::uint32_t id, std::uint8_t b0) {
  CanFrame f;
  f.id = id;
  f.dlc = 1;
  f.data[0] = b0;
  return f;
}

TEST(SocketCanEvents, ControllerStatesBecomeEventsNeverFrames) {
  SocketCan dev("vcan0");
  SocketCan plain("vcan0");
  SocketCan was_on("vcan0");
  ASSERT_EQ(dev.report_events(true), BusStatus::kOk) << dev.last_error();
  // Acceptance filters select data frames only; the error mask is separate.
  ASSERT_EQ(dev.set_filters({{0x181, 0x7FF}, {0x182, 0x7FF}}), BusStatus::kOk);
  ASSERT_EQ(was_on.report_events(true), BusStatus::kOk);
  ASSERT_EQ(was_on.report_events(false), BusStatus::kOk);
  RawSocket driver;
  driver.send(kErrCrtl, 8, 0x10);  // rx passive
  driver.send(0x181, 1);
  driver.send(kErrCrtl, 8, 0x40);  // back to error active
  driver.send(kErrBusOff, 8);
  driver.send(kErrRestarted, 8);
  driver.send(kErrCrtl, 8, 0x01);  // controller FIFO overflow
  driver.send(0x182, 1);

  RxFrame rx;
  auto expect_event = [&](BusEventKind kind) {
    SCOPED_TRACE(to_string(kind));
    ASSERT_EQ(dev.receive(rx, 1000), BusStatus::kEvent) << dev.last_error();
    const auto e = dev.take_event();
    ASSERT_TRUE(e.has_value());
    EXPECT_EQ(e->kind, kind);
    EXPECT_EQ(e->lost_frames, 0u);
    EXPECT_GT(e->time_us, 1'600'000'000'000'000LL);  // the kernel's timestamp
    EXPECT_EQ(dev.take_event(), std::nullopt);
  };
  expect_event(BusEventKind::kErrorPassive);
  ASSERT_EQ(dev.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame.id, 0x181u);
  expect_event(BusEventKind::kErrorActive);
  expect_event(BusEventKind::kBusOff);
  expect_event(BusEventKind::kBusOffRecovered);
  expect_event(BusEventKind::kRxOverrun);
  ASSERT_EQ(dev.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame.id, 0x182u);
  EXPECT_EQ(dev.receive(rx, 100), BusStatus::kTimeout);
  EXPECT_EQ(dev.rx_dropped(), 0u);

  // Sockets that do not report events see the data frames only.
  for (SocketCan* s : {&plain, &was_on}) {
    ASSERT_EQ(s->receive(rx, 1000), BusStatus::kOk);
    EXPECT_EQ(rx.frame, frame(0x181, 0));
    ASSERT_EQ(s->receive(rx, 1000), BusStatus::kOk);
    EXPECT_EQ(rx.frame, frame(0x182, 0));
    EXPECT_EQ(s->receive(rx, 100), BusStatus::kTimeout);
    EXPECT_EQ(s->take_event(), std::nullopt);
  }
}

TEST(SocketCanEvents, ReceiveQueueDropsAreCountedAndReported) {
  SocketCan dev("vcan0");
  SocketCan tx("vcan0");
  ASSERT_EQ(dev.report_events(true), BusStatus::kOk);
  // The smallest receive buffer the kernel allows (it clamps to SOCK_MIN_RCVBUF): a few frames.
  const int rcvbuf = 0;
  ASSERT_EQ(::setsockopt(dev.fd(), SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf), 0);
  std::uint32_t sent = 0;
  for (int i = 0; i < 100; ++i)
    if (tx.send(frame(0x200, static_cast<std::uint8_t>(i))) == BusStatus::kOk) ++sent;
  ASSERT_EQ(sent, 100u) << tx.last_error();

  std::uint32_t received = 0;
  std::uint32_t lost_reported = 0;
  auto drain_events = [&] {
    while (auto e = dev.take_event()) {
      EXPECT_EQ(e->kind, BusEventKind::kRxOverrun);
      lost_reported += e->lost_frames;
    }
  };
  RxFrame rx;
  for (BusStatus s; (s = dev.receive(rx, 200)) != BusStatus::kTimeout;) {
    ASSERT_EQ(s, BusStatus::kOk);
    ++received;
    drain_events();
  }
  // The drop count rides on the next frame queued: send one more to learn the total.
  ASSERT_EQ(tx.send(frame(0x201, 0xEE)), BusStatus::kOk);
  ++sent;
  ASSERT_EQ(dev.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x201, 0xEE));
  ++received;
  drain_events();

  EXPECT_LT(received, sent);  // the queue did overflow
  EXPECT_EQ(lost_reported, sent - received);
  EXPECT_EQ(dev.rx_dropped(), sent - received);
}

}  // namespace
}  // namespace inclino::bus
