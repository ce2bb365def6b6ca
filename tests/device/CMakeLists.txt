# Every *_test.cpp here is one part of the unit-test binary.
file(GLOB INCLINO_DEVICE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
inclino_gtest(device_unit_tests unit
  SOURCES ${INCLINO_DEVICE_TESTS}
  LIBS inclino_device)
