# device/canopen/: the CiA 301 services: SDO server, NMT, EMCY, the PDO publisher, the transmit trace.
inclino_library(inclino_device_canopen inclino_protocol)
