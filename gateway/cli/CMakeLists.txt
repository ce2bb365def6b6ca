# gateway/cli/: one file per subcommand (cmd_NAME.cpp), each adding itself to the CLI11 app.
inclino_library(inclino_gateway_cli inclino_gateway_calibrate inclino_gateway_decode inclino_gateway_master
                inclino_gateway_report inclino_gateway_common inclino_app CLI11::CLI11 fmt::fmt
                nlohmann_json::nlohmann_json)
