// The six-position capture as an explicit state machine, fed with the Raw frames' samples in
// order; time comes from the sample counter (1/ODR per sample), never from a clock, so a live
// run and `solve --log` on its capture log take exactly the same decisions.
//
//   Waiting  --still in a face not yet captured--> Capturing(face)
//   Capturing --motion, or the face changes--> Waiting        (the partial capture is dropped)
//   Capturing --`seconds` of still samples--> Waiting (face done) ... --all six--> Complete
//   Waiting, still in a face already captured: reported as Refused (nothing is captured)
//   discard(face): a captured face is forgotten (its Raw window failed the MAC check) and can
//   be captured again
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "calib/capture.hpp"
#include "calib/orientation.hpp"
#include "calib/positions.hpp"
#include "calib/stillness.hpp"

namespace inclino::gateway {

enum class CaptureState { kWaiting, kCapturing, kRefused, kComplete };
const char* to_string(CaptureState state);

// The capture's stillness detector: tau 0.1 s, quiet below 6 mg, motion above 12 mg, still after
// 0.25 s quiet, and a reading 25 mg off the mean is a jump (a face change restarts the mean at
// once). After a step between faces the dispersion falls from 12 to 6 mg in
// tau * ln(12^2 / 6^2) = 0.14 s, so the capture starts ~0.39 s after the step (without the jump
// the old face's memory took tau * ln(alpha * (2 g)^2 / 6 mg^2) = 0.93 s to fade: ~1.4 s).
// The capture itself (seconds of still samples) restarts on motion; the 0.25 s only keep a
// passing pause from starting one.
inline calib::StillnessConfig capture_stillness() {
  calib::StillnessConfig c{0.1, 6.0, 12.0, 0.25};
  c.jump_mg = 25.0;
  return c;
}

struct CaptureSettings {
  double odr_hz = 100.0;
  double seconds = 5.0;  // per position
  double nominal_lsb_per_g = calib::kNominalLsbPerG;
  calib::StillnessConfig stillness = capture_stillness();
};

// What the operator display and the progress bar need after each sample.
struct CaptureStatus {
  CaptureState state = CaptureState::kWaiting;
  std::optional<calib::Position> face;  // the face down now (nullopt: ambiguous)
  bool still = false;
  double progress = 0;         // of the current position's capture, 0..1
  int done = 0;                // positions captured
  std::uint32_t restarts = 0;  // captures restarted by motion so far
  bool face_finished = false;  // this sample completed a position
};

class CaptureController {
 public:
  explicit CaptureController(const CaptureSettings& settings);
  // One raw sample with its Raw-frame counter (0..255, wraps); lost frames are counted.
  const CaptureStatus& add(const Eigen::Vector3d& raw_lsb, std::uint8_t sample_counter);
  // Forgets the captured face `p` so that it is captured again; false when it was not done.
  bool discard(calib::Position p);
  const CaptureStatus& status() const { return status_; }
  bool done(calib::Position p) const { return done_[calib::index_of(p)]; }
  const calib::Capture& capture() const { return capture_; }
  std::uint64_t lost_samples() const { return lost_; }
  std::uint64_t samples() const { return samples_; }

 private:
  CaptureSettings settings_;
  calib::StillnessDetector stillness_;
  calib::Capture capture_;
  calib::Capture current_;  // the position being captured, until it is complete
  std::array<calib::Capture, calib::kPositionCount> faces_;  // each finished face on its own
  std::optional<calib::Position> capturing_;
  std::array<bool, calib::kPositionCount> done_{};
  CaptureStatus status_;
  std::optional<std::uint8_t> last_counter_;
  std::uint64_t lost_ = 0, samples_ = 0;
};

}  // namespace inclino::gateway
