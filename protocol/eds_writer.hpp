// A CiA 306 Electronic Data Sheet of the object dictionary, for CANopen tools.
#pragma once

#include <string>

namespace inclino::protocol {

// The EDS text for `node` (1..127): node-relative values (COB-IDs) as that node's numbers, the node
// in [DeviceComissioning].
// Deterministic (no dates from a clock): the same input gives the same bytes.
std::string eds_text(int node);

}  // namespace inclino::protocol
