// The capture state machine fed with simulated samples: faces captured once each, motion
// restarts a capture, a face already done is refused, lost frames break a capture.
#include "gateway/calibrate/capture_controller.hpp"

#include <gtest/gtest.h>

#include "calib/solve.hpp"
#include "calib/validate.hpp"
#include "sim/sensor.hpp"

namespace inclino::gateway {
namespace {

class Feed {
 public:
  explicit Feed(CaptureController& c) : c_(c), sensor_(sim::SimSensor::from_seed(17)) {}
  // Holds the rig at a face for `seconds`; returns the last status.
  CaptureStatus hold(calib::Position p, double seconds) {
    const auto a = calib::position_rig_angles(p);
    EXPECT_TRUE(sensor_.set_rig(a.pitch_deg, a.roll_deg));
    CaptureStatus s;
    for (int i = 0; i < static_cast<int>(seconds * 100); ++i) s = next();
    return s;
  }
  CaptureStatus next(std::uint16_t skip = 0) {
    index_ += 1 + skip;
    const auto r = sensor_.sample_raw(index_);
    // The Raw frame's 8-bit counter: the low byte of the sample's sequence number.
    const auto& s = c_.add(Eigen::Vector3d(r[0], r[1], r[2]), static_cast<std::uint8_t>(index_));
    if (s.face_finished) ++finished_;
    return s;
  }
  sim::SimSensor& sensor() { return sensor_; }
  // Samples that completed a face so far.
  int finished() const { return finished_; }

 private:
  CaptureController& c_;
  sim::SimSensor sensor_;
  std::uint64_t index_ = 0;
  int finished_ = 0;
};

CaptureSettings settings() {
  CaptureSettings s;
  s.seconds = 2;
  return s;
}

TEST(CaptureController, CapturesEachFaceOnceAndCompletes) {
  CaptureController c(settings());
  Feed f(c);
  int faces = 0;
  for (const auto p : calib::kAllPositions) {
    const auto s = f.hold(p, 5.0);
    ++faces;
    EXPECT_TRUE(c.done(p)) << calib::position_name(p);
    EXPECT_EQ(s.done, faces) << calib::position_name(p);
    // Exactly one sample finished this face: one per face held so far, none twice.
    EXPECT_EQ(f.finished(), faces) << calib::position_name(p);
  }
  EXPECT_EQ(c.lost_samples(), 0u);  // 3000 samples: the 8-bit counter wrapped 11 times
  EXPECT_EQ(c.samples(), 3000u);
  EXPECT_EQ(c.status().state, CaptureState::kComplete);
  EXPECT_EQ(c.status().done, 6);
  for (const auto p : calib::kAllPositions) {
    EXPECT_EQ(c.capture().at(p).acc.count(), 200u);
    EXPECT_EQ(c.capture().at(p).segments, 1u);
  }
  const auto sol = calib::solve(c.capture());
  EXPECT_TRUE(calib::assess(c.capture(), sol).fit());
}

TEST(CaptureController, MotionRestartsTheCapture) {
  CaptureController c(settings());
  Feed f(c);
  f.hold(calib::Position::z_down, 1.5);  // ~0.4 s to settle, then about 1 s captured
  ASSERT_EQ(c.status().state, CaptureState::kCapturing);
  // A knock: tilted 20 deg for a moment.
  f.sensor().set_rig(20, 0);
  for (int i = 0; i < 5; ++i) f.next();
  EXPECT_NE(c.status().state, CaptureState::kCapturing);
  EXPECT_EQ(c.status().restarts, 1u);
  f.hold(calib::Position::z_down, 5.0);
  EXPECT_TRUE(c.done(calib::Position::z_down));
  EXPECT_EQ(c.capture().at(calib::Position::z_down).acc.count(), 200u);  // none from before
}

// capture_stillness(): after the jump the dispersion restarts at 12 mg and must fall below 6 mg
// (tau * ln(144 / 36) = 0.14 s at tau 0.1 s, a little more with the sensor's noise), then stay
// quiet for min_still_s = 0.25 s: the capture of the new face starts 0.25 s + 0.14 s after the
// step, so between 25 and 45 samples at 100 Hz (the target: settling <= 0.5 s per face;
// the detector without the jump restart took ~140).
TEST(CaptureController, ANewFaceIsCapturedWithinHalfASecondOfTheStep) {
  CaptureController c(settings());
  Feed f(c);
  f.hold(calib::Position::x_up, 5.0);
  ASSERT_TRUE(c.done(calib::Position::x_up));
  const auto a = calib::position_rig_angles(calib::Position::z_down);
  ASSERT_TRUE(f.sensor().set_rig(a.pitch_deg, a.roll_deg));  // a 90 deg step: |delta g| = 1.41 g
  int samples = 0;
  while (f.next().state != CaptureState::kCapturing && samples < 300) ++samples;
  EXPECT_GE(samples, 25);
  EXPECT_LE(samples, 45);
}

TEST(CaptureController, AFaceAlreadyCapturedIsRefused) {
  CaptureController c(settings());
  Feed f(c);
  f.hold(calib::Position::x_up, 5.0);
  f.hold(calib::Position::z_down, 5.0);
  const auto s = f.hold(calib::Position::x_up, 5.0);
  EXPECT_EQ(s.state, CaptureState::kRefused);
  EXPECT_EQ(c.capture().at(calib::Position::x_up).acc.count(), 200u);
  EXPECT_EQ(c.capture().at(calib::Position::x_up).segments, 1u);
}

TEST(CaptureController, LostFramesBreakACaptureAndAreCounted) {
  CaptureController c(settings());
  Feed f(c);
  f.hold(calib::Position::y_down, 1.5);
  ASSERT_EQ(c.status().state, CaptureState::kCapturing);
  f.next(3);  // three Raw frames lost
  EXPECT_EQ(c.lost_samples(), 3u);
  EXPECT_EQ(c.status().restarts, 1u);
}

TEST(CaptureController, ADiscardedFaceIsCapturedAgain) {
  CaptureController c(settings());
  Feed f(c);
  f.hold(calib::Position::x_up, 5.0);
  f.hold(calib::Position::z_down, 5.0);
  ASSERT_EQ(c.status().done, 2);
  EXPECT_TRUE(c.discard(calib::Position::z_down));
  EXPECT_FALSE(c.discard(calib::Position::z_down));  // not done any more
  EXPECT_FALSE(c.done(calib::Position::z_down));
  EXPECT_EQ(c.status().done, 1);
  EXPECT_EQ(c.capture().at(calib::Position::z_down).acc.count(), 0u);
  EXPECT_EQ(c.capture().at(calib::Position::x_up).acc.count(), 200u);
  f.hold(calib::Position::z_down, 5.0);
  EXPECT_TRUE(c.done(calib::Position::z_down));
  EXPECT_EQ(c.capture().at(calib::Position::z_down).acc.count(), 200u);
  EXPECT_EQ(c.capture().at(calib::Position::z_down).segments, 1u);
  EXPECT_EQ(f.finished(), 3);
}

}  // namespace
}  // namespace inclino::gateway
