#!/usr/bin/env python3
"""Physical diagnostics of two final states run from the same bed (bedload's
particle CSV and LAMMPS's sorted dump), computed by the same code for both,
and the agreement check of bench/lammps/compare.sh.

usage: compare.py BED.csv BEDLOAD_FINAL.csv LAMMPS_FINAL.dump LX LY DENSITY TOL_JSON
Exits 1 when a diagnostic differs by more than its stated tolerance.
"""
import csv
import json
import math
import sys


def read_csv(p):
    with open(p) as f:
        rows = list(csv.DictReader(f))
    return [
        dict(
            x=float(r["x"]), y=float(r["y"]), z=float(r["z"]), d=float(r["d"]),
            v=(float(r["vx"]), float(r["vy"]), float(r["vz"])),
            w=(float(r["wx"]), float(r["wy"]), float(r["wz"])),
            fixed=r["fixed"].strip() in ("1", "true"),
        )
        for r in rows
    ]


def read_dump(p):
    with open(p) as f:
        lines = f.read().splitlines()
    k = next(i for i, l in enumerate(lines) if l.startswith("ITEM: ATOMS"))
    cols = lines[k].split()[2:]
    out = []
    for l in lines[k + 1:]:
        if not l.strip():
            continue
        r = dict(zip(cols, l.split()))
        out.append(dict(
            id=int(r["id"]),
            x=float(r["x"]), y=float(r["y"]), z=float(r["z"]), d=float(r["diameter"]),
            v=(float(r["vx"]), float(r["vy"]), float(r["vz"])),
            w=(float(r["omegax"]), float(r["omegay"]), float(r["omegaz"])),
            fixed=r["type"] == "2",
        ))
    out.sort(key=lambda p: p["id"])
    return out


def dist(p, q, lx, ly):
    """Distance between two grain centres, periodic in x and y (minimum image), m."""
    dx = p["x"] - q["x"]
    dx -= lx * round(dx / lx)
    dy = p["y"] - q["y"]
    dy -= ly * round(dy / ly)
    dz = p["z"] - q["z"]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


def diagnostics(ps, lx, ly, rho):
    """Contacts (grain pairs with overlap > 0, not both fixed, periodic in x
    and y), mean and max overlap (in mean diameters), kinetic energy of the
    mobile grains (translational + rotational, J) and their mean height."""
    dmax = max(p["d"] for p in ps)
    dmean = sum(p["d"] for p in ps) / len(ps)
    nx, ny = max(1, int(lx / dmax)), max(1, int(ly / dmax))
    cx, cy = lx / nx, ly / ny
    cells = {}
    for i, p in enumerate(ps):
        key = (int(p["x"] % lx / cx) % nx, int(p["y"] % ly / cy) % ny, int(p["z"] // dmax))
        cells.setdefault(key, []).append(i)
    overl = []
    for (a, b, c), members in cells.items():
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    other = cells.get(((a + da) % nx, (b + db) % ny, c + dc))
                    if not other:
                        continue
                    for i in members:
                        pi = ps[i]
                        for j in other:
                            if j <= i:
                                continue
                            pj = ps[j]
                            if pi["fixed"] and pj["fixed"]:
                                continue
                            ov = 0.5 * (pi["d"] + pj["d"]) - dist(pi, pj, lx, ly)
                            if ov > 0:
                                overl.append(ov)
    # a pair can be seen twice when nx or ny < 3 (not the case for the paper's box)
    ke = 0.0
    zs = []
    for p in ps:
        if p["fixed"]:
            continue
        r = 0.5 * p["d"]
        m = rho * 4.0 / 3.0 * math.pi * r ** 3
        ke += 0.5 * m * sum(c * c for c in p["v"]) + 0.5 * 0.4 * m * r * r * sum(c * c for c in p["w"])
        zs.append(p["z"])
    return dict(
        contacts=len(overl),
        mean_overlap_d=sum(overl) / len(overl) / dmean if overl else 0.0,
        max_overlap_d=max(overl) / dmean if overl else 0.0,
        kinetic_energy=ke,
        mean_z_mobile=sum(zs) / len(zs),
    )


def distances(a, b, lx, ly):
    """Per mobile grain distance between two states (periodic x, y), m."""
    out = []
    for p, q in zip(a, b):
        if p["fixed"]:
            continue
        out.append(dist(p, q, lx, ly))
    return out


def main():
    bed, fb, fl, lx, ly, rho, tol = sys.argv[1:8]
    lx, ly, rho = float(lx), float(ly), float(rho)
    tol = json.loads(tol)
    b0, b1, l1 = read_csv(bed), read_csv(fb), read_dump(fl)
    if not (len(b0) == len(b1) == len(l1)):
        sys.exit(f"particle counts differ: bed {len(b0)}, bedload {len(b1)}, LAMMPS {len(l1)}")
    dmean = sum(p["d"] for p in b0) / len(b0)
    d0, db, dl = (diagnostics(s, lx, ly, rho) for s in (b0, b1, l1))
    print(f"{'diagnostic':<22} {'initial bed':>14} {'bedload':>14} {'LAMMPS':>14} {'rel. diff':>10} {'tolerance':>10}")
    ok = True
    for k in d0:
        rel = abs(db[k] - dl[k]) / max(abs(dl[k]), 1e-300)
        t = tol.get(k)
        flag = "" if t is None or rel <= t else "  FAIL"
        ok &= flag == ""
        print(f"{k:<22} {d0[k]:>14.6g} {db[k]:>14.6g} {dl[k]:>14.6g} {rel:>10.2e} {t if t is not None else '-':>10}{flag}")
    moved = sorted(distances(b0, l1, lx, ly))
    apart = distances(b1, l1, lx, ly)
    close = sum(1 for x in apart if x <= 1e-3 * dmean) / len(apart)
    med = sorted(apart)[len(apart) // 2]
    print(f"mobile grains: median displacement from the bed {moved[len(moved) // 2] / dmean:.2e} d "
          f"(max {moved[-1] / dmean:.2e} d); median distance between the two codes {med / dmean:.2e} d, "
          f"max {max(apart) / dmean:.2e} d")
    t = tol.get("fraction_within_1e-3_d")
    flag = "" if t is None or close >= t else "  FAIL"
    ok &= flag == ""
    print(f"fraction of mobile grains the two codes place within 1e-3 d of each other: {close:.4f} (at least {t}){flag}")
    print("AGREEMENT: " + ("PASS" if ok else "FAIL"))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
