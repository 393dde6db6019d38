#!/usr/bin/env python3
"""Renumber a bed CSV along the Morton (Z-order) curve that bedload's
`settle.order = "morton"` uses (engine::neighbor::morton_order): cubic cells
of the largest diameter, x, y wrapped into the periodic box, cell indices
interleaved x lowest, then y, then z; grains in one cell keep their order.
A bed bedload settles today comes out in this order; this puts an older bed
or a tiled one (bench/tile_bed.py) in it too.

usage: morton_bed.py BED.csv LX LY OUT.csv
"""
import csv
import math
import sys

bed, lx, ly, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
with open(bed) as f:
    r = csv.reader(f)
    head = next(r)
    rows = list(r)
ix, iy, iz, idd = (head.index(k) for k in ("x", "y", "z", "d"))
cell = max(float(row[idd]) for row in rows)


def spread(v):
    v &= 0x1FFFFF
    out = 0
    for b in range(21):
        out |= ((v >> b) & 1) << (3 * b)
    return out


def index(v):
    return min(max(math.floor(v / cell), 0), 0x1FFFFF)


def key(k):
    row = rows[k]
    x = float(row[ix]) % lx
    y = float(row[iy]) % ly
    z = float(row[iz])
    return (spread(index(x)) | spread(index(y)) << 1 | spread(index(z)) << 2, k)


order = sorted(range(len(rows)), key=key)
with open(out, "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(head)
    w.writerows(rows[k] for k in order)
