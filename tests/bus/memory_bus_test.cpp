#include "bus/memory_bus.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace inclino::bus {
namespace {

CanFrame frame(std::uint32_t id, std::uint8_t b0) {
  CanFrame f;
  f.id = id;
  f.dlc = 1;
  f.data[0] = b0;
  return f;
}

TEST(MemoryBus, DeliversToOthersNotToSender) {
  MemoryBus bus;
  auto a = bus.open();
  auto b = bus.open();
  auto c = bus.open();
  ASSERT_EQ(a->send(frame(0x181, 7)), BusStatus::kOk);
  RxFrame rx;
  ASSERT_EQ(b->receive(rx, 100), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x181, 7));
  EXPECT_GT(rx.time_us, 0);
  ASSERT_EQ(c->receive(rx, 100), BusStatus::kOk);
  EXPECT_EQ(rx.frame.id, 0x181u);
  EXPECT_EQ(a->receive(rx, 0), BusStatus::kTimeout);
  EXPECT_EQ(bus.frames_sent(), 1u);
}

TEST(MemoryBus, FiltersSelectFrames) {
  MemoryBus bus;
  auto tx = bus.open();
  auto rxi = bus.open();
  ASSERT_EQ(rxi->set_filters({{0x580, 0x7FF}}), BusStatus::kOk);
  tx->send(frame(0x181, 1));
  tx->send(frame(0x581, 2));
  tx->send(frame(0x580, 3));
  RxFrame rx;
  ASSERT_EQ(rxi->receive(rx, 100), BusStatus::kOk);
  EXPECT_EQ(rx.frame.data[0], 3);
  EXPECT_EQ(rxi->receive(rx, 0), BusStatus::kTimeout);
}

TEST(MemoryBus, KeepsOrderAndWakesBlockedReceiver) {
  MemoryBus bus;
  auto tx = bus.open();
  auto rxi = bus.open();
  std::thread sender([&] {
    for (int i = 0; i < 100; ++i) tx->send(frame(0x100, static_cast<std::uint8_t>(i)));
  });
  for (int i = 0; i < 100; ++i) {
    RxFrame rx;
    ASSERT_EQ(rxi->receive(rx, -1), BusStatus::kOk);
    EXPECT_EQ(rx.frame.data[0], i);
  }
  sender.join();
}

TEST(MemoryBus, CloseEndsReceivers) {
  MemoryBus bus;
  auto rxi = bus.open();
  std::thread closer([&] { bus.close(); });
  RxFrame rx;
  EXPECT_EQ(rxi->receive(rx, -1), BusStatus::kClosed);
  closer.join();
  EXPECT_EQ(rxi->send(frame(1, 1)), BusStatus::kClosed);
}

}  // namespace
}  // namespace inclino::bus

namespace inclino::bus {
namespace {

TEST(MemoryBusEvents, ReachOnlyEndpointsThatReportThem) {
  MemoryBus bus;
  auto dev = bus.open();
  auto other = bus.open();
  ASSERT_EQ(dev->report_events(true), BusStatus::kOk);
  EXPECT_EQ(bus.inject_event({BusEventKind::kErrorPassive, 0, 1234}), 1u);
  RxFrame rx;
  EXPECT_EQ(other->receive(rx, 0), BusStatus::kTimeout);
  EXPECT_EQ(other->take_event(), std::nullopt);
  EXPECT_EQ(dev->take_event(), std::nullopt);  // not reached by receive() yet
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kEvent);
  EXPECT_EQ(dev->take_event(), (BusEvent{BusEventKind::kErrorPassive, 0, 1234}));
  EXPECT_EQ(dev->take_event(), std::nullopt);
  EXPECT_EQ(dev->receive(rx, 0), BusStatus::kTimeout);
  EXPECT_EQ(bus.frames_sent(), 0u);  // events are not frames
}

TEST(MemoryBusEvents, KeepTheirPlaceAmongFrames) {
  MemoryBus bus;
  auto tx = bus.open();
  auto dev = bus.open();
  dev->report_events(true);
  tx->send(frame(0x181, 1));
  bus.inject_event({BusEventKind::kRxOverrun, 7, 0});
  bus.inject_event({BusEventKind::kBusOff, 0, 0});
  tx->send(frame(0x182, 2));
  RxFrame rx;
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x181, 1));
  EXPECT_EQ(dev->take_event(), std::nullopt);
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kEvent);
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kEvent);
  auto e = dev->take_event();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, BusEventKind::kRxOverrun);
  EXPECT_EQ(e->lost_frames, 7u);
  EXPECT_GT(e->time_us, 0);  // 0 became the injection time
  e = dev->take_event();
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->kind, BusEventKind::kBusOff);
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kOk);
  EXPECT_EQ(rx.frame, frame(0x182, 2));
}

TEST(MemoryBusEvents, WakeABlockedReceiver) {
  MemoryBus bus;
  auto dev = bus.open();
  dev->report_events(true);
  std::thread injector([&] { bus.inject_event({BusEventKind::kBusOffRecovered, 0, 9}); });
  RxFrame rx;
  EXPECT_EQ(dev->receive(rx, -1), BusStatus::kEvent);
  injector.join();
  EXPECT_EQ(dev->take_event(), (BusEvent{BusEventKind::kBusOffRecovered, 0, 9}));
}

TEST(MemoryBusEvents, ReportingOffDropsPendingAndLaterEvents) {
  MemoryBus bus;
  auto dev = bus.open();
  dev->report_events(true);
  bus.inject_event({BusEventKind::kErrorPassive, 0, 1});
  bus.inject_event({BusEventKind::kErrorActive, 0, 2});
  RxFrame rx;
  ASSERT_EQ(dev->receive(rx, 100), BusStatus::kEvent);  // reached, not taken
  dev->report_events(false);
  EXPECT_EQ(dev->take_event(), std::nullopt);
  EXPECT_EQ(dev->receive(rx, 0), BusStatus::kTimeout);
  EXPECT_EQ(bus.inject_event({BusEventKind::kBusOff, 0, 3}), 0u);
  EXPECT_EQ(dev->receive(rx, 0), BusStatus::kTimeout);
}

}  // namespace
}  // namespace inclino::bus
