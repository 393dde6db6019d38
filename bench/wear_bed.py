#!/usr/bin/env python3
"""Wear a bed's order down as a flowing bed wears it: a random fraction F of
the grains (seeded) trade their rows among themselves, the others keep
theirs. In run 2 of the full-length study a third of the grains ended in
another slab than they started in, most of them grains that had been in
transport and could be anywhere in the bed; F = 0.33 mimics that, F = 1
is a random order. docs/performance.md ("The re-sort at rebuilds").

usage: wear_bed.py BED.csv F SEED OUT.csv
"""
import random
import sys

bed, frac, seed, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
with open(bed) as f:
    head = f.readline()
    rows = f.readlines()
rng = random.Random(seed)
picked = sorted(rng.sample(range(len(rows)), round(frac * len(rows))))
moved = picked[:]
rng.shuffle(moved)
new = rows[:]
for a, b in zip(picked, moved):
    new[a] = rows[b]
with open(out, "w") as f:
    f.write(head)
    f.writelines(new)
