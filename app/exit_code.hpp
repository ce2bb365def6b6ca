// The exit statuses of inclino-device and inclino-gateway; scripts may rely on them.
#pragma once

namespace inclino {

// An exit status of either binary. A command's own failure maps to one of these in main().
enum ExitCode : int {
  kExitOk = 0,      // the operation succeeded
  kExitFailed = 1,  // the operation ran and failed: a negative verdict (calibration refused), or
                    // the device's CAN interface, serial line or trace failing while it runs
  kExitUsage = 2,   // bad command line, or a named device or file that cannot be used
  kExitInput = 3,   // an input file is missing or malformed
  kExitBus = 4,     // the CAN interface or the device failed (no response, abort)
  kExitInterrupted = 130  // SIGINT
};

}  // namespace inclino
