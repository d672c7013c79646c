#!/usr/bin/env python3
"""Writes assets/heightmap.png: the hand-made 16-bit heightmap of levels/heightmap.ron.

A bay in the south-east, a ridge in the north-west, a lake in the west and
gentle hills: the kind of input the paper's Figure 1 shows. Pure standard
library, so it runs anywhere: python3 tools/make_heightmap.py
"""
import math
import struct
import zlib

W = H = 384


def height(x, y):
    u, v = x / W, y / H
    ridge = 0.55 * math.exp(-((u + v - 0.35) ** 2) / 0.02)
    bay = -0.75 * math.exp(-(((u - 0.85) ** 2) + ((v - 0.9) ** 2)) / 0.06)
    lake = -0.55 * math.exp(-(((u - 0.2) ** 2) + ((v - 0.62) ** 2)) / 0.006)
    hills = 0.08 * math.sin(u * 17.0 + 1.3) * math.cos(v * 13.0 + 0.4)
    return 0.45 + ridge + bay + lake + hills


def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def main():
    rows = [[height(x, y) for x in range(W)] for y in range(H)]
    lo = min(min(r) for r in rows)
    hi = max(max(r) for r in rows)
    raw = b"".join(
        b"\x00" + b"".join(struct.pack(">H", int(65535 * (v - lo) / (hi - lo))) for v in row) for row in rows
    )
    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", W, H, 16, 0, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 9))
        + chunk(b"IEND", b"")
    )
    with open("assets/heightmap.png", "wb") as f:
        f.write(png)


if __name__ == "__main__":
    main()
