# Every *_test.cpp here is one part of the unit-test binary.
file(GLOB INCLINO_PROTOCOL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
# tests/protocol: unit tests of the codecs and tables (label unit), the generated-file drift
# checks (unit), and the cross-checks with independent tools on the host (label tool).
inclino_gtest(protocol_unit_tests unit
  SOURCES ${INCLINO_PROTOCOL_TESTS}
  LIBS inclino_protocol)

add_executable(protocol_tool protocol_tool.cpp)
set_target_properties(protocol_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(protocol_tool PRIVATE inclino_protocol nlohmann_json::nlohmann_json)

# The committed DBC is exactly `inclino-gateway dbc --node 1`.
add_test(NAME protocol_dbc_matches_gateway
  COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:inclino-gateway>;dbc;--node;1"
          -DEXPECTED=${INCLINO_ROOT}/dbc/inclino.dbc
          "-DREGENERATE=build/bin/inclino-gateway dbc --node 1 --out dbc/inclino.dbc"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_output.cmake)
set_tests_properties(protocol_dbc_matches_gateway PROPERTIES LABELS unit)

# canmatrix (python3-canmatrix for /usr/bin/python3) reads the DBC and agrees with the C++ codecs.
add_test(NAME protocol_canmatrix_crosscheck
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/canmatrix_crosscheck.py
          ${INCLINO_ROOT}/dbc/inclino.dbc $<TARGET_FILE:protocol_tool>)
set_tests_properties(protocol_canmatrix_crosscheck PROPERTIES LABELS tool TIMEOUT 300)

# The EDS follows CiA 306 and holds every OD entry.
add_test(NAME protocol_eds_check
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/eds_check.py
          $<TARGET_FILE:inclino-gateway> $<TARGET_FILE:protocol_tool>)
set_tests_properties(protocol_eds_check PROPERTIES LABELS tool TIMEOUT 120)

# The CLI: help text, node range, --out.
add_test(NAME protocol_gateway_dbc_cli
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/gateway_dbc_cli.py
          $<TARGET_FILE:inclino-gateway>)
set_tests_properties(protocol_gateway_dbc_cli PROPERTIES LABELS unit)

# J1939: the committed J1939 DBC is exactly `inclino-gateway dbc --j1939`, and
# canmatrix reads it and decodes the C++ J1939 encoders' payloads (j1939_tool samples).
add_executable(j1939_tool j1939_tool.cpp)
set_target_properties(j1939_tool PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
target_link_libraries(j1939_tool PRIVATE inclino_protocol nlohmann_json::nlohmann_json)
add_test(NAME protocol_j1939_dbc_matches_gateway
  COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:inclino-gateway>;dbc;--j1939"
          -DEXPECTED=${INCLINO_ROOT}/dbc/inclino-j1939.dbc
          "-DREGENERATE=build/bin/inclino-gateway dbc --j1939 --out dbc/inclino-j1939.dbc"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_output.cmake)
set_tests_properties(protocol_j1939_dbc_matches_gateway PROPERTIES LABELS unit)
add_test(NAME protocol_j1939_canmatrix_check
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/j1939_canmatrix_check.py
          ${INCLINO_ROOT}/dbc/inclino-j1939.dbc $<TARGET_FILE:j1939_tool>)
set_tests_properties(protocol_j1939_canmatrix_check PROPERTIES LABELS tool TIMEOUT 120)
