// `calibrate`: the remote six-position calibration of one device over CAN, as one object whose
// steps run() takes in order (gateway/cli/cmd_calibrate.cpp):
//   1 find the node (heartbeat, 0x1000), read identity and mounting (0x2103); the current
//     parameters, temperature compensation (0x2102) and filter (0x2002) are read while the faces
//     settle and capture (calibration_current.cpp)
//   2 unlock (0x2300), start the session (0x2200:1 = 1, needs the unlock; a failed start relocks),
//     read its token (0x2200:2), receive Raw; the keep-alive writes the token to 0x2200:2 every
//     second (only the owner's keep-alives feed the device's 5 s session watchdog)
//   3 capture the six faces (rig or operator; named in housing axes, solved in sensor axes
//     through the mounting), progress shown, motion restarts a capture; at the end of each face
//     the Raw window is closed (0x2200:3 = token) and its report read (0x2200:4) and checked
//     (gateway/calibrate/raw_stream.hpp); a face with a lost, corrupt or forged frame is captured again
//     (3 refusals of one face: failure). With --second-temperature, the six faces again there.
//   4 solve and run the fitness verdict (each temperature), fit the temperature slopes: refused
//     with every reason, nothing written
//   5 write 0x2100:1..12, commit with the CRC-32, read back 0x2100:13; write the temperature
//     compensation 0x2102; check the verification positions (gateway/calibrate/verify_positions.hpp); write
//     the certificate 0x2101:1..8 (with the time) and the record 0x2101:9..15
//     (gateway/calibrate/calibration_record.hpp); store (which ends the session)
//   6 report before/after; --out DIR keeps capture.log, result.json, report.html, report.svg;
//     result.json's "timings" holds each step's wall time and, per face, settling and capture
// Any failing step ends the session, so the device keeps its old parameters (the session puts
// back calibration, certificate and compensation), and names the step.
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "bus/socketcan.hpp"
#include "calib/certificate.hpp"
#include "calib/positions.hpp"
#include "calib/validate.hpp"
#include "crypto/secret.hpp"
#include "gateway/calibrate/capture_controller.hpp"
#include "gateway/calibrate/raw_stream.hpp"
#include "gateway/report/report.hpp"
#include "gateway/master/sdo_client.hpp"
#include "gateway/calibrate/verify_positions.hpp"

namespace inclino::gateway {

// Set by SIGINT/SIGTERM: the running step fails, nothing is written after it.
extern std::atomic<bool> g_calibrate_abort;

class BatchLink;  // gateway/calibrate/calibration_batch.hpp: the table and the board shared by a batch

struct CalibrateOptions {
  std::string iface = "vcan0";
  int node = 1;
  std::vector<int> nodes;  // --nodes: a batch (gateway/calibrate/calibration_batch.hpp); empty: `node`
  // --station, --operator: the record's (0x2101:14, :15) and the batch report's.
  std::string station, operator_name;
  std::string secret_file;
  std::string rig;  // "" (operator) or "sim"
  double rig_error_deg = 0;
  double rig_verify_error_deg = 0;  // the sim rig's error at the verification positions
  unsigned rig_seed = 1;
  double seconds = 5;
  double nominal_lsb_per_g = calib::kNominalLsbPerG;
  std::string out_dir;
  bool json = false;
  double max_placement_deg = calib::FitnessLimits{}.max_placement_deg;
  double fixture_tolerance_deg = 0;
  std::optional<double> temperature_c;         // sim: the rig's temperature for the first faces
  std::optional<double> second_temperature_c;  // six faces again there; fits the slopes
  std::vector<VerifyTarget> verify;            // verification positions (empty: none)
  // How well a verification position is known (default: operator 0.1, sim rig 0).
  std::optional<double> verify_tolerance_deg;
  // A batch's bus (gateway/calibrate/bus_plan.hpp): --bitrate, --max-bus-load, and what the plan sets in
  // each unit's session: Raw every raw_divider-th sample (0x2200:5), Tilt and Accel paused
  // (0x2200:6 = 3 when quiet).
  int sdo_timeout_ms = 1000;  // --sdo-timeout-ms: how long each SDO answer may take
  double bit_rate_bps = 250'000;
  double max_load_percent = 70;
  int raw_divider = 1;
  bool quiet = false;
};

// The devices' sample rate the capture's time comes from (0x2001 default, the Raw frames' rate
// at raw_divider 1).
inline constexpr double kDeviceOdrHz = 100.0;
// The fitness rule's samples per face (calib::FitnessLimits::min_samples) in Raw frames when
// each frame is the mean of raw_divider samples (0x2200:5): the same time of data.
inline std::uint64_t min_frames_per_face(std::uint64_t min_samples, int raw_divider) {
  const auto n = static_cast<std::uint64_t>(raw_divider < 1 ? 1 : raw_divider);
  return (min_samples + n - 1) / n;
}

class Calibration {
 public:
  // `batch`: one unit of a batch (its messages go to its own log, its state to the board, and
  // the sim rig turns with the others'); nullptr: the one device of a plain run.
  explicit Calibration(const CalibrateOptions& o, BatchLink* batch = nullptr);
  ~Calibration();

  // Runs every step; the exit status of the calibrate command.
  int run();
  // result.json's content (complete once run() returned).
  const nlohmann::json& result() const { return result_; }

 private:
  // A message: stderr, or the unit's calibrate.log in a batch. printf-style.
  void say(const char* format, ...) __attribute__((format(printf, 2, 3)));
  // The unit's line on the batch board (nothing outside a batch).
  void show_state(const std::string& text);
  // The sim rig's table turns: in a batch, waits until every unit still running is here; the
  // time so far goes to timings[step_key], the wait to timings["table_wait_ms"].
  void table_turn(const char* step_key);
  // In a batch: tells the SDO budget this unit's streams now (raw_divider_now_, tilt_on_,
  // accel_on_), or none once its session is over.
  void report_streams(bool in_session);
  int fail(const std::string& step, const std::string& why, int code);
  // The certificate being computed beside the write and commit (cmd_calibrate.cpp): waits for
  // it the first time, puts it into result.json and the log, and returns it.
  const calib::Certificate& certificate();
  // In a batch (o_.quiet): Raw down to 1 Hz once the last face is captured; 0 or the exit status.
  int slow_raw_after_capture();
  // True when Ctrl-C was pressed: the caller fails the step (nothing is written after it).
  bool interrupted() const { return g_calibrate_abort; }
  bool sdo_ok(bool ok, const std::string& step) {
    if (!ok) failure_ = {step, sdo_->failure().text};
    return ok;
  }
  // --- capture (calibration_capture.cpp) ---
  // Captures the six faces once (round 1, 2); 0 or the exit status of the failure. With the sim
  // rig and `rig_temperature_c`, sets the rig's temperature first. `mean_temperature_c`: the
  // device's mean temperature over the faces (none when it has no temperature).
  int capture_round(int round, std::optional<double> rig_temperature_c,
                    std::optional<double>& mean_temperature_c);
  void progress(const CaptureStatus& s, const std::string& target);
  bool capture_until(std::optional<calib::Position> face, int timeout_ms);
  // Receives one frame for up to timeout_ms: a Raw frame is logged, checked and fed to the
  // controller (its status returned). nullopt when none came.
  // `received` (when given) is set when any frame came.
  std::optional<CaptureStatus> pump(int timeout_ms, bool* received = nullptr);
  // The keep-alive when it is due; false (failure_ set) when the session is gone.
  bool keep_alive();
  // Closes the Raw window of the face just finished and checks its report; 1 accepted, 0 refused
  // (the face is discarded and captured again), -1 failed (failure_ set).
  int check_face(calib::Position face);
  // The device's temperature (0x2020:4), none when it reports "not available" or on no answer.
  std::optional<double> read_temperature();
  // A face's name in housing axes (what the operator places) for a face in sensor axes.
  std::string housing_name(calib::Position sensor_face) const;
  void end_session();
  // Adds the wall time since the previous lap to timings_[key] (ms): the overhead split.
  void lap(const char* key);
  // --- verification (calibration_verify.cpp) ---
  enum class FrameWait { kFrame, kTimeout, kFailed };
  // The next frame with CAN-ID `id` on the Raw socket before deadline_ms (calibrate_mono_ms),
  // keeping the session alive: kFrame (in `rx`), kTimeout, or kFailed (keep-alive, failure_ set).
  FrameWait next_frame(std::uint32_t id, std::int64_t deadline_ms, bus::RxFrame& rx);
  // Waits until the device has taken `samples` more samples, counted by the session's Raw
  // frames; false with failure_ set.
  bool wait_samples(int samples);
  // Before the first verification position: snapshots come from the Accel TPDO when it runs
  // (resumed if the bus plan paused it), else over SDO.
  bool start_snapshots();
  // The next independent calibrated reading (0x2020:1..3, a filter window after the previous
  // one) in housing axes (the taught rotation undone), g.
  bool snapshot(Eigen::Vector3d& g_housing);
  // Checks every verification position against `predicted_deg`; 1 all pass, 0 one failed (the
  // results in `out`), -1 failed otherwise (failure_ set).
  int verify_positions(double predicted_deg, std::vector<VerifyResult>& out);
  // report.html and report.svg in --out DIR (nothing without --out).
  void write_report(const std::vector<PositionResidual>& rows);
  // --- the current settings (calibration_current.cpp) ---
  // Step 1's reads that the capture does not need (the parameters and their CRC, compensation,
  // filter): the next one (all that remain with `all`). True when one went or none remains;
  // false on a failed read (failure_ set).
  bool read_current(bool all);
  bool current_read() const { return current_reads_ == kCurrentReads; }
  // --- the record (calibration_record.cpp) ---
  // Writes the traceability record 0x2101:9..15 and result.json's "record"; 0 or the exit
  // status of the failure.
  int write_record(std::optional<double> temperature_c, double residual_rms_mg,
                   const std::vector<PositionResidual>& rows);

  CalibrateOptions o_;
  BatchLink* batch_ = nullptr;
  std::FILE* say_ = stderr;  // where say() writes
  std::mt19937 rng_;
  std::unique_ptr<bus::SocketCan> sdo_bus_, raw_bus_;
  std::unique_ptr<SdoClient> sdo_;
  std::unique_ptr<CaptureController> ctl_;
  // capture.log (--out) and the CRC-32 of its bytes, which the record keeps (0x2101:12): every
  // line of the capture goes through log_line(); seal_capture_log() ends it after the last face.
  void log_line(std::string_view line);
  void seal_capture_log();
  std::ofstream log_;
  std::uint32_t capture_crc_ = 0;
  bool capture_sealed_ = false;
  std::optional<crypto::Secret> secret_;
  std::uint32_t serial_ = 0, token_ = 0;
  RawStream stream_;
  std::array<int, calib::kPositionCount> refusals_{};
  int faces_refused_ = 0;
  std::array<bool, calib::kPositionCount> verified_{};  // faces whose Raw window was accepted
  std::vector<double> face_temperatures_c_;             // of the faces of this round
  bool session_started_ = false;
  std::int64_t last_keepalive_ms_ = 0, last_progress_ms_ = 0;
  // result.json "timings": each step's wall time and, per face, rig move, settling (from the
  // move or prompt to the start of the capture that completed), capture and Raw-window check.
  nlohmann::json timings_ = nlohmann::json::object();
  std::int64_t start_ms_ = 0, lap_ms_ = 0, capture_start_ms_ = 0, rig_ms_ = 0;
  std::uint64_t capture_start_samples_ = 0;
  int round_ = 1;
  int last_progress_step_ = -1;
  // The board line's fields but its percentage, as shown last.
  struct BoardKey {
    int done = -1;
    std::string target;
    std::optional<calib::Position> face;
    bool still = false;
    CaptureState state = CaptureState::kWaiting;
    bool operator==(const BoardKey&) const = default;
  };
  BoardKey last_board_key_;
  int mapping_ = 0;                                         // 0x2103:6
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();  // 0x2103:3..5
  int filter_window_ = 10;                                  // 0x2002
  std::future<calib::Certificate> certifying_;
  std::optional<calib::Certificate> certificate_;
  // The device's settings before the calibration (read_current): 12 + 1 + 7 + 1 reads.
  static constexpr int kCurrentReads = 21;
  int current_reads_ = 0;
  bool current_read_failed_ = false;  // a failed read_current() during the capture
  calib::Params12 old_params_{};
  std::uint32_t crc_before_ = 0;
  std::array<std::int32_t, 7> compensation_{};  // 0x2102:1..7 as the device holds them
  int accel_every_ = 0;      // snapshots: every n-th Accel frame (0: 0x2020 over SDO)
  int raw_divider_now_ = 1;  // 0x2200:5 as last written (after a batch's capture: 100)
  bool tilt_on_ = true, accel_on_ = true;  // 0x2200:6 as last written (a batch pauses both)
  std::int64_t budget_wait_ms_ = 0;        // SDO requests' waits for the batch's budget
  std::pair<std::string, std::string> failure_;
  nlohmann::json result_;
  nlohmann::json placements_ = nlohmann::json::array();
};

// The steady clock in milliseconds.
std::int64_t calibrate_mono_ms();
// Rig angles of the gravity direction g0 tilted by `error_deg` about a random horizontal axis
// (the sim rig's placement error); exactly g0's angles when error_deg is 0.
calib::RigAngles tilted_rig_angles(const Eigen::Vector3d& g0, double error_deg, std::mt19937& rng);

}  // namespace inclino::gateway
