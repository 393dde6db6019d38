//! Tracers measured in the DEM (docs/exner.md): mark the grains of the top
//! layer at one frame and follow, frame by frame, the tracer fraction of
//! the stationary grains in d50-thick bins of depth below the mean bed, and
//! the tracer fraction of the grains in transport.
//!
//! Depths use the reference of the bed surface and of the entrainment
//! heights: z~ = eta(t) - (z + r), with eta(t) the mean of the column tops
//! of that frame (section 4.2). Stationary means u_x < u_th (eq. 17);
//! fixed (roughness) grains are never tracers and never counted. Fractions
//! are by volume (tracer volume over grain volume).

use std::f64::consts::PI;

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

use super::surface::bed_surface;
use crate::io::rundir::RunData;

/// What to mark and how to bin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerParams {
    /// Time of the marking, s since the flow started (the nearest frame).
    pub mark_time: f64,
    /// a: grains whose tops lie above eta - a d50 at the mark are tracers.
    pub layer_top_d50: f64,
    /// Stationary below this u_x (m/s).
    pub u_th: f64,
    /// Bed-surface column size (d50).
    pub column_size_d50: f64,
    /// Depth band [lo, hi) (d50) in which the solid fraction of the deposit
    /// is measured.
    pub solid_band_d50: (f64, f64),
    /// Bin thickness (d50); bin edges at its multiples.
    pub bin_d50: f64,
}

/// Counts of one depth bin at one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BinCount {
    pub grains: usize,
    pub tracers: usize,
    /// m^3.
    pub volume: f64,
    /// m^3.
    pub tracer_volume: f64,
}

impl BinCount {
    fn add(&mut self, v: f64, tracer: bool) {
        self.grains += 1;
        self.volume += v;
        if tracer {
            self.tracers += 1;
            self.tracer_volume += v;
        }
    }

    /// Tracer fraction by volume (None when empty).
    pub fn fraction(&self) -> Option<f64> {
        (self.volume > 0.0).then(|| self.tracer_volume / self.volume)
    }
}

/// One frame after the mark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerFrame {
    /// s since the flow started.
    pub time: f64,
    /// Mean bed height of the frame (m).
    pub eta: f64,
    /// Stationary grains per depth bin.
    pub bins: Vec<BinCount>,
    /// Grains in transport (u_x >= u_th).
    pub moving: BinCount,
}

/// The tracer measurement of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracerMeasurement {
    pub params: TracerParams,
    /// Frame of the mark and its time (s).
    pub mark_frame: usize,
    pub mark_time: f64,
    /// Mean bed height at the mark (m).
    pub eta_mark: f64,
    /// Bin edges in z~ / d50 (multiples of the bin thickness), bins + 1
    /// values.
    pub bin_edges_d50: Vec<f64>,
    /// Tracers marked and their volume (m^3).
    pub tracers: usize,
    pub tracer_volume: f64,
    /// Frames from the mark to the last one.
    pub frames: Vec<TracerFrame>,
    /// Solid fraction 1 - lambda_p of the deposit: stationary grain volume
    /// in the depth band over its volume, mean over the frames.
    pub solid_fraction: f64,
    /// Mean volume of the grains in transport per unit bed area (m).
    pub transport_volume: f64,
    /// Volume of the grains stationary at one frame and moving at the next,
    /// per unit bed area and time (m/s), over the frames after the mark.
    pub transition_rate: f64,
    /// Bed area Lx Ly (m^2) and d50 (m).
    pub area: f64,
    pub d50: f64,
}

fn volume(d: f64) -> f64 {
    PI * d * d * d / 6.0
}

/// Mean of the column tops of frame `k` (m).
pub fn frame_eta(run: &RunData, k: usize, u_th: f64, column_size_d50: f64) -> Result<f64> {
    let b = bed_surface(run, k..k + 1, u_th, column_size_d50);
    if b.z_top.is_empty() {
        bail!(
            "{}: frame {k} has no stationary grain in any column",
            run.dir.display()
        );
    }
    Ok(super::stats::mean(&b.z_top))
}

/// Mark and follow the tracers of `run`.
pub fn measure_tracers(run: &RunData, p: &TracerParams) -> Result<TracerMeasurement> {
    let m = &run.manifest;
    let d50 = m.d50_nominal;
    if run.frames() == 0 {
        bail!("{}: the snapshots hold no frames", run.dir.display());
    }
    if !(p.layer_top_d50.is_finite()) {
        bail!(
            "tracers: layer top a = {} must be a number",
            p.layer_top_d50
        );
    }
    if !(p.bin_d50.is_finite() && p.bin_d50 > 0.0) {
        bail!(
            "tracers: bin thickness = {} d50 must be positive",
            p.bin_d50
        );
    }
    if !(p.solid_band_d50.1 > p.solid_band_d50.0) {
        bail!("tracers: the solid-fraction band must have hi > lo");
    }
    let mark = (0..run.frames())
        .min_by(|&a, &b| {
            (run.time[a] - p.mark_time)
                .abs()
                .total_cmp(&(run.time[b] - p.mark_time).abs())
        })
        .unwrap_or(0);
    let eta_mark = frame_eta(run, mark, p.u_th, p.column_size_d50)?;
    let cut = eta_mark - p.layer_top_d50 * d50;
    let tracer: Vec<bool> = (0..run.n)
        .map(|i| !run.fixed[i] && run.pos_at(mark, i)[2] + 0.5 * run.diameter[i] > cut)
        .collect();
    let n_tr = tracer.iter().filter(|t| **t).count();
    if n_tr == 0 {
        bail!(
            "tracers: no grain has its top above eta - {} d50 at t = {} s",
            p.layer_top_d50,
            run.time[mark]
        );
    }
    let tr_vol: f64 = (0..run.n)
        .filter(|&i| tracer[i])
        .map(|i| volume(run.diameter[i]))
        .sum();
    // depths of the stationary grains, frame by frame (in d50)
    let mut depth: Vec<Vec<(usize, f64)>> = Vec::new();
    let mut etas = Vec::new();
    let mut moving = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut transitions = 0.0;
    for k in mark..run.frames() {
        if k + 1 < run.frames() {
            transitions += (0..run.n)
                .filter(|&i| {
                    !run.fixed[i]
                        && run.vel_at(k, i)[0] < p.u_th
                        && !(run.vel_at(k + 1, i)[0] < p.u_th)
                })
                .map(|i| volume(run.diameter[i]))
                .sum::<f64>();
        }
        let eta = frame_eta(run, k, p.u_th, p.column_size_d50)?;
        let mut d = Vec::new();
        let mut mv = BinCount::default();
        for (i, &is_tracer) in tracer.iter().enumerate() {
            if run.fixed[i] {
                continue;
            }
            if run.vel_at(k, i)[0] < p.u_th {
                let z = (eta - (run.pos_at(k, i)[2] + 0.5 * run.diameter[i])) / d50;
                lo = lo.min(z);
                hi = hi.max(z);
                d.push((i, z));
            } else {
                mv.add(volume(run.diameter[i]), is_tracer);
            }
        }
        depth.push(d);
        etas.push(eta);
        moving.push(mv);
    }
    let bw = p.bin_d50;
    let (lo, hi) = ((lo / bw).floor(), (hi / bw).floor() + 1.0);
    let nb = (hi - lo) as usize;
    let edges: Vec<f64> = (0..=nb).map(|j| (lo + j as f64) * bw).collect();
    let lo = lo * bw;
    let area = m.lx * m.ly;
    let (band_lo, band_hi) = p.solid_band_d50;
    let mut solid = 0.0;
    let mut frames = Vec::with_capacity(depth.len());
    for (j, d) in depth.iter().enumerate() {
        let mut bins = vec![BinCount::default(); nb];
        let mut band = 0.0;
        for &(i, z) in d {
            let v = volume(run.diameter[i]);
            bins[(((z - lo) / bw) as usize).min(nb - 1)].add(v, tracer[i]);
            if z >= band_lo && z < band_hi {
                band += v;
            }
        }
        solid += band / (area * (band_hi - band_lo) * d50);
        frames.push(TracerFrame {
            time: run.time[mark + j],
            eta: etas[j],
            bins,
            moving: moving[j],
        });
    }
    let nf = frames.len() as f64;
    let transport_volume = frames.iter().map(|f| f.moving.volume).sum::<f64>() / (nf * area);
    let span = run.time[run.frames() - 1] - run.time[mark];
    let transition_rate = if span > 0.0 {
        transitions / (area * span)
    } else {
        0.0
    };
    Ok(TracerMeasurement {
        params: p.clone(),
        mark_frame: mark,
        mark_time: run.time[mark],
        eta_mark,
        bin_edges_d50: edges,
        tracers: n_tr,
        tracer_volume: tr_vol,
        frames,
        solid_fraction: solid / nf,
        transport_volume,
        transition_rate,
        area,
        d50,
    })
}

impl TracerMeasurement {
    /// Rows of `tracers.csv` (header [`TRACERS_HEADER`]).
    pub fn profile_rows(&self) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        for f in &self.frames {
            for (j, b) in f.bins.iter().enumerate() {
                rows.push(vec![
                    format!("{:.6}", f.time),
                    format!("{}", self.bin_edges_d50[j]),
                    format!("{}", self.bin_edges_d50[j + 1]),
                    b.grains.to_string(),
                    b.tracers.to_string(),
                    format!("{:.6e}", b.volume),
                    format!("{:.6e}", b.tracer_volume),
                    b.fraction().map(|v| format!("{v:.6}")).unwrap_or_default(),
                    format!("{:.6}", b.volume / (self.area * self.d50)),
                ]);
            }
        }
        rows
    }

    /// Rows of `tracers_transport.csv` (header [`TRANSPORT_HEADER`]).
    pub fn transport_rows(&self) -> Vec<Vec<String>> {
        self.frames
            .iter()
            .map(|f| {
                vec![
                    format!("{:.6}", f.time),
                    format!("{:.6e}", f.eta),
                    f.moving.grains.to_string(),
                    f.moving.tracers.to_string(),
                    format!("{:.6e}", f.moving.volume),
                    f.moving
                        .fraction()
                        .map(|v| format!("{v:.6}"))
                        .unwrap_or_default(),
                    format!(
                        "{:.6}",
                        f.bins.iter().map(|b| b.tracer_volume).sum::<f64>() / self.tracer_volume
                    ),
                ]
            })
            .collect()
    }
}

/// Header of `tracers.csv`: per frame and depth bin (z~ = eta - z_top, in
/// d50, positive into the bed) the stationary grains, the tracers among
/// them, their volumes, the tracer fraction by volume and the solid
/// density (grain volume over bin volume).
pub const TRACERS_HEADER: &[&str] = &[
    "time_s",
    "z_tilde_lo_d50",
    "z_tilde_hi_d50",
    "stationary_grains",
    "tracer_grains",
    "stationary_volume_m3",
    "tracer_volume_m3",
    "f_tracer",
    "solid_density",
];

/// Header of `tracers_transport.csv`.
pub const TRANSPORT_HEADER: &[&str] = &[
    "time_s",
    "eta_m",
    "moving_grains",
    "moving_tracers",
    "moving_volume_m3",
    "f_tracer_transport",
    "tracer_volume_in_bed_fraction",
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::rundir::Manifest;

    const D: f64 = 0.01;

    /// One column (column size 100 d50), grains of d = d50 = 10 mm, two
    /// frames 0.1 s apart, u_th = 0.1 m/s. Tops (in d50) at frame 0: A 10
    /// (the surface), B 9.5, C 8.7, D 7.2 stationary; E 11 moving; F fixed.
    /// Mark with a = 1 at frame 0: tops above 9 are tracers: A, B, E.
    /// Frame 1: A and D move, E rests with its top at 10.2 (the surface).
    #[test]
    fn tracer_bins_by_hand() {
        let j = serde_json::json!({
            "n_particles": 6, "d50_nominal": D, "lx": 0.1, "ly": 0.1,
            "rho_s": 2650.0, "rho_f": 1000.0, "g": 9.81, "tau_star": 0.1,
            "tau0": 16.0, "u_tau": 0.126, "spinup": 0.0, "duration": 0.1,
            "output_interval": 0.1, "status": "finished",
        });
        let manifest = Manifest::from_json(&j.to_string(), "test").unwrap();
        let tops0 = [10.0, 9.5, 8.7, 7.2, 11.0, 1.0];
        let tops1 = [11.5, 9.5, 8.7, 12.0, 10.2, 1.0];
        let u0 = [0.0, 0.0, 0.0, 0.0, 0.5, 0.0];
        let u1 = [0.5, 0.0, 0.0, 0.5, 0.0, 0.0];
        let mut pos = Vec::new();
        let mut vel = Vec::new();
        for (tops, u) in [(tops0, u0), (tops1, u1)] {
            for i in 0..6 {
                pos.extend([0.05, 0.05, (tops[i] - 0.5) * D]);
                vel.extend([u[i], 0.0, 0.0]);
            }
        }
        let run = RunData {
            dir: std::env::temp_dir(),
            manifest,
            time: vec![0.0, 0.1],
            n: 6,
            pos,
            image: vec![0; 24],
            vel,
            diameter: vec![D; 6],
            fixed: vec![false, false, false, false, false, true],
            class: Vec::new(),
            z_bed: Vec::new(),
        };
        let p = TracerParams {
            mark_time: 0.0,
            layer_top_d50: 1.0,
            u_th: 0.1,
            column_size_d50: 100.0,
            solid_band_d50: (1.0, 3.0),
            bin_d50: 1.0,
        };
        let m = measure_tracers(&run, &p).unwrap();
        let v = PI * D * D * D / 6.0;
        assert_eq!(m.tracers, 3);
        assert!((m.tracer_volume - 3.0 * v).abs() < 1e-18);
        // frame 0: eta = 10 d50; z~ = 0 (A), 0.5 (B), 1.3 (C), 2.8 (D)
        assert!((m.eta_mark - 10.0 * D).abs() < 1e-12);
        // frame 1: eta = 10.2; z~ = 0 (E), 0.7 (B), 1.5 (C): bins 0..3
        assert_eq!(m.bin_edges_d50, vec![0.0, 1.0, 2.0, 3.0]);
        let f0 = &m.frames[0];
        assert_eq!(
            (
                f0.bins[0].grains,
                f0.bins[0].tracers,
                f0.bins[1].grains,
                f0.bins[2].grains
            ),
            (2, 2, 1, 1)
        );
        assert_eq!(f0.bins[0].fraction(), Some(1.0));
        assert_eq!(f0.bins[1].fraction(), Some(0.0));
        assert_eq!(f0.moving.fraction(), Some(1.0));
        let f1 = &m.frames[1];
        assert!((f1.eta - 10.2 * D).abs() < 1e-12);
        assert_eq!((f1.bins[0].grains, f1.bins[0].tracers), (2, 2));
        assert_eq!((f1.bins[1].grains, f1.bins[2].grains), (1, 0));
        // in transport at frame 1: A (tracer) and D (not)
        assert_eq!(f1.moving.fraction(), Some(0.5));
        // solid band [1, 3) d50: C and D at frame 0, C at frame 1
        let band = 0.1 * 0.1 * 2.0 * D;
        assert!((m.solid_fraction - 0.5 * (2.0 * v + v) / band).abs() < 1e-12);
        // transport volume: E at frame 0, A and D at frame 1
        assert!((m.transport_volume - 1.5 * v / 0.01).abs() < 1e-15);
        // A and D start moving between the frames
        assert!((m.transition_rate - 2.0 * v / (0.01 * 0.1)).abs() < 1e-12);
        // finer bins: 0.5 d50
        let m2 = measure_tracers(&run, &TracerParams { bin_d50: 0.5, ..p }).unwrap();
        assert_eq!(m2.bin_edges_d50.len(), 7);
        assert_eq!(m2.frames[0].bins[2].grains, 1); // C at 1.3 in [1, 1.5)
    }
}
