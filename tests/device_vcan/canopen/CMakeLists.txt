# inclino-device against the independent CANopen master node-canopen (npm canopen 6.2.1, pinned
# by package-lock.json), on vcan0 through can_relay.py. One CTest test per file (node --test).
#
# node_modules are NOT installed here: scripts/test runs `npm ci` into ${INCLINO_CANOPEN_NPM_DIR}
# on the host before the vcan VM boots (the VM sees the host read-only). By hand:
#   mkdir -p build/canopen-npm && cp tests/device_vcan/canopen/package*.json build/canopen-npm/ &&
#   (cd build/canopen-npm && npm ci)
find_program(INCLINO_NODE node)
if(NOT INCLINO_NODE)
  set(INCLINO_NODE node) # not installed yet: the tests then fail saying so
endif()
set(INCLINO_CANOPEN_NPM_DIR ${CMAKE_BINARY_DIR}/canopen-npm)

foreach(part pdo sdo nmt sync emcy lss)
  inclino_vcan_test(vcan.canopen.${part} 600 ${CMAKE_CURRENT_SOURCE_DIR}
                    ${INCLINO_NODE} --test test_${part}.js)
  set_tests_properties(vcan.canopen.${part} PROPERTIES ENVIRONMENT
    "${INCLINO_VCAN_ENV};NODE_PATH=${INCLINO_CANOPEN_NPM_DIR}/node_modules")
endforeach()
set_tests_properties(vcan.canopen.lss PROPERTIES COST 38)
