# tests/crypto/: the secret file and the Raw frames' MAC.
inclino_gtest(crypto_unit_tests unit SOURCES secret_test.cpp raw_mac_test.cpp LIBS inclino_crypto)
