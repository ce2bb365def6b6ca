#include "gateway/report/report.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>

#include "calib/positions.hpp"

namespace inclino::gateway {

std::vector<PositionResidual> residuals(const calib::Capture& capture,
                                        const calib::Matrix43& before,
                                        const calib::Matrix43& after) {
  std::vector<PositionResidual> rows;
  for (const auto p : calib::kAllPositions) {
    const auto& acc = capture.at(p).acc;
    if (acc.count() == 0) continue;
    PositionResidual r;
    r.position = p;
    r.samples = acc.count();
    const Eigen::Vector3d raw = acc.mean_raw_lsb();
    const Eigen::Vector3d target = calib::position_target_g(p);
    const Eigen::Vector3d b = calib::apply(before, raw), a = calib::apply(after, raw);
    for (int i = 0; i < 3; ++i) {
      r.before_mg[static_cast<std::size_t>(i)] = (b[i] - target[i]) * 1000.0;
      r.after_mg[static_cast<std::size_t>(i)] = (a[i] - target[i]) * 1000.0;
    }
    r.g_error_before_mg = (b.norm() - 1.0) * 1000.0;
    r.g_error_after_mg = (a.norm() - 1.0) * 1000.0;
    rows.push_back(r);
  }
  return rows;
}

nlohmann::json residuals_json(const std::vector<PositionResidual>& rows) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& r : rows) {
    j.push_back({{"position", calib::position_name(r.position)},
                 {"samples", r.samples},
                 {"residual_before_mg", r.before_mg},
                 {"residual_after_mg", r.after_mg},
                 {"g_error_before_mg", r.g_error_before_mg},
                 {"g_error_after_mg", r.g_error_after_mg}});
  }
  return j;
}

nlohmann::json placement_json(const calib::Placement& placement) {
  if (!placement.estimated) return nullptr;
  nlohmann::json j = nlohmann::json::array();
  for (const calib::PairPlacement& pp : placement.pairs) {
    const Eigen::Vector3d m = 1000.0 * pp.mean_error_g;
    j.push_back({{"pair", calib::pair_name(pp.axis)},
                 {"angle_deg", pp.angle_deg},
                 {"noise_deg", pp.noise_deg},
                 {"mean_error_mrad", {m.x(), m.y(), m.z()}},
                 {"g_diff_mg", pp.g_diff_mg},
                 {"g_diff_sigma_mg", pp.g_diff_sigma_mg},
                 {"likelier_face", pp.likelier_face
                                       ? nlohmann::json(calib::position_name(*pp.likelier_face))
                                       : nlohmann::json(nullptr)}});
  }
  return j;
}

nlohmann::json certificate_json(const calib::Certificate& c) {
  if (!c.valid) return nullptr;
  return {{"sigma_deg", c.sigma_deg},
          {"p95_deg", c.p95_deg},
          {"p95_low_deg", c.p95_low_deg},
          {"p95_high_deg", c.p95_high_deg},
          {"noise_sigma_deg", c.noise_sigma_deg},
          {"noise_p95_deg", c.noise_p95_deg},
          {"fixture_tolerance_deg", c.fixture_tolerance_deg}};
}

nlohmann::json verdict_json(const calib::Verdict& verdict) {
  nlohmann::json reasons = nlohmann::json::array();
  for (const auto& f : verdict.findings)
    reasons.push_back({{"reason", calib::reason_text(f.reason)}, {"detail", f.detail}});
  return {{"fit", verdict.fit()}, {"reasons", reasons}};
}

std::string verdict_text(const calib::Verdict& verdict) {
  std::string why;
  for (const auto& f : verdict.findings)
    why += "\n  - " + std::string(calib::reason_text(f.reason)) + ": " + f.detail;
  return why;
}

std::string placement_text(const calib::Placement& placement, double max_placement_deg) {
  if (!placement.estimated) return "Placement: not estimated (needs all six faces, solved)\n";
  std::string s;
  for (const calib::PairPlacement& pp : placement.pairs)
    s += fmt::format(
        "Placement {}: {:.3f} deg (+-{:.3f}, limit {:g}), |g| down-up {:+.3f} mg "
        "(+-{:.3f}){}\n",
        calib::pair_name(pp.axis), pp.angle_deg, pp.noise_deg, max_placement_deg, pp.g_diff_mg,
        pp.g_diff_sigma_mg,
        pp.likelier_face ? ", likelier " + std::string(calib::position_name(*pp.likelier_face))
                         : std::string());
  return s;
}

std::string certificate_text(const calib::Certificate& c) {
  if (!c.valid) return "Certificate: none (not solved with all six faces)\n";
  return fmt::format(
      "Certificate (|pitch|, |roll| <= 80 deg): 1 sigma {:.4f} deg, p95 {:.4f} deg (90 % of "
      "calibrations like this one: {:.4f}..{:.4f} deg); capture noise alone {:.4f} / {:.4f} deg; "
      "declared fixture tolerance {:g} deg\n",
      c.sigma_deg, c.p95_deg, c.p95_low_deg, c.p95_high_deg, c.noise_sigma_deg, c.noise_p95_deg,
      c.fixture_tolerance_deg);
}

namespace {

// One panel: grouped bars (x, y, z) per position, symmetric scale around zero.
std::string panel(const std::vector<PositionResidual>& rows, bool after, double x0, double y0,
                  double w, double h, const std::string& title) {
  double max_mg = 0;
  for (const auto& r : rows)
    for (double v : after ? r.after_mg : r.before_mg) max_mg = std::max(max_mg, std::fabs(v));
  if (max_mg <= 0) max_mg = 1;
  // A round full scale: 1, 2 or 5 times a power of ten.
  const double p10 = std::pow(10.0, std::floor(std::log10(max_mg)));
  double scale = p10;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p10 >= max_mg) {
      scale = m * p10;
      break;
    }
  std::string s = fmt::format(
      "<g><text x='{}' y='{}' font-size='14' font-weight='bold'>{}</text>"
      "<line x1='{}' y1='{}' x2='{}' y2='{}' stroke='#444'/>"
      "<text x='{}' y='{}' font-size='10' text-anchor='end'>+{:g} mg</text>"
      "<text x='{}' y='{}' font-size='10' text-anchor='end'>-{:g} mg</text>"
      "<text x='{}' y='{}' font-size='10' text-anchor='end'>0</text>",
      x0, y0 - 8, title, x0, y0 + h / 2, x0 + w, y0 + h / 2, x0 - 4, y0 + 10, scale, x0 - 4, y0 + h,
      scale, x0 - 4, y0 + h / 2 + 4);
  static const char* kColors[] = {"#d62728", "#2ca02c", "#1f77b4"};
  const double group = w / std::max<std::size_t>(rows.size(), 1);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& v = after ? rows[i].after_mg : rows[i].before_mg;
    for (int a = 0; a < 3; ++a) {
      const double val = v[static_cast<std::size_t>(a)];
      const double bh = std::fabs(val) / scale * (h / 2);
      const double bx = x0 + group * static_cast<double>(i) + group * (0.15 + 0.23 * a);
      const double by = val >= 0 ? y0 + h / 2 - bh : y0 + h / 2;
      s += fmt::format(
          "<rect x='{:.1f}' y='{:.1f}' width='{:.1f}' height='{:.1f}' fill='{}'>"
          "<title>{} {}: {:.3f} mg</title></rect>",
          bx, by, group * 0.2, std::max(bh, 0.5), kColors[a],
          calib::position_name(rows[i].position), "xyz"[a], val);
    }
    s += fmt::format("<text x='{:.1f}' y='{}' font-size='11' text-anchor='middle'>{}</text>",
                     x0 + group * (static_cast<double>(i) + 0.5), y0 + h + 14,
                     calib::position_name(rows[i].position));
  }
  return s + "</g>";
}

}  // namespace

std::string report_html(const nlohmann::json& result, const std::vector<PositionResidual>& rows) {
  std::string svg =
      "<svg xmlns='http://www.w3.org/2000/svg' width='760' height='420' font-family='sans-serif'>"
      "<rect width='760' height='420' fill='white'/>";
  svg += panel(rows, false, 60, 40, 660, 140,
               "Residual per position and axis, before (old parameters)");
  svg += panel(rows, true, 60, 240, 660, 140, "After (new parameters)");
  svg +=
      "<g font-size='11'><rect x='560' y='398' width='10' height='10' fill='#d62728'/>"
      "<text x='574' y='407'>x</text><rect x='600' y='398' width='10' height='10' "
      "fill='#2ca02c'/><text x='614' y='407'>y</text><rect x='640' y='398' width='10' "
      "height='10' fill='#1f77b4'/><text x='654' y='407'>z</text></g></svg>";
  std::string table =
      "<table border='1' cellpadding='4' cellspacing='0'><tr><th>position</th><th>samples</th>"
      "<th>residual before (x, y, z) mg</th><th>residual after (x, y, z) mg</th>"
      "<th>|g| error before mg</th><th>|g| error after mg</th></tr>";
  for (const auto& r : rows) {
    table += fmt::format(
        "<tr><td>{}</td><td>{}</td><td>{:.2f}, {:.2f}, {:.2f}</td><td>{:.3f}, {:.3f}, {:.3f}</td>"
        "<td>{:.2f}</td><td>{:.3f}</td></tr>",
        calib::position_name(r.position), r.samples, r.before_mg[0], r.before_mg[1], r.before_mg[2],
        r.after_mg[0], r.after_mg[1], r.after_mg[2], r.g_error_before_mg, r.g_error_after_mg);
  }
  table += "</table>";
  if (result.contains("placement") && result["placement"].is_array()) {
    table +=
        "<h2>Placement per axis pair</h2><table border='1' cellpadding='4' cellspacing='0'><tr>"
        "<th>pair</th><th>estimate deg</th><th>noise deg</th><th>|g| down &minus; up mg</th>"
        "<th>likelier face</th></tr>";
    for (const auto& p : result["placement"])
      table += fmt::format(
          "<tr><td>{}</td><td>{:.3f}</td><td>{:.3f}</td><td>{:+.3f} &plusmn; {:.3f}</td><td>{}</td>"
          "</tr>",
          p.value("pair", ""), p.value("angle_deg", 0.0), p.value("noise_deg", 0.0),
          p.value("g_diff_mg", 0.0), p.value("g_diff_sigma_mg", 0.0),
          p["likelier_face"].is_string() ? p["likelier_face"].get<std::string>() : "-");
    table += "</table>";
  }
  if (result.contains("certificate") && result["certificate"].is_object()) {
    const auto& c = result["certificate"];
    table += fmt::format(
        "<h2>Accuracy certificate</h2><p>Tilt error over |pitch|, |roll| &le; 80&deg;: "
        "1&sigma; {:.4f}&deg;, 95&nbsp;% bound {:.4f}&deg; (90&nbsp;% of calibrations like this "
        "one: {:.4f}&ndash;{:.4f}&deg;), declared fixture tolerance {:g}&deg;.</p>",
        c.value("sigma_deg", 0.0), c.value("p95_deg", 0.0), c.value("p95_low_deg", 0.0),
        c.value("p95_high_deg", 0.0), c.value("fixture_tolerance_deg", 0.0));
  }
  if (result.contains("verification") && result["verification"].is_array() &&
      !result["verification"].empty()) {
    table +=
        "<h2>Verification positions</h2><table border='1' cellpadding='4' cellspacing='0'><tr>"
        "<th>position pitch, roll deg</th><th>reads pitch, roll deg</th><th>error deg</th>"
        "<th>limit deg</th><th>verdict</th></tr>";
    for (const auto& v : result["verification"])
      table += fmt::format(
          "<tr><td>{:.2f}, {:.2f}</td><td>{:.3f}, {:.3f}</td><td>{:.3f}</td><td>{:.3f}</td>"
          "<td>{}</td></tr>",
          v.value("pitch_deg", 0.0), v.value("roll_deg", 0.0), v.value("measured_pitch_deg", 0.0),
          v.value("measured_roll_deg", 0.0), v.value("error_deg", 0.0), v.value("limit_deg", 0.0),
          v.value("pass", false) ? "pass" : "FAIL");
    table += "</table>";
  }
  return fmt::format(
      "<!doctype html><html><head><meta charset='utf-8'><title>inclino calibration, node {}"
      "</title></head><body style='font-family:sans-serif'><h1>inclino calibration report</h1>"
      "<p>Node {} &middot; serial {} &middot; {}</p>{}<h2>Residuals</h2>"
      "{}<h2>Result</h2><pre>{}</pre></body></html>\n",
      result.value("node", 0), result.value("node", 0),
      result.contains("identity") ? result["identity"].value("serial", 0u) : 0u,
      result.value("ok", false)
          ? fmt::format("accepted and stored, CRC-32 0x{:08X}", result.value("crc32", 0u))
          : std::string("refused: nothing stored"),
      svg, table, result.dump(2));
}

}  // namespace inclino::gateway
