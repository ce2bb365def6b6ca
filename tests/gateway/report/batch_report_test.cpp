// The batch report (gateway/report/batch_report.hpp): outcome mapping, counts, key figures, escaping,
// dates; expectations written by hand from result.json's format (cmd_calibrate.cpp), XML 1.0
// and `date -u -d @T`.
#include "gateway/report/batch_report.hpp"

#include <gtest/gtest.h>

namespace inclino::gateway {
namespace {

using nlohmann::json;

json refused(const std::string& step, const std::string& error) {
  return {{"node", 1}, {"ok", false}, {"failed_step", step}, {"error", error}};
}

// A stored unit as cmd_calibrate.cpp writes it (the fields the batch reads).
json stored_unit(int node, std::uint32_t serial, std::uint32_t crc) {
  return {{"node", node},
          {"ok", true},
          {"identity", {{"device_type", 410}, {"serial", serial}, {"revision", 131072}}},
          {"certificate", {{"p95_deg", 0.0123}, {"p95_high_deg", 0.0456}, {"sigma_deg", 0.006}}},
          {"verification",
           {{{"error_deg", 0.0041}, {"pass", true}}, {{"error_deg", 0.0093}, {"pass", true}}}},
          {"crc32", crc},
          {"record", {{"capture_crc", "0x00C0FFEE"}, {"station", "EOL-3"}}},
          {"duration_s", 24.344}};
}

TEST(BatchReport, OutcomeFollowsTheStepAndTheErrorText) {
  EXPECT_EQ(unit_outcome(stored_unit(1, 1, 1)), UnitOutcome::kPassed);
  // Refused: the unit was judged (exit status 1 of calibrate).
  EXPECT_EQ(unit_outcome(refused("fitness", "the calibration is refused:\n  - motion: x")),
            UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(refused("temperature fit", "cross term")), UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(refused("capture x_down", "face refused 3 times: 2 frames lost")),
            UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(refused("unlock", "0x2300:1: SDO abort 0x08000000 (x) (wrong secret?)")),
            UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(refused("commit", "0x2100:14: SDO abort 0x06090030 (value range)")),
            UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(refused("verify", "live CRC-32 0x00000001 differs from the written")),
            UnitOutcome::kRefused);
  // Errors: no verdict (exit status 3, 4, 130).
  EXPECT_EQ(unit_outcome(refused("find node", "no heartbeat from node 7")), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("open bus", "can0")), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("read parameters", "0x2100:3: SDO abort 0x06020000 (x)")),
            UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("rig z_up", "0x5F00:1: SDO abort")), UnitOutcome::kError);
  // A refusal step whose device stopped answering, or an interrupt, is an error.
  EXPECT_EQ(
      unit_outcome(refused("commit", "0x2100:14: no SDO response from node 3 within 1000 ms")),
      UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("capture", "interrupted (Ctrl-C)")), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("store", "no answer to the store request; the device runs")),
            UnitOutcome::kError);
  // Unknown steps and results without one give no verdict.
  EXPECT_EQ(unit_outcome(refused("frobnicate", "?")), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(json{{"node", 1}, {"ok", false}}), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(json()), UnitOutcome::kError);
}

TEST(BatchReport, VerifyPositionsIsRefusedOnlyWhenAPositionWasOverItsLimit) {
  json over = refused("verify positions", "a verification position reads 0.200 deg off");
  over["verification"] = {{{"error_deg", 0.01}, {"pass", true}},
                          {{"error_deg", 0.2}, {"pass", false}}};
  EXPECT_EQ(unit_outcome(over), UnitOutcome::kRefused);
  json none = refused("verify positions", "no still reading within 5 deg of pitch 30.0");
  none["verification"] = json::array();
  EXPECT_EQ(unit_outcome(none), UnitOutcome::kError);
}

TEST(BatchReport, ExitStatusDecidesWhenGivenButNotForAUnitThatStoppedAnswering) {
  // "write" alone reads as an error (exit 4); with status 1 it is refused, with 4 an error.
  const json write = refused("write", "0x2100:1: SDO abort 0x06090030 (value range)");
  EXPECT_EQ(unit_outcome(write), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(write, 1), UnitOutcome::kRefused);
  EXPECT_EQ(unit_outcome(write, 4), UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(refused("fitness", "x"), 130), UnitOutcome::kError);
  // calibrate exits 1 for an unplugged unit's keep-alive: no answer, so an error.
  EXPECT_EQ(unit_outcome(refused("capture (keep-alive)",
                                 "the device ended the calibration session: 0x2200:2: no SDO "
                                 "response from node 23 within 1000 ms"),
                         1),
            UnitOutcome::kError);
  EXPECT_EQ(unit_outcome(stored_unit(1, 1, 1), 0), UnitOutcome::kPassed);
  EXPECT_EQ(unit_outcome(stored_unit(1, 1, 1), 4), UnitOutcome::kError);  // inconsistent
}

TEST(BatchReport, SummaryReadsTheKeyFiguresAndFallsBackForTheDuration) {
  const UnitSummary s = summarize({12, stored_unit(12, 923700976, 4163233593u), ""});
  EXPECT_EQ(s.node, 12);
  ASSERT_TRUE(s.serial && s.crc32 && s.certificate_p95_deg && s.max_verification_error_deg);
  EXPECT_EQ(*s.serial, 923700976u);
  EXPECT_EQ(*s.crc32, 4163233593u);
  EXPECT_EQ(s.capture_crc_hex, "0x00C0FFEE");
  EXPECT_DOUBLE_EQ(*s.certificate_p95_deg, 0.0123);
  EXPECT_DOUBLE_EQ(*s.certificate_p95_high_deg, 0.0456);
  EXPECT_DOUBLE_EQ(*s.max_verification_error_deg, 0.0093);  // the larger of 0.0041, 0.0093
  EXPECT_DOUBLE_EQ(s.duration_s, 24.344);
  // A failed unit has no duration_s: the steps' ms add up (100 + 50 + 12000), "faces" ignored.
  json failed = refused("fitness", "x");
  failed["timings"] = {{"find_ms", 100},
                       {"unlock_ms", 50},
                       {"capture_ms", 12000},
                       {"faces", json::array({{{"capture_ms", 999}}})}};
  const UnitSummary f = summarize({3, failed, ""});
  EXPECT_DOUBLE_EQ(f.duration_s, 12.15);
  EXPECT_FALSE(f.serial || f.crc32 || f.certificate_p95_deg || f.max_verification_error_deg);
  failed["identity"] = {{"serial", -1}};  // not a serial: none
  EXPECT_FALSE(summarize({3, failed, ""}).serial);
  failed["timings"]["total_ms"] = 20000;
  EXPECT_DOUBLE_EQ(summarize({3, failed, ""}).duration_s, 20.0);
}

std::vector<BatchUnit> three_units() {
  json fit = refused("fitness", "the calibration is refused:\n  - face misplaced: x_down/x_up");
  fit["identity"] = {{"serial", 5}};
  fit["certificate"] = {{"p95_deg", 1.138}, {"p95_high_deg", 1.79}};
  return {{20, stored_unit(20, 2000, 0xF825E739u), "<svg xmlns='x'><rect/></svg>\n"},
          {7, refused("find node", "no heartbeat from node 7"), ""},
          {9, fit, "<svg><g/></svg>"}};
}

TEST(BatchReport, JsonCountsAndUnitsByNode) {
  BatchInfo info;
  info.station = "EOL-3";
  info.started_at_s = 1797496967;
  info.finished_at_s = 1797496967 + 30.5;
  info.options = {{"seconds", 5}};
  const json j = json::parse(batch_json(info, three_units()));
  EXPECT_EQ(j["counts"],
            json({{"units", 3}, {"passed", 1}, {"failed", 2}, {"refused", 1}, {"errors", 1}}));
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_DOUBLE_EQ(j["duration_s"].get<double>(), 30.5);
  EXPECT_EQ(j["started_at"], "2026-12-17T08:42:47Z");
  EXPECT_EQ(j["options"]["seconds"], 5);
  ASSERT_EQ(j["units"].size(), 3u);
  EXPECT_EQ(j["units"][0]["node"], 7);
  EXPECT_EQ(j["units"][0]["outcome"], "error");
  EXPECT_EQ(j["units"][0]["serial"], nullptr);
  EXPECT_EQ(j["units"][1]["node"], 9);
  EXPECT_EQ(j["units"][1]["outcome"], "refused");
  EXPECT_EQ(j["units"][1]["failed_step"], "fitness");
  EXPECT_DOUBLE_EQ(j["units"][1]["certificate_p95_deg"].get<double>(), 1.138);
  EXPECT_EQ(j["units"][2]["node"], 20);
  EXPECT_EQ(j["units"][2]["ok"], true);
  EXPECT_EQ(j["units"][2]["crc32"], 4163233593u);
  EXPECT_EQ(j["units"][2]["crc32_hex"], "0xF825E739");
  EXPECT_EQ(j["units"][2]["capture_crc_hex"], "0x00C0FFEE");
  EXPECT_TRUE(j["units"][1]["capture_crc_hex"].is_null());         // refused: no record
  EXPECT_EQ(j["units"][2]["result"]["identity"]["serial"], 2000);  // the full result
  EXPECT_EQ(j["passed"], 1);
  EXPECT_EQ(j["failed"], 2);
  EXPECT_FALSE(j["units"][0].contains("exit_status"));
  auto units = three_units();
  units[1].exit_status = 4;
  units[1].dir = "node-7";
  const json k = json::parse(batch_json(info, units));
  EXPECT_EQ(k["units"][0]["exit_status"], 4);
  EXPECT_EQ(k["units"][0]["dir"], "node-7");
}

TEST(BatchReport, JunitMapsRefusalsToFailuresAndNoVerdictToErrors) {
  BatchInfo info;
  info.station = "EOL-3";
  info.started_at_s = 1797496967;
  info.finished_at_s = 1797496967 + 30.5;
  const std::string x = batch_junit_xml(info, three_units());
  EXPECT_NE(x.find("tests=\"3\" failures=\"1\" errors=\"1\" skipped=\"0\" time=\"30.500\" "
                   "timestamp=\"2026-12-17T08:42:47\" hostname=\"EOL-3\""),
            std::string::npos)
      << x;
  EXPECT_NE(x.find("<failure message=\"fitness: the calibration is refused: - face misplaced: "
                   "x_down/x_up\" type=\"fitness\">the calibration is refused:&#10;  - face "
                   "misplaced: x_down/x_up</failure>"),
            std::string::npos)
      << x;
  EXPECT_NE(x.find("<error message=\"find node: no heartbeat from node 7\" type=\"find node\">"),
            std::string::npos);
  // By node: 7, 9, 20; the stored one has its CRC and certificate as properties.
  const auto n7 = x.find("name=\"node 7 serial unknown\""), n9 = x.find("name=\"node 9 serial 5\"");
  const auto n20 = x.find("name=\"node 20 serial 2000\" time=\"24.344\"");
  ASSERT_NE(n20, std::string::npos);
  EXPECT_LT(n7, n9);
  EXPECT_LT(n9, n20);
  EXPECT_NE(x.find("<property name=\"crc32\" value=\"0xF825E739\"/>", n20), std::string::npos);
  EXPECT_NE(x.find("<property name=\"capture_crc\" value=\"0x00C0FFEE\"/>", n20),
            std::string::npos);
  EXPECT_NE(x.find("<property name=\"certificate_p95_deg\" value=\"0.012300\"/>", n20),
            std::string::npos);
  EXPECT_EQ(x.find("<failure", n20), std::string::npos);
  EXPECT_NE(x.find("<system-out>node 20, serial 2000: stored, CRC-32 0xF825E739", n20),
            std::string::npos);
}

TEST(BatchReport, HostileStationNameIsEscapedEverywhere) {
  BatchInfo info;
  info.station = "A&B <\"x\"> 'y'\x01\n\xFF]]>";
  info.operator_name = "<script>alert(1)</script>";
  const std::string want_xml =
      "A&amp;B &lt;&quot;x&quot;&gt; &apos;y&apos;\xEF\xBF\xBD&#10;\xEF\xBF\xBD]]&gt;";
  const std::string x = batch_junit_xml(info, three_units());
  EXPECT_NE(x.find("hostname=\"" + want_xml + "\""), std::string::npos) << x;
  EXPECT_NE(x.find("<property name=\"station\" value=\"" + want_xml + "\"/>"), std::string::npos);
  EXPECT_EQ(x.find(info.station), std::string::npos);
  EXPECT_EQ(x.find('\x01'), std::string::npos);
  const std::string h = batch_html(info, three_units());
  EXPECT_EQ(h.find("<script>"), std::string::npos);
  EXPECT_NE(h.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_NE(h.find("A&amp;B &lt;&quot;x&quot;&gt; &#39;y&#39;"), std::string::npos);
  // batch.json keeps the name, with the invalid byte replaced (JSON escapes the rest).
  const json j = json::parse(batch_json(info, three_units()));
  EXPECT_EQ(j["station"], "A&B <\"x\"> 'y'\x01\n\xEF\xBF\xBD]]>");
}

TEST(BatchReport, XmlEscapeKeepsUtf8AndReplacesWhatXmlCannotHold) {
  EXPECT_EQ(xml_escape("&<>\"'"), "&amp;&lt;&gt;&quot;&apos;");
  EXPECT_EQ(xml_escape("a\tb\nc\rd"), "a&#9;b&#10;c&#13;d");
  EXPECT_EQ(xml_escape("25 \xC2\xB0"
                       "C \xE2\x82\xAC \xF0\x9F\x98\x80"),
            "25 \xC2\xB0"
            "C \xE2\x82\xAC \xF0\x9F\x98\x80");  // U+00B0, U+20AC, U+1F600 kept
  const std::string r = "\xEF\xBF\xBD";          // U+FFFD
  EXPECT_EQ(xml_escape(std::string("\x00\x1F\x7F", 3)), r + r + "\x7F");  // DEL is allowed
  EXPECT_EQ(xml_escape("\xC0\xAF"), r + r);          // overlong '/': each byte alone
  EXPECT_EQ(xml_escape("\xED\xA0\x80"), r + r + r);  // a surrogate
  EXPECT_EQ(xml_escape("x\xE2\x82"), "x" + r + r);   // cut short
  EXPECT_EQ(xml_escape("\xEF\xBF\xBE"), r);          // U+FFFE is not an XML character
  EXPECT_EQ(html_escape("'"), "&#39;");
}

TEST(BatchReport, HtmlEmbedsEveryPlotAndNothingExternal) {
  auto units = three_units();
  units.push_back({30, stored_unit(30, 3000, 1), "<script>alert(1)</script>"});
  const std::string h = batch_html({}, units);
  std::size_t svgs = 0;
  for (auto at = h.find("<svg"); at != std::string::npos; at = h.find("<svg", at + 1)) ++svgs;
  EXPECT_EQ(svgs, 2u);  // nodes 20 and 9; 7 has none; 30's is not an SVG
  EXPECT_NE(h.find("<svg xmlns='x'><rect/></svg>"), std::string::npos);
  EXPECT_EQ(h.find("<script"), std::string::npos);
  for (const char* external : {"src=", "<link", "url(", "@import", "href='http", "href=\"http"})
    EXPECT_EQ(h.find(external), std::string::npos) << external;
  EXPECT_NE(h.find("4 units: 2 passed, 1 refused, 1 errors"), std::string::npos);
  EXPECT_NE(h.find("<tr class='refused'><td><a href='#node-9'>9</a>"), std::string::npos);
}

}  // namespace
}  // namespace inclino::gateway
