# Every *_test.cpp here is one part of the unit-test binary.
file(GLOB INCLINO_GATEWAY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
inclino_gtest(gateway_unit_tests unit SOURCES ${INCLINO_GATEWAY_TESTS}
              LIBS inclino_gateway)
add_dependencies(gateway_unit_tests inclino-gateway)
target_compile_definitions(gateway_unit_tests PRIVATE
                           INCLINO_GATEWAY_BIN="$<TARGET_FILE:inclino-gateway>")
