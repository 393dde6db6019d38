//! `bedload export`: a run for other tools (docs/output.md): ParaView
//! (`vtk`), OVITO (`lammps`, a LAMMPS dump trajectory) and LAMMPS itself
//! (`lammps-data`, a data file of a bed). Argument checks and printing
//! only; the formats are in `bedload::io::{vtk, lammps}`.

use anyhow::{Context, Result};
use bedload::analysis;
use bedload::io::lammps::{self, DataBox, Grain};
use bedload::io::output::Manifest;
use bedload::io::vtk;
use bedload::protocol::setup::read_particle_csv;
use clap::{Args, Subcommand};
use std::path::PathBuf;

use super::commands::{check_run_dir, input};

/// `bedload export ...`.
#[derive(Subcommand, Debug)]
pub enum ExportCmd {
    /// ParaView: one VTK PolyData file (.vtp) per frame and a run.pvd time series.
    Vtk(VtkArgs),
    /// OVITO: the snapshots as one LAMMPS `dump custom` trajectory.
    Lammps(LammpsArgs),
    /// LAMMPS: a bed (bed.csv or a run's bed) as a data file for `read_data`
    /// (atom_style sphere).
    LammpsData(LammpsDataArgs),
}

/// `bedload export vtk`.
#[derive(Args, Debug)]
pub struct VtkArgs {
    /// Run directory (with manifest.json and snapshots/)
    run_dir: PathBuf,
    /// Output directory [default: RUN_DIR/vtk]
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write every K-th frame only
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
    /// a_u of eq. 17 for the `moving` flag
    #[arg(long, value_name = "X", default_value_t = analysis::paper::A_U)]
    a_u: f64,
    /// tau_c* of eq. 17 for the `moving` flag
    #[arg(long, value_name = "X", default_value_t = analysis::paper::TAU_C_STAR)]
    tau_c_star: f64,
    /// Floating-point arrays as Float32 (half the size) instead of Float64
    #[arg(long = "f32")]
    f32: bool,
    /// Data arrays as ASCII text instead of raw appended binary (about 4
    /// times larger)
    #[arg(long)]
    ascii: bool,
}

/// `bedload export lammps`.
#[derive(Args, Debug)]
pub struct LammpsArgs {
    /// Run directory (with manifest.json and snapshots/)
    run_dir: PathBuf,
    /// Output file [default: RUN_DIR/lammps/trajectory.dump]
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Write every K-th frame only
    #[arg(long, value_name = "K", default_value_t = 1,
          value_parser = clap::value_parser!(u64).range(1..))]
    every: u64,
}

/// `bedload export lammps-data`.
#[derive(Args, Debug)]
pub struct LammpsDataArgs {
    /// A particle CSV (bed.csv format) or a run directory (its bed.csv,
    /// with the density and box from its manifest)
    bed_or_run: PathBuf,
    /// Output file [default: RUN_DIR/lammps/bed.data, or the CSV's name
    /// with .data]
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Grain density, kg/m^3 [default: the run's rho_s; required for a CSV]
    #[arg(long, value_name = "KG_M3")]
    density: Option<f64>,
    /// Box length (x, periodic), m [default: the run's lx; required for a CSV]
    #[arg(long, value_name = "M")]
    lx: Option<f64>,
    /// Box width (y, periodic), m [default: the run's ly; required for a CSV]
    #[arg(long, value_name = "M")]
    ly: Option<f64>,
    /// Box top, m (the box is 0..zhi in z) [default: twice the highest grain top]
    #[arg(long, value_name = "M")]
    zhi: Option<f64>,
}

fn positive(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(input(format!("--{name} = {v} must be a positive number")))
    }
}

fn every(k: u64) -> usize {
    usize::try_from(k).unwrap_or(usize::MAX)
}

/// `bedload export`.
pub fn export(cmd: ExportCmd) -> Result<()> {
    match cmd {
        ExportCmd::Vtk(a) => export_vtk(a),
        ExportCmd::Lammps(a) => {
            check_run_dir(&a.run_dir)?;
            let out = a
                .out
                .unwrap_or_else(|| a.run_dir.join("lammps").join("trajectory.dump"));
            let e = lammps::export_dump(&a.run_dir, &out, every(a.every))
                .with_context(|| format!("LAMMPS export of {}", a.run_dir.display()))?;
            println!(
                "wrote {} frames to {} (LAMMPS dump custom; open it in OVITO)",
                e.frames,
                e.path.display()
            );
            Ok(())
        }
        ExportCmd::LammpsData(a) => export_data(a),
    }
}

fn export_vtk(a: VtkArgs) -> Result<()> {
    check_run_dir(&a.run_dir)?;
    positive("a-u", a.a_u)?;
    if !(a.tau_c_star.is_finite() && a.tau_c_star >= 0.0) {
        return Err(input(format!(
            "--tau-c-star = {} must be >= 0",
            a.tau_c_star
        )));
    }
    let out = a.out.unwrap_or_else(|| a.run_dir.join("vtk"));
    let opts = vtk::VtkOptions {
        threshold: vtk::MovingThreshold {
            a_u: a.a_u,
            tau_c_star: a.tau_c_star,
        },
        every: every(a.every),
        encoding: if a.ascii {
            vtk::Encoding::Ascii
        } else {
            vtk::Encoding::Binary
        },
        f32: a.f32,
    };
    let e = vtk::export_vtk_opts(&a.run_dir, &out, &opts)
        .with_context(|| format!("VTK export of {}", a.run_dir.display()))?;
    println!(
        "wrote {} frames (.vtp) and {} (u_th = {:.4} m/s for `moving`); open the .pvd in ParaView (docs/analysis.md)",
        e.frames.len(),
        e.pvd.display(),
        e.u_th
    );
    Ok(())
}

fn export_data(a: LammpsDataArgs) -> Result<()> {
    let src = &a.bed_or_run;
    let (csv, manifest, default_out) = if src.is_dir() {
        let m = Manifest::load(src).map_err(|e| {
            input(format!(
                "{} is not a run directory ({e:#}); pass a run directory or a particle CSV",
                src.display()
            ))
        })?;
        let csv = src.join("bed.csv");
        if !csv.is_file() {
            return Err(input(format!(
                "run directory {} has no bed.csv (the run stopped before its bed was settled)",
                src.display()
            )));
        }
        (csv, Some(m), src.join("lammps").join("bed.data"))
    } else if src.is_file() {
        (src.clone(), None, src.with_extension("data"))
    } else {
        return Err(input(format!(
            "{} does not exist (expected a particle CSV or a run directory)",
            src.display()
        )));
    };
    let pick = |name: &str, flag: Option<f64>, run: Option<f64>| -> Result<f64> {
        match flag.or(run) {
            Some(v) => positive(name, v),
            None => Err(input(format!(
                "--{name} is required for a particle CSV (a run directory gives it)"
            ))),
        }
    };
    let m = manifest.as_ref();
    let density = pick("density", a.density, m.map(|m| m.rho_s))?;
    let lx = pick("lx", a.lx, m.map(|m| m.lx))?;
    let ly = pick("ly", a.ly, m.map(|m| m.ly))?;
    let set = read_particle_csv(&csv)?;
    let grains: Vec<Grain> = (0..set.diameter.len())
        .map(|i| Grain {
            pos: set.pos[i].to_array(),
            diameter: set.diameter[i],
            vel: set.vel[i].to_array(),
            omega: set.omega[i].to_array(),
            fixed: set.fixed[i],
        })
        .collect();
    let top = grains
        .iter()
        .map(|g| g.pos[2] + 0.5 * g.diameter)
        .fold(0.0, f64::max);
    let zhi = match a.zhi {
        Some(z) => positive("zhi", z)?,
        None => 2.0 * top,
    };
    if zhi <= top {
        return Err(input(format!(
            "--zhi = {zhi} m is below the highest grain top ({top} m)"
        )));
    }
    let out = a.out.unwrap_or(default_out);
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let b = DataBox {
        density,
        lx,
        ly,
        zhi,
    };
    lammps::write_data(&out, &grains, &b, &csv.display().to_string())?;
    println!(
        "wrote {} grains to {} (LAMMPS data file, atom_style sphere; box 0..{lx} x 0..{ly} x 0..{zhi} m)",
        grains.len(),
        out.display()
    );
    Ok(())
}
