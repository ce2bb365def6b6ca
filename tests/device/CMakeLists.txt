# tests/device/ mirrors device/: every *_test.cpp below here is one part of the unit-test binary.
file(GLOB_RECURSE INCLINO_DEVICE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
inclino_gtest(device_unit_tests unit
  SOURCES ${INCLINO_DEVICE_TESTS}
  LIBS inclino_device inclino_crypto ZLIB::ZLIB)
# The CLI tests run the device binary.
add_dependencies(device_unit_tests inclino-device)

# store_hammer: the store/kill test's write loop as a program, for trying the store by hand.
add_executable(store_hammer store/store_hammer.cpp)
target_link_libraries(store_hammer PRIVATE inclino_device)
set_target_properties(store_hammer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
