//! End to end through the binary: a tiny real run, `bedload analyze`,
//! `bedload export vtk`, a scaled two-run sweep on one bed (and its resume),
//! and bad input (exit code 2, a message naming the problem).

use std::path::Path;
use std::process::Command;

fn bedload(args: &[&str], cwd: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bedload"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// ~300 particles in a small box, Verlet, 0.15 s of flow at tau* = 0.2.
const TINY: &str = r#"
version = 1
name = "tiny"
seed = 7
[domain]
lx = 0.06
ly = 0.04
[particles]
n = 300
[flow]
tau_star = 0.2
[time]
integrator = "verlet"
spinup = 0.05
duration = 0.1
output_interval = 0.01
[settle]
min_time = 0.1
max_time = 2.0
ke_threshold = 1e-8
[output]
precision = "f64"
"#;

fn json(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap()
}

/// (time, q_star) rows of series.csv.
fn series(p: &Path) -> Vec<(f64, f64)> {
    let t = std::fs::read_to_string(p).unwrap();
    let mut lines = t.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let it = head.iter().position(|c| *c == "time_s").unwrap();
    let iq = head.iter().position(|c| *c == "q_star").unwrap();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[it].parse().unwrap(), f[iq].parse().unwrap())
        })
        .collect()
}

/// `label:outcome` of each run of the latest sweep, from `sweep.json`.
fn outcomes(sw: &Path) -> Vec<String> {
    let j = json(&sw.join("sweep.json"));
    j["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let s = |k: &str| r[k].as_str().unwrap_or_default().to_string();
            format!("{}:{}", s("label"), s("outcome"))
        })
        .collect()
}

#[test]
fn run_analyze_and_export_vtk() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("tiny.toml"), TINY).unwrap();
    let (code, _, err) = bedload(
        &[
            "run",
            "tiny.toml",
            "--out",
            "run",
            "--threads",
            "1",
            "--quiet",
        ],
        d,
    );
    assert_eq!(code, 0, "run failed: {err}");
    let run = d.join("run");

    // analyze (the 0.5 s entrainment look-ahead does not fit in 0.15 s)
    let (code, out, err) = bedload(&["analyze", "run", "--entrain-dt", "0.03"], d);
    assert_eq!(code, 0, "analyze failed: {err}");
    assert!(out.contains("q*_T"), "{out}");
    assert!(out.contains("summary.json"), "{out}");
    let s = json(&run.join("analysis/summary.json"));
    let q_t = s["transport"]["q_star_mean"].as_f64().unwrap();
    let n_frames = s["transport"]["n_frames"].as_u64().unwrap() as usize;
    // eq. 14 recomputed from series.csv over [t_s, t_s + T]
    let rows = series(&run.join("series.csv"));
    let (ts, tt, dt_out) = (0.05, 0.1, 0.01);
    let eps = 1e-6 * dt_out;
    let win: Vec<f64> = rows
        .iter()
        .filter(|(t, _)| *t >= ts - eps && *t <= ts + tt + eps)
        .map(|r| r.1)
        .collect();
    assert_eq!(win.len(), 11, "frames in the window");
    assert_eq!(n_frames, win.len());
    let mean = win.iter().sum::<f64>() / win.len() as f64;
    let scale = rows.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    assert!(scale > 0.0, "no transport at all at tau* = 0.2");
    // series.csv holds 7 significant digits
    assert!(
        (q_t - mean).abs() <= 1e-5 * scale + 1e-12,
        "q*_T {q_t} vs mean of series.csv {mean}"
    );
    assert_eq!(s["params"]["entrain_dt"].as_f64(), Some(0.03));

    // tracers (docs/exner.md): the grains whose tops lie above eta - 0.5 d50
    // at the mark are the tracers, so at the mark every depth bin above
    // z~ = 0.5 d50 is all tracer and every bin below none
    let (code, _, err) = bedload(&["tracers", "run", "--layer-top-d50", "0.5"], d);
    assert_eq!(code, 0, "tracers failed: {err}");
    let csv = |p: &str| -> Vec<Vec<String>> {
        std::fs::read_to_string(run.join(p))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let trows = csv("analysis/tracers/tracers.csv");
    let t_mark = trows[0][0].clone();
    let mut checked = 0;
    for r in trows.iter().filter(|r| r[0] == t_mark && r[3] != "0") {
        let (lo, hi): (f64, f64) = (r[1].parse().unwrap(), r[2].parse().unwrap());
        let f: f64 = r[7].parse().unwrap();
        if hi <= 0.5 {
            assert_eq!(f, 1.0, "bin [{lo}, {hi}] d50 at the mark");
            checked += 1;
        } else if lo >= 0.5 {
            assert_eq!(f, 0.0, "bin [{lo}, {hi}] d50 at the mark");
            checked += 1;
        }
    }
    assert!(checked >= 3, "{checked} bins checked");
    // the Exner check: the model starts from the measured profile and keeps
    // every fraction in [0, 1]
    let (code, out, err) = bedload(&["exner", "run"], d);
    assert_eq!(code, 0, "exner failed: {err}");
    assert!(out.contains("profile RMS"), "{out}");
    let prof = csv("analysis/exner/exner_profiles.csv");
    for r in &prof {
        let model: f64 = r[5].parse().unwrap();
        assert!((0.0..=1.0).contains(&model), "{r:?}");
        if r[0] == prof[0][0] && !r[4].is_empty() {
            let dem: f64 = r[4].parse().unwrap();
            assert!((model - dem).abs() < 1e-6, "at the mark: {r:?}");
        }
    }
    for f in [
        "fig3a_q_star",
        "fig5_frame",
        "fig6_bed_heights",
        "fig8_entrainment",
    ] {
        for ext in ["png", "svg"] {
            let p = run.join("analysis").join(format!("{f}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 100, "{} missing or empty", p.display());
        }
    }
    let png = std::fs::read(run.join("analysis/fig3a_q_star.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");

    // another window into another directory: eq. 14 over [0.1, 0.15] s, and
    // the default analysis left as it was
    let before = std::fs::read(run.join("analysis/summary.json")).unwrap();
    let (code, _, err) = bedload(
        &[
            "analyze",
            "run",
            "--t-start",
            "0.1",
            "--window",
            "0.05",
            "--entrain-dt",
            "0.03",
            "--no-figures",
            "--out",
            "run/w2",
        ],
        d,
    );
    assert_eq!(code, 0, "analyze --out failed: {err}");
    assert_eq!(
        std::fs::read(run.join("analysis/summary.json")).unwrap(),
        before
    );
    let s2 = json(&run.join("w2/summary.json"));
    // q* of the series.csv frames in [0.1, 0.15] s at multiples of `every` s
    let in_window = |every: f64| -> Vec<f64> {
        rows.iter()
            .filter(|(t, _)| *t >= 0.1 - eps && *t <= 0.15 + eps)
            .filter(|(t, _)| ((t / every).round() * every - t).abs() <= eps)
            .map(|r| r.1)
            .collect()
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let win2 = in_window(1e-9);
    assert_eq!(win2.len(), 6, "frames in [0.1, 0.15]");
    let mean2 = mean(&win2);
    let q2 = s2["transport"]["q_star_mean"].as_f64().unwrap();
    assert!(
        (q2 - mean2).abs() <= 1e-5 * scale + 1e-12,
        "windowed q*_T {q2} vs {mean2}"
    );
    assert!(!run.join("w2/fig3a_q_star.png").exists());

    // the fluid stationary test (u_x < u_f): the run's frames carry the
    // tracker's z_bed of the series.csv row at each frame's time, the
    // manifest its log law; without them the analysis refuses, naming why
    let data = bedload::io::rundir::RunData::load(&run).unwrap();
    assert!(data.has_fluid_profile());
    let z_of: Vec<(f64, f64)> = std::fs::read_to_string(run.join("series.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (c[0], c[3])
        })
        .collect();
    for (k, &t) in data.time.iter().enumerate() {
        let row = z_of.iter().find(|r| (r.0 - t).abs() <= 1e-6).unwrap();
        assert_eq!(data.z_bed[k], row.1, "frame {k} at t = {t}");
    }
    let (code, _, err) = bedload(
        &[
            "analyze",
            "run",
            "--entrain-dt",
            "0.03",
            "--stationary",
            "fluid",
            "--no-figures",
            "--out",
            "run/wf",
        ],
        d,
    );
    assert_eq!(code, 0, "analyze --stationary fluid failed: {err}");
    let sf = json(&run.join("wf/summary.json"));
    assert_eq!(sf["params"]["stationary"].as_str(), Some("fluid"));
    let mut no_series = data.clone();
    no_series.z_bed.clear();
    let params = bedload::analysis::summary::AnalysisParams {
        stationary: bedload::analysis::summary::Stationary::Fluid,
        entrain_dt: 0.03,
        ..Default::default()
    };
    let e = bedload::analysis::single::analyze_data_to(&no_series, &params, &d.join("nf"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("series.csv") && e.contains("z1_d50"), "{e}");
    assert!(!d.join("nf").exists(), "nothing written");

    // one frame in two: eq. 14 over the frames at multiples of 2 output
    // intervals in the same window (0.10, 0.12, 0.14 s)
    let (code, _, err) = bedload(
        &[
            "analyze",
            "run",
            "--t-start",
            "0.1",
            "--window",
            "0.05",
            "--entrain-dt",
            "0.04",
            "--frame-stride",
            "2",
            "--no-figures",
            "--out",
            "run/w2s",
        ],
        d,
    );
    assert_eq!(code, 0, "analyze --frame-stride failed: {err}");
    let s3 = json(&run.join("w2s/summary.json"));
    assert_eq!(s3["params"]["frame_stride"].as_u64(), Some(2));
    let dt_out = s3["run"]["output_interval"].as_f64().unwrap();
    let half = in_window(dt_out);
    assert_eq!(
        half.len(),
        3,
        "frames at multiples of {dt_out} s in [0.1, 0.15]"
    );
    let mean3 = mean(&half);
    let q3 = s3["transport"]["q_star_mean"].as_f64().unwrap();
    assert!(
        (q3 - mean3).abs() <= 1e-5 * scale + 1e-12,
        "q*_T one frame in two {q3} vs {mean3}"
    );
    let (code, _, err) = bedload(&["analyze", "run", "--frame-stride", "0"], d);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--frame-stride = 0"), "{err}");

    // every analysis parameter is accepted
    let (code, _, err) = bedload(
        &[
            "analyze",
            "run",
            "--t-start",
            "0.02",
            "--window",
            "0.1",
            "--a-u",
            "4",
            "--tau-c-star",
            "0.05",
            "--column-d50",
            "3",
            "--bins",
            "6",
            "--entrain-dt",
            "0.02",
            "--height",
            "centre",
            "--frame-time",
            "0.1",
            "--no-figures",
        ],
        d,
    );
    assert_eq!(code, 0, "{err}");
    let s = json(&run.join("analysis/summary.json"));
    assert_eq!(s["params"]["bins"].as_u64(), Some(6));
    assert_eq!(s["params"]["height_ref"].as_str(), Some("centre"));
    assert_eq!(s["params"]["t_start"].as_f64(), Some(0.02));

    // export vtk: one .vtp per frame, listed in the .pvd
    let (code, out, err) = bedload(&["export", "vtk", "run", "--out", "vtk"], d);
    assert_eq!(code, 0, "export failed: {err}");
    assert!(out.contains("run.pvd"), "{out}");
    let frames = rows.len();
    let mut vtp: Vec<String> = std::fs::read_dir(d.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".vtp"))
        .collect();
    vtp.sort();
    assert_eq!(vtp.len(), frames);
    let pvd = std::fs::read_to_string(d.join("vtk/run.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), frames);
    for f in &vtp {
        assert!(pvd.contains(f.as_str()), "{f} not in run.pvd");
    }
    // with a stride
    let (code, _, err) = bedload(
        &["export", "vtk", "run", "--out", "vtk3", "--every", "3"],
        d,
    );
    assert_eq!(code, 0, "{err}");
    let n3 = std::fs::read_dir(d.join("vtk3"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".vtp")
        })
        .count();
    assert_eq!(n3, frames.div_ceil(3));
}

#[test]
fn scaled_sweep_on_one_bed_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("tiny.toml"), TINY).unwrap();
    std::fs::write(
        d.join("mini.toml"),
        r#"
version = 1
name = "mini"
base = "tiny.toml"
[[run]]
label = "hi"
set = { "flow.tau_star" = 0.2 }
[[run]]
label = "lo"
set = { "flow.tau_star" = 0.15 }
"#,
    )
    .unwrap();
    let args = [
        "sweep",
        "mini.toml",
        "--out",
        "sw",
        "--scale-run",
        "0.5",
        "--threads",
        "1",
        "--entrain-dt",
        "0.02",
        "--progress-every",
        "0.001",
    ];
    let (code, out, err) = bedload(&args, d);
    assert_eq!(code, 0, "sweep failed: {err}\n{out}");
    // progress lines per run, with the estimate of the time left
    for l in ["hi", "lo"] {
        assert!(
            err.lines()
                .any(|x| x.contains(&format!("] run {l}:")) && x.contains("| ETA phase")),
            "no progress line of run {l}:\n{err}"
        );
    }
    let sw = d.join("sw");
    for l in ["hi", "lo"] {
        let m = json(&sw.join(l).join("manifest.json"));
        assert_eq!(m["status"].as_str(), Some("finished"), "{l}");
        let note = m["scale_note"].as_str().unwrap_or_default();
        assert!(note.contains("x 0.5"), "{l}: scale_note {note:?}");
        assert!((m["duration"].as_f64().unwrap() - 0.05).abs() < 1e-12);
        assert!((m["spinup"].as_f64().unwrap() - 0.025).abs() < 1e-12);
        let s = json(&sw.join(l).join("analysis/summary.json"));
        assert!(s["scale_note"]
            .as_str()
            .unwrap_or_default()
            .contains("x 0.5"));
    }
    // one bed: `hi` settled, `lo` started from its bed.csv
    let lo = json(&sw.join("lo/manifest.json"));
    let src = lo["bed_source"].as_str().unwrap();
    assert!(src.ends_with("hi/bed.csv"), "bed_source {src}");
    assert!(lo["settle_time"].is_null());
    assert!(json(&sw.join("hi/manifest.json"))["settle_time"].is_f64());
    // marked as scaled in the tables and the aggregate
    let t3 = std::fs::read_to_string(sw.join("table3.md")).unwrap();
    assert!(t3.contains("SCALED"), "{t3}");
    let t3c = std::fs::read_to_string(sw.join("table3.csv")).unwrap();
    assert!(t3c.contains("scaled run"), "{t3c}");
    assert!(std::fs::read_to_string(sw.join("table4.md"))
        .unwrap()
        .contains("SCALED"));
    assert!(sw.join("fig4b_q_vs_tau.png").is_file());
    assert_eq!(outcomes(&sw), ["hi:started", "lo:started"]);

    // a second invocation redoes nothing
    let started = |l: &str| json(&sw.join(l).join("manifest.json"))["started"].clone();
    let before = (started("hi"), started("lo"));
    let (code, out, err) = bedload(&args, d);
    assert_eq!(code, 0, "second sweep failed: {err}\n{out}");
    assert_eq!((started("hi"), started("lo")), before);
    assert_eq!(outcomes(&sw), ["hi:kept", "lo:kept"], "{err}");

    // an unfinished run with a checkpoint is continued from it, not redone,
    // and gives the same outputs
    let mp = sw.join("lo/manifest.json");
    let series_before = std::fs::read(sw.join("lo/series.csv")).unwrap();
    let interrupt = || {
        let m = std::fs::read_to_string(&mp).unwrap();
        std::fs::write(
            &mp,
            m.replace("\"status\": \"finished\"", "\"status\": \"interrupted\""),
        )
        .unwrap();
    };
    interrupt();
    let (code, out, err) = bedload(&args, d);
    assert_eq!(code, 0, "resume failed: {err}\n{out}");
    assert_eq!(outcomes(&sw), ["hi:kept", "lo:resumed"], "{err}");
    assert_eq!(json(&mp)["status"].as_str(), Some("finished"));
    assert_eq!((started("hi"), started("lo")), before);
    assert_eq!(
        std::fs::read(sw.join("lo/series.csv")).unwrap(),
        series_before
    );

    // without a checkpoint it is redone from scratch, from the shared bed
    interrupt();
    std::fs::remove_file(sw.join("lo/checkpoint.bin")).unwrap();
    let (code, out, err) = bedload(&args, d);
    assert_eq!(code, 0, "redo failed: {err}\n{out}");
    assert_eq!(started("hi"), before.0);
    assert_eq!(
        json(&mp)["status"].as_str(),
        Some("finished"),
        "lo not redone"
    );
    assert_eq!(outcomes(&sw), ["hi:kept", "lo:redone"], "{err}");
    assert_eq!(
        std::fs::read(sw.join("lo/series.csv")).unwrap(),
        series_before
    );

    // other options: the finished runs are kept but marked STALE in the
    // tables and the final lines; --force redoes them with the new options
    let mut other: Vec<&str> = args.to_vec();
    other.extend(["--set", "flow.a_u=4.0"]);
    let (code, out, err) = bedload(&other, d);
    assert_eq!(code, 0, "{err}\n{out}");
    assert_eq!(outcomes(&sw), ["hi:kept", "lo:kept"], "{err}");
    let t3 = std::fs::read_to_string(sw.join("table3.md")).unwrap();
    assert!(t3.contains("STALE: hi, lo"), "{t3}");
    assert!(out.contains("warning: runs hi, lo were kept"), "{out}");
    assert!(err.contains("DIFFERENT config"), "{err}");
    other.push("--force");
    let (code, out, err) = bedload(&other, d);
    assert_eq!(code, 0, "{err}\n{out}");
    assert_eq!(outcomes(&sw), ["hi:redone", "lo:redone"], "{err}");
    assert!(!std::fs::read_to_string(sw.join("table3.md"))
        .unwrap()
        .contains("STALE"));
    let cfg = std::fs::read_to_string(sw.join("lo/config.toml")).unwrap();
    assert!(cfg.contains("a_u = 4.0"), "{cfg}");

    // a collected copy of a run (its analysis, no snapshots) is kept with
    // its analysis when the options are the same, and fails naming the
    // missing snapshots when they are not
    other.pop();
    std::fs::remove_dir_all(sw.join("hi/snapshots")).unwrap();
    let summary = std::fs::read(sw.join("hi/analysis/summary.json")).unwrap();
    let (code, out, err) = bedload(&other, d);
    assert_eq!(code, 0, "{err}\n{out}");
    assert_eq!(outcomes(&sw), ["hi:kept", "lo:kept"], "{err}");
    assert!(err.contains("a collected copy"), "{err}");
    assert_eq!(
        std::fs::read(sw.join("hi/analysis/summary.json")).unwrap(),
        summary
    );
    let t3 = std::fs::read_to_string(sw.join("table3.md")).unwrap();
    assert!(t3.contains("| hi |"), "{t3}");
    let i = other.iter().position(|a| *a == "--entrain-dt").unwrap();
    other[i + 1] = "0.03";
    let (code, _, err) = bedload(&other, d);
    assert_ne!(code, 0, "{err}");
    assert!(err.contains("snapshots"), "{err}");
}

#[test]
fn bad_input_exits_2_naming_the_problem() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(
        d.join("badkey.toml"),
        "version = 1\nname = 'x'\nbase = 'demo'\nbogus_key = 3\n[[run]]\nlabel = 'a'\n",
    )
    .unwrap();
    std::fs::write(
        d.join("badset.toml"),
        "version = 1\nname = 'x'\nbase = 'demo'\n[[run]]\nlabel = 'a'\nset = { 'flow.tau_starr' = 0.1 }\n",
    )
    .unwrap();
    std::fs::write(
        d.join("ok.toml"),
        "version = 1\nname = 'x'\nbase = 'demo'\n[[run]]\nlabel = 'a'\n",
    )
    .unwrap();
    std::fs::create_dir(d.join("empty")).unwrap();
    std::fs::write(d.join("bed.csv"), "x,y,z,d\n0.01,0.01,0.005,0.007\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["analyze", "nothere"], "nothere"),
        (&["analyze", "empty"], "manifest.json"),
        (&["analyze", "empty", "--bins", "0"], "--bins"),
        (&["export", "vtk", "nothere"], "nothere"),
        (&["export", "vtk", "empty", "--every", "0"], "every"),
        (&["export", "lammps", "nothere"], "nothere"),
        (&["export", "lammps", "empty"], "manifest.json"),
        (&["export", "lammps-data", "nothere.csv"], "nothere.csv"),
        (&["export", "lammps-data", "bed.csv"], "--density"),
        (
            &[
                "export",
                "lammps-data",
                "bed.csv",
                "--density",
                "2650",
                "--lx",
                "0.1",
                "--ly",
                "0",
            ],
            "--ly",
        ),
        (
            &[
                "export",
                "lammps-data",
                "bed.csv",
                "--density",
                "2650",
                "--lx",
                "0.1",
                "--ly",
                "0.1",
                "--zhi",
                "0.001",
            ],
            "--zhi",
        ),
        (&["export", "lammps-data", "empty"], "empty"),
        (&["sweep", "badkey.toml"], "bogus_key"),
        (&["sweep", "badset.toml"], "tau_starr"),
        (&["sweep", "missing.toml"], "missing.toml"),
        (&["sweep", "--preset", "papers"], "papers"),
        (&["sweep", "ok.toml", "--scale-run", "0"], "--scale-run"),
        (&["sweep", "ok.toml", "--scale-run", "1.5"], "--scale-run"),
        (&["sweep", "ok.toml", "--jobs", "0"], "--jobs"),
        (&["sweep"], "required"),
    ];
    for (args, needle) in cases {
        let (code, _, err) = bedload(args, d);
        assert_eq!(code, 2, "case {args:?}: exit {code}, stderr: {err}");
        assert!(
            err.contains(needle),
            "case {args:?}: `{needle}` not in: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    // nothing was created by the rejected sweeps
    assert!(!d.join("runs").exists());
}
