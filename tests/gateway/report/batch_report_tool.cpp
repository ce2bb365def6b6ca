// Test-only: the batch report (gateway/report/batch_report.hpp) of result.json files, for
// batch_junit_check.py. Each RESULT's report.svg is read from its folder when there.
//   batch_report_tool --out DIR [--station S] [--operator O] [--version V] [--started T]
//                     [--finished T] [--option KEY=VALUE]... RESULT.json...
// writes DIR/batch.json, DIR/batch-junit.xml and DIR/batch.html; exit 0, or 2 on bad input.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gateway/report/batch_report.hpp"

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace inclino::gateway;
  BatchInfo info;
  std::string out;
  std::vector<std::string> results;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--out" && has_value) {
      out = argv[++i];
    } else if (a == "--station" && has_value) {
      info.station = argv[++i];
    } else if (a == "--operator" && has_value) {
      info.operator_name = argv[++i];
    } else if (a == "--version" && has_value) {
      info.gateway_version = argv[++i];
    } else if (a == "--started" && has_value) {
      info.started_at_s = std::stod(argv[++i]);
    } else if (a == "--finished" && has_value) {
      info.finished_at_s = std::stod(argv[++i]);
    } else if (a == "--option" && has_value) {
      const std::string kv = argv[++i];
      const auto eq = kv.find('=');
      if (eq == std::string::npos) return std::fprintf(stderr, "--option KEY=VALUE\n"), 2;
      info.options[kv.substr(0, eq)] = kv.substr(eq + 1);
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "batch_report_tool: unknown or incomplete option %s\n", a.c_str());
      return 2;
    } else {
      results.push_back(a);
    }
  }
  if (out.empty() || results.empty()) {
    std::fprintf(stderr, "usage: batch_report_tool --out DIR [options] RESULT.json...\n");
    return 2;
  }
  std::vector<BatchUnit> units;
  for (const auto& r : results) {
    const auto j = nlohmann::json::parse(slurp(r), nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      std::fprintf(stderr, "batch_report_tool: %s: not a JSON object\n", r.c_str());
      return 2;
    }
    const auto svg = std::filesystem::path(r).parent_path() / "report.svg";
    units.push_back(
        {j.value("node", 0), j, std::filesystem::exists(svg) ? slurp(svg) : std::string()});
  }
  std::filesystem::create_directories(out);
  std::ofstream(out + "/" + kBatchJsonFile) << batch_json(info, units);
  std::ofstream(out + "/" + kBatchJunitFile) << batch_junit_xml(info, units);
  std::ofstream(out + "/" + kBatchHtmlFile) << batch_html(info, units);
  return 0;
}
