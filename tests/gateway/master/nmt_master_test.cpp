// observed_state / ensure_operational (gateway/master/nmt_master.hpp) on the in-memory bus, with the
// frames a CiA 301 node sends written out by hand: heartbeat 0x700 + n with the state byte
// (0x00 boot-up, 0x05 operational, 0x7F pre-operational), Tilt PDO 0x180 + n.
#include "gateway/master/nmt_master.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "bus/memory_bus.hpp"

namespace inclino::gateway {
namespace {

protocol::CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> data) {
  protocol::CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), f.data.begin());
  return f;
}

TEST(NmtMaster, ATiltPdoMeansOperationalWithoutWaitingForTheHeartbeat) {
  bus::MemoryBus bus;
  auto master = bus.open(), node = bus.open();
  ASSERT_EQ(node->send(frame(0x183, {0, 0, 0, 0, 0, 1, 0, 0x55})), bus::BusStatus::kOk);
  const auto state = observed_state(*master, 3, 100);
  ASSERT_TRUE(state);
  EXPECT_EQ(*state, protocol::NmtState::kOperational);
}

TEST(NmtMaster, AnotherNodesPdoIsNotThisNodesState) {
  bus::MemoryBus bus;
  auto master = bus.open(), node = bus.open();
  ASSERT_EQ(node->send(frame(0x184, {0, 0, 0, 0, 0, 1, 0, 0x55})), bus::BusStatus::kOk);
  ASSERT_EQ(node->send(frame(0x703, {0x7F})), bus::BusStatus::kOk);
  const auto state = observed_state(*master, 3, 100);
  ASSERT_TRUE(state);
  EXPECT_EQ(*state, protocol::NmtState::kPreOperational);
}

TEST(NmtMaster, NothingFromTheNodeIsNoState) {
  bus::MemoryBus bus;
  auto master = bus.open();
  EXPECT_FALSE(observed_state(*master, 3, 20));
}

TEST(NmtMaster, APreOperationalNodeIsStartedWithNmtStart) {
  bus::MemoryBus bus;
  auto master = bus.open(), node = bus.open();
  ASSERT_EQ(node->send(frame(0x703, {0x7F})), bus::BusStatus::kOk);
  // The node's answer to NMT start comes after the command: queue it once the command is seen.
  std::thread responder([&] {
    bus::RxFrame rx;
    while (node->receive(rx, 2000) == bus::BusStatus::kOk)
      if (rx.frame.id == 0x000) {
        // NMT: byte 0 command specifier 0x01 = start, byte 1 the node-ID.
        EXPECT_EQ(rx.frame.dlc, 2);
        EXPECT_EQ(rx.frame.data[0], 0x01);
        EXPECT_EQ(rx.frame.data[1], 3);
        node->send(frame(0x703, {0x05}));
        return;
      }
  });
  bool started = false;
  const auto state = ensure_operational(*master, 3, 2000, started);
  responder.join();
  ASSERT_TRUE(state);
  EXPECT_EQ(*state, protocol::NmtState::kOperational);
  EXPECT_TRUE(started);
}

}  // namespace
}  // namespace inclino::gateway
