#!/usr/bin/env python3
"""Write a bedload particle CSV (bed.csv format) as a LAMMPS data file
(atom_style sphere): type 1 = mobile grain, type 2 = fixed grain.
Atom IDs follow the CSV row order (ID = row + 1), so the two codes' final
states can be compared particle by particle.

usage: bed2lammps.py BED.csv DENSITY LX LY ZHI OUT.data
"""
import csv
import sys


def main():
    bed, rho, lx, ly, zhi, out = sys.argv[1:7]
    rho, lx, ly, zhi = float(rho), float(lx), float(ly), float(zhi)
    with open(bed) as f:
        rows = list(csv.DictReader(f))
    lines = [
        f"bedload bed {bed}: {len(rows)} grains",
        "",
        f"{len(rows)} atoms",
        "2 atom types",
        "",
        f"0 {lx!r} xlo xhi",
        f"0 {ly!r} ylo yhi",
        f"0 {zhi!r} zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    for k, r in enumerate(rows):
        t = 2 if r["fixed"].strip() in ("1", "true") else 1
        x = float(r["x"]) % lx
        y = float(r["y"]) % ly
        lines.append(f"{k + 1} {t} {r['d']} {rho!r} {x!r} {y!r} {r['z']}")
    lines += ["", "Velocities", ""]
    for k, r in enumerate(rows):
        fixed = r["fixed"].strip() in ("1", "true")
        v = ["0"] * 6 if fixed else [r[c] for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
        lines.append(f"{k + 1} " + " ".join(v))
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
