// The project's version, one number for both binaries (CMakeLists.txt project()).
#pragma once

namespace inclino {

// "X.Y.Z".
inline constexpr const char* kVersion = INCLINO_VERSION;
// "inclino-gateway X.Y.Z": --version, reports and result files.
inline constexpr const char* kGatewayVersion = "inclino-gateway " INCLINO_VERSION;
// "inclino-device X.Y.Z": --version.
inline constexpr const char* kDeviceVersion = "inclino-device " INCLINO_VERSION;

}  // namespace inclino
