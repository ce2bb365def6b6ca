#include "gateway/report/batch_report.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include "protocol/utc_time.hpp"

namespace inclino::gateway {

namespace {

// ---- reading a result.json that may be partial or hand-made ----

std::optional<double> number_at(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return std::nullopt;
  return j[key].get<double>();
}

std::optional<std::uint32_t> u32_at(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_number_integer()) return std::nullopt;
  // A parsed result holds unsigned integers, one built in memory signed ones: both are read.
  const auto& v = j[key];
  const bool fits = v.is_number_unsigned()
                        ? v.get<std::uint64_t>() <= 0xFFFFFFFFu
                        : v.get<std::int64_t>() >= 0 && v.get<std::int64_t>() <= 0xFFFFFFFF;
  if (!fits) return std::nullopt;
  return static_cast<std::uint32_t>(v.get<std::uint64_t>());
}

std::string string_at(const nlohmann::json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j[key].is_string()) return {};
  return j[key].get<std::string>();
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

// The steps calibrate ends with exit status 4 or 3 (cmd_calibrate.cpp): no verdict on the unit.
bool is_error_step(std::string_view step) {
  static constexpr std::array<std::string_view, 10> kExact{
      "prepare",     "read secret",     "open bus",      "find node",         "identity",
      "read filter", "read parameters", "read mounting", "read compensation", "write"};
  static constexpr std::array<std::string_view, 2> kPrefix{"start session", "rig "};
  return std::find(kExact.begin(), kExact.end(), step) != kExact.end() ||
         std::any_of(kPrefix.begin(), kPrefix.end(),
                     [&](std::string_view p) { return starts_with(step, p); });
}

// The steps it ends with exit status 1: the unit was judged, or the device refused.
bool is_refusal_step(std::string_view step) {
  static constexpr std::array<std::string_view, 11> kExact{"unlock",
                                                           "fitness",
                                                           "fitness at the second temperature",
                                                           "second temperature",
                                                           "temperature fit",
                                                           "commit",
                                                           "verify",
                                                           "write compensation",
                                                           "write certificate",
                                                           "write record",
                                                           "store"};
  static constexpr std::array<std::string_view, 3> kPrefix{"capture", "close the Raw window",
                                                           "read the Raw window"};
  return std::find(kExact.begin(), kExact.end(), step) != kExact.end() ||
         std::any_of(kPrefix.begin(), kPrefix.end(),
                     [&](std::string_view p) { return starts_with(step, p); });
}

// Errors whatever the step: the unit or the bus stopped answering, or the run was interrupted.
bool is_error_text(std::string_view error) {
  static constexpr std::array<std::string_view, 5> kMarks{"interrupted (Ctrl-C)", "no SDO response",
                                                          "no answer", "send failed",
                                                          "two nodes answer as node"};
  return std::any_of(kMarks.begin(), kMarks.end(),
                     [&](std::string_view m) { return error.find(m) != std::string_view::npos; });
}

// ---- escaping ----

constexpr char32_t kReplacement = 0xFFFD;

// Decodes one UTF-8 sequence at s[i] (strict: no overlong forms, surrogates or > U+10FFFF);
// an invalid byte reads as U+FFFD and is skipped alone.
char32_t next_code_point(std::string_view s, std::size_t& i) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  int extra = 0;
  char32_t cp = 0, min = 0;
  if (b0 < 0x80) {
    ++i;
    return b0;
  } else if ((b0 & 0xE0) == 0xC0) {
    extra = 1, cp = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    extra = 2, cp = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    extra = 3, cp = b0 & 0x07, min = 0x10000;
  } else {
    ++i;
    return kReplacement;
  }
  for (int k = 1; k <= extra; ++k) {
    const std::size_t at = i + static_cast<std::size_t>(k);
    if (at >= s.size() || (static_cast<unsigned char>(s[at]) & 0xC0) != 0x80) {
      ++i;
      return kReplacement;
    }
    cp = (cp << 6) | (static_cast<unsigned char>(s[at]) & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
    ++i;
    return kReplacement;
  }
  i += static_cast<std::size_t>(extra) + 1;
  return cp;
}

void append_utf8(std::string& out, char32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

std::string escape(std::string_view text, const char* apostrophe) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const char32_t cp = next_code_point(text, i);
    switch (cp) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += apostrophe;
        break;
      case '\t':
        out += "&#9;";
        break;
      case '\n':
        out += "&#10;";
        break;
      case '\r':
        out += "&#13;";
        break;
      default:
        append_utf8(out, cp < 0x20 || cp == 0xFFFE || cp == 0xFFFF ? kReplacement : cp);
    }
  }
  return out;
}

// Whitespace runs (the verdict's "\n  - " lists) as one space: a one-line message.
std::string one_line(std::string_view s) {
  std::string out;
  bool space = false;
  for (const char c : s) {
    if (c == ' ' || c == '\n' || c == '\r' || c == '\t') {
      space = true;
      continue;
    }
    if (space && !out.empty()) out += ' ';
    space = false;
    out += c;
  }
  return out;
}

std::string crc_hex(std::uint32_t crc) {
  return fmt::format("0x{:08X}", crc);
}

// The units' summaries, by node (stable: equal nodes keep the caller's order), with their units.
std::vector<std::pair<UnitSummary, const BatchUnit*>> by_node(const std::vector<BatchUnit>& units) {
  std::vector<std::pair<UnitSummary, const BatchUnit*>> rows;
  for (const auto& u : units) rows.emplace_back(summarize(u), &u);
  std::stable_sort(rows.begin(), rows.end(),
                   [](const auto& a, const auto& b) { return a.first.node < b.first.node; });
  return rows;
}

struct Counts {
  int units = 0, passed = 0, refused = 0, errors = 0;
};

Counts count(const std::vector<std::pair<UnitSummary, const BatchUnit*>>& rows) {
  Counts c;
  for (const auto& [s, u] : rows) {
    ++c.units;
    if (s.outcome == UnitOutcome::kPassed) ++c.passed;
    if (s.outcome == UnitOutcome::kRefused) ++c.refused;
    if (s.outcome == UnitOutcome::kError) ++c.errors;
  }
  return c;
}

// The batch's wall time: the units ran together, so their durations do not add up to it.
double batch_seconds(const BatchInfo& info) {
  return std::max(0.0, info.finished_at_s - info.started_at_s);
}

std::string serial_text(const UnitSummary& s) {
  return s.serial ? std::to_string(*s.serial) : std::string("unknown");
}

// One line for the terminal, <system-out> and the HTML table's title.
std::string summary_line(const UnitSummary& s) {
  std::string line = fmt::format("node {}, serial {}: ", s.node, serial_text(s));
  if (s.outcome == UnitOutcome::kPassed)
    line += "stored" + (s.crc32 ? ", CRC-32 " + crc_hex(*s.crc32) : std::string());
  else if (s.outcome == UnitOutcome::kRefused)
    line += "refused at " + s.failed_step + ": " + one_line(s.error);
  else
    line += "no verdict, error at " + (s.failed_step.empty() ? "?" : s.failed_step) + ": " +
            one_line(s.error);
  if (s.certificate_p95_deg)
    line += fmt::format("; certificate p95 {:.4f} deg", *s.certificate_p95_deg);
  if (s.max_verification_error_deg)
    line += fmt::format("; largest verification error {:.4f} deg", *s.max_verification_error_deg);
  return line + fmt::format("; {:.3f} s", s.duration_s);
}

std::string option_text(const nlohmann::json& v) {
  return v.is_string() ? v.get<std::string>()
                       : v.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string xml_property(std::string_view name, std::string_view value, const char* indent) {
  return fmt::format("{}<property name=\"{}\" value=\"{}\"/>\n", indent, xml_escape(name),
                     xml_escape(value));
}

// The inline plot: report.svg as report.cpp writes it (an <svg> element, no script); anything
// else is not embedded.
bool embeddable_svg(std::string_view svg) {
  while (!svg.empty() && std::isspace(static_cast<unsigned char>(svg.back()))) svg.remove_suffix(1);
  while (!svg.empty() && std::isspace(static_cast<unsigned char>(svg.front())))
    svg.remove_prefix(1);
  if (!starts_with(svg, "<svg") || svg.size() < 10 || svg.substr(svg.size() - 6) != "</svg>")
    return false;
  std::string lower(svg);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return lower.find("<script") == std::string::npos &&
         lower.find("<foreignobject") == std::string::npos;
}

// Unix time as ISO 8601 in UTC without a zone, "YYYY-MM-DDThh:mm:ss" (JUnit's timestamp): the
// whole second at or before `unix_s`.
std::string utc_text(double unix_s) {
  return protocol::iso8601_utc(static_cast<std::int64_t>(std::floor(unix_s)));
}

}  // namespace

const char* outcome_name(UnitOutcome outcome) {
  switch (outcome) {
    case UnitOutcome::kPassed:
      return "passed";
    case UnitOutcome::kRefused:
      return "refused";
    case UnitOutcome::kError:
      return "error";
  }
  return "error";
}

UnitOutcome unit_outcome(const nlohmann::json& result, std::optional<int> exit_status) {
  const bool ok =
      result.is_object() && result.value("ok", false) == true && !result.contains("failed_step");
  if (ok && exit_status.value_or(0) == 0) return UnitOutcome::kPassed;
  const std::string step = string_at(result, "failed_step");
  const std::string error = string_at(result, "error");
  if (ok || is_error_text(error)) return UnitOutcome::kError;  // ok with a failing status: error
  if (exit_status) return *exit_status == 1 ? UnitOutcome::kRefused : UnitOutcome::kError;
  if (is_error_step(step)) return UnitOutcome::kError;
  if (step == "verify positions") {
    // Refused when a position was measured over its limit; else no reading came (exit 4).
    const bool over = result.contains("verification") && result["verification"].is_array() &&
                      std::any_of(result["verification"].begin(), result["verification"].end(),
                                  [](const nlohmann::json& v) {
                                    return v.is_object() && v.value("pass", true) == false;
                                  });
    return over ? UnitOutcome::kRefused : UnitOutcome::kError;
  }
  return is_refusal_step(step) ? UnitOutcome::kRefused : UnitOutcome::kError;
}

UnitSummary summarize(const BatchUnit& unit) {
  const nlohmann::json& r = unit.result;
  UnitSummary s;
  s.node = unit.node;
  s.outcome = unit_outcome(r, unit.exit_status);
  s.failed_step = string_at(r, "failed_step");
  s.error = string_at(r, "error");
  if (r.is_object() && r.contains("identity")) s.serial = u32_at(r["identity"], "serial");
  if (r.is_object() && r.contains("certificate")) {
    s.certificate_p95_deg = number_at(r["certificate"], "p95_deg");
    s.certificate_p95_high_deg = number_at(r["certificate"], "p95_high_deg");
  }
  if (r.is_object() && r.contains("verification") && r["verification"].is_array())
    for (const auto& v : r["verification"])
      if (const auto e = number_at(v, "error_deg"))
        s.max_verification_error_deg = std::max(s.max_verification_error_deg.value_or(*e), *e);
  s.crc32 = u32_at(r, "crc32");
  if (r.is_object() && r.contains("record"))
    s.capture_crc_hex = string_at(r["record"], "capture_crc");
  if (const auto d = number_at(r, "duration_s")) {
    s.duration_s = *d;
  } else if (r.is_object() && r.contains("timings") && r["timings"].is_object()) {
    const auto& t = r["timings"];
    if (const auto total = number_at(t, "total_ms")) {
      s.duration_s = *total / 1000.0;
    } else {
      double ms = 0;
      for (const auto& [key, v] : t.items())
        if (v.is_number() && key.size() > 3 && key.substr(key.size() - 3) == "_ms")
          ms += v.get<double>();
      s.duration_s = ms / 1000.0;
    }
  }
  return s;
}

std::string batch_json(const BatchInfo& info, const std::vector<BatchUnit>& units) {
  const auto rows = by_node(units);
  const Counts c = count(rows);
  auto opt = [](const auto& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [s, u] : rows) {
    list.push_back(
        {{"node", s.node},
         {"serial", opt(s.serial)},
         {"ok", s.outcome == UnitOutcome::kPassed},
         {"outcome", outcome_name(s.outcome)},
         {"failed_step",
          s.failed_step.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.failed_step)},
         {"error", s.error.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.error)},
         {"certificate_p95_deg", opt(s.certificate_p95_deg)},
         {"certificate_p95_high_deg", opt(s.certificate_p95_high_deg)},
         {"max_verification_error_deg", opt(s.max_verification_error_deg)},
         {"crc32", opt(s.crc32)},
         {"crc32_hex", s.crc32 ? nlohmann::json(crc_hex(*s.crc32)) : nullptr},
         {"capture_crc_hex",
          s.capture_crc_hex.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.capture_crc_hex)},
         {"duration_s", s.duration_s},
         {"result", u->result}});
    if (u->exit_status) list.back()["exit_status"] = *u->exit_status;
    if (!u->dir.empty()) list.back()["dir"] = u->dir;
  }
  const nlohmann::json j = {{"type", "batch"},
                            {"format", 1},
                            {"station", info.station},
                            {"operator", info.operator_name},
                            {"gateway_version", info.gateway_version},
                            {"hostname", info.hostname.empty() ? info.station : info.hostname},
                            {"started_at_s", info.started_at_s},
                            {"finished_at_s", info.finished_at_s},
                            {"started_at", utc_text(info.started_at_s) + "Z"},
                            {"finished_at", utc_text(info.finished_at_s) + "Z"},
                            {"duration_s", batch_seconds(info)},
                            {"options", info.options},
                            {"ok", c.units > 0 && c.passed == c.units},
                            {"passed", c.passed},  // = counts.passed, counts.failed
                            {"failed", c.refused + c.errors},
                            {"counts",
                             {{"units", c.units},
                              {"passed", c.passed},
                              {"failed", c.refused + c.errors},
                              {"refused", c.refused},
                              {"errors", c.errors}}},
                            {"units", list}};
  return j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string batch_junit_xml(const BatchInfo& info, const std::vector<BatchUnit>& units) {
  const auto rows = by_node(units);
  const Counts c = count(rows);
  const std::string time = fmt::format("{:.3f}", batch_seconds(info));
  const std::string suite_name =
      "inclino calibration" + (info.station.empty() ? std::string() : " at " + info.station);
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += fmt::format(
      "<testsuites name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" time=\"{}\">\n",
      xml_escape(suite_name), c.units, c.refused, c.errors, time);
  x += fmt::format(
      "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{}\" errors=\"{}\" skipped=\"0\" "
      "time=\"{}\" timestamp=\"{}\" hostname=\"{}\" id=\"0\" package=\"inclino\">\n",
      xml_escape(suite_name), c.units, c.refused, c.errors, time, utc_text(info.started_at_s),
      xml_escape(info.hostname.empty() ? info.station : info.hostname));
  x += "    <properties>\n";
  const char* in = "      ";
  x += xml_property("station", info.station, in);
  x += xml_property("operator", info.operator_name, in);
  x += xml_property("gateway_version", info.gateway_version, in);
  x += xml_property("started_at_s", fmt::format("{:.3f}", info.started_at_s), in);
  x += xml_property("finished_at_s", fmt::format("{:.3f}", info.finished_at_s), in);
  if (info.options.is_object())
    for (const auto& [key, v] : info.options.items())
      x += xml_property("option." + key, option_text(v), in);
  x += "    </properties>\n";
  for (const auto& [s, u] : rows) {
    x += fmt::format(
        "    <testcase classname=\"inclino.calibrate\" name=\"node {} serial {}\" "
        "time=\"{:.3f}\">\n",
        s.node, serial_text(s), s.duration_s);
    const char* pin = "        ";
    x += "      <properties>\n";
    x += xml_property("node", std::to_string(s.node), pin);
    if (s.serial) x += xml_property("serial", std::to_string(*s.serial), pin);
    x += xml_property("outcome", outcome_name(s.outcome), pin);
    if (s.crc32) x += xml_property("crc32", crc_hex(*s.crc32), pin);
    if (!s.capture_crc_hex.empty()) x += xml_property("capture_crc", s.capture_crc_hex, pin);
    if (s.certificate_p95_deg)
      x += xml_property("certificate_p95_deg", fmt::format("{:.6f}", *s.certificate_p95_deg), pin);
    if (s.certificate_p95_high_deg)
      x += xml_property("certificate_p95_high_deg",
                        fmt::format("{:.6f}", *s.certificate_p95_high_deg), pin);
    if (s.max_verification_error_deg)
      x += xml_property("max_verification_error_deg",
                        fmt::format("{:.6f}", *s.max_verification_error_deg), pin);
    x += "      </properties>\n";
    if (s.outcome != UnitOutcome::kPassed) {
      const char* tag = s.outcome == UnitOutcome::kRefused ? "failure" : "error";
      const std::string step = s.failed_step.empty() ? "unknown" : s.failed_step;
      x += fmt::format("      <{} message=\"{}\" type=\"{}\">{}</{}>\n", tag,
                       xml_escape(step + ": " + one_line(s.error)), xml_escape(step),
                       xml_escape(s.error), tag);
    }
    x += "      <system-out>" + xml_escape(summary_line(s)) + "</system-out>\n";
    x += "    </testcase>\n";
  }
  return x + "  </testsuite>\n</testsuites>\n";
}

std::string batch_html(const BatchInfo& info, const std::vector<BatchUnit>& units) {
  const auto rows = by_node(units);
  const Counts c = count(rows);
  auto opt = [](const std::optional<double>& v, const char* fmt_text) {
    return v ? fmt::format(fmt::runtime(fmt_text), *v) : std::string("&ndash;");
  };
  std::string h = fmt::format(
      "<!doctype html><html><head><meta charset='utf-8'><title>inclino batch calibration, {}"
      "</title><style>body{{font-family:sans-serif}} td,th{{padding:4px 8px}} "
      ".passed{{background:#d9f2d9}} .refused{{background:#f8d7d7}} .error{{background:#fde9c4}}"
      "</style></head><body><h1>inclino batch calibration</h1>"
      "<p>Station {} &middot; operator {} &middot; {} &middot; started {} UTC &middot; "
      "{:.1f} s</p><p><b>{} units: {} passed, {} refused, {} errors</b></p>",
      html_escape(info.station), html_escape(info.station), html_escape(info.operator_name),
      html_escape(info.gateway_version), utc_text(info.started_at_s), batch_seconds(info), c.units,
      c.passed, c.refused, c.errors);
  h += "<table border='1' cellspacing='0'><tr><th>node</th><th>serial</th><th>verdict</th>"
       "<th>certificate p95 deg</th><th>largest verification error deg</th><th>CRC-32</th>"
       "<th>duration s</th><th>reason</th></tr>";
  for (const auto& [s, u] : rows) {
    const char* name = outcome_name(s.outcome);
    const std::string verdict = s.outcome == UnitOutcome::kPassed
                                    ? "passed"
                                    : std::string(name) + " at " + html_escape(s.failed_step);
    h += fmt::format(
        "<tr class='{}'><td><a href='#node-{}'>{}</a></td><td>{}</td><td>{}</td><td>{}</td>"
        "<td>{}</td><td>{}</td><td>{:.1f}</td><td>{}</td></tr>",
        name, s.node, s.node, html_escape(serial_text(s)), verdict,
        opt(s.certificate_p95_deg, "{:.4f}"), opt(s.max_verification_error_deg, "{:.4f}"),
        s.crc32 ? crc_hex(*s.crc32) : std::string("&ndash;"), s.duration_s,
        html_escape(one_line(s.error)));
  }
  h += "</table>";
  for (const auto& [s, u] : rows) {
    h += fmt::format("<h2 id='node-{}'>Node {}, serial {}: {}</h2>", s.node, s.node,
                     html_escape(serial_text(s)), outcome_name(s.outcome));
    if (!s.error.empty()) h += "<pre>" + html_escape(s.error) + "</pre>";
    if (embeddable_svg(u->report_svg))
      h += "<div>" + u->report_svg + "</div>";
    else
      h += "<p>No plot (the unit stopped before its residuals were solved).</p>";
  }
  return h + "</body></html>\n";
}

std::string xml_escape(std::string_view text) {
  return escape(text, "&apos;");
}

std::string html_escape(std::string_view text) {
  return escape(text, "&#39;");
}

}  // namespace inclino::gateway
