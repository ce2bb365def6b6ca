# gateway/report/: the calibration report (JSON, text, plot data) and the batch report (JUnit, CSV).
inclino_library(inclino_gateway_report inclino_calib inclino_protocol fmt::fmt nlohmann_json::nlohmann_json)
