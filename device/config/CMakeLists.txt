# device/config/: DeviceConfig, the values the object dictionary stores. Header-only.
inclino_library(inclino_device_config inclino_protocol)
