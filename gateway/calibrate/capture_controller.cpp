#include "gateway/calibrate/capture_controller.hpp"

#include <cmath>

namespace inclino::gateway {

const char* to_string(CaptureState state) {
  switch (state) {
    case CaptureState::kWaiting:
      return "waiting";
    case CaptureState::kCapturing:
      return "capturing";
    case CaptureState::kRefused:
      return "refused";
    case CaptureState::kComplete:
      return "complete";
  }
  return "?";
}

CaptureController::CaptureController(const CaptureSettings& settings)
    : settings_(settings), stillness_(settings.stillness) {}

const CaptureStatus& CaptureController::add(const Eigen::Vector3d& raw_lsb,
                                            std::uint8_t sample_counter) {
  std::uint8_t step = 1;
  if (last_counter_) {
    step = static_cast<std::uint8_t>(sample_counter - *last_counter_);
    if (step == 0) return status_;  // a repeated frame carries nothing new
    lost_ += step - 1u;
  }
  last_counter_ = sample_counter;
  ++samples_;
  status_.face_finished = false;
  if (status_.state == CaptureState::kComplete) return status_;

  const double dt_s = step / settings_.odr_hz;
  stillness_.update(raw_lsb / settings_.nominal_lsb_per_g, dt_s);
  status_.still = stillness_.still();
  const auto orient = calib::classify_orientation(stillness_.mean_g() * settings_.nominal_lsb_per_g,
                                                  settings_.nominal_lsb_per_g);
  status_.face = orient.position;

  // A lost frame inside a capture is motion we cannot see: start that position over.
  const bool broken = step != 1;
  if (capturing_ && (!status_.still || status_.face != capturing_ || broken)) {
    capturing_.reset();
    current_ = calib::Capture{};
    status_.restarts++;
  }
  if (!capturing_ && status_.still && status_.face && !broken) {
    if (done_[calib::index_of(*status_.face)]) {
      status_.state = CaptureState::kRefused;
      status_.progress = 0;
      return status_;
    }
    capturing_ = status_.face;
  }
  if (!capturing_) {
    status_.state = CaptureState::kWaiting;
    status_.progress = 0;
    return status_;
  }
  status_.state = CaptureState::kCapturing;
  current_.add(*capturing_, raw_lsb);
  const auto needed = static_cast<std::uint64_t>(std::ceil(settings_.seconds * settings_.odr_hz));
  const auto have = current_.at(*capturing_).acc.count();
  status_.progress = static_cast<double>(have) / static_cast<double>(needed);
  if (have >= needed) {
    // The finished position joins the capture as one segment.
    capture_.merge(current_);
    faces_[calib::index_of(*capturing_)] = current_;
    done_[calib::index_of(*capturing_)] = true;
    status_.done++;
    status_.face_finished = true;
    status_.progress = 1;
    capturing_.reset();
    current_ = calib::Capture{};
    if (status_.done == static_cast<int>(calib::kPositionCount))
      status_.state = CaptureState::kComplete;
  }
  return status_;
}

bool CaptureController::discard(calib::Position p) {
  const auto i = calib::index_of(p);
  if (!done_[i]) return false;
  done_[i] = false;
  faces_[i] = calib::Capture{};
  capture_ = calib::Capture{};
  for (std::size_t k = 0; k < calib::kPositionCount; ++k)
    if (done_[k]) capture_.merge(faces_[k]);
  status_.done--;
  if (status_.state == CaptureState::kComplete) status_.state = CaptureState::kWaiting;
  status_.face_finished = false;
  return true;
}

}  // namespace inclino::gateway
