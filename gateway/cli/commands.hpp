// inclino-gateway subcommands: one file per subcommand (cmd_NAME.cpp), each adding itself to the
// CLI11 app. A subcommand's callback stores its exit status in `exit_code`.
#pragma once

#include <CLI/CLI.hpp>

#include "app/exit_code.hpp"
#include "app/version.hpp"

namespace inclino::gateway {



// `solve --csv FILE [--json]` (cmd_solve.cpp).
void add_solve_command(CLI::App& app, int& exit_code);
// `dbc --node N` and `eds --node N` (cmd_dbc.cpp).
void add_dbc_commands(CLI::App& app, int& exit_code);
// `rig --pitch P --roll R` (cmd_rig.cpp).
void add_rig_command(CLI::App& app, int& exit_code);
// `params list|get|set|reset` (cmd_params.cpp).
void add_params_command(CLI::App& app, int& exit_code);
// `monitor` (cmd_monitor.cpp).
void add_monitor_command(CLI::App& app, int& exit_code);
// `calibrate` (cmd_calibrate.cpp).
void add_calibrate_command(CLI::App& app, int& exit_code);
// `decode --log FILE` (cmd_decode.cpp).
void add_decode_command(CLI::App& app, int& exit_code);
// `lss scan|assign|set-id|inquire` (cmd_lss.cpp).
void add_lss_command(CLI::App& app, int& exit_code);

}  // namespace inclino::gateway
