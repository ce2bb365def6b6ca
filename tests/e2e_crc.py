"""CRC-8/SAE-J1850 and the E2E CRC of the Tilt, Raw and Alarm frames, written from their
definition (SPEC section 4), not from the C++ code, for the tests and benchmarks that build or
check frames: poly 0x1D, init 0xFF, xorout 0xFF, no reflection; check("123456789") = 0x4B. The E2E
CRC is that CRC over the CAN ID's low byte, its high byte and data bytes 0..6."""


def crc8_j1850(data):
    """CRC-8/SAE-J1850 of the bytes `data`, one bit at a time."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def e2e_crc(can_id, data7):
    """The E2E byte (data byte 7) of a frame with identifier `can_id` and data bytes 0..6."""
    return crc8_j1850(bytes([can_id & 0xFF, (can_id >> 8) & 0xFF]) + bytes(data7))


assert crc8_j1850(b"123456789") == 0x4B
