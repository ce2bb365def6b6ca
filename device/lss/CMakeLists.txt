# device/lss/: the CiA 305 LSS slave.
inclino_library(inclino_device_lss inclino_protocol)
