# inclino: CAN-bus inclinometer product stack.
# Layers (one-way): calib (Eigen) <- sim, protocol <- bus; crypto; app (header-only) <- device,
# gateway.
# One folder is one static library; docs/architecture.md draws the graph, and the CTest
# layers.include_direction checks every #include against these targets' links.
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
option(INCLINO_TESTS "Build the tests (needs GoogleTest)" ON)
option(INCLINO_BENCHMARKS "Build the benchmarks (needs Google Benchmark)" ON)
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
if(INCLINO_TESTS)
  find_package(GTest REQUIRED)
endif()
if(INCLINO_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Every header is included from the repository root: #include "calib/model.hpp".
set(INCLINO_ROOT ${CMAKE_CURRENT_SOURCE_DIR})

# inclino_library(NAME DEPS...): this folder's library, from its own *.cpp (not its subfolders',
# not main.cpp), linked to DEPS. A folder of headers only gives an INTERFACE library.
function(inclino_library name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  list(REMOVE_ITEM sources ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
  if(sources)
    add_library(${name} STATIC ${sources})
    target_include_directories(${name} PUBLIC ${INCLINO_ROOT})
    target_link_libraries(${name} PUBLIC ${ARGN})
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${INCLINO_ROOT})
    target_link_libraries(${name} INTERFACE ${ARGN})
  endif()
endfunction()

add_subdirectory(calib)
add_subdirectory(sim)
add_subdirectory(protocol)
add_subdirectory(crypto)
add_subdirectory(bus)
add_subdirectory(app)
add_subdirectory(device)
add_subdirectory(gateway)
# cmake --install: binaries, DBC and EDS files, docs, the systemd unit and its config.
add_subdirectory(packaging)

if(INCLINO_TESTS)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()
if(INCLINO_BENCHMARKS)
  add_subdirectory(bench)
endif()
