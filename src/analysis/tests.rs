//! Tests of the per-run analysis on synthetic trajectories and a synthetic
//! run directory, of the aggregate, and of the VTK export.

use std::f64::consts::PI;
use std::path::Path;

use approx::assert_abs_diff_eq;

use super::single::{
    bed_surface, entrainment_events, lag_frames, threshold_velocity, transport_series,
    window_frames, HeightRef,
};
use super::*;
use crate::io::npy::{self, Dtype, NpyAppender};
use crate::io::rundir::{Manifest, RunData};
use crate::io::vtk::{export_vtk, export_vtk_with};

const D50: f64 = 0.0071;
const LX: f64 = 0.35;
const LY: f64 = 0.085;

fn manifest(n: usize, tau_star: f64, spinup: f64, duration: f64, dt: f64) -> Manifest {
    let tau0 = tau_star * 1650.0 * 9.81 * D50;
    let j = serde_json::json!({
        "n_particles": n,
        "d50_nominal": D50,
        "lx": LX,
        "ly": LY,
        "rho_s": 2650.0,
        "rho_f": 1000.0,
        "g": 9.81,
        "tau_star": tau_star,
        "tau0": tau0,
        "u_tau": (tau0 / 1000.0).sqrt(),
        "spinup": spinup,
        "duration": duration,
        "output_interval": dt,
        "status": "finished",
    });
    Manifest::from_json(&j.to_string(), "test manifest").unwrap()
}

/// u_th by hand for tau* = 0.1044, d50 = 7.1 mm (SPEC defaults):
/// tau0 = 0.1044 * 1650 * 9.81 * 0.0071 = 11.998 Pa, u_tau = 0.10954 m/s,
/// u_tauc = sqrt(0.051 * 1650 * 9.81 * 0.0071 / 1000) = sqrt(0.00586113)
/// = 0.076558 m/s, u_th = 5 (u_tau - u_tauc) = 0.164889 m/s.
#[test]
fn threshold_velocity_by_hand() {
    let m = manifest(1, 0.1044, 2.5, 20.0, 0.05);
    let (utc, uth) = threshold_velocity(m.u_tau, 0.051, 2650.0, 1000.0, 9.81, D50, 5.0);
    assert_abs_diff_eq!(m.u_tau, 0.109536, epsilon = 2e-6);
    assert_abs_diff_eq!(utc, 0.076558, epsilon = 1e-6);
    assert_abs_diff_eq!(uth, 0.164889, epsilon = 1e-5);
}

/// In-memory trajectories: frames every 0.05 s for 5 s (look-ahead 0.5 s =
/// 10 frames), u_th = 0.1649 m/s so the minimum displacement is 82.45 mm.
///
/// - particle 0 rocks: x = x0 +- 1 mm, u_x = +-0.3 m/s (above u_th) in
///   alternate frames: never entrained.
/// - particle 1 rests at x0 = 0.30 m, moves at 0.4 m/s for t in [1, 2) (so
///   it crosses the periodic boundary at x = 0.35 m after 0.125 s), rests
///   for t in [2, 3), moves for t in [3, 4), rests: entrained twice. The
///   first frame k with x(t_k + 0.5) - x(t_k) >= 82.45 mm is t_k = 0.75 s
///   (0.4 * 0.25 = 100 mm; at 0.70 s only 80 mm): frame 15; the second is
///   frame 55.
/// - particle 2 is fixed but has the trajectory of particle 1: excluded.
/// - particle 3 creeps at u_x = 0.15 m/s < u_th (stationary by velocity)
///   but only covers 75 mm in 0.5 s: never entrained.
fn trajectories() -> RunData {
    trajectories_at(0.05, 100)
}

/// [`trajectories`] written every `dt` (s), `f` frames (particle 0 rocks
/// from frame to frame).
fn trajectories_at(dt: f64, f: usize) -> RunData {
    let n = 4;
    let m = manifest(n, 0.1044, 0.0, 5.0, dt);
    let mut pos = vec![0.0; f * n * 3];
    let mut image = vec![0i32; f * n * 2];
    let mut vel = vec![0.0; f * n * 3];
    let x1 = |t: f64| -> (f64, f64) {
        // unwrapped position and velocity of particle 1
        let v = 0.4;
        let moved = |a: f64, b: f64| (t.min(b) - a).max(0.0) * v;
        let x = 0.30 + moved(1.0, 2.0) + moved(3.0, 4.0);
        let u = if (1.0..2.0).contains(&t) || (3.0..4.0).contains(&t) {
            v
        } else {
            0.0
        };
        (x, u)
    };
    for k in 0..f {
        let t = k as f64 * dt;
        let mut set = |p: usize, xu: f64, y: f64, z: f64, u: f64| {
            let i = k * n + p;
            pos[i * 3] = xu.rem_euclid(LX);
            pos[i * 3 + 1] = y;
            pos[i * 3 + 2] = z;
            image[i * 2] = (xu / LX).floor() as i32;
            vel[i * 3] = u;
        };
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        set(0, 0.1 + 0.001 * s, 0.02, 0.03, 0.3 * s);
        let (x, u) = x1(t);
        set(1, x, 0.04, 0.03, u);
        set(2, x, 0.06, 0.03, u);
        set(3, 0.05 + 0.15 * t, 0.07, 0.03, 0.15);
    }
    RunData {
        dir: std::env::temp_dir(),
        manifest: m,
        time: (0..f).map(|k| k as f64 * dt).collect(),
        n,
        pos,
        image,
        vel,
        diameter: vec![D50; n],
        fixed: vec![false, false, true, false],
        class: Vec::new(),
        z_bed: Vec::new(),
    }
}

#[test]
fn planted_entrainment_events() {
    let run = trajectories();
    let m = &run.manifest;
    let (_, u_th) = threshold_velocity(m.u_tau, 0.051, m.rho_s, m.rho_f, m.g, D50, 5.0);
    let lag = lag_frames(&run.time, 0.5, m.output_interval);
    assert_eq!(lag, 10);
    let eta = 0.036;
    let all = entrainment_events(&run, u_th, 0..100, lag, eta, HeightRef::Top);
    let got: Vec<(usize, usize)> = all.events.iter().map(|e| (e.particle, e.frame)).collect();
    assert_eq!(got, vec![(1, 15), (1, 55)]);
    // frames 0..90 have a frame 10 ahead
    assert_eq!(all.frames_examined, 90);
    // unwrapped displacement of the first event: 0.4 m/s * 0.25 s, across
    // the boundary (wrapped x goes 0.30 -> 0.05)
    assert_abs_diff_eq!(all.events[0].displacement, 0.1, epsilon = 1e-12);
    assert!(run.pos_at(25, 1)[0] < 0.1 && run.image[(25 * 4 + 1) * 2] == 1);
    // height: eta - (z + r) = 0.036 - 0.03355
    assert_abs_diff_eq!(
        all.events[0].z_tilde,
        0.036 - 0.03 - 0.5 * D50,
        epsilon = 1e-15
    );
    let c = entrainment_events(&run, u_th, 0..100, lag, eta, HeightRef::Centre);
    assert_abs_diff_eq!(c.events[1].z_tilde, 0.006, epsilon = 1e-15);
    // windows: only events inside are reported, and history before the
    // window is respected (after the event at frame 15 the particle is not
    // re-armed until it has come to rest again, so a window starting at 16
    // does not count frames 16-19 where it is still about to move).
    let w = entrainment_events(&run, u_th, 30..100, lag, eta, HeightRef::Top);
    assert_eq!(w.events.len(), 1);
    assert_eq!(w.events[0].frame, 55);
    let w = entrainment_events(&run, u_th, 16..40, lag, eta, HeightRef::Top);
    assert!(w.events.is_empty());
    // If the displacement were not unwrapped, the first excursion (which
    // crosses the boundary) would be missed: check the wrapped difference
    // really is negative.
    assert!(run.pos_at(25, 1)[0] - run.pos_at(15, 1)[0] < 0.0);
}

/// Frames every 10 ms read one in five are the frames every 50 ms, and the
/// look-ahead test fires later on them: particle 1 of [`trajectories`]
/// covers x(t + 0.5) - x(t) = 0.4 (t - 0.5) >= 82.45 mm from t = 0.7061 s,
/// so at frame 71 (0.71 s) of the 10-ms frames and at frame 15 (0.75 s) of
/// the 50-ms ones; the second excursion at 2.71 s and 2.75 s.
#[test]
fn a_frame_stride_reads_the_run_at_the_coarser_frames() {
    let fine = trajectories_at(0.01, 500);
    let coarse = trajectories();
    let s = fine.every(5).unwrap();
    assert_eq!(s.frames(), coarse.frames());
    assert_abs_diff_eq!(s.manifest.output_interval, 0.05, epsilon = 1e-15);
    for k in 0..s.frames() {
        assert_abs_diff_eq!(s.time[k], coarse.time[k], epsilon = 1e-12);
        for p in 0..s.n {
            for c in 0..3 {
                assert_abs_diff_eq!(s.pos_at(k, p)[c], coarse.pos_at(k, p)[c], epsilon = 1e-12);
                assert_abs_diff_eq!(s.vel_at(k, p)[c], coarse.vel_at(k, p)[c], epsilon = 1e-12);
            }
        }
    }
    assert_eq!(s.image, coarse.image);
    let m = &fine.manifest;
    let (_, u_th) = threshold_velocity(m.u_tau, 0.051, m.rho_s, m.rho_f, m.g, D50, 5.0);
    let events = |run: &RunData| {
        let lag = lag_frames(&run.time, 0.5, run.manifest.output_interval);
        entrainment_events(run, u_th, 0..run.frames(), lag, 0.036, HeightRef::Top)
            .events
            .iter()
            .map(|e| (e.particle, e.frame))
            .collect::<Vec<_>>()
    };
    assert_eq!(events(&fine), vec![(1, 71), (1, 271)]);
    assert_eq!(events(&s), vec![(1, 15), (1, 55)]);
    assert_eq!(events(&s), events(&coarse));
    // a stride of 0 is refused, 1 is the run itself
    assert!(fine.every(0).is_err());
    assert_eq!(fine.every(1).unwrap().time, fine.time);
    // the readings add the 50-ms reading only to runs written more often
    use crate::analysis::readings::paper_frame_stride;
    assert_eq!(paper_frame_stride(0.01), Some(5));
    assert_eq!(paper_frame_stride(0.025), Some(2));
    assert_eq!(paper_frame_stride(0.05), None);
    assert_eq!(paper_frame_stride(0.03), None);
    assert_eq!(paper_frame_stride(0.1), None);
}

/// Bed surface of in-memory frames: columns are 2 d50 (25 x 6); a moving
/// particle above the bed and a fixed one are ignored.
#[test]
fn bed_surface_by_hand() {
    let mut run = trajectories();
    assert_eq!(super::single::column_grid(LX, LY, D50, 2.0), (25, 6));
    // at frame 0: particles 0 (rocking, u = +0.3 > u_th: moving), 1 (rest,
    // top 0.03355), 2 (fixed), 3 (creeping 0.15 < u_th: stationary, top
    // 0.03355). Raise particle 3 to z = 0.04.
    run.pos[3 * 3 + 2] = 0.04;
    let (_, u_th) = {
        let m = &run.manifest;
        threshold_velocity(m.u_tau, 0.051, m.rho_s, m.rho_f, m.g, D50, 5.0)
    };
    let b = bed_surface(&run, 0..1, u_th, 2.0);
    let mut z = b.z_top.clone();
    z.sort_by(f64::total_cmp);
    assert_eq!(z.len(), 2);
    assert_abs_diff_eq!(z[0], 0.03 + 0.5 * D50, epsilon = 1e-15);
    assert_abs_diff_eq!(z[1], 0.04 + 0.5 * D50, epsilon = 1e-15);
    assert_eq!(b.empty, 148);
}

#[test]
fn window_selection() {
    let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.05).collect();
    // [0.5, 2.5]: frames 10..=50
    assert_eq!(window_frames(&t, 0.5, 2.5, 0.05), 10..51);
    assert_eq!(window_frames(&t, 10.0, 12.0, 0.05).len(), 0);
}

// ---------------------------------------------------------------------------
// Synthetic run directory
// ---------------------------------------------------------------------------

const F: usize = 60;
const DT: f64 = 0.05;
const N_FIXED: usize = 30;
const N_TOP: usize = 150;
const N_LOW: usize = 115;
const N_ENTR: usize = 5;
const N_SALT: usize = 10;
const N: usize = N_FIXED + N_TOP + N_LOW + N_ENTR + N_SALT; // 310

/// Planted run: 310 particles of d = d50, 60 frames at 0.05 s, window
/// [0.5, 2.5] s = frames 10..=50 (41 frames).
/// - 30 fixed particles on the wall;
/// - one stationary top particle at the centre of each of the 25 x 6
///   columns, centre height 30 mm + ((j mod 5) - 2) mm, so z_top = that +
///   r: eta = 30 + 3.55 = 33.55 mm and the population variance of z_top is
///   2 mm^2 (values -2..2 mm, 30 columns each);
/// - 115 stationary particles lower down (centres <= 22 mm);
/// - 5 particles at centre heights 18..22 mm that start moving at 0.5 m/s
///   at t = 1.0 s (frame 20): entrained at frame 14 (0.5 * (0.7 + 0.5 -
///   1.0) = 0.1 m >= 82.45 mm, while at frame 13 only 75 mm);
/// - 10 saltating particles at 45 mm moving at u_x = 0.4 + 0.01 k m/s.
fn synthetic_run(dir: &Path, scale_note: Option<&str>) {
    let snaps = dir.join("snapshots");
    std::fs::create_dir_all(&snaps).unwrap();
    let r = 0.5 * D50;
    let diam = vec![D50; N];
    let mut fixed = vec![0u8; N];
    fixed[..N_FIXED].fill(1);
    npy::write_array(
        &snaps.join("diameter.npy"),
        Dtype::F64,
        &[N],
        &npy::f64_bytes(&diam),
    )
    .unwrap();
    npy::write_array(&snaps.join("fixed.npy"), Dtype::U8, &[N], &fixed).unwrap();
    let times: Vec<f64> = (0..F).map(|k| k as f64 * DT).collect();
    npy::write_array(
        &snaps.join("time.npy"),
        Dtype::F64,
        &[F],
        &npy::f64_bytes(&times),
    )
    .unwrap();
    let mut pa = NpyAppender::create(&snaps.join("pos.npy"), Dtype::F32, &[N, 3]).unwrap();
    let mut va = NpyAppender::create(&snaps.join("vel.npy"), Dtype::F64, &[N, 3]).unwrap();
    let mut wa = NpyAppender::create(&snaps.join("omega.npy"), Dtype::F64, &[N, 3]).unwrap();
    let mut ia = NpyAppender::create(&snaps.join("image.npy"), Dtype::I32, &[N, 2]).unwrap();
    let (dx, dy) = (LX / 25.0, LY / 6.0);
    for (k, &t) in times.iter().enumerate() {
        let mut pos = Vec::with_capacity(N * 3);
        let mut vel = Vec::with_capacity(N * 3);
        let mut img = Vec::with_capacity(N * 2);
        let mut push = |xu: f64, y: f64, z: f64, u: f64| {
            pos.extend([xu.rem_euclid(LX), y, z]);
            img.extend([(xu / LX).floor() as i32, 0]);
            vel.extend([u, 0.0, 0.0]);
        };
        for i in 0..N_FIXED {
            push((i as f64 + 0.5) * LX / N_FIXED as f64, 0.5 * LY, r, 0.0);
        }
        for j in 0..N_TOP {
            let (ix, iy) = (j % 25, j / 25);
            let zc = 0.030 + 0.001 * ((j % 5) as f64 - 2.0);
            push((ix as f64 + 0.5) * dx, (iy as f64 + 0.5) * dy, zc, 0.0);
        }
        for i in 0..N_LOW {
            let x = (i as f64 * 0.618_034).fract() * LX;
            let y = (i as f64 * 0.414_214).fract() * LY;
            push(x, y, 0.012 + 0.01 * (i as f64 / N_LOW as f64), 0.0);
        }
        for i in 0..N_ENTR {
            let moving = t >= 1.0 - 1e-9;
            let x = 0.02 + 0.07 * i as f64 + if moving { 0.5 * (t - 1.0) } else { 0.0 };
            push(
                x,
                0.01 + 0.015 * i as f64,
                0.018 + 0.001 * i as f64,
                if moving { 0.5 } else { 0.0 },
            );
        }
        let us = 0.4 + 0.01 * k as f64;
        for i in 0..N_SALT {
            // x advances with the speed; exact positions do not matter
            push(0.03 * i as f64 + us * t, 0.008 * i as f64, 0.045, us);
        }
        let f32s: Vec<u8> = pos.iter().flat_map(|v| (*v as f32).to_le_bytes()).collect();
        pa.append(&f32s).unwrap();
        va.append(&npy::f64_bytes(&vel)).unwrap();
        wa.append(&npy::f64_bytes(&vec![0.5; N * 3])).unwrap();
        let ib: Vec<u8> = img.iter().flat_map(|v| v.to_le_bytes()).collect();
        ia.append(&ib).unwrap();
    }
    let m = manifest(N, 0.1044, 0.5, 2.0, DT);
    let mut j = serde_json::json!({
        "program": "bedload-test",
        "status": "finished",
        "seed": 1,
        "n_particles": N,
        "d50_nominal": D50,
        "d50_realised": 0.00712,
        "lx": LX, "ly": LY,
        "rho_s": 2650.0, "rho_f": 1000.0, "g": 9.81,
        "tau_star": 0.1044, "tau0": m.tau0, "u_tau": m.u_tau,
        "spinup": 0.5, "duration": 2.0, "output_interval": DT,
    });
    if let Some(n) = scale_note {
        j["scale_note"] = serde_json::Value::from(n);
    }
    std::fs::write(dir.join("manifest.json"), j.to_string()).unwrap();
    // series.csv consistent with the snapshots
    let mut s =
        String::from("time,q,q_star,z_bed,moving,kinetic_energy,max_overlap_d50,contacts\n");
    for (k, &t) in times.iter().enumerate() {
        let (q, qs) = q_by_hand(k);
        s.push_str(&format!("{t},{q},{qs},0.03,10,0,0,0\n"));
    }
    std::fs::write(dir.join("series.csv"), s).unwrap();
}

/// q and q* of frame k of the synthetic run by hand (eqs. 12 and 13).
fn q_by_hand(k: usize) -> (f64, f64) {
    let v = PI * D50.powi(3) / 6.0;
    let t = k as f64 * DT;
    let sum_u = N_SALT as f64 * (0.4 + 0.01 * k as f64)
        + if t >= 1.0 - 1e-9 {
            N_ENTR as f64 * 0.5
        } else {
            0.0
        };
    let q = v * sum_u / (LX * LY);
    (q, q / ((1.65 * 9.81 * D50).sqrt() * D50))
}

#[test]
fn end_to_end_synthetic_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run-3");
    synthetic_run(&dir, None);
    // missing-file / missing-key messages
    let bad = tmp.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    let e = analyze_run(&bad, &AnalysisParams::default()).unwrap_err();
    assert!(format!("{e:#}").contains("manifest.json"), "{e:#}");
    std::fs::write(
        bad.join("manifest.json"),
        r#"{"status":"finished","n_particles":3}"#,
    )
    .unwrap();
    let e = analyze_run(&bad, &AnalysisParams::default()).unwrap_err();
    assert!(format!("{e:#}").contains("d50_nominal"), "{e:#}");
    std::fs::copy(dir.join("manifest.json"), bad.join("manifest.json")).unwrap();
    let e = analyze_run(&bad, &AnalysisParams::default()).unwrap_err();
    assert!(format!("{e:#}").contains("diameter.npy"), "{e:#}");

    let run = RunData::load(&dir).unwrap();
    let (_, qs) = transport_series(&run);
    for (k, q) in qs.iter().enumerate() {
        assert_abs_diff_eq!(*q, q_by_hand(k).1, epsilon = 1e-12);
    }

    let s = analyze_run(&dir, &AnalysisParams::default()).unwrap();
    // transport: mean over frames 10..=50 by hand
    let by_hand: Vec<f64> = (10..=50).map(|k| q_by_hand(k).1).collect();
    let mean = by_hand.iter().sum::<f64>() / 41.0;
    assert_eq!(s.transport.n_frames, 41);
    assert_abs_diff_eq!(s.transport.q_star_mean, mean, epsilon = 1e-12);
    assert!(s.transport.series_csv_max_abs_diff.unwrap() < 1e-12);
    // moving particles per frame: 10 saltating + 5 entrained in frames 20..=50
    assert_abs_diff_eq!(
        s.transport.moving_mean,
        10.0 + 5.0 * 31.0 / 41.0,
        epsilon = 1e-12
    );
    assert_eq!(s.run.n_fixed, N_FIXED);
    // bed: 150 columns, one top each, every frame; eta and s_eta by hand
    // (pos is f4: z is rounded to ~2e-9 m)
    assert_eq!((s.bed.nx, s.bed.ny), (25, 6));
    assert_eq!(s.bed.samples, 150 * 41);
    assert_eq!(s.bed.empty_column_frames, 0);
    assert_abs_diff_eq!(s.bed.eta, 0.030 + 0.5 * D50, epsilon = 1e-8);
    let n = (150 * 41) as f64;
    let s_eta = (2e-6 * n / (n - 1.0)).sqrt();
    assert_abs_diff_eq!(s.bed.s_eta.unwrap(), s_eta, epsilon = 1e-8);
    assert_abs_diff_eq!(s.bed.s_eta_d50.unwrap(), s_eta / D50, epsilon = 2e-6);
    // entrainment: the 5 planted events at frame 14, heights eta - (z + r)
    assert_eq!(s.entrainment.events, N_ENTR);
    assert_eq!(s.entrainment.lag_frames, 10);
    let mz = s.entrainment.moments.unwrap().mean;
    // mean centre 20 mm, top 23.55 mm
    assert_abs_diff_eq!(mz, s.bed.eta - (0.020 + 0.5 * D50), epsilon = 1e-8);
    let ev = std::fs::read_to_string(dir.join("analysis/entrainment_events.csv")).unwrap();
    assert_eq!(ev.lines().count(), 1 + N_ENTR);
    assert!(
        ev.lines()
            .skip(1)
            .all(|l| l.split(',').nth(1) == Some("14")),
        "{ev}"
    );
    // files
    for f in [
        "summary.json",
        "q_star_series.csv",
        "bed_heights_hist.csv",
        "entrainment_hist.csv",
        "bed_frame.csv",
        "fig3a_q_star.png",
        "fig3a_q_star.svg",
        "fig6_bed_heights.png",
        "fig6_bed_heights.svg",
        "fig8_entrainment.png",
        "fig8_entrainment.svg",
        "fig5_frame.png",
        "fig5_frame.svg",
    ] {
        let p = dir.join("analysis").join(f);
        let meta = std::fs::metadata(&p).unwrap_or_else(|_| panic!("missing {f}"));
        assert!(meta.len() > 100, "{f} is too small");
        if f.ends_with(".png") {
            let b = std::fs::read(&p).unwrap();
            assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
        }
    }
    let svg = std::fs::read_to_string(dir.join("analysis/fig6_bed_heights.svg")).unwrap();
    assert!(svg.contains("Gaussian fit"));
    // bed heights histogram: 10 bins, counts sum to the samples; the five
    // planted values -2..2 mm fall in bins 0, 2, 4/5, 7, 9
    let h = std::fs::read_to_string(dir.join("analysis/bed_heights_hist.csv")).unwrap();
    let counts: Vec<usize> = h
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert_eq!(counts.len(), 10);
    assert_eq!(counts.iter().sum::<usize>(), 150 * 41);
    assert_eq!(counts.iter().filter(|&&c| c == 30 * 41).count(), 5);
    // the running mean column ends at q*_T when the window is the tail
    let qsc = std::fs::read_to_string(dir.join("analysis/q_star_series.csv")).unwrap();
    let row50: Vec<&str> = qsc.lines().nth(51).unwrap().split(',').collect();
    assert_eq!(row50[3], "1");
    assert_abs_diff_eq!(row50[4].parse::<f64>().unwrap(), mean, epsilon = 1e-12);
    // summary.json round-trips
    // (serde_json parses floats to within an ulp, so compare with tolerance)
    let back = Summary::load(&dir.join("analysis/summary.json")).unwrap();
    assert_eq!(back.files, s.files);
    assert!(s.files.contains(&"analysis/summary.json".to_string()));
    assert_eq!(Summary::load_run(&dir).unwrap().files, s.files);
    assert_eq!(back.entrainment.events, s.entrainment.events);
    assert_abs_diff_eq!(back.bed.eta, s.bed.eta, epsilon = 1e-15);
    assert_abs_diff_eq!(
        back.transport.q_star_mean,
        s.transport.q_star_mean,
        epsilon = 1e-15
    );
    assert_eq!(
        back.bed.histogram.as_ref().unwrap().counts,
        s.bed.histogram.as_ref().unwrap().counts
    );
    assert!(s.to_text().contains("q*_T"));
    assert!(s.to_text().contains("paper (run 3)"));

    // ---- VTK export
    let vdir = tmp.path().join("vtk");
    let v = export_vtk(&dir, &vdir).unwrap();
    assert_eq!(v.frames.len(), F);
    let pvd = std::fs::read_to_string(&v.pvd).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), F);
    assert!(pvd.contains("timestep=\"2.95\""));
    let vtp = std::fs::read_to_string(&v.frames[30]).unwrap();
    assert!(vtp.contains(&format!("NumberOfPoints=\"{N}\"")));
    // moving array at frame 30: 10 saltating + 5 entrained (the last 15)
    let moving = vtp
        .split("Name=\"moving\" format=\"ascii\">")
        .nth(1)
        .unwrap()
        .split("</DataArray>")
        .next()
        .unwrap();
    let flags: Vec<&str> = moving.split_whitespace().collect();
    assert_eq!(flags.len(), N);
    assert_eq!(flags.iter().filter(|f| **f == "1").count(), 15);
    assert!(flags[N - 15..].iter().all(|f| *f == "1"));
    let v2 = export_vtk_with(
        &dir,
        &tmp.path().join("vtk2"),
        &crate::io::vtk::MovingThreshold::default(),
        7,
    )
    .unwrap();
    assert_eq!(v2.frames.len(), 9); // frames 0, 7, ..., 56
    assert!(v2.frames[8].ends_with("frame_00056.vtp"));
    if std::env::var_os("BEDLOAD_KEEP_TEST_OUTPUT").is_some() {
        eprintln!("kept {}", tmp.keep().display());
    }
}

/// Aggregate over summaries planted on exact eq. 15 and eq. 18 curves at
/// the paper's Table 3 Shields numbers: the fits return the planted
/// constants; the tables carry the paper's values and relative
/// differences; a scaled run marks the titles.
#[test]
fn aggregate_recovers_planted_laws() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run-x");
    synthetic_run(&dir, Some("N/10, T/10"));
    let p = AnalysisParams {
        figures: false,
        ..Default::default()
    };
    let base = analyze_run(&dir, &p).unwrap();
    assert_eq!(base.scale_note.as_deref(), Some("N/10, T/10"));
    let mut sums = Vec::new();
    for r in paper::TABLE3.iter() {
        let mut s = base.clone();
        s.run.tau_star = r.tau_star;
        s.transport.q_star_mean = stats::eq15(r.tau_star, 2.59, 0.051);
        s.bed.s_eta_d50 = Some(stats::eq18(r.tau_star, 0.84, 0.29, 0.051));
        sums.push((r.run.to_string(), s));
    }
    // a 3b run far off the curves must not affect the fits
    let mut off = base.clone();
    off.run.tau_star = 0.1044;
    off.transport.q_star_mean = 1.0;
    sums.push(("3b".to_string(), off));
    let out = tmp.path().join("agg");
    let a = aggregate(&sums, &out).unwrap();
    let lin = a.transport_linearised.as_ref().unwrap();
    assert_abs_diff_eq!(lin.a_q, 2.59, epsilon = 1e-9);
    assert_abs_diff_eq!(lin.tau_c, 0.051, epsilon = 1e-11);
    let nl = a.transport_nonlinear.as_ref().unwrap();
    assert_abs_diff_eq!(nl.a_q, 2.59, epsilon = 1e-6);
    let r = a.roughness.as_ref().unwrap();
    assert_abs_diff_eq!(r.a, 0.84, epsilon = 1e-8);
    assert_abs_diff_eq!(r.b, 0.29, epsilon = 1e-9);
    assert_eq!(r.n, 7);
    assert!((a.brownlie_tau_c.unwrap() - 0.0529).abs() < 5e-5);
    // Table 3: run 1 q* = 2.59 (0.1193 - 0.051)^1.5 = 0.14623 vs paper 0.050
    let t3 = std::fs::read_to_string(out.join("table3.csv")).unwrap();
    let header: Vec<&str> = t3.lines().next().unwrap().split(',').collect();
    let row1: Vec<&str> = t3.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(row1[col("run")], "1");
    let q1: f64 = row1[col("q_star")].parse().unwrap();
    assert_abs_diff_eq!(q1, 2.59 * (0.1193f64 - 0.051).powf(1.5), epsilon = 1e-12);
    assert_eq!(row1[col("q_star_paper")], "0.05");
    let rd: f64 = row1[col("q_star_rel_diff")].parse().unwrap();
    assert_abs_diff_eq!(rd, (q1 - 0.05) / 0.05, epsilon = 1e-12);
    let row3b: Vec<&str> = t3.lines().nth(8).unwrap().split(',').collect();
    assert_eq!(row3b[col("run")], "3b");
    assert_eq!(row3b[col("q_star_paper")], "");
    assert_eq!(row3b[col("in_fits")], "0");
    let t4 = std::fs::read_to_string(out.join("table4.md")).unwrap();
    assert!(t4.contains("| a_q | 2.5900"), "{t4}");
    assert!(t4.contains("SCALED: N/10, T/10"));
    assert!(std::fs::read_to_string(out.join("table3.md"))
        .unwrap()
        .contains("SCALED"));
    for f in [
        "fig4a_q23_vs_tau",
        "fig4b_q_vs_tau",
        "fig7_s_eta_vs_tau",
        "fig9_entrainment_vs_excess",
    ] {
        let svg = std::fs::read_to_string(out.join(format!("{f}.svg"))).unwrap();
        assert!(svg.contains("SCALED"), "{f} title is not marked");
        assert!(
            std::fs::metadata(out.join(format!("{f}.png")))
                .unwrap()
                .len()
                > 1000
        );
    }
    let j: Aggregate =
        serde_json::from_str(&std::fs::read_to_string(out.join("aggregate.json")).unwrap())
            .unwrap();
    assert_eq!(j.runs.len(), 8);
    if std::env::var_os("BEDLOAD_KEEP_TEST_OUTPUT").is_some() {
        eprintln!("kept {}", tmp.keep().display());
    }
}

#[test]
fn readings_of_the_event_height_and_the_tests() {
    use crate::analysis::entrainment::{entrainment_events_read, ScanReading};
    use crate::analysis::summary::{EntrainTest, EventFrame, Stationary};
    let mut run = trajectories();
    let n = run.n;
    // particle 1 rises 1 mm a frame, so each reading picks another frame;
    // particle 0 jitters by +-10 mm: a path of 20 mm a frame, no net motion
    for k in 0..run.frames() {
        run.pos[(k * n + 1) * 3 + 2] = 0.03 + 0.001 * k as f64;
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        run.pos[(k * n) * 3] = 0.1 + 0.01 * s;
    }
    let m = &run.manifest;
    let (_, u_th) = threshold_velocity(m.u_tau, 0.051, m.rho_s, m.rho_f, m.g, D50, 5.0);
    let lag = lag_frames(&run.time, 0.5, m.output_interval);
    let eta = 0.05;
    let z1 = |k: usize| 0.03 + 0.001 * k as f64;
    let scan = |event_frame, height_ref, test| {
        let r = ScanReading {
            height_ref,
            event_frame,
            stationary: Stationary::Ux,
            test,
        };
        entrainment_events_read(&run, u_th, 0..100, lag, eta, &r)
    };
    let first = |event_frame| scan(event_frame, HeightRef::Centre, EntrainTest::Net).events[0];
    // the trigger frame is 15; particle 1 moves from t = 1 s (frame 20)
    assert_abs_diff_eq!(
        first(EventFrame::Trigger).z_tilde,
        eta - z1(15),
        epsilon = 1e-15
    );
    assert_abs_diff_eq!(
        first(EventFrame::LastStationary).z_tilde,
        eta - z1(19),
        epsilon = 1e-15
    );
    assert_abs_diff_eq!(
        first(EventFrame::FirstMoving).z_tilde,
        eta - z1(20),
        epsilon = 1e-15
    );
    // over frames 5..=15: the highest is 15, the mean that of frame 10
    assert_abs_diff_eq!(
        first(EventFrame::MaxBefore).z_tilde,
        eta - z1(15),
        epsilon = 1e-15
    );
    assert_abs_diff_eq!(
        first(EventFrame::MeanBefore).z_tilde,
        eta - z1(10),
        epsilon = 1e-12
    );
    // top and bottom: -+ r
    let top = scan(EventFrame::Trigger, HeightRef::Top, EntrainTest::Net).events[0];
    let bot = scan(EventFrame::Trigger, HeightRef::Bottom, EntrainTest::Net).events[0];
    assert_abs_diff_eq!(top.z_tilde, eta - z1(15) - 0.5 * D50, epsilon = 1e-15);
    assert_abs_diff_eq!(bot.z_tilde, eta - z1(15) + 0.5 * D50, epsilon = 1e-15);
    // the path-length test also takes the jittering grain (200 mm of path
    // in 0.5 s against u_th * 0.5 s), once, at its first stationary frame
    // (frame 1: u_x = -0.3 m/s; at even frames u_x = 0.3 m/s >= u_th)
    let net = scan(EventFrame::Trigger, HeightRef::Top, EntrainTest::Net);
    let path = scan(EventFrame::Trigger, HeightRef::Top, EntrainTest::Path);
    let who = |s: &crate::analysis::entrainment::EntrainmentScan| {
        s.events
            .iter()
            .map(|e| (e.particle, e.frame))
            .collect::<Vec<_>>()
    };
    assert!(0.2 >= u_th * 0.5, "u_th = {u_th}");
    assert_eq!(who(&net), vec![(1, 15), (1, 55)]);
    assert!(0.3 >= u_th);
    assert_eq!(who(&path), vec![(0, 1), (1, 15), (1, 55)]);
    // the speed test: a grain moving fast across the flow is not stationary
    let no_fluid = || unreachable!("only the fluid test asks for u_f");
    assert!(Stationary::Ux.holds([0.0, 2.0 * u_th, 0.0], u_th, no_fluid));
    assert!(!Stationary::Speed.holds([0.0, 2.0 * u_th, 0.0], u_th, no_fluid));
}

/// `--stationary fluid`: u_x < u_f(z), the run's log law at the grain's
/// centre with each frame's zero plane z_bed - z1 d50. Particle 3 sits at
/// z = 30 mm; with z_bed = 30 mm and z1 = 2 d50 it is 2 d50 above the zero
/// plane, where u_f = u_tau/kappa ln((2 + 3.5/30)/(3.5/30)) = u_tau/kappa
/// ln 18.14; one frame later the bed has risen by 1 d50 and u_f = u_tau/kappa
/// ln 9.57, 0.78 of it (0.7794). A grain at 0.9 of the first u_f is stationary at
/// the first frame and moving at the second. Without the profile (an old
/// manifest, no series.csv) u_f is NaN and no grain is stationary by it.
#[test]
fn the_fluid_stationary_test_uses_the_log_law_at_each_frames_zero_plane() {
    use crate::analysis::summary::Stationary;
    let mut run = trajectories_at(0.05, 2);
    assert!(!run.has_fluid_profile());
    assert!(run.fluid_velocity_at(0, 0.03).is_nan());
    run.manifest.kappa = Some(0.41);
    run.manifest.ks_d50 = Some(3.5);
    run.manifest.z1_d50 = Some(2.0);
    run.z_bed = vec![0.03, 0.03 + D50];
    assert!(run.has_fluid_profile());
    let a = run.manifest.u_tau / 0.41;
    let z0: f64 = 3.5 / 30.0;
    let uf = [a * ((2.0 + z0) / z0).ln(), a * ((1.0 + z0) / z0).ln()];
    let z = run.pos_at(0, 3)[2];
    assert_eq!(z, 0.03);
    for k in 0..2 {
        let got = run.fluid_velocity_at(k, z);
        assert!(
            (got - uf[k]).abs() <= 1e-12 * uf[k],
            "frame {k}: {got} against {}",
            uf[k]
        );
        run.vel[(k * run.n + 3) * 3] = 0.9 * uf[0];
    }
    assert!((uf[1] / uf[0] - 0.779).abs() < 1e-3);
    assert!(Stationary::Fluid.holds_at(&run, 0, 3, 0.0));
    assert!(!Stationary::Fluid.holds_at(&run, 1, 3, 1e9));
    // below the zero plane the fluid is still: nothing is slower than it
    assert_eq!(run.fluid_velocity_at(0, 0.03 - 3.0 * D50), 0.0);
    run.z_bed.clear();
    assert!(!Stationary::Fluid.holds_at(&run, 0, 3, 1e9));
}

/// With the flow's lengths in units of a sieve median L = 1.1 d50
/// (`flow_length` in the manifest), z1 = 2.2 d50 and z0 = 3.85/30 d50: at
/// the bed surface u_f = u_tau/kappa ln(1 + z1/z0) = u_tau/kappa ln(18.14)
/// as with L = d50 (z1/z0 does not depend on L), one d50 above it
/// u_tau/kappa ln((3.2 + 0.12833)/0.12833) = ln 25.94 against ln 26.71 with
/// L = d50.
#[test]
fn the_fluid_velocity_takes_the_manifests_flow_length() {
    let mut run = trajectories_at(0.05, 1);
    run.manifest.kappa = Some(0.41);
    run.manifest.ks_d50 = Some(3.5);
    run.manifest.z1_d50 = Some(2.0);
    run.z_bed = vec![0.03];
    let a = run.manifest.u_tau / 0.41;
    let at = |run: &RunData, h: f64| run.fluid_velocity_at(0, 0.03 + h * D50) / a;
    let nominal = [at(&run, 0.0), at(&run, 1.0)];
    run.manifest.flow_length = Some(D50);
    assert_eq!([at(&run, 0.0), at(&run, 1.0)], nominal);
    run.manifest.flow_length = Some(1.1 * D50);
    let sieve = [at(&run, 0.0), at(&run, 1.0)];
    let z0 = 3.5 / 30.0;
    assert!((nominal[0] - (1.0f64 + 2.0 / z0).ln()).abs() < 1e-12);
    assert!((sieve[0] - nominal[0]).abs() < 1e-12);
    assert!((nominal[1] - ((3.0 + z0) / z0).ln()).abs() < 1e-12);
    assert!((sieve[1] - ((3.2 + 1.1 * z0) / (1.1 * z0)).ln()).abs() < 1e-12);
    assert!((nominal[1].exp() - 26.71).abs() < 0.01 && (sieve[1].exp() - 25.94).abs() < 0.01);
}
