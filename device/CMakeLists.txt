# device/: inclino-device. This folder is the node (device.*: the services wired to one bus and
# one sensor); the folders below it are the services; j1939/ and modbus/ are the other two
# transports, which serve the node; main.cpp composes them.
foreach(dir config sensor canopen lss security od store)
  add_subdirectory(${dir})
endforeach()
inclino_library(inclino_device_node inclino_device_od inclino_device_store inclino_device_lss
                inclino_device_canopen inclino_device_sensor inclino_device_security inclino_bus
                nlohmann_json::nlohmann_json OpenSSL::Crypto)
add_subdirectory(j1939)
add_subdirectory(modbus)
# Everything of the device, for main.cpp, the tests and the benchmarks.
add_library(inclino_device INTERFACE)
target_link_libraries(inclino_device INTERFACE inclino_device_node inclino_device_j1939
                      inclino_device_modbus fmt::fmt)
add_executable(inclino-device main.cpp)
target_link_libraries(inclino-device PRIVATE inclino_device inclino_app CLI11::CLI11)
