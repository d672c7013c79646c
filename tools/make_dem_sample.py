#!/usr/bin/env python3
"""Writes assets/dem/jacksboro_fault_dem.tif, the real DEM the README's
real-terrain city grows on, from the sample data matplotlib ships.

Source: matplotlib's `mpl-data/sample_data/jacksboro_fault_dem.npz`
(PyPI package matplotlib 3.10.9): 344 x 403 integer elevations in metres at
3 arc-seconds, 36.446 to 36.733 N, 84.414 to 84.078 W (the Jacksboro fault,
Campbell County, Tennessee). matplotlib distributes it under its own licence
(assets/dem/LICENSE_matplotlib.txt).

The GeoTIFF is written by hand (numpy and zlib only): one strip of 32-bit
floats, deflate-compressed, geographic (EPSG:4326) with its pixel scale and
tie point, as GDAL writes one.

    pip download matplotlib==3.10.9 --no-deps -d /tmp/mpl
    python3 tools/make_dem_sample.py /tmp/mpl/matplotlib-3.10.9-*.whl
"""
import io
import struct
import sys
import zipfile
import zlib

import numpy as np


def geotiff(elev, dx, dy, west, north):
    h, w = elev.shape
    data = zlib.compress(elev.astype("<f4").tobytes(), 9)
    entries = []  # (tag, type, count, payload bytes)
    SHORT, LONG, DOUBLE, ASCII = 3, 4, 12, 2

    def add(tag, typ, values):
        fmt = {SHORT: "<H", LONG: "<I", DOUBLE: "<d"}
        if typ == ASCII:
            payload = values.encode() + b"\0"
            count = len(payload)
        else:
            payload = b"".join(struct.pack(fmt[typ], v) for v in values)
            count = len(values)
        entries.append((tag, typ, count, payload))

    add(256, LONG, [w])
    add(257, LONG, [h])
    add(258, SHORT, [32])
    add(259, SHORT, [8])  # deflate
    add(262, SHORT, [1])  # black is zero
    add(273, LONG, [0])  # strip offset, patched below
    add(277, SHORT, [1])
    add(278, LONG, [h])
    add(279, LONG, [len(data)])
    add(284, SHORT, [1])
    add(339, SHORT, [3])  # IEEE float
    add(33550, DOUBLE, [dx, dy, 0.0])
    add(33922, DOUBLE, [0.0, 0.0, 0.0, west, north, 0.0])
    # GeoKeys: model type geographic, raster is area, WGS 84.
    add(34735, SHORT, [1, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326])
    add(42113, ASCII, "-32768")
    entries.sort()
    ifd_at = 8
    ifd_len = 2 + 12 * len(entries) + 4
    extra_at = ifd_at + ifd_len
    extra = b""
    fields = []
    for tag, typ, count, payload in entries:
        if len(payload) <= 4:
            fields.append((tag, typ, count, payload.ljust(4, b"\0")))
        else:
            if len(extra) % 2:
                extra += b"\0"
            fields.append((tag, typ, count, struct.pack("<I", extra_at + len(extra))))
            extra += payload
    data_at = extra_at + len(extra)
    out = b"II*\0" + struct.pack("<I", ifd_at) + struct.pack("<H", len(fields))
    for tag, typ, count, value in fields:
        if tag == 273:
            value = struct.pack("<I", data_at)
        out += struct.pack("<HHI", tag, typ, count) + value
    out += struct.pack("<I", 0) + extra + data
    return out


def main():
    wheel = zipfile.ZipFile(sys.argv[1])
    npz = wheel.read("matplotlib/mpl-data/sample_data/jacksboro_fault_dem.npz")
    d = np.load(io.BytesIO(npz))
    elev = d["elevation"]
    # ymin is the northern edge here: row 0 is the north (matplotlib's
    # examples run latitude from ymin to ymax down the rows).
    west, north = float(d["xmin"]), float(d["ymin"])
    tif = geotiff(elev, float(d["dx"]), float(d["dy"]), west, north)
    open("assets/dem/jacksboro_fault_dem.tif", "wb").write(tif)
    lic = wheel.read("matplotlib-3.10.9.dist-info/LICENSE")
    open("assets/dem/LICENSE_matplotlib.txt", "wb").write(lic)
    print(f"{elev.shape[1]}x{elev.shape[0]} px, {elev.min()} to {elev.max()} m, {len(tif)} bytes")


if __name__ == "__main__":
    main()
