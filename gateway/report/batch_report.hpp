// The end-of-line batch report (docs/batch.md): from the per-unit results of one batch
// calibration (each unit's result.json and report.svg, gateway/cli/cmd_calibrate.cpp and report.cpp)
// three texts for --out: batch.json, a JUnit XML with one test case per unit (the schema
// Jenkins, GitLab and junitparser read) and an HTML summary with every unit's plot inline.
// Pure functions: no I/O, no clock; the caller gives the times and writes the files.
//
// Outcome of a unit (unit_outcome): passed (result "ok"), refused (JUnit <failure>: the unit was
// judged and refused, or the device refused a step: exit status 1 of calibrate) or error (JUnit
// <error>: no verdict: the unit did not answer, the bus or the station failed, interrupted: exit
// status 3, 4 or 130), decided from the exit status when given, else from "failed_step", and
// from "error", as docs/batch.md tabulates.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace inclino::gateway {

// The file names in --out.
inline constexpr const char* kBatchJsonFile = "batch.json";
inline constexpr const char* kBatchJunitFile = "batch-junit.xml";
inline constexpr const char* kBatchHtmlFile = "batch.html";

struct BatchUnit {
  BatchUnit() = default;
  BatchUnit(int node_id, nlohmann::json unit_result, std::string svg = {},
            std::optional<int> status = std::nullopt, std::string folder = {})
      : node(node_id),
        result(std::move(unit_result)),
        report_svg(std::move(svg)),
        exit_status(status),
        dir(std::move(folder)) {}

  int node = 0;
  nlohmann::json result;           // the unit's result.json (a failed unit's partial one too)
  std::string report_svg;          // its report.svg (report.cpp); empty when the unit has none
  std::optional<int> exit_status;  // its Calibration::run() status, when known
  std::string dir;                 // its folder in --out ("node-10"), when known
};

struct BatchInfo {
  std::string station;  // the station (fixture) name
  std::string operator_name;
  std::string gateway_version;  // e.g. "inclino-gateway 0.1.0"
  std::string hostname;         // the JUnit suite's hostname; empty: the station
  double started_at_s = 0;      // Unix time, s
  double finished_at_s = 0;
  nlohmann::json options = nlohmann::json::object();  // the calibrate options, name -> value
};

enum class UnitOutcome { kPassed, kRefused, kError };

// A unit's key figures, read from its result (absent ones empty).
struct UnitSummary {
  int node = 0;
  std::optional<std::uint32_t> serial;
  UnitOutcome outcome = UnitOutcome::kError;
  std::string failed_step, error;
  std::optional<double> certificate_p95_deg, certificate_p95_high_deg;
  std::optional<double> max_verification_error_deg;  // largest of result["verification"]
  std::optional<std::uint32_t> crc32;                // the stored calibration's (passed units)
  std::string capture_crc_hex;  // the record's CRC-32 of capture.log ("0x..."), "" without one
  double duration_s = 0;  // "duration_s", else timings "total_ms", else the sum of the steps' ms
};

// "passed", "refused" or "error".
const char* outcome_name(UnitOutcome outcome);
// The outcome of one result.json (see the top of this file); with the unit's exit status, that
// decides (0 passed, 1 refused, else error) but for a unit that stopped answering (an error).
UnitOutcome unit_outcome(const nlohmann::json& result,
                         std::optional<int> exit_status = std::nullopt);
// The key figures of a unit (node from BatchUnit::node).
UnitSummary summarize(const BatchUnit& unit);
// batch.json: the batch's info, counts, and per unit (by node) its key figures and full result.
std::string batch_json(const BatchInfo& info, const std::vector<BatchUnit>& units);
// The JUnit XML: one <testsuite>, one <testcase> per unit (by node).
std::string batch_junit_xml(const BatchInfo& info, const std::vector<BatchUnit>& units);
// The HTML summary: one self-contained page, no external resources.
std::string batch_html(const BatchInfo& info, const std::vector<BatchUnit>& units);

// Text for XML 1.0 content and attributes: & < > " ' escaped, tab, LF and CR as character
// references, other control characters, U+FFFE/U+FFFF and invalid UTF-8 as U+FFFD.
std::string xml_escape(std::string_view text);
// The same for HTML (' as &#39;).
std::string html_escape(std::string_view text);

}  // namespace inclino::gateway
