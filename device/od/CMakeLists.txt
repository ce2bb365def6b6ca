# device/od/: the node state and every object-dictionary entry bound to its storage and hooks.
inclino_library(inclino_device_od inclino_device_config inclino_device_canopen inclino_device_security
                inclino_device_sensor inclino_protocol inclino_crypto inclino_sim OpenSSL::Crypto)
