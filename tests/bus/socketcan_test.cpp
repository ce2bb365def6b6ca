// Kernel SocketCAN on vcan0 (label vcan: run through scripts/with-vcan), and a can-utils round
// trip in both directions: our frames read by candump, cansend's frames read by us.
#include "bus/socketcan.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "protocol/candump.hpp"

namespace inclino::bus {
namespace {

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, bool ext = false) {
  CanFrame f;
  f.id = id;
  f.extended = ext;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

TEST(SocketCan, SendAndReceiveBetweenTwoSockets) {
  SocketCan a("vcan0");
  SocketCan b("vcan0");
  const auto sent = frame(0x181, {0x10, 0x27, 0xF0, 0xD8, 0x01, 0x03, 0x00, 0xAB});
  ASSERT_EQ(a.send(sent), BusStatus::kOk) << a.last_error();
  RxFrame rx;
  ASSERT_EQ(b.receive(rx, 1000), BusStatus::kOk) << b.last_error();
  EXPECT_EQ(rx.frame, sent);
  EXPECT_GT(rx.time_us, 1'600'000'000'000'000LL);  // a kernel timestamp, Unix epoch
  // The sender does not see its own frame unless asked to.
  EXPECT_EQ(a.receive(rx, 50), BusStatus::kTimeout);
}

TEST(SocketCan, ExtendedAndShortFrames) {
  SocketCan a("vcan0");
  SocketCan b("vcan0");
  const auto ext = frame(0x18FEF100, {1, 2, 3}, true);
  const auto empty = frame(0x700, {});
  ASSERT_EQ(a.send(ext), BusStatus::kOk);
  ASSERT_EQ(a.send(empty), BusStatus::kOk);
  RxFrame rx;
  ASSERT_EQ(b.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame, ext);
  ASSERT_EQ(b.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame, empty);
}

TEST(SocketCan, FiltersPassOnlyMatchingIds) {
  SocketCan tx("vcan0");
  SocketCan rx_sock("vcan0");
  ASSERT_EQ(rx_sock.set_filters({{0x580, 0x780}}), BusStatus::kOk);  // 0x580..0x5FF
  tx.send(frame(0x181, {1}));
  tx.send(frame(0x5FF, {2}));
  tx.send(frame(0x601, {3}));
  tx.send(frame(0x581, {4}));
  tx.send(frame(0x581, {5}, true));  // 29-bit 0x581 must not pass an 11-bit filter
  RxFrame rx;
  ASSERT_EQ(rx_sock.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame.data[0], 2);
  ASSERT_EQ(rx_sock.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame.data[0], 4);
  EXPECT_EQ(rx_sock.receive(rx, 100), BusStatus::kTimeout);
  // An empty list accepts everything again.
  ASSERT_EQ(rx_sock.set_filters({}), BusStatus::kOk);
  tx.send(frame(0x181, {6}));
  ASSERT_EQ(rx_sock.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(rx.frame.data[0], 6);
}

TEST(SocketCan, InterfacesAreSeparate) {
  SocketCan on0("vcan0");
  SocketCan on1("vcan1");
  SocketCan tx1("vcan1");
  tx1.send(frame(0x123, {9}));
  RxFrame rx;
  ASSERT_EQ(on1.receive(rx, 1000), BusStatus::kOk);
  EXPECT_EQ(on0.receive(rx, 100), BusStatus::kTimeout);
}

TEST(SocketCan, MissingInterfaceIsAClearError) {
  try {
    SocketCan bad("vcan9");
    FAIL() << "opened a missing interface";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("vcan9"), std::string::npos) << e.what();
  }
}

// Our frames, read by can-utils' candump in its log format and parsed back by our codec.
TEST(CanUtils, CandumpReadsOurFrames) {
  SocketCan tx("vcan0");
  FILE* pipe = ::popen("candump -L -n 3 vcan0,321:7FF", "r");
  ASSERT_NE(pipe, nullptr);
  // candump is ready at some unknown moment: send numbered frames (one per 20 ms, a pace, not a
  // synchronisation) until it has taken three and exited.
  std::atomic<bool> done{false};
  std::thread sender([&] {
    for (std::uint8_t k = 0; k < 250 && !done; ++k) {
      tx.send(frame(0x321, {k, 0xCA, 0xFE}));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  std::vector<std::string> lines;
  char buf[256];
  while (std::fgets(buf, sizeof buf, pipe) != nullptr) lines.emplace_back(buf);
  done = true;
  sender.join();
  EXPECT_EQ(::pclose(pipe), 0);
  ASSERT_EQ(lines.size(), 3u);
  int first = -1;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto parsed = protocol::parse_candump(lines[i]);
    ASSERT_TRUE(parsed.has_value()) << lines[i];
    EXPECT_EQ(parsed->iface, "vcan0");
    EXPECT_EQ(parsed->frame.id, 0x321u);
    ASSERT_EQ(parsed->frame.dlc, 3);
    if (i == 0) first = parsed->frame.data[0];
    EXPECT_EQ(parsed->frame.data[0], first + static_cast<int>(i));  // consecutive, none lost
    EXPECT_EQ(parsed->frame.data[1], 0xCA);
    EXPECT_EQ(parsed->frame.data[2], 0xFE);
  }
}

// cansend's frames, received by our socket.
TEST(CanUtils, WeReceiveCansendFrames) {
  SocketCan rx_sock("vcan0");
  ASSERT_EQ(std::system("cansend vcan0 5A1#DEADBEEF01"), 0);
  ASSERT_EQ(std::system("cansend vcan0 1ABCDE00#11"), 0);
  RxFrame rx;
  ASSERT_EQ(rx_sock.receive(rx, 2000), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x5A1, {0xDE, 0xAD, 0xBE, 0xEF, 0x01}));
  ASSERT_EQ(rx_sock.receive(rx, 2000), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x1ABCDE00, {0x11}, true));
}

}  // namespace
}  // namespace inclino::bus
