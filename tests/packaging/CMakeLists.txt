# Packaging: the install tree, the systemd unit's command line, --version, and the packager's
# build without the test libraries.
set(INCLINO_PACKAGING_ARGS --build ${CMAKE_BINARY_DIR} --prefix ${CMAKE_INSTALL_PREFIX}
                           --source ${INCLINO_ROOT})
add_test(NAME packaging.install_tree
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_install.py tree
                 ${INCLINO_PACKAGING_ARGS})
add_test(NAME packaging.unit_command
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_install.py run
                 ${INCLINO_PACKAGING_ARGS})
add_test(NAME packaging.version
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_version.py
                 ${CMAKE_BINARY_DIR}/bin ${PROJECT_VERSION})
add_test(NAME packaging.no_test_libraries
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_no_test_libraries.sh ${INCLINO_ROOT})
set_tests_properties(packaging.install_tree packaging.unit_command PROPERTIES LABELS tool
                     TIMEOUT 120 ENVIRONMENT PYTHONDONTWRITEBYTECODE=1)
set_tests_properties(packaging.version PROPERTIES LABELS unit TIMEOUT 30)
set_tests_properties(packaging.no_test_libraries PROPERTIES LABELS tool TIMEOUT 300)
