# device/store/: the power-cut-safe parameter file and its JSON form.
inclino_library(inclino_device_store inclino_device_od nlohmann_json::nlohmann_json ZLIB::ZLIB)
