// DeviceConfig <-> JSON (nlohmann_json), with a range check of every field: from_json refuses a
// value outside its range (or not representable) with the field's name, the value and the range.
// Used by the parameter store (device/store/param_store.hpp) and --check-store.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "device/config/config.hpp"

namespace inclino::device {

// A JSON document that is not a valid DeviceConfig. out_of_range() tells a field whose value is
// outside its range from a structural error (missing field, wrong type, unknown key).
class ConfigJsonError : public std::runtime_error {
 public:
  ConfigJsonError(const std::string& what, bool out_of_range)
      : std::runtime_error(what), out_of_range_(out_of_range) {}
  bool out_of_range() const { return out_of_range_; }

 private:
  bool out_of_range_;
};

// Every field, by its store key (the texts as JSON strings); calibration as an array of 12 numbers,
// parity as "N"/"E"/"O".
void to_json(nlohmann::json& j, const DeviceConfig& config);
// The configuration in a store file of format `version` (1 to 4): every field of that version
// and no unknown key; fields newer than the version take their defaults. Throws ConfigJsonError.
DeviceConfig config_from_json(const nlohmann::json& j, int version);
// config_from_json of the current format.
void from_json(const nlohmann::json& j, DeviceConfig& config);

// The first field of `config` outside its stored range ("node_id 0 outside 1..127"), or "".
std::string config_range_error(const DeviceConfig& config);

}  // namespace inclino::device
