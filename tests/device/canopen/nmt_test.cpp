// NMT slave state machine and heartbeat producer: every transition of CiA 301 Figure 48, with
// the frames written out by hand (boot-up 0x700+n [00]; heartbeat 0x700+n [state]).
#include "device/canopen/nmt.hpp"

#include <gtest/gtest.h>

namespace inclino::device {
namespace {

using protocol::CanFrame;
using protocol::NmtState;

// Frames written out by hand: identifier and payload bytes.
constexpr auto frame = &protocol::make_frame;
CanFrame nmt(std::uint8_t cs, std::uint8_t node) {
  return frame(0x000, {cs, node});
}

constexpr std::uint8_t kStart = 0x01, kStop = 0x02, kPreOp = 0x80, kResetNode = 0x81,
                       kResetComm = 0x82;

// A node of id 5 booted into pre-operational at t = 0.
Nmt booted(bool auto_start = false) {
  Nmt n(5, auto_start);
  EXPECT_EQ(n.boot(0), std::vector<CanFrame>{frame(0x705, {0x00})});
  return n;
}

TEST(Nmt, StartsInitialisingAndBootsToPreOperational) {
  Nmt n(5, false);
  EXPECT_EQ(n.state(), NmtState::kBootUp);
  EXPECT_FALSE(n.sdo_allowed());
  EXPECT_FALSE(n.pdo_allowed());
  EXPECT_FALSE(n.emcy_allowed());
  EXPECT_EQ(n.boot(1'000), std::vector<CanFrame>{frame(0x705, {0x00})});
  EXPECT_EQ(n.state(), NmtState::kPreOperational);
  EXPECT_TRUE(n.sdo_allowed());
  EXPECT_TRUE(n.emcy_allowed());
  EXPECT_FALSE(n.pdo_allowed());
}

TEST(Nmt, AutoStartBootsToOperational) {
  Nmt n(0x7F, true);
  EXPECT_EQ(n.boot(0), std::vector<CanFrame>{frame(0x77F, {0x00})});
  EXPECT_EQ(n.state(), NmtState::kOperational);
  EXPECT_TRUE(n.pdo_allowed());
  EXPECT_TRUE(n.sdo_allowed());
  EXPECT_TRUE(n.emcy_allowed());
}

TEST(Nmt, UnconfiguredNodeStaysSilentAndInitialising) {
  Nmt n(Nmt::kUnconfigured, true);
  EXPECT_FALSE(n.configured());
  EXPECT_TRUE(n.boot(0).empty());
  EXPECT_EQ(n.state(), NmtState::kBootUp);
  EXPECT_FALSE(n.poll_heartbeat(100, 100'000));
  EXPECT_FALSE(n.poll_heartbeat(100, 1'000'000));
  EXPECT_EQ(n.on_command(nmt(kStart, 0), 0), Nmt::Outcome{});
  EXPECT_EQ(n.state(), NmtState::kBootUp);
  // LSS assigns node 9; the device resets communication and boots again.
  n.set_node_id(9);
  EXPECT_EQ(n.boot(2'000'000), std::vector<CanFrame>{frame(0x709, {0x00})});
  EXPECT_EQ(n.state(), NmtState::kOperational);
}

TEST(Nmt, EveryTransitionFromPreOperational) {
  {
    Nmt n = booted();
    EXPECT_EQ(n.on_command(nmt(kStart, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kOperational);
  }
  {
    Nmt n = booted();
    EXPECT_EQ(n.on_command(nmt(kStop, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kStopped);
  }
  {
    Nmt n = booted();
    EXPECT_EQ(n.on_command(nmt(kPreOp, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, false}));
    EXPECT_EQ(n.state(), NmtState::kPreOperational);
  }
  {
    Nmt n = booted();
    EXPECT_EQ(n.on_command(nmt(kResetNode, 5), 0),
              (Nmt::Outcome{false, NmtAction::kResetNode, true}));
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
  {
    Nmt n = booted();
    EXPECT_EQ(n.on_command(nmt(kResetComm, 5), 0),
              (Nmt::Outcome{false, NmtAction::kResetCommunication, true}));
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
}

TEST(Nmt, EveryTransitionFromOperational) {
  const auto from_operational = [] {
    Nmt n = booted(true);
    EXPECT_EQ(n.state(), NmtState::kOperational);
    return n;
  };
  {
    Nmt n = from_operational();
    EXPECT_EQ(n.on_command(nmt(kStart, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, false}));
    EXPECT_EQ(n.state(), NmtState::kOperational);
  }
  {
    Nmt n = from_operational();
    EXPECT_EQ(n.on_command(nmt(kStop, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kStopped);
  }
  {
    Nmt n = from_operational();
    EXPECT_EQ(n.on_command(nmt(kPreOp, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kPreOperational);
  }
  {
    Nmt n = from_operational();
    EXPECT_EQ(n.on_command(nmt(kResetNode, 5), 0).action, NmtAction::kResetNode);
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
  {
    Nmt n = from_operational();
    EXPECT_EQ(n.on_command(nmt(kResetComm, 5), 0).action, NmtAction::kResetCommunication);
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
}

TEST(Nmt, EveryTransitionFromStoppedIncludingResets) {
  const auto from_stopped = [] {
    Nmt n = booted();
    n.on_command(nmt(kStop, 5), 0);
    EXPECT_EQ(n.state(), NmtState::kStopped);
    EXPECT_FALSE(n.sdo_allowed());
    EXPECT_FALSE(n.pdo_allowed());
    EXPECT_FALSE(n.emcy_allowed());
    return n;
  };
  {
    Nmt n = from_stopped();
    EXPECT_EQ(n.on_command(nmt(kStart, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kOperational);
  }
  {
    Nmt n = from_stopped();
    EXPECT_EQ(n.on_command(nmt(kStop, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, false}));
    EXPECT_EQ(n.state(), NmtState::kStopped);
  }
  {
    Nmt n = from_stopped();
    EXPECT_EQ(n.on_command(nmt(kPreOp, 5), 0), (Nmt::Outcome{false, NmtAction::kNone, true}));
    EXPECT_EQ(n.state(), NmtState::kPreOperational);
  }
  {
    Nmt n = from_stopped();
    EXPECT_EQ(n.on_command(nmt(kResetNode, 5), 0),
              (Nmt::Outcome{false, NmtAction::kResetNode, true}));
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
  {
    Nmt n = from_stopped();
    EXPECT_EQ(n.on_command(nmt(kResetComm, 5), 0),
              (Nmt::Outcome{false, NmtAction::kResetCommunication, true}));
    EXPECT_EQ(n.state(), NmtState::kBootUp);
  }
}

TEST(Nmt, ResetThenBootSendsBootUpAgain) {
  Nmt n = booted(true);
  n.on_command(nmt(kStop, 0), 0);
  EXPECT_EQ(n.on_command(nmt(kResetComm, 0), 10).action, NmtAction::kResetCommunication);
  // Initialising: no heartbeat, and commands wait for boot().
  EXPECT_FALSE(n.poll_heartbeat(100, 200'000));
  EXPECT_EQ(n.on_command(nmt(kStart, 0), 20), Nmt::Outcome{});
  EXPECT_EQ(n.state(), NmtState::kBootUp);
  EXPECT_EQ(n.boot(300'000), std::vector<CanFrame>{frame(0x705, {0x00})});
  EXPECT_EQ(n.state(), NmtState::kOperational);  // auto start applies after every reset
}

TEST(Nmt, BroadcastReachesEveryNodeOthersAreIgnored) {
  Nmt n = booted();
  EXPECT_EQ(n.on_command(nmt(kStart, 0), 0).state_changed, true);
  EXPECT_EQ(n.state(), NmtState::kOperational);
  EXPECT_EQ(n.on_command(nmt(kStop, 6), 0), Nmt::Outcome{});
  EXPECT_EQ(n.on_command(nmt(kResetNode, 4), 0), Nmt::Outcome{});
  EXPECT_EQ(n.on_command(nmt(0x03, 6), 0), Nmt::Outcome{});  // not ours to judge
  EXPECT_EQ(n.state(), NmtState::kOperational);
  EXPECT_EQ(n.on_command(nmt(kPreOp, 0), 0).state_changed, true);
  EXPECT_EQ(n.state(), NmtState::kPreOperational);
}

TEST(Nmt, MalformedFramesAreCountedAndChangeNothing) {
  Nmt n = booted();
  const Nmt::Outcome bad{true, NmtAction::kNone, false};
  EXPECT_EQ(n.on_command(frame(0x000, {kStart}), 0), bad);
  EXPECT_EQ(n.on_command(frame(0x000, {kStart, 5, 0}), 0), bad);
  EXPECT_EQ(n.on_command(frame(0x000, {}), 0), bad);
  EXPECT_EQ(n.on_command(nmt(0x03, 5), 0), bad);  // unknown command to us
  EXPECT_EQ(n.on_command(nmt(0x00, 0), 0), bad);  // unknown command to all
  EXPECT_EQ(n.state(), NmtState::kPreOperational);
  // Not an NMT frame at all: ignored, not counted.
  EXPECT_EQ(n.on_command(frame(0x001, {kStart, 5}), 0), Nmt::Outcome{});
}

TEST(NmtHeartbeat, CarriesTheRealStateEveryPeriod) {
  Nmt n = booted();  // boot-up at 0
  EXPECT_FALSE(n.poll_heartbeat(100, 0));
  EXPECT_FALSE(n.poll_heartbeat(100, 99'999));
  EXPECT_EQ(n.poll_heartbeat(100, 100'000), frame(0x705, {0x7F}));
  EXPECT_FALSE(n.poll_heartbeat(100, 150'000));
  n.on_command(nmt(kStart, 5), 160'000);
  EXPECT_EQ(n.poll_heartbeat(100, 200'000), frame(0x705, {0x05}));
  n.on_command(nmt(kStop, 5), 250'000);
  EXPECT_EQ(n.poll_heartbeat(100, 300'500), frame(0x705, {0x04}));  // stopped still beats
  EXPECT_FALSE(n.poll_heartbeat(100, 399'999));                     // grid: 400 ms
  EXPECT_EQ(n.poll_heartbeat(100, 400'000), frame(0x705, {0x04}));
}

TEST(NmtHeartbeat, NoBurstAfterAnOverrun) {
  Nmt n = booted();
  EXPECT_EQ(n.poll_heartbeat(100, 100'000), frame(0x705, {0x7F}));
  // The caller was away for 350 ms: one heartbeat, then the next a period later.
  EXPECT_EQ(n.poll_heartbeat(100, 450'000), frame(0x705, {0x7F}));
  EXPECT_FALSE(n.poll_heartbeat(100, 450'001));
  EXPECT_FALSE(n.poll_heartbeat(100, 549'999));
  EXPECT_EQ(n.poll_heartbeat(100, 550'000), frame(0x705, {0x7F}));
}

TEST(NmtHeartbeat, ZeroIsOffAndANewPeriodRestartsTheSchedule) {
  Nmt n = booted();
  EXPECT_FALSE(n.poll_heartbeat(0, 0));
  EXPECT_FALSE(n.poll_heartbeat(0, 5'000'000));
  // Switched on at 5.01 s: the first one a period later.
  EXPECT_FALSE(n.poll_heartbeat(50, 5'010'000));
  EXPECT_EQ(n.poll_heartbeat(50, 5'060'000), frame(0x705, {0x7F}));
  // Switched from 50 ms to 1000 ms at 5.07 s.
  EXPECT_FALSE(n.poll_heartbeat(1000, 5'070'000));
  EXPECT_FALSE(n.poll_heartbeat(1000, 6'069'999));
  EXPECT_EQ(n.poll_heartbeat(1000, 6'070'000), frame(0x705, {0x7F}));
}

TEST(NmtHeartbeat, FirstHeartbeatAPeriodAfterEachBootUp) {
  Nmt n = booted();
  EXPECT_EQ(n.poll_heartbeat(10, 10'000), frame(0x705, {0x7F}));
  n.on_command(nmt(kResetNode, 5), 12'000);
  n.set_node_id(6);
  EXPECT_EQ(n.boot(20'000), std::vector<CanFrame>{frame(0x706, {0x00})});
  EXPECT_FALSE(n.poll_heartbeat(10, 29'999));
  EXPECT_EQ(n.poll_heartbeat(10, 30'000), frame(0x706, {0x7F}));
}

}  // namespace
}  // namespace inclino::device
