// The J1939 DBC writer; conventions and the message list at the top of j1939_dbc.hpp.
//   SG_ Name : start|size@1+ (resolution,offset) [min|max] "unit" Receiver   (little-endian)
#include "protocol/j1939_dbc.hpp"

#include <charconv>
#include <utility>
#include <vector>

#include "protocol/dbc_text.hpp"
#include "protocol/j1939.hpp"

namespace inclino::protocol::j1939 {

namespace {

using Values = DbcText::Values;

struct Signal {
  std::string name;
  int start, size;
  double resolution, offset, min, max;
  std::string unit;
  std::uint32_t spn;  // 0: none given
  std::string comment;
  Values values;
};

struct Message {
  std::string name;
  std::uint32_t id;  // 29-bit
  int dlc;
  bool from_device;
  int cycle_ms;
  std::string comment;
  std::vector<Signal> signals;
};

// 12 significant digits: 64.51 rather than 64.50999999999999.
std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 12);
  return std::string(buf, r.ptr);
}

const Values kCompensation{{0, "Off"}, {1, "On"}, {2, "Error"}, {3, "Not available"}};
const Values kMerit{{0, "Fully functional"}, {1, "Degraded"}, {2, "Error"}, {3, "Not available"}};
const Values kLamp{{0, "Off"}, {1, "On"}, {3, "Not available"}};
const Values kFlash{{0, "Slow flash"}, {1, "Fast flash"}, {3, "Do not flash"}};
const Values kAngle24{{0xFE0000, "Error"}, {0xFFFFFF, "Not available"}};
const Values kAngle16{{0xFE00, "Error"}, {0xFFFF, "Not available"}};
const Values kLatency{{0xFE, "Error"}, {0xFF, "Not available"}};

Signal angle24(const std::string& name, int start, std::uint32_t spn, const std::string& what) {
  return {name,
          start,
          24,
          kSsi2Resolution,
          kSsi2Offset,
          kSsi2Offset,
          kSsi2RawMax * kSsi2Resolution + kSsi2Offset,
          "deg",
          spn,
          what + ", 1/32768 deg/bit, offset -250; 0xFExxxx error, 0xFFxxxx not available",
          kAngle24};
}
Signal angle16(const std::string& name, int start, std::uint32_t spn, const std::string& unit,
               const std::string& what) {
  return {name,
          start,
          16,
          kSsiResolution,
          kSsiOffset,
          kSsiOffset,
          kSsiRawMax * kSsiResolution + kSsiOffset,
          unit,
          spn,
          what + ", 0.002/bit, offset -64; 0xFExx error, 0xFFxx not available",
          kAngle16};
}
Signal two_bits(const std::string& name, int start, std::uint32_t spn, const Values& v,
                const std::string& what) {
  return {name, start, 2, 1, 0, 0, 3, "", spn, what, v};
}
Signal latency(const std::string& name, std::uint32_t spn) {
  return {name,    56,
          8,       0.5,
          0,       0,
          125,     "ms",
          spn,     "Roll and pitch measurement latency, 0.5 ms/bit; 0xFE error, 0xFF not available",
          kLatency};
}
Signal plain(const std::string& name, int start, int size, std::uint32_t spn,
             const std::string& what, Values v = {}) {
  const double max = static_cast<double>((1ull << size) - 1);
  return {name, start, size, 1, 0, 0, max, "", spn, what, std::move(v)};
}

std::vector<Message> messages(std::uint8_t sa) {
  Values requestable;
  for (const std::uint32_t pgn :
       {kPgnSsi2, kPgnSsi, kPgnDm1, kPgnAddressClaimed, kPgnSoftwareId, kPgnComponentId})
    requestable.emplace_back(pgn, "PGN " + std::to_string(pgn));
  return {
      {"SSI2",
       can_id(kPrioritySsi2, kPgnSsi2, sa),
       8,
       true,
       10,
       "Slope Sensor Information 2 (PGN 61481): extended-range pitch and roll",
       {angle24("PitchAngleExtRange", 0, 4976, "Pitch angle extended range"),
        angle24("RollAngleExtRange", 24, 4977, "Roll angle extended range"),
        two_bits("PitchAngleExtRangeCompensation", 48, 4978, kCompensation,
                 "Pitch angle extended range compensation"),
        two_bits("PitchAngleExtRangeFigureOfMerit", 50, 4979, kMerit,
                 "Pitch angle extended range figure of merit"),
        two_bits("RollAngleExtRangeCompensation", 52, 4980, kCompensation,
                 "Roll angle extended range compensation"),
        two_bits("RollAngleExtRangeFigureOfMerit", 54, 4981, kMerit,
                 "Roll angle extended range figure of merit"),
        latency("RollPitchExtRangeLatency", 4982)}},
      {"SSI",
       can_id(kPrioritySsi, kPgnSsi, sa),
       8,
       true,
       10,
       "Slope Sensor Information (PGN 61459): pitch, roll, pitch rate",
       {angle16("PitchAngle", 0, 3318, "deg", "Pitch angle"),
        angle16("RollAngle", 16, 3319, "deg", "Roll angle"),
        angle16("PitchRate", 32, 3322, "deg/s", "Pitch rate"),
        two_bits("PitchAngleFigureOfMerit", 48, 3323, kMerit, "Pitch angle figure of merit"),
        two_bits("RollAngleFigureOfMerit", 50, 3324, kMerit, "Roll angle figure of merit"),
        two_bits("PitchRateFigureOfMerit", 52, 3325, kMerit, "Pitch rate figure of merit"),
        two_bits("PitchAndRollCompensated", 54, 3326, kCompensation, "Pitch and roll compensated"),
        latency("RollPitchLatency", 3327)}},
      {"DM1",
       can_id(kPriorityDm1, kPgnDm1, sa),
       8,
       true,
       1000,
       "DM1 active DTCs (PGN 65226), the 8-byte form: no DTC (SPN 0, FMI 0) or one DTC. SPN = "
       "DTC1SpnLow + DTC1SpnHigh * 65536",
       {two_bits("ProtectLampStatus", 0, 987, kLamp, "Protect lamp"),
        two_bits("AmberWarningLampStatus", 2, 624, kLamp, "Amber warning lamp: tilt alarm, fault"),
        two_bits("RedStopLampStatus", 4, 623, kLamp, "Red stop lamp"),
        two_bits("MalfunctionIndicatorLampStatus", 6, 1213, kLamp, "Malfunction indicator lamp"),
        two_bits("FlashProtectLamp", 8, 3041, kFlash, "Flash protect lamp"),
        two_bits("FlashAmberWarningLamp", 10, 3040, kFlash, "Flash amber warning lamp"),
        two_bits("FlashRedStopLamp", 12, 3039, kFlash, "Flash red stop lamp"),
        two_bits("FlashMalfunctionIndicatorLamp", 14, 3038, kFlash, "Flash MIL"),
        plain("DTC1SpnLow", 16, 16, 1214, "SPN bits 0-15",
              {{kSpnPitchAlarm & 0xFFFF, "Pitch alarm (with high 7)"}}),
        plain("DTC1Fmi", 32, 5, 1215, "Failure mode identifier",
              {{kFmiAlarm, "Condition exists"},
               {kFmiSensorNoData, "Bad intelligent device or component"},
               {kFmiSensorImplausible, "Data erratic, intermittent or incorrect"}}),
        plain("DTC1SpnHigh", 37, 3, 1214, "SPN bits 16-18"),
        plain("DTC1OccurrenceCount", 40, 7, 1216, "Occurrence count; 127 not available"),
        plain("DTC1ConversionMethod", 47, 1, 1706, "SPN conversion method; 0 = J1939-73 v4")}},
      {"Request",
       can_id(kPriorityRequest, kPgnRequest, kServiceToolAddress, sa),
       3,
       false,
       0,
       "Request (PGN 59904) from the service tool to the device",
       {{"RequestedPgn", 0, 24, 1, 0, 0, kPgnMax, "", 2540, "Requested PGN", requestable}}},
      {"Acknowledgement",
       can_id(kPriorityAck, kPgnAck, sa, kAddressGlobal),
       8,
       true,
       0,
       "Acknowledgement (PGN 59392), sent to global: NACK of a request for a PGN the device does "
       "not send",
       {plain("ControlByte", 0, 8, 0, "Control byte",
              {{0, "ACK"}, {1, "NACK"}, {2, "Access denied"}, {3, "Cannot respond"}}),
        plain("GroupFunctionValue", 8, 8, 0, "Group function value; 255 not applicable"),
        plain("AddressAcknowledged", 32, 8, 0, "Address of the requester"),
        plain("AcknowledgedPgn", 40, 24, 0, "PGN of the request")}},
      {"AddressClaimed",
       can_id(kPriorityAddressClaimed, kPgnAddressClaimed, sa, kAddressGlobal),
       8,
       true,
       0,
       "Address Claimed (PGN 60928): the device's NAME",
       {plain("IdentityNumber", 0, 21, 0, "Identity number: serial number, low 21 bits"),
        plain("ManufacturerCode", 21, 11, 0, "Manufacturer code; 0 = none assigned"),
        plain("EcuInstance", 32, 3, 0, "ECU instance"),
        plain("FunctionInstance", 35, 5, 0, "Function instance"),
        plain("Function", 40, 8, 0, "Function; 255 = not assigned"),
        plain("VehicleSystem", 49, 7, 0, "Vehicle system"),
        plain("VehicleSystemInstance", 56, 4, 0, "Vehicle system instance"),
        plain("IndustryGroup", 60, 3, 0, "Industry group; 0 = global"),
        plain("ArbitraryAddressCapable", 63, 1, 0, "Arbitrary address capable",
              {{0, "No"}, {1, "Yes"}})}},
  };
}

}  // namespace

std::string j1939_dbc_text(std::uint8_t sa) {
  const std::string address = std::to_string(sa);
  const std::string tool = std::to_string(kServiceToolAddress);
  DbcText w("inclino J1939, source address " + address,
            {"NS_DESC_", "CM_", "BA_DEF_", "BA_", "VAL_", "BA_DEF_DEF_", "SIG_VALTYPE_"});
  w.comment("", "inclino CAN inclinometer, SAE J1939, source address " + address +
                    ". Generated by inclino-gateway dbc --j1939 --address " + address +
                    "; do not edit.");
  w.comment("BU_ Inclino", "inclino inclinometer (J1939 ECU)");
  w.comment("BU_ Gateway", "inclino-gateway or another service tool, source address " + tool);
  for (const Message& m : messages(sa)) {
    const std::uint32_t id = 0x80000000u | m.id;
    const std::string id_text = std::to_string(id);
    const char* rx = m.from_device ? "Gateway" : "Inclino";
    w.message(id, m.name, m.dlc, m.from_device ? "Inclino" : "Gateway");
    w.message_comment(id, m.comment);
    w.attribute("BA_ \"VFrameFormat\" BO_ " + id_text + " 3;");
    if (m.cycle_ms > 0)
      w.attribute("BA_ \"GenMsgCycleTime\" BO_ " + id_text + " " + std::to_string(m.cycle_ms) +
                  ";");
    for (const Signal& s : m.signals) {
      w.signal(s.name, "", s.start, s.size, false, num(s.resolution), num(s.offset), num(s.min),
               num(s.max), s.unit, rx);
      w.signal_comment(id, s.name, s.comment);
      if (s.spn != 0)
        w.attribute("BA_ \"SPN\" SG_ " + id_text + " " + s.name + " " + std::to_string(s.spn) +
                    ";");
      w.values(id, s.name, s.values);
    }
    w.line("");
  }
  const std::string station = "BA_ \"NmStationAddress\" BU_ Inclino " + address + ";";
  const std::string tool_station = "BA_ \"NmStationAddress\" BU_ Gateway " + tool + ";";
  return std::move(w).finish({
      "BA_DEF_ \"ProtocolType\" STRING ;",
      "BA_DEF_ \"BusType\" STRING ;",
      "BA_DEF_ \"DBName\" STRING ;",
      "BA_DEF_ BU_ \"NmStationAddress\" INT 0 255;",
      "BA_DEF_ BO_ \"VFrameFormat\" ENUM  "
      "\"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\";",
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;",
      "BA_DEF_ SG_ \"SPN\" INT 0 524287;",
      "BA_DEF_DEF_ \"ProtocolType\" \"\";",
      "BA_DEF_DEF_ \"BusType\" \"CAN\";",
      "BA_DEF_DEF_ \"DBName\" \"\";",
      "BA_DEF_DEF_ \"NmStationAddress\" 254;",
      "BA_DEF_DEF_ \"VFrameFormat\" \"J1939PG\";",
      "BA_DEF_DEF_ \"GenMsgCycleTime\" 0;",
      "BA_DEF_DEF_ \"SPN\" 0;",
      "BA_ \"ProtocolType\" \"J1939\";",
      "BA_ \"BusType\" \"CAN\";",
      "BA_ \"DBName\" \"inclino_j1939\";",
      station,
      tool_station,
  });
}

}  // namespace inclino::protocol::j1939
