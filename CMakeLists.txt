# inclino: CAN-bus inclinometer product stack.
# Layers (one-way): calib (Eigen) <- sim, protocol <- bus <- device, gateway. See the README.
cmake_minimum_required(VERSION 3.25)
project(inclino VERSION 0.2.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Debug info in RelWithDebInfo builds. CI turns it off (.ci/run): -g nearly doubled the compile
# time of the test files (tests/device/device_services_test.cpp: 36 s with, 19 s without, 2026-12-17).
option(INCLINO_DEBUG_INFO "Debug info (-g) in RelWithDebInfo builds" ON)
if(NOT INCLINO_DEBUG_INFO)
  string(REPLACE "-g" "" CMAKE_CXX_FLAGS_RELWITHDEBINFO "${CMAKE_CXX_FLAGS_RELWITHDEBINFO}")
endif()
option(INCLINO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(INCLINO_BENCHMARKS "Build the benchmarks" ON)
# Warnings as errors is for development builds (scripts/test and CI turn it on); a user's or a
# packager's build with another compiler version warns but does not stop on a new warning.
option(INCLINO_WERROR "Treat warnings as errors" OFF)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(INCLINO_WERROR)
  add_compile_options(-Werror)
endif()
if(INCLINO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Dependencies, found the CMake way; nothing is vendored.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(ZLIB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# Every header is included from the repository root: #include "calib/model.hpp".
set(INCLINO_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

add_subdirectory(calib)
add_subdirectory(sim)
add_subdirectory(protocol)
add_subdirectory(crypto)
add_subdirectory(bus)
add_subdirectory(device)
add_subdirectory(gateway)

enable_testing()
include(GoogleTest)
add_subdirectory(tests)
if(INCLINO_BENCHMARKS)
  add_subdirectory(bench)
endif()
