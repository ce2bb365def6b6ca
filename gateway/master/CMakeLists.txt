# gateway/master/: the CANopen master side: SDO client, its bus-load budget, NMT and LSS masters.
inclino_library(inclino_gateway_master inclino_gateway_common inclino_protocol inclino_bus)
