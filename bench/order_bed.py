#!/usr/bin/env python3
"""Renumber a bed CSV in slabs: the cells (cubes of the largest diameter) are
cut into slabs W cells wide across the box's longer horizontal side, the
slabs come in order along it, and within a slab the grains follow a Morton
(Z-order) curve, the cell indices' bits interleaved (x, y wrapped into the
periodic box; grains in one cell keep their order). W = 1 is bedload's `settle.order = "slabs"`
(engine::neighbor::slab_order), the order of a bed it settles itself;
W = 0 the plain Morton curve (`"morton"`). Other widths were an experiment
of docs/performance.md ("Cost against N"): which order keeps a large bed's
working set in cache.

usage: order_bed.py BED.csv LX LY W OUT.csv
"""
import csv
import math
import sys

bed, lx, ly, w, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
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
    cx = index(float(row[ix]) % lx)
    cy = index(float(row[iy]) % ly)
    cz = index(float(row[iz]))
    if w == 0:
        return (0, spread(cx) | spread(cy) << 1 | spread(cz) << 2, k)
    along, across = (cx, cy) if lx >= ly else (cy, cx)
    # within the slab: the Morton curve of (position in the slab, across, z)
    return (along // w, spread(along % w) | spread(across) << 1 | spread(cz) << 2, k)


order = sorted(range(len(rows)), key=key)
with open(out, "w", newline="") as f:
    wr = csv.writer(f, lineterminator="\n")
    wr.writerow(head)
    wr.writerows(rows[k] for k in order)
