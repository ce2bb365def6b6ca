// The calibration report: per-position residuals before and after, as JSON (result.json) and as
// an HTML page with an inline SVG plot (report.html).
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/capture.hpp"
#include "calib/certificate.hpp"
#include "calib/model.hpp"
#include "calib/placement.hpp"
#include "calib/validate.hpp"

namespace inclino::gateway {

struct PositionResidual {
  calib::Position position;
  std::uint64_t samples = 0;
  std::array<double, 3> before_mg{};  // mean calibrated - expected, per axis, old parameters
  std::array<double, 3> after_mg{};   // the same with the new parameters
  double g_error_before_mg = 0;       // |mean calibrated| - 1 g
  double g_error_after_mg = 0;
};

// Residuals of every captured position with the old and the new X.
std::vector<PositionResidual> residuals(const calib::Capture& capture,
                                        const calib::Matrix43& before,
                                        const calib::Matrix43& after);
// The residuals as JSON rows.
nlohmann::json residuals_json(const std::vector<PositionResidual>& rows);
// The placement estimate per axis pair as JSON: [{"pair", "angle_deg", "noise_deg",
// "mean_error_mrad", "g_diff_mg", "g_diff_sigma_mg", "likelier_face"}] (null when not estimated).
nlohmann::json placement_json(const calib::Placement& placement);
// The accuracy certificate as JSON (null when not valid).
nlohmann::json certificate_json(const calib::Certificate& certificate);
// One line per pair and one for the certificate, for the terminal.
std::string placement_text(const calib::Placement& placement, double max_placement_deg);
// {"fit": ..., "reasons": [{"reason", "detail"}, ...]} of a fitness verdict.
nlohmann::json verdict_json(const calib::Verdict& verdict);
// "\n  - reason: detail" for each finding of a verdict.
std::string verdict_text(const calib::Verdict& verdict);
std::string certificate_text(const calib::Certificate& certificate);
// A self-contained HTML page: summary table and an SVG bar chart of the residuals per position
// and axis, before and after (each panel on its own scale), the placement per axis pair and the
// certificate (from result["placement"] and result["certificate"] when present).
std::string report_html(const nlohmann::json& result, const std::vector<PositionResidual>& rows);

}  // namespace inclino::gateway
