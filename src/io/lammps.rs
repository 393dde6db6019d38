//! LAMMPS formats, for OVITO and LAMMPS itself (docs/output.md):
//!
//! - [`export_dump`]: a run's snapshots as one LAMMPS `dump custom` text
//!   trajectory (`id type x y z ix iy iz vx vy vz omegax omegay omegaz
//!   radius`), which OVITO (and LAMMPS' `read_dump`, `rerun`) reads as is;
//! - [`write_data`]: a set of grains as a LAMMPS data file (`atom_style
//!   sphere`), what `read_data` reads (bench/lammps/compare.sh).
//!
//! Types: 1 = mobile grain, 2 = fixed grain; atom ids = particle index + 1.
//! Numbers are written in the shortest form that reads back to the same
//! value (f32 snapshots as f32), so nothing is lost.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::io::npy::{self, Dtype};
use crate::io::rundir::RunData;

/// What [`export_dump`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpExport {
    /// The trajectory file.
    pub path: PathBuf,
    /// Frames written.
    pub frames: usize,
}

/// A number in its shortest round-trip form, as f32 when the snapshot was f32.
fn num(s: &mut String, v: f64, f32_data: bool) {
    if f32_data {
        let _ = write!(s, "{}", v as f32);
    } else {
        let _ = write!(s, "{v}");
    }
}

/// Write every `every`-th frame (0 taken as 1) of the run in `run_dir` to
/// `out` as a LAMMPS `dump custom` trajectory. Each frame:
/// `ITEM: TIMESTEP` (the step since the flow started, time / dt rounded),
/// `ITEM: TIME` (s since the flow started), the particle count, the box
/// `ITEM: BOX BOUNDS pp pp ff` (x in [0, Lx), y in [0, Ly) periodic; z
/// fixed, from min(0, lowest grain bottom) to the highest grain top of the
/// frame) and one line per grain: `id type x y z ix iy iz vx vy vz omegax
/// omegay omegaz radius` (SI units: m, m/s, rad/s; x, y wrapped into the
/// box with their image counters, iz = 0; angular velocity 0 when
/// `omega.npy` is absent). Written whole or not at all.
pub fn export_dump(run_dir: &Path, out: &Path, every: usize) -> Result<DumpExport> {
    let run = RunData::load(run_dir)?;
    let omega = crate::io::vtk::load_omega(run_dir, &run)?;
    let f32_data = npy::read_header(&run_dir.join("snapshots").join("pos.npy"))
        .map(|h| h.dtype == Dtype::F32)
        .unwrap_or(false);
    let m = &run.manifest;
    let n = run.n;
    let mut s = String::with_capacity(run.frames() * (n * 120 + 200) / every.max(1));
    let mut frames = 0;
    for k in (0..run.frames()).step_by(every.max(1)) {
        let step = if m.dt > 0.0 {
            (run.time[k] / m.dt).round() as i64
        } else {
            k as i64
        };
        let (mut zlo, mut zhi) = (0.0f64, f64::NEG_INFINITY);
        for p in 0..n {
            let z = run.pos_at(k, p)[2];
            let r = 0.5 * run.diameter[p];
            zlo = zlo.min(z - r);
            zhi = zhi.max(z + r);
        }
        if !zhi.is_finite() {
            zhi = 0.0;
        }
        let _ = write!(
            s,
            "ITEM: TIMESTEP\n{step}\nITEM: TIME\n{}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp ff\n0 {}\n0 {}\n{zlo} {zhi}\nITEM: ATOMS id type x y z ix iy iz vx vy vz omegax omegay omegaz radius\n",
            run.time[k], m.lx, m.ly
        );
        for p in 0..n {
            let x = run.pos_at(k, p);
            let v = run.vel_at(k, p);
            let img = &run.image[(k * n + p) * 2..(k * n + p) * 2 + 2];
            let _ = write!(s, "{} {} ", p + 1, if run.fixed[p] { 2 } else { 1 });
            for c in x {
                num(&mut s, c, f32_data);
                s.push(' ');
            }
            let _ = write!(s, "{} {} 0", img[0], img[1]);
            for c in v {
                s.push(' ');
                num(&mut s, c, f32_data);
            }
            for c in 0..3 {
                s.push(' ');
                match &omega {
                    Some(w) => num(&mut s, w[(k * n + p) * 3 + c], f32_data),
                    None => s.push('0'),
                }
            }
            let _ = writeln!(s, " {}", 0.5 * run.diameter[p]);
        }
        frames += 1;
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    crate::io::vtk::write_whole(out, s.as_bytes())?;
    Ok(DumpExport {
        path: out.to_path_buf(),
        frames,
    })
}

/// Grains for [`write_data`] (SI units).
#[derive(Debug, Clone, Copy)]
pub struct Grain {
    pub pos: [f64; 3],
    pub diameter: f64,
    pub vel: [f64; 3],
    pub omega: [f64; 3],
    pub fixed: bool,
}

/// The box and density of a LAMMPS data file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataBox {
    /// Grain density, kg/m^3.
    pub density: f64,
    /// Box length (x, periodic), m.
    pub lx: f64,
    /// Box width (y, periodic), m.
    pub ly: f64,
    /// Box top (z from 0), m.
    pub zhi: f64,
}

/// A LAMMPS data file (`atom_style sphere`) of `grains`, what
/// bench/lammps/bed2lammps.py wrote (this replaces it): a title line naming `source`, the
/// counts, the box `0 Lx`, `0 Ly`, `0 zhi`, an `Atoms # sphere` section
/// (`id type diameter density x y z`, x and y wrapped into the box; type 1
/// mobile, 2 fixed) and a `Velocities` section (`id vx vy vz wx wy wz`,
/// zero for fixed grains). Ids follow the order of `grains` (index + 1).
pub fn data_file(grains: &[Grain], b: &DataBox, source: &str) -> String {
    let n = grains.len();
    let mut s = String::with_capacity(n * 140 + 256);
    let _ = write!(
        s,
        "bedload bed {source}: {n} grains\n\n{n} atoms\n2 atom types\n\n0 {} xlo xhi\n0 {} ylo yhi\n0 {} zlo zhi\n\nAtoms # sphere\n\n",
        b.lx, b.ly, b.zhi
    );
    for (k, g) in grains.iter().enumerate() {
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {}",
            k + 1,
            if g.fixed { 2 } else { 1 },
            g.diameter,
            b.density,
            g.pos[0].rem_euclid(b.lx),
            g.pos[1].rem_euclid(b.ly),
            g.pos[2]
        );
    }
    s.push_str("\nVelocities\n\n");
    for (k, g) in grains.iter().enumerate() {
        let (v, w) = if g.fixed {
            ([0.0; 3], [0.0; 3])
        } else {
            (g.vel, g.omega)
        };
        let _ = writeln!(
            s,
            "{} {} {} {} {} {} {}",
            k + 1,
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2]
        );
    }
    s
}

/// [`data_file`] written whole (or not at all) to `out`.
pub fn write_data(out: &Path, grains: &[Grain], b: &DataBox, source: &str) -> Result<()> {
    crate::io::vtk::write_whole(out, data_file(grains, b, source).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_file_layout_wraps_and_zeroes_fixed_velocities() {
        let g = [
            Grain {
                pos: [0.25, -0.01, 0.003],
                diameter: 0.007,
                vel: [1.0, 2.0, 3.0],
                omega: [4.0, 5.0, 6.0],
                fixed: false,
            },
            Grain {
                pos: [0.05, 0.02, 0.0035],
                diameter: 0.0065,
                vel: [1.0, 1.0, 1.0],
                omega: [1.0, 1.0, 1.0],
                fixed: true,
            },
        ];
        let b = DataBox {
            density: 2650.0,
            lx: 0.2,
            ly: 0.1,
            zhi: 0.3,
        };
        let t = data_file(&g, &b, "bed.csv");
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "bedload bed bed.csv: 2 grains");
        assert_eq!(lines[2], "2 atoms");
        assert_eq!(lines[5], "0 0.2 xlo xhi");
        assert_eq!(lines[7], "0 0.3 zlo zhi");
        assert_eq!(lines[9], "Atoms # sphere");
        // 0.25 mod 0.2 and -0.01 mod 0.1, as Python's % gives them
        let a: Vec<f64> = lines[11].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(a[..4], [1.0, 1.0, 0.007, 2650.0]);
        assert_eq!(a[4], 0.25f64.rem_euclid(0.2));
        assert!((a[4] - 0.05).abs() < 1e-15 && (a[5] - 0.09).abs() < 1e-15);
        assert_eq!(lines[12], "2 2 0.0065 2650 0.05 0.02 0.0035");
        assert_eq!(lines[14], "Velocities");
        assert_eq!(lines[16], "1 1 2 3 4 5 6");
        assert_eq!(lines[17], "2 0 0 0 0 0 0");
    }
}
