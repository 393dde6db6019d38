//! The command line: bad input gives exit code 2, a message naming the key,
//! and no run directory; the config printer round-trips.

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

#[test]
fn bad_inputs_exit_2_and_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("nan.csv"),
        "x,y,z,d\n0.1,0.02,0.01,0.007\n0.2,0.02,NaN,0.007\n",
    )
    .unwrap();
    std::fs::write(d.join("text.csv"), "x,y,z,d\n0.1,0.02,abc,0.007\n").unwrap();
    std::fs::write(d.join("nocol.csv"), "x,y,d\n0.1,0.02,0.007\n").unwrap();
    std::fs::write(
        d.join("badcol.csv"),
        "x,y,z,d,colour\n0.1,0.02,0.01,0.007,3\n",
    )
    .unwrap();
    std::fs::write(d.join("short.csv"), "x,y,z,d\n0.1,0.02,0.01\n").unwrap();
    std::fs::write(d.join("outside.csv"), "x,y,z,d\n0.5,0.02,0.01,0.007\n").unwrap();
    std::fs::write(
        d.join("overlap.csv"),
        "x,y,z,d\n0.1,0.02,0.01,0.007\n0.101,0.02,0.01,0.007\n",
    )
    .unwrap();
    std::fs::write(d.join("both.toml"), "[flow]\ntau_star = 0.1\ntau0 = 10.0\n").unwrap();
    std::fs::write(d.join("v2.toml"), "version = 2\n").unwrap();
    std::fs::write(d.join("syntax.toml"), "[time\ndt = 1\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--set", "flow.tau_starr=0.1"], "tau_starr"),
        (&["--set", "colour=1"], "colour"),
        (&["--set", "time.dt=-1e-6"], "time.dt"),
        (&["--set", "time.dt=0"], "time.dt"),
        (&["--set", "time.dt=\"abc\""], "time.dt"),
        (&["--set", "time.dt=1e-4"], "time.dt"),
        (&["--set", "particles.friction=-0.2"], "particles.friction"),
        (&["--set", "particles.n=100000000"], "particles.n"),
        (&["--set", "particles.n=0"], "particles.n"),
        (&["--set", "flow.tau_star=0"], "flow.tau_star"),
        (&["--set", "flow.tau_star=-0.05"], "flow.tau_star"),
        (&["--set", "flow.tau0=-3"], "flow.tau0"),
        (
            &["--set", "particles.poisson_ratio=0.6"],
            "particles.poisson_ratio",
        ),
        (
            &["--set", "particles.size.sigma_g=0.8"],
            "particles.size.sigma_g",
        ),
        (&["--set", "time.integrator=\"euler\""], "time.integrator"),
        (&["--set", "domain.lx=0.01"], "domain.lx"),
        (
            &["--set", "time.output_interval=1e-7"],
            "time.output_interval",
        ),
        (
            &["--set", "contact.damping_alpha=-1"],
            "contact.damping_alpha",
        ),
        (&["--set", "neighbor.skin_d50=0"], "neighbor.skin_d50"),
        (&["--set", "nonsense"], "key=value"),
        (&["--set", "particles.initial=\"nan.csv\""], "not finite"),
        (&["--set", "particles.initial=\"text.csv\""], "column `z`"),
        (
            &["--set", "particles.initial=\"nocol.csv\""],
            "missing required column `z`",
        ),
        (
            &["--set", "particles.initial=\"badcol.csv\""],
            "unknown column `colour`",
        ),
        (&["--set", "particles.initial=\"short.csv\""], "3 fields"),
        (
            &["--set", "particles.initial=\"outside.csv\""],
            "outside the box",
        ),
        (&["--set", "particles.bed=\"overlap.csv\""], "overlap"),
        (&["--set", "particles.bed=\"missing.csv\""], "cannot read"),
    ];
    for (k, (args, needle)) in cases.iter().enumerate() {
        let out = d.join(format!("out{k}"));
        let mut a = vec!["run", "demo", "--quiet", "--out", out.to_str().unwrap()];
        a.extend_from_slice(args);
        let (code, _, err) = bedload(&a, d);
        assert_eq!(code, 2, "case {args:?}: exit {code}, stderr: {err}");
        assert!(
            err.contains(needle),
            "case {args:?}: message does not name `{needle}`: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "case {args:?}: a run directory was created");
    }
    // files and presets
    let file_cases: &[(&[&str], &str)] = &[
        (&["run", "paper-8"], "did you mean `paper-"),
        (&["run", "dmeo"], "did you mean `demo`"),
        (&["run", "both.toml"], "flow.tau_star"),
        (&["run", "v2.toml"], "version"),
        (&["run", "syntax.toml"], "line 1"),
        (&["run", "nothere.toml"], "cannot read"),
        (&["config", "paper-33"], "unknown preset"),
        (&["run", "demo", "--threads", "0"], "--threads"),
    ];
    for (args, needle) in file_cases {
        let (code, _, err) = bedload(args, d);
        assert_eq!(code, 2, "case {args:?}: exit {code}, stderr: {err}");
        assert!(
            err.contains(needle),
            "case {args:?}: `{needle}` not in: {err}"
        );
    }
}

#[test]
fn config_prints_every_preset_and_round_trips_through_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let (code, out, _) = bedload(&["presets"], dir.path());
    assert_eq!(code, 0);
    for p in ["demo", "paper-1", "paper-3a", "paper-3b", "paper-7"] {
        assert!(out.contains(p), "{p} missing from presets list");
    }
    let (code, toml, _) = bedload(&["config", "paper-5"], dir.path());
    assert_eq!(code, 0);
    assert!(toml.contains("tau_star = 0.0908") && toml.contains("# "));
    std::fs::write(dir.path().join("p5.toml"), &toml).unwrap();
    let (code, toml2, err) = bedload(&["config", "p5.toml"], dir.path());
    assert_eq!(code, 0, "{err}");
    assert_eq!(toml, toml2);
    let (code, t3, _) = bedload(&["config", "paper-5", "--set", "flow.tau0=10"], dir.path());
    assert_eq!(code, 0);
    assert!(t3.contains("tau0 = 10") && !t3.contains("\ntau_star ="));
}

#[test]
fn blow_up_stops_the_run_with_a_diagnosis() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // two grains closing at 60 m/s with a 20 us step: the first contact step
    // overlaps them by ~1 mm, far above guard.max_overlap_d50 = 0.05
    std::fs::write(
        d.join("fast.csv"),
        "x,y,z,d,vx\n0.040,0.05,0.05,0.0071,30\n0.0482,0.05,0.05,0.0071,-30\n",
    )
    .unwrap();
    std::fs::write(
        d.join("fast.toml"),
        "[domain]\nlx = 0.1\nly = 0.1\nwall = false\ngravity = [0.0, 0.0, 0.0]\n\
         [particles]\ninitial = \"fast.csv\"\n[flow]\nenabled = false\n[settle]\nenabled = false\n\
         [time]\ndt = 2e-5\nmin_steps_per_contact = 0\nspinup = 0\nduration = 0.01\noutput_interval = 0.001\n",
    )
    .unwrap();
    let (code, _, err) = bedload(&["run", "fast.toml", "--quiet", "--out", "blow"], d);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("blew up") && err.contains("particles 0 and 1") && err.contains("d50"),
        "{err}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("blow/manifest.json")).unwrap())
            .unwrap();
    assert_eq!(m["status"], "failed");
    assert!(
        m["reason"].as_str().unwrap().contains("step"),
        "{}",
        m["reason"]
    );
}

/// `sweep --slurm --dry-run` writes the job scripts (no SLURM needed): one
/// array task per run with the throttle, the early signal, the stage
/// commands, the dependencies; bad `[slurm]` keys exit 2 naming the key.
#[test]
fn slurm_dry_run_writes_the_job_scripts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = r#"
version = 1
name = "s"
base = "demo"
[[run]]
label = "a"
set = { "flow.tau_star" = 0.1 }
[[run]]
label = "b"
set = { "flow.tau_star" = 0.2 }
[slurm]
partition = "short"
time = "1:00:00"
throttle = 1
"#;
    std::fs::write(d.join("s.toml"), sweep).unwrap();
    let (code, out, err) = bedload(
        &[
            "sweep",
            "s.toml",
            "--out",
            "sw",
            "--slurm",
            "--dry-run",
            "--cpus-per-task",
            "4",
            "--signal-lead",
            "300",
            "--set",
            "time.duration=0.5",
        ],
        d,
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("nothing submitted"), "{out}");
    let read = |f: &str| std::fs::read_to_string(d.join("sw/slurm").join(f)).unwrap();
    let run = read("run.sh");
    for want in [
        "#SBATCH --array=0,1%1\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --partition=short\n",
        "#SBATCH --time=1:00:00\n",
        "#SBATCH --signal=B:TERM@300\n",
        "#SBATCH --requeue\n",
        "--set time.duration=0.5 --stage run --index \"$SLURM_ARRAY_TASK_ID\"\n",
    ] {
        assert!(run.contains(want), "run.sh lacks {want:?}:\n{run}");
    }
    // b starts from a's bed: a settle job, which the others wait for
    assert!(read("settle.sh").contains("--stage settle\n"));
    assert!(read("aggregate.sh").contains("--stage aggregate\n"));
    let submit = read("submit.sh");
    assert!(
        submit.contains("--dependency=afterok:$settle run.sh"),
        "{submit}"
    );
    assert!(
        submit.contains("--dependency=afterok:$settle,afterany:$runs aggregate.sh"),
        "{submit}"
    );
    // nothing is run
    assert!(!d.join("sw/a").exists());
    let bad = sweep.replace("throttle = 1", "throttle = 0");
    std::fs::write(d.join("bad.toml"), bad).unwrap();
    let (code, _, err) = bedload(&["sweep", "bad.toml", "--slurm", "--dry-run"], d);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("slurm.throttle"), "{err}");
}

/// docs/config.md section 6 is `bedload config demo` as the binary prints it
/// now: every key, its default and its description.
#[test]
fn the_config_reference_shows_the_demo_preset_as_printed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (code, printed, err) = bedload(&["config", "demo"], root);
    assert_eq!(code, 0, "{err}");
    let doc = std::fs::read_to_string(root.join("docs/config.md")).unwrap();
    let start = doc
        .find("# bedload run configuration (all SI units).")
        .expect("docs/config.md shows the demo preset");
    let end = start + doc[start..].find("```").unwrap();
    assert!(
        doc[start..end] == printed,
        "docs/config.md section 6 differs from `bedload config demo`: regenerate it"
    );
}

/// Every example the repository ships is valid as it stands: each sweep
/// file of examples/sweeps/ plans (`sweep --dry-run`, from the repository
/// root as their headers say) with every run it names, and each scene of
/// examples/scenes/ loads and checks (`config`).
#[test]
fn the_shipped_examples_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap();
    let mut files: Vec<_> = std::fs::read_dir(root.join("examples/sweeps"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let labels: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("label = \""))
            .filter_map(|l| l.split('"').next())
            .collect();
        let dest = out.path().join(f.file_stem().unwrap());
        let (code, _, err) = bedload(
            &[
                "sweep",
                f.to_str().unwrap(),
                "--dry-run",
                "--out",
                dest.to_str().unwrap(),
            ],
            root,
        );
        assert_eq!(code, 0, "{}: {err}", f.display());
        for l in labels {
            assert!(
                err.contains(&format!("] run {l} ")),
                "{}: run {l} not in the plan:\n{err}",
                f.display()
            );
        }
    }
    for f in std::fs::read_dir(root.join("examples/scenes")).unwrap() {
        let f = f.unwrap().path();
        if f.extension().is_some_and(|x| x == "toml") {
            let (code, _, err) = bedload(&["config", f.to_str().unwrap()], root);
            assert_eq!(code, 0, "{}: {err}", f.display());
        }
    }
}
