// Mounting orientation: how the sensor's axes sit in the housing, and a rotation taught by a
// level zero-set. AN4508 warns that axis signs may need reversing to match the body.
//
//   a_housing = M * a_sensor     M: a signed axis permutation, one of 48: the 24 rotations
//                                (det M = +1) and the 24 reflections (det M = -1) that a sensor
//                                with one reversed axis needs
//   a_body    = R * a_housing    R: the rotation taught by level_teach() (identity by default)
//
// A mapping's name lists, for housing X, Y and Z in turn, the sensor axis that measures it with
// its sign: "+x+y+z" is the identity, "+x+y-z" the Z axis reversed (a reflection), "+y-x+z" a
// 90 deg turn about Z (housing X = sensor +y, housing Y = sensor -x). Codes 0..47 (the stored and
// bus value): permutation index * 8 + sign bits, permutations in the order xyz xzy yxz yzx zxy
// zyx, sign bit 0 housing X negative, bit 1 Y, bit 2 Z; code 0 is the identity.
//
// Linux IIO `in_accel_mount_matrix` ("x1, y1, z1; x2, y2, z2; x3, y3, z3", industrialio-core.c)
// is the same kind of matrix, row by row: device = M * sensor (iio bindings "mount-matrix").
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>

#include "calib/positions.hpp"

namespace inclino::calib {

inline constexpr int kMappingCount = 48;
inline constexpr int kMappingIdentity = 0;

// M of mapping `code` (0..47); the identity for a code out of range.
Eigen::Matrix3d mapping_matrix(int code);
// "+x+y+z" style name of `code`; "" for a code out of range.
std::string mapping_name(int code);
// The code of a name ("+x+y-z"; a missing sign means +, case-insensitive); nullopt when it is
// not one of the 48 (an axis twice, a letter other than x y z).
std::optional<int> parse_mapping(std::string_view name);
// The code of a signed permutation matrix (entries within `tolerance` of 0 or +-1); nullopt for
// any other matrix.
std::optional<int> mapping_code(const Eigen::Matrix3d& m, double tolerance = 1e-6);
// Whether `code` is a proper rotation (det +1) rather than a reflection.
bool mapping_is_rotation(int code);

// The six-position face the sensor lies on while the housing lies on `housing` (the position
// whose target is M^T target(housing)); the calibration is solved in sensor axes on it.
Position sensor_face(int code, Position housing);
// The housing face while the sensor lies on `sensor` (target M target(sensor)): what an
// operator is told to place.
Position housing_face(int code, Position sensor);

// The smallest rotation R with R * g_housing / |g_housing| = (0, 0, 1): the housing as it sits
// now reads level afterwards (pitch 0, roll 0). Upside down (g within 1e-9 of -Z) it turns 180
// deg about X. nullopt for a zero or non-finite vector.
std::optional<Eigen::Matrix3d> level_teach(const Eigen::Vector3d& g_housing);

// The rotation of a rotation vector (axis times angle, rad); the identity for a zero vector.
Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& v_rad);
// The rotation vector of a rotation matrix, rad (inverse of rotation_from_vector).
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);

// Parses an IIO mount matrix ("x1, y1, z1; x2, y2, z2; x3, y3, z3"); nullopt unless it has nine
// finite numbers and is orthogonal within 1e-3 (a rotation or reflection).
std::optional<Eigen::Matrix3d> parse_iio_mount_matrix(std::string_view text);

}  // namespace inclino::calib
