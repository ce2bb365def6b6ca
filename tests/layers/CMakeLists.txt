# The include direction: every #include follows the library targets' links, which have no cycle.
add_test(NAME layers.include_direction
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${INCLINO_ROOT})
set_tests_properties(layers.include_direction PROPERTIES LABELS unit TIMEOUT 60)
