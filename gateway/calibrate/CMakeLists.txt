# gateway/calibrate/: the remote six-position calibration, for one unit or a batch: capture,
# solve, verdict, store, verification and its record.
inclino_library(inclino_gateway_calibrate inclino_gateway_master inclino_gateway_report inclino_gateway_common
                inclino_app inclino_calib inclino_sim inclino_protocol inclino_crypto inclino_bus
                fmt::fmt nlohmann_json::nlohmann_json ZLIB::ZLIB)
