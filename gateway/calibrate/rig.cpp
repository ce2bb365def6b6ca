#include "gateway/calibrate/rig.hpp"

namespace inclino::gateway {

bool move_rig(SdoClient& sdo, double pitch_deg, double roll_deg) {
  // Every intermediate pair must be a possible orientation (sin^2 p + sin^2 r <= 1): when
  // pitch first is refused as out of range, roll goes first.
  if (sdo.write_float(0x5F00, 1, static_cast<float>(pitch_deg)))
    return sdo.write_float(0x5F00, 2, static_cast<float>(roll_deg));
  if (sdo.failure().abort_code != 0x06090030) return false;
  return sdo.write_float(0x5F00, 2, static_cast<float>(roll_deg)) &&
         sdo.write_float(0x5F00, 1, static_cast<float>(pitch_deg));
}

}  // namespace inclino::gateway
