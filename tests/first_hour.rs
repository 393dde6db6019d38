//! A researcher's first hour: progress outside a terminal, every pre-run
//! check made before anything is written, did-you-mean for keys and
//! tables, numbers without float noise.

use std::path::Path;
use std::process::{Command, Stdio};

mod common;

fn bedload(args: &[&str], cwd: &Path) -> (i32, String, String) {
    common::bedload_in(env!("CARGO_BIN_EXE_bedload"), args, cwd)
}

/// ~300 grains in a small box, velocity Verlet: fill, settle (>= 0.1 s),
/// roughen and 30 ms of flow, a few seconds in all.
const TINY: &str = r#"
version = 1
name = "tiny"
seed = 11
[domain]
lx = 0.06
ly = 0.04
[particles]
n = 300
[flow]
tau_star = 0.2
[time]
integrator = "verlet"
spinup = 0.01
duration = 0.02
output_interval = 0.01
[settle]
min_time = 0.1
max_time = 2.0
ke_threshold = 1e-8
[output]
snapshots = true
"#;

#[test]
fn a_run_with_stderr_in_a_file_writes_notes_and_progress_lines() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("tiny.toml"), TINY).unwrap();
    let log = d.join("stderr.log");
    let status = Command::new(env!("CARGO_BIN_EXE_bedload"))
        .args(["run", "tiny.toml", "--out", "out", "--threads", "1"])
        .current_dir(d)
        // the interval from the environment: a line at every report
        .env("BEDLOAD_PROGRESS_EVERY", "0")
        .stdout(Stdio::null())
        .stderr(Stdio::from(std::fs::File::create(&log).unwrap()))
        .status()
        .unwrap();
    assert!(status.success());
    let err = std::fs::read_to_string(&log).unwrap();
    let stamped = |needle: &str| {
        err.lines()
            .any(|l| l.starts_with("[20") && l.contains("Z] ") && l.contains(needle))
    };
    for note in ["settled after", "roughened:", "settle phase started"] {
        assert!(stamped(note), "no time-stamped `{note}` in:\n{err}");
    }
    assert!(stamped("settle t = "), "no settle progress line:\n{err}");
    assert!(
        err.lines().any(|l| l.contains("] flow   t = ")
            && l.contains("of 0.030 s")
            && l.contains("steps/s")
            && l.contains("q* ")
            && l.contains("ETA phase ")
            && l.contains(", run ")),
        "no flow progress line:\n{err}"
    );
    // no terminal control characters from a progress bar
    assert!(!err.contains('\u{1b}'), "{err}");
}

#[test]
fn progress_interval_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = bedload(&["run", "demo", "--progress-every=-1"], dir.path());
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--progress-every"), "{err}");
    assert!(!dir.path().join("runs").exists());
}

#[test]
fn late_errors_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // (command, needle): each must exit 2, name the problem, write nothing
    let cases: &[(&[&str], &str)] = &[
        // 5e-6 s is the largest dt for the smallest grain (4.09 mm) on
        // the wall at 1 m/s: 1e-3 s resolves it in 0.0 steps
        (&["config", "demo", "--set", "time.dt=1e-3"], "time.dt"),
        (
            &["config", "demo", "--set", "particles.bed=missing.csv"],
            "missing.csv: cannot read",
        ),
        (
            &["run", "demo", "--set", "particles.bed=missing.csv"],
            "missing.csv: cannot read",
        ),
        (
            &["config", "demo", "--set", "particles.size.d50=7.1"],
            "write 7.1e-3",
        ),
        (
            &["run", "demo", "--set", "particles.size.d50=7.1"],
            "config key `particles.size.d50`",
        ),
        (
            &["config", "demo", "--set", "particles.size.truncation=1e-6"],
            "particles.size.truncation",
        ),
        (
            &[
                "sweep",
                "--preset",
                "paper",
                "--dry-run",
                "--set",
                "time.dt=1e-5",
            ],
            "sweep run `1`: config key `time.dt`",
        ),
    ];
    for (args, needle) in cases {
        let (code, out, err) = bedload(args, d);
        assert_eq!(code, 2, "{args:?}: exit {code}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
        assert!(out.is_empty(), "{args:?} printed: {out}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            std::fs::read_dir(d).unwrap().next().is_none(),
            "{args:?} wrote something"
        );
    }
    // 1e-5 s with the smallest grain's Hertz contact at 1 m/s (demo's
    // smallest grain 4.523 mm, grain sizes by number: 17.30 us) is 1.7
    // steps (< 3)
    let (_, _, err) = bedload(&["config", "demo", "--set", "time.dt=1e-5"], d);
    assert!(err.contains("in only 1.7 steps"), "{err}");
    // truncation 0 is allowed: every grain has the median diameter
    let (code, toml, err) = bedload(
        &["config", "demo", "--set", "particles.size.truncation=0"],
        d,
    );
    assert_eq!(code, 0, "{err}");
    assert!(toml.contains("truncation = 0"), "{toml}");
}

#[test]
fn misspelt_keys_and_tables_get_did_you_mean() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("table.toml"), "[flwo]\ntau_star = 0.1\n").unwrap();
    std::fs::write(d.join("key.toml"), "[time]\nspinnup = 1.0\n").unwrap();
    std::fs::write(
        d.join("nested.toml"),
        "[particles.sise]\nd50 = 7.1e-3\n[time]\ndt = 5e-6\n",
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["config", "demo", "--set", "flow.tau_starr=0.1"],
            "unknown key `flow.tau_starr`, did you mean `flow.tau_star`?",
        ),
        (
            &["config", "demo", "--set", "flwo.tau_star=0.1"],
            "unknown table `[flwo]`, did you mean `[flow]`?",
        ),
        (
            &["config", "table.toml"],
            "unknown table `[flwo]`, did you mean `[flow]`?",
        ),
        (
            &["config", "key.toml"],
            "unknown key `time.spinnup`, did you mean `time.spinup`?",
        ),
        // reported in the right table, not in the one before it
        (
            &["run", "nested.toml"],
            "unknown table `[particles.sise]`, did you mean `[particles.size]`?",
        ),
        // the right name in another table
        (
            &["config", "demo", "--set", "flow.integrator=\"rk4\""],
            "did you mean `time.integrator`?",
        ),
    ];
    for (args, needle) in cases {
        let (code, _, err) = bedload(args, d);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
    }
}

#[test]
fn scaled_windows_print_without_float_noise() {
    let dir = tempfile::tempdir().unwrap();
    // 20 s x 0.3 = 6.000000000000001 in floating point
    let (code, _, err) = bedload(
        &[
            "sweep",
            "--preset",
            "paper",
            "--scale-run",
            "0.3",
            "--dry-run",
        ],
        dir.path(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("t_s = 0.75 s, T = 6 s"), "{err}");
    assert!(!err.contains("00000000"), "{err}");
    assert!(err.contains("expected wall time of the sweep"), "{err}");
}

#[test]
fn presets_print_an_expected_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, err) = bedload(&["presets"], dir.path());
    assert_eq!(code, 0, "{err}");
    for p in ["demo", "paper-3", "paper-3b"] {
        let line = out.lines().find(|l| l.starts_with(p)).unwrap();
        assert!(line.contains('~'), "{line}");
    }
    assert!(out.contains("an estimate"), "{out}");
}
