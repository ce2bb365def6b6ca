// `dbc --node N [--out FILE]`, `dbc --j1939 [--address N] [--out FILE]` and
// `eds --node N [--out FILE]`: write the CANopen or the SAE J1939 CAN database, or the CiA 306 EDS
// of a node. The text comes from protocol/ (dbc_writer, eds_writer); this file only
// writes it out.
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "gateway/cli/commands.hpp"
#include "protocol/dbc_writer.hpp"
#include "protocol/eds_writer.hpp"
#include "protocol/j1939.hpp"
#include "protocol/j1939_dbc.hpp"

namespace inclino::gateway {

namespace {

struct Options {
  int node = 1;
  std::string out;
  bool j1939 = false;  // dbc only: the J1939 database
  int address = protocol::j1939::kDefaultAddress;
};

// Writes `text` to `path`, or to stdout when `path` is empty; the exit status.
int write_text(const std::string& text, const std::string& path) {
  if (path.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return std::fflush(stdout) == 0 ? kExitOk : kExitFailed;
  }
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    return kExitInput;
  }
  file << text;
  file.close();
  if (!file) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    return kExitInput;
  }
  return kExitOk;
}

void add_options(CLI::App* sub, Options& options) {
  sub->add_option("--node", options.node, "CANopen node ID of the device, 1..127")
      ->check(CLI::Range(1, 127))
      ->capture_default_str();
  sub->add_option("--out", options.out, "Write to FILE instead of standard output");
}

}  // namespace

void add_dbc_commands(CLI::App& app, int& exit_code) {
  auto dbc_options = std::make_shared<Options>();
  auto eds_options = std::make_shared<Options>();

  auto* dbc = app.add_subcommand(
      "dbc",
      "Write the Vector CAN database (DBC) of a node: every frame and signal with units, ranges, "
      "value tables, cycle times and the multiplexed SDO objects. With --j1939, the SAE J1939 "
      "database instead (SSI2, SSI, DM1, Request, Acknowledgement, Address Claimed with SPNs).\n"
      "Examples:\n"
      "  inclino-gateway dbc --node 1 > inclino.dbc   (the committed dbc/inclino.dbc)\n"
      "  inclino-gateway dbc --node 5 --out node5.dbc\n"
      "  inclino-gateway dbc --j1939 --out inclino-j1939.dbc   (the committed "
      "dbc/inclino-j1939.dbc, source address 128)\n"
      "  inclino-gateway dbc --j1939 --address 130");
  add_options(dbc, *dbc_options);
  auto* j1939 = dbc->add_flag("--j1939", dbc_options->j1939,
                              "Write the SAE J1939 database instead of the CANopen one");
  dbc->add_option("--address", dbc_options->address,
                  "J1939 source address of the device, 0..253 (with --j1939)")
      ->check(CLI::Range(0, 253))
      ->capture_default_str()
      ->needs(j1939);
  dbc->callback([&exit_code, dbc_options] {
    const std::string text =
        dbc_options->j1939
            ? protocol::j1939::j1939_dbc_text(static_cast<std::uint8_t>(dbc_options->address))
            : protocol::dbc_text(dbc_options->node);
    exit_code = write_text(text, dbc_options->out);
  });

  auto* eds = app.add_subcommand(
      "eds",
      "Write the CiA 306 electronic data sheet (EDS) of a node's object dictionary for CANopen "
      "tools.\n"
      "Examples:\n"
      "  inclino-gateway eds --node 1 > inclino.eds\n"
      "  inclino-gateway eds --node 5 --out node5.eds");
  add_options(eds, *eds_options);
  eds->callback([&exit_code, eds_options] {
    exit_code = write_text(protocol::eds_text(eds_options->node), eds_options->out);
  });
}

}  // namespace inclino::gateway
