# Packaging: --version of both binaries.
add_test(NAME packaging.version
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_version.py
                 ${CMAKE_BINARY_DIR}/bin ${PROJECT_VERSION})
set_tests_properties(packaging.version PROPERTIES LABELS unit TIMEOUT 30)
