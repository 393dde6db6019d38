#!/usr/bin/env python3
"""Tile a periodic settled bed NX x NY times in x and y (a wider box, the same
bed depth): the N-scaling benchmark of docs/performance.md.

usage: tile_bed.py BED.csv LX LY NX NY OUT.csv
The tiled bed is periodic in the box NX*LX by NY*LY (pass those as
domain.lx and domain.ly).
"""
import csv
import sys

bed, lx, ly, nx, ny, out = sys.argv[1:7]
lx, ly, nx, ny = float(lx), float(ly), int(nx), int(ny)
with open(bed) as f:
    r = csv.reader(f)
    head = next(r)
    rows = list(r)
ix, iy = head.index("x"), head.index("y")
with open(out, "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(head)
    for a in range(nx):
        for b in range(ny):
            for row in rows:
                row = list(row)
                row[ix] = repr(float(row[ix]) % lx + a * lx)
                row[iy] = repr(float(row[iy]) % ly + b * ly)
                w.writerow(row)
