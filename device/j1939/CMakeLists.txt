# device/j1939/: the J1939 node (address claim, PGNs) and its link to the kernel J1939 socket.
inclino_library(inclino_device_j1939 inclino_device_node inclino_bus)
