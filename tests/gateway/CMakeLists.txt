# tests/gateway/ mirrors gateway/: every *_test.cpp below here is one part of the unit-test binary.
# inclino_device: calibration_inprocess_test runs a calibration against a real device in process.
file(GLOB_RECURSE INCLINO_GATEWAY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
inclino_gtest(gateway_unit_tests unit SOURCES ${INCLINO_GATEWAY_TESTS}
              LIBS inclino_gateway inclino_device)
add_dependencies(gateway_unit_tests inclino-gateway)
target_compile_definitions(gateway_unit_tests PRIVATE
                           INCLINO_GATEWAY_BIN="$<TARGET_FILE:inclino-gateway>")

# The batch report (gateway/report/batch_report.hpp): batch_report_tool (test-only) writes it from
# result.json files; junitparser (python3-junitparser) reads the JUnit XML back.
add_executable(batch_report_tool report/batch_report_tool.cpp)
set_target_properties(batch_report_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(batch_report_tool PRIVATE inclino_gateway)
add_test(NAME gateway.batch_junit
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report/batch_junit_check.py
                 $<TARGET_FILE:batch_report_tool> ${CMAKE_CURRENT_BINARY_DIR}/batch_junit)
set_tests_properties(gateway.batch_junit PROPERTIES LABELS unit TIMEOUT 60)
