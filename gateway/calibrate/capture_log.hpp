// Reading a calibration session's capture log (candump format, as `calibrate --out` keeps it)
// for `inclino-gateway solve --log`: the Raw frames of one node go through the same
// CaptureController as in the live run, so the same frames give the same capture.
#pragma once

#include <istream>
#include <string_view>

#include "gateway/calibrate/capture_controller.hpp"
#include "gateway/calibrate/capture_csv.hpp"

namespace inclino::gateway {

// The capture log's first line: the rate of its Raw frames, Hz.
inline constexpr std::string_view kCaptureLogRatePrefix = "# raw_hz ";

// Reads the log; `node` 0 takes the node of the first Raw frame. Lines that are not candump
// lines are an error naming the line; frames of other nodes or kinds, and Raw frames failing
// their CRC, are skipped; a `# discard FACE: why` line (the live run refused that face's Raw
// window) discards the face as the live run did; a `# raw_hz R` line before the first frame is
// the Raw frames' rate (a batch's divider) and replaces settings.odr_hz.
CsvResult read_capture_log(std::istream& in, int node, const CaptureSettings& settings);

}  // namespace inclino::gateway
