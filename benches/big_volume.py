#!/usr/bin/env python3
"""Writes a volume bigger than the device: a u16 raw file and its JSON
sidecar (standard library only, one row at a time, no array in memory).

    python3 benches/big_volume.py OUT_DIR [X Y Z]

The default, 2048 x 2048 x 512 voxels of 0.25 x 0.25 x 1 mm, is 4 GiB on disk
(8 GiB as the f32 values a device holds, past lavapipe's 2 GiB heap): nested
ellipsoids of soft tissue (1000), a bone shell (2200) and brain (1060) in air
(0). Render it from disk in pieces (docs/performance.md, "Region reads"):

    voxray render OUT_DIR/big.json --size 512x512 --stats -o big.png
"""

import json
import math
import os
import struct
import sys


SHELLS = (((0.92, 0.95, 0.9), 1000), ((0.85, 0.88, 0.82), 2200), ((0.8, 0.83, 0.77), 1060))


def widths(nx, y, z):
    """Each shell's width in voxels along the row at normalised y, z in
    [-1, 1] (0 where the row misses it): the row is a function of these."""
    out = []
    for (a, b, c), _ in SHELLS:
        inside = 1.0 - (y / b) ** 2 - (z / c) ** 2
        out.append(round(a * math.sqrt(inside) * nx) if inside > 0 else 0)
    return tuple(out)


def row(nx, key):
    """One row of voxels along x, centred spans of each shell's width."""
    values = [0] * nx
    # Outer to inner: each shell overwrites the span of the one outside it.
    for width, (_, value) in zip(key, SHELLS):
        lo = (nx - width) // 2
        values[lo:lo + width] = [value] * width
    return struct.pack(f"<{nx}H", *values)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    nx, ny, nz = (int(v) for v in sys.argv[2:5]) if len(sys.argv) > 4 else (2048, 2048, 512)
    os.makedirs(out, exist_ok=True)
    raw = os.path.join(out, "big.raw")
    # Many rows share their widths: each pattern is packed once.
    cache = {}
    with open(raw, "wb") as f:
        for k in range(nz):
            z = (k + 0.5) / nz * 2 - 1
            for j in range(ny):
                y = (j + 0.5) / ny * 2 - 1
                key = widths(nx, y, z)
                if key not in cache:
                    cache[key] = row(nx, key)
                f.write(cache[key])
    with open(os.path.join(out, "big.json"), "w") as f:
        json.dump({"raw_file": "big.raw", "dims_xyz": [nx, ny, nz], "dtype": "uint16",
                   "spacing_xyz": [0.25, 0.25, 1.0], "byte_order": "little"}, f)
    print(f"wrote {raw}: {nx}x{ny}x{nz} u16, {nx * ny * nz * 2 / 2**30:.2f} GiB")


if __name__ == "__main__":
    main()
