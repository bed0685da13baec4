#!/usr/bin/env python3
"""Writes a seed corpus for the `decode` target: one valid frame of each message type, built here
independently of the Rust code (zlib's CRC-32 and a COBS encoder written from the description in
docs/protocol.md), so the seeds also check that the documentation is enough to implement the
protocol. Run from crates/protocol/fuzz: python3 make-seeds.py"""
import os
import struct
import zlib


def cobs(data):
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(byte)
            if len(block) == 254:
                out += bytes([255]) + block
                block = bytearray()
    out += bytes([len(block) + 1]) + block
    return bytes(out)


def frame(message_type, seq, payload):
    body = bytes([1, message_type]) + struct.pack("<H", seq) + payload
    body += struct.pack("<I", zlib.crc32(body))
    return cobs(body) + b"\0"


FRAMES = [
    frame(0x01, 0, bytes([1]) + struct.pack("<I", 63) + bytes([5]) + b"1.0.0"),
    frame(0x10, 1, b""),
    frame(0x11, 2, struct.pack("<HHf", 1, 15, 80.0) + bytes([10]) + b"shifter_mm"),
    frame(0x12, 3, bytes([0]) + struct.pack("<H", 3)),
    frame(0x12, 4, bytes([1, 10]) + b"shifter_mm"),
    frame(0x13, 5, struct.pack("<HHf", 1, 1, 120.0)),
    frame(0x13, 6, struct.pack("<HHf", 2, 3, -150.0)),
    frame(0x14, 7, struct.pack("<HHfB", 1, 1, 120.0, 0)),
    frame(0x20, 8, struct.pack("<HB", 3, 1)),
    frame(0x20, 9, struct.pack("<HB", 4, 2)),
    frame(0x21, 10, struct.pack("<HBB", 3, 1, 0)),
    frame(0x30, 11, struct.pack("<I7fB", 1000, 1.5, -20, 0, 270, 110, -60, 7.4, 1)),
]

if __name__ == "__main__":
    os.makedirs("corpus/decode", exist_ok=True)
    # The decode target's first byte is the chunk size it cuts the stream into.
    for i, f in enumerate(FRAMES):
        with open(f"corpus/decode/seed{i:02}", "wb") as out:
            out.write(bytes([7]) + f)
    with open("corpus/decode/all", "wb") as out:
        out.write(bytes([255]) + b"".join(FRAMES))
