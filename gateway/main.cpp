// inclino-gateway: monitor, calibrate and configure inclino devices over CAN.
#include <cstdio>

#include "gateway/cli/commands.hpp"

int main(int argc, char** argv) {
  using namespace inclino;
  using namespace inclino::gateway;
  CLI::App app{
      "inclino-gateway: tools for inclino CAN inclinometers.\n"
      "Examples:\n"
      "  inclino-gateway calibrate --can vcan0 --node 1 --secret-file s.hex --rig sim --out run1\n"
      "  inclino-gateway monitor --can vcan0 --count 5\n"
      "  inclino-gateway params get tilt_period --can vcan0 --node 1\n"
      "  inclino-gateway solve --csv capture.csv --json\n"
      "  inclino-gateway dbc --node 5 > node5.dbc\n"
      "  inclino-gateway decode --log candump.log --csv --out frames.csv\n"
      "  inclino-gateway eds --node 1 > inclino.eds\n"
      "  inclino-gateway lss assign --can vcan0 --first 10 --json"};
  app.require_subcommand(1);
  app.set_version_flag("--version", kGatewayVersion);
  int exit_code = kExitOk;
  add_solve_command(app, exit_code);
  add_dbc_commands(app, exit_code);
  add_monitor_command(app, exit_code);
  add_params_command(app, exit_code);
  add_rig_command(app, exit_code);
  add_calibrate_command(app, exit_code);
  add_decode_command(app, exit_code);
  add_lss_command(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitUsage;
  }
  return exit_code;
}
