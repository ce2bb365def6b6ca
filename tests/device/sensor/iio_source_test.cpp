#include "device/sensor/iio_source.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <limits>

#include "calib/mounting.hpp"
#include "tests/cli_run.hpp"
#include "tests/device/file_test_util.hpp"

namespace inclino::device {
namespace {

using testing::fresh_dir;
using testing::put;

// A folder laid out like /sys/bus/iio/devices/iio:deviceN of a 1 mg/LSB accelerometer.
std::filesystem::path iio_fixture() {
  const auto dir = fresh_dir() / "iio:device0";
  std::filesystem::create_directories(dir);
  put(dir / "name", "lis3dh\n");
  put(dir / "in_accel_x_raw", "12\n");
  put(dir / "in_accel_y_raw", "-34\n");
  put(dir / "in_accel_z_raw", "1002\n");
  put(dir / "in_accel_scale", "0.009806650\n");
  put(dir / "sampling_frequency", "100.000000\n");
  return dir;
}

std::string open_error(const std::filesystem::path& dir) {
  try {
    IioSource s(dir);
  } catch (const SourceError& e) {
    return e.what();
  }
  return "";
}

TEST(IioSource, ReadsRawAxesScaleAndRate) {
  const auto dir = iio_fixture();
  IioSource s(dir);
  EXPECT_DOUBLE_EQ(s.sensitivity_g_per_lsb(), 0.009806650 / 9.80665);
  EXPECT_NEAR(s.sensitivity_g_per_lsb(), 0.001, 1e-12);
  EXPECT_DOUBLE_EQ(s.odr_hz(), 100.0);
  EXPECT_EQ(s.describe(), "iio:" + dir.string());
  RawSample r;
  ASSERT_EQ(s.read(r), ReadStatus::kOk) << s.error();
  EXPECT_EQ(r.ax, 12);
  EXPECT_EQ(r.ay, -34);
  EXPECT_EQ(r.az, 1002);
  EXPECT_FALSE(r.temperature_c.has_value());
  EXPECT_EQ(s.error(), "");
}

TEST(IioSource, EveryReadSeesTheCurrentValue) {
  const auto dir = iio_fixture();
  IioSource s(dir);
  RawSample r;
  for (int v : {0, -1, 2047, -2048, 32767, -32768, 100000}) {
    put(dir / "in_accel_y_raw", std::to_string(v) + "\n");
    ASSERT_EQ(s.read(r), ReadStatus::kOk) << s.error();
    EXPECT_EQ(r.ay, v);
  }
}

TEST(IioSource, TemperatureFromRawOffsetAndScale) {
  const auto dir = iio_fixture();
  put(dir / "in_temp_raw", "250\n");
  put(dir / "in_temp_offset", "50\n");
  put(dir / "in_temp_scale", "100\n");  // milli-degrees C per LSB: (250 + 50) * 100 = 30000 m°C
  IioSource s(dir);
  RawSample r;
  ASSERT_EQ(s.read(r), ReadStatus::kOk) << s.error();
  ASSERT_TRUE(r.temperature_c.has_value());
  EXPECT_DOUBLE_EQ(*r.temperature_c, 30.0);
}

TEST(IioSource, TemperatureFromProcessedInput) {
  const auto dir = iio_fixture();
  put(dir / "in_temp_input", "-12500\n");
  IioSource s(dir);
  RawSample r;
  ASSERT_EQ(s.read(r), ReadStatus::kOk) << s.error();
  EXPECT_DOUBLE_EQ(r.temperature_c.value(), -12.5);
}

TEST(IioSource, PerAxisScaleAndPrefixedRateAreAccepted) {
  const auto dir = iio_fixture();
  std::filesystem::remove(dir / "in_accel_scale");
  std::filesystem::remove(dir / "sampling_frequency");
  put(dir / "in_accel_x_scale", "0.0023942\n");
  put(dir / "in_accel_sampling_frequency", "400\n");
  IioSource s(dir);
  EXPECT_DOUBLE_EQ(s.sensitivity_g_per_lsb(), 0.0023942 / kStandardGravity);
  EXPECT_DOUBLE_EQ(s.odr_hz(), 400.0);
}

TEST(IioSource, MissingFilesAreNamed) {
  auto dir = iio_fixture();
  std::filesystem::remove(dir / "in_accel_y_raw");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_y_raw").string() + ": missing");
  dir = iio_fixture();
  std::filesystem::remove(dir / "in_accel_scale");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_scale").string() + ": missing (accelerometer scale)");
  dir = iio_fixture();
  std::filesystem::remove(dir / "sampling_frequency");
  EXPECT_EQ(open_error(dir),
            (dir / "sampling_frequency").string() + ": missing (sampling frequency)");
  EXPECT_EQ(open_error(dir / "nothing"),
            (dir / "nothing").string() + ": not a directory (expected an IIO device folder)");
}

TEST(IioSource, MalformedFilesAreNamedWithTheirContent) {
  auto dir = iio_fixture();
  put(dir / "in_accel_scale", "fast\n");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_scale").string() + ": not a number: \"fast\"");
  dir = iio_fixture();
  put(dir / "in_accel_scale", "-0.0098\n");
  EXPECT_NE(open_error(dir).find("in_accel_scale: accelerometer scale must be positive"),
            std::string::npos);
  dir = iio_fixture();
  put(dir / "sampling_frequency", "0\n");
  EXPECT_NE(open_error(dir).find("sampling_frequency: sampling frequency must be positive"),
            std::string::npos);
  dir = iio_fixture();
  put(dir / "in_accel_z_raw", "12.5\n");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_z_raw").string() + ": not an integer: \"12.5\"");
  dir = iio_fixture();
  put(dir / "in_accel_x_raw", "");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_x_raw").string() + ": not an integer: \"\"");
  dir = iio_fixture();
  put(dir / "in_temp_raw", "warm\n");
  EXPECT_EQ(open_error(dir), (dir / "in_temp_raw").string() + ": not a number: \"warm\"");
}

TEST(IioSource, AReadThatFailsLaterReportsTheFileAndRecovers) {
  const auto dir = iio_fixture();
  IioSource s(dir);
  RawSample r;
  r.ax = 777;
  put(dir / "in_accel_x_raw", "garbage\n");
  ASSERT_EQ(s.read(r), ReadStatus::kError);
  EXPECT_EQ(s.error(), (dir / "in_accel_x_raw").string() + ": not an integer: \"garbage\"");
  EXPECT_EQ(r.ax, 777);  // untouched on failure
  put(dir / "in_accel_x_raw", "5\n");
  ASSERT_EQ(s.read(r), ReadStatus::kOk);
  EXPECT_EQ(r.ax, 5);
  EXPECT_EQ(s.error(), "");
}

// The sensor loop runs at 1..1000 Hz (as --odr): a faster part would give a zero pacing period
// (1e6 / 3e6 rounds to 0 us), which aborted the device (SIGABRT) instead of refusing the input.
TEST(IioSource, SamplingFrequencyOutsideTheLoopsRangeIsRefused) {
  auto dir = iio_fixture();
  put(dir / "sampling_frequency", "3000000\n");
  EXPECT_EQ(open_error(dir), (dir / "sampling_frequency").string() +
                                 ": sampling frequency 3000000 Hz is outside 1..1000 Hz (the "
                                 "range of --odr)");
  put(dir / "sampling_frequency", "1000.5\n");
  EXPECT_EQ(open_error(dir), (dir / "sampling_frequency").string() +
                                 ": sampling frequency 1000.5 Hz is outside 1..1000 Hz (the "
                                 "range of --odr)");
  put(dir / "sampling_frequency", "0.5\n");
  EXPECT_EQ(open_error(dir), (dir / "sampling_frequency").string() +
                                 ": sampling frequency 0.5 Hz is outside 1..1000 Hz (the range "
                                 "of --odr)");
  // The prefixed file is named when it is the one read.
  dir = iio_fixture();
  std::filesystem::remove(dir / "sampling_frequency");
  put(dir / "in_accel_sampling_frequency", "3200\n");
  EXPECT_EQ(open_error(dir), (dir / "in_accel_sampling_frequency").string() +
                                 ": sampling frequency 3200 Hz is outside 1..1000 Hz (the range "
                                 "of --odr)");
}

TEST(IioSource, SamplingFrequencyAtTheEndsOfTheRangeIsAccepted) {
  const auto dir = iio_fixture();
  put(dir / "sampling_frequency", "1000.000000\n");
  EXPECT_DOUBLE_EQ(IioSource(dir).odr_hz(), 1000.0);
  put(dir / "sampling_frequency", "1\n");
  EXPECT_DOUBLE_EQ(IioSource(dir).odr_hz(), 1.0);
}

// Full scale from the scan element type (sysfs-bus-iio: [be|le]:[s|u]bits/storagebits[>>shift]).
TEST(IioSource, FullScaleFromTheScanElementType) {
  auto dir = iio_fixture();
  EXPECT_FALSE(IioSource(dir).full_scale().has_value());  // no type file: unknown
  std::filesystem::create_directories(dir / "scan_elements");
  put(dir / "scan_elements" / "in_accel_x_type", "le:s12/16>>4\n");  // LIS3DH: 12 bit signed
  EXPECT_EQ(IioSource(dir).full_scale(), (RawFullScale{-2048, 2047}));
  put(dir / "scan_elements" / "in_accel_x_type", "be:s16/16\n");
  EXPECT_EQ(IioSource(dir).full_scale(), (RawFullScale{-32768, 32767}));
  put(dir / "scan_elements" / "in_accel_x_type", "le:s10/16X3>>6\n");
  EXPECT_EQ(IioSource(dir).full_scale(), (RawFullScale{-512, 511}));
  // The shared type, unsigned: [0, 2^10 - 1].
  std::filesystem::remove(dir / "scan_elements" / "in_accel_x_type");
  put(dir / "scan_elements" / "in_accel_type", "le:u10/16\n");
  EXPECT_EQ(IioSource(dir).full_scale(), (RawFullScale{0, 1023}));
  // Kernel 5.11 and later: the attributes in buffer0/.
  dir = iio_fixture();
  std::filesystem::create_directories(dir / "buffer0");
  put(dir / "buffer0" / "in_accel_x_type", "le:s14/16>>2\n");
  EXPECT_EQ(IioSource(dir).full_scale(), (RawFullScale{-8192, 8191}));
}

TEST(IioSource, MalformedScanElementTypeIsNamed) {
  const auto dir = iio_fixture();
  std::filesystem::create_directories(dir / "scan_elements");
  const auto file = dir / "scan_elements" / "in_accel_x_type";
  for (const std::string bad : {"s12/16", "le:x12/16", "le:s12", "le:s40/64", "le:s16/8",
                                "le:s12/16>4", "le:s12/16>>", "le:s12/16 junk"}) {
    put(file, bad + "\n");
    EXPECT_EQ(open_error(dir), file.string() +
                                   ": not a scan element type ([be|le]:[s|u]bits/storagebits"
                                   "[>>shift]): \"" +
                                   bad + "\"")
        << bad;
  }
}

// in_accel_mount_matrix, rows of device = M * chip (kernel iio_read_mount_matrix()): the rows
// "0, 1, 0; -1, 0, 0; 0, 0, 1" say device X = chip +y, device Y = chip -x, Z = z: "+y-x+z". A
// 45 deg turn is no signed permutation and is refused, naming the file; none is the identity.
TEST(IioSource, MountMatrixBecomesAMappingOrIsRefused) {
  const auto dir = iio_fixture();
  EXPECT_EQ(IioSource(dir).mount_mapping(), 0);
  put(dir / "in_accel_mount_matrix", "0, 1, 0; -1, 0, 0; 0, 0, 1\n");
  EXPECT_EQ(IioSource(dir).mount_mapping(), *calib::parse_mapping("+y-x+z"));
  put(dir / "in_accel_mount_matrix",
      "0.7071068, -0.7071068, 0; 0.7071068, 0.7071068, 0; 0, 0, 1\n");
  const auto why = open_error(dir);
  EXPECT_EQ(why.rfind((dir / "in_accel_mount_matrix").string(), 0), 0u) << why;
  EXPECT_NE(why.find("not a signed axis permutation"), std::string::npos) << why;
  put(dir / "in_accel_mount_matrix", "1, 0; 0, 1\n");
  EXPECT_NE(open_error(dir).find("not a mount matrix"), std::string::npos);
}

// The command line: inclino-device exits 2 with the message, not SIGABRT.
using testutil::Run;

Run run_device(const std::string& args) {
  return testutil::run_shell("timeout 20 " + std::string(INCLINO_BINARY_DIR) +
                             "/bin/inclino-device " + args);
}

TEST(IioSourceCli, ARateBeyondTheLoopsRangeExitsWithStatus2) {
  const auto bin = std::filesystem::path(INCLINO_BINARY_DIR) / "bin" / "inclino-device";
  ASSERT_TRUE(std::filesystem::exists(bin)) << bin << ": build inclino-device first";
  const auto dir = iio_fixture();
  put(dir / "sampling_frequency", "3000000\n");
  const auto store = dir.parent_path() / "device.store";
  const auto r =
      run_device("--can none --sensor iio:" + dir.string() + " --store " + store.string());
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("sampling frequency 3000000 Hz is outside 1..1000 Hz"), std::string::npos)
      << r.out;
}

// The plausibility limits: an empty |g| range and values outside their ranges are usage errors.
TEST(DeviceCli, UnusableSensorLimitsExitWithStatus2) {
  const auto store = iio_fixture().parent_path() / "device.store";
  const std::string base = "--can none --sensor sim --store " + store.string() + " ";
  auto r = run_device(base + "--accel-min-g 1.2 --accel-max-g 1.1");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_NE(r.out.find("--accel-min-g/--accel-max-g: the |g| range needs 0 <= min_g < max_g"),
            std::string::npos)
      << r.out;
  for (const char* bad : {"--stuck-samples 1", "--accel-fault-ms -1", "--accel-max-g 11",
                          "--saturation-fault-ms -5"}) {
    r = run_device(base + bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.out;
  }
}

}  // namespace
}  // namespace inclino::device
