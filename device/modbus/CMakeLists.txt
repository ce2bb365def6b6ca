# device/modbus/: the Modbus RTU slave (libmodbus) over the register map of protocol/.
inclino_library(inclino_device_modbus inclino_device_node PkgConfig::MODBUS)
