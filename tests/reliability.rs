//! Checkpoints, resume and exact reproducibility (docs/reliability.md):
//! an interrupted and resumed run, and a run killed at random moments and
//! resumed, give outputs byte-identical to an uninterrupted run; the thread
//! count changes nothing; bad input gives exit code 2 and touches nothing.

use bedload::config::{Config, IntegratorKind, Precision};
use bedload::engine::state::Phase;
use bedload::io::checkpoint;
use bedload::io::output::{Manifest, Status};
use bedload::protocol::run::{self, Observer, Progress, RunOptions, Silent};
use bedload::RunError;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// A small run: ~300 grains in a 0.06 m x 0.04 m box, Verlet, outputs every
/// 5 ms, checkpoints every 10 ms, f64 snapshots.
fn small() -> Config {
    let mut c = Config {
        name: "ck".into(),
        ..Config::default()
    };
    c.domain.lx = 0.06;
    c.domain.ly = 0.04;
    c.particles.n = 300;
    c.time.integrator = IntegratorKind::Verlet;
    c.time.output_interval = 0.005;
    c.time.spinup = 0.01;
    c.time.duration = 0.04;
    c.output.checkpoint_interval = 0.01;
    c.output.precision = Precision::F64;
    c.settle.min_time = 0.05;
    c.settle.max_time = 2.0;
    c.settle.ke_threshold = 1e-7;
    c.flow.tau_star = Some(0.3);
    c.validate().unwrap();
    c
}

/// A settled bed (settled once per test binary), as a particle CSV.
fn bed() -> &'static Path {
    static BED: OnceLock<PathBuf> = OnceLock::new();
    BED.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let mut c = small();
        c.time.spinup = 0.0;
        c.time.duration = 0.0;
        run::run(&c, &dir.join("settle"), &opts(None), &mut Silent).unwrap();
        dir.join("settle").join("bed.csv")
    })
}

/// `small()` on the settled bed (no settle phase).
fn on_bed() -> Config {
    let mut c = small();
    c.particles.bed = bed().display().to_string();
    c
}

fn opts(stop: Option<Arc<AtomicBool>>) -> RunOptions {
    RunOptions {
        force: false,
        threads: 1,
        command: "test".into(),
        stop,
        scale_note: None,
        stop_after_bed: false,
    }
}

/// Sets the stop flag after `after` progress callbacks of `phase`.
struct StopAfter {
    phase: Phase,
    after: usize,
    seen: usize,
    stop: Arc<AtomicBool>,
}

impl Observer for StopAfter {
    fn progress(&mut self, p: &Progress) {
        if p.phase == self.phase {
            self.seen += 1;
            if self.seen == self.after {
                self.stop.store(true, Ordering::SeqCst);
            }
        }
    }
}

/// Run with a stop request after `after` progress callbacks of `phase`;
/// expects the run to stop with `Interrupted`.
fn interrupt(dir: &Path, cfg: Option<&Config>, phase: Phase, after: usize) {
    let stop = Arc::new(AtomicBool::new(false));
    let mut obs = StopAfter {
        phase,
        after,
        seen: 0,
        stop: stop.clone(),
    };
    let o = opts(Some(stop));
    let r = match cfg {
        Some(c) => run::run(c, dir, &o, &mut obs),
        None => run::resume(dir, &o, &mut obs),
    };
    assert!(matches!(r, Err(RunError::Interrupted)), "{r:?}");
    let m = Manifest::read(dir).unwrap();
    assert_eq!(m.status, Status::Interrupted);
    assert!(dir.join(checkpoint::FILE).exists());
}

/// Every output file that must not depend on how the run was done.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for f in ["series.csv", "bed.csv"] {
        m.insert(f.to_string(), std::fs::read(dir.join(f)).unwrap());
    }
    for e in std::fs::read_dir(dir.join("snapshots")).unwrap() {
        let p = e.unwrap().path();
        m.insert(
            format!("snapshots/{}", p.file_name().unwrap().to_string_lossy()),
            std::fs::read(&p).unwrap(),
        );
    }
    m
}

fn assert_same(a: &Path, b: &Path) {
    let (x, y) = (outputs(a), outputs(b));
    assert_eq!(
        x.keys().collect::<Vec<_>>(),
        y.keys().collect::<Vec<_>>(),
        "file sets differ"
    );
    for (k, v) in &x {
        assert!(
            v == &y[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    let frames = (x["series.csv"].iter().filter(|&&c| c == b'\n').count() - 1) as u64;
    assert_eq!(Manifest::read(b).unwrap().frames, frames);
}

/// All files of a directory tree with their contents (to show nothing changed).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut m = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                m.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    m
}

fn copy_tree(from: &Path, to: &Path) {
    for (p, bytes) in tree(from) {
        let q = to.join(p.strip_prefix(from).unwrap());
        std::fs::create_dir_all(q.parent().unwrap()).unwrap();
        std::fs::write(q, bytes).unwrap();
    }
}

#[test]
fn interrupted_and_resumed_runs_are_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = small();
    let a = tmp.path().join("a");
    let sa = run::run(&cfg, &a, &opts(None), &mut Silent).unwrap();
    assert!(sa.frames_in_window > 0);
    // interrupted in the settle phase, then in the flow phase at an output
    // frame that is not a periodic checkpoint, then resumed to the end
    let b = tmp.path().join("b");
    interrupt(&b, Some(&cfg), Phase::Settle, 3);
    interrupt(&b, None, Phase::Flow, 15);
    let (ck, _, _) = checkpoint::read_latest(&b).unwrap();
    assert_eq!(ck.phase, Phase::Flow);
    assert_eq!(ck.phase_step, 3000, "stopped at the next output frame");
    assert_eq!(ck.frames, 4);
    let sb = run::resume(&b, &opts(None), &mut Silent).unwrap();
    assert!(!sb.already_finished);
    assert_same(&a, &b);
    let m = Manifest::read(&b).unwrap();
    assert_eq!(m.status, Status::Finished);
    assert_eq!(m.steps, sa.steps);
    assert_eq!(m.settle_time, Manifest::read(&a).unwrap().settle_time);
    // each continuation is recorded, from the step of its checkpoint
    assert!(Manifest::read(&a).unwrap().resumed.is_empty());
    assert_eq!(m.resumed.len(), 2, "{:?}", m.resumed);
    assert!(m.resumed[0].step < m.resumed[1].step, "{:?}", m.resumed);
    assert_eq!(m.resumed[1].step, ck.step);
    assert!(!b.join("run.lock").exists());
    // a finished run: resume says so and changes nothing
    let before = tree(&b);
    let s = run::resume(&b, &opts(None), &mut Silent).unwrap();
    assert!(s.already_finished);
    assert_eq!(s.q_star_mean.to_bits(), sa.q_star_mean.to_bits());
    assert_eq!(tree(&b), before);
}

/// `cfg` run once on each thread count of `threads`, into `dir/t{n}`.
fn on_threads(cfg: &Config, dir: &Path, threads: &[usize]) -> Vec<PathBuf> {
    threads
        .iter()
        .map(|&n| {
            let d = dir.join(format!("t{n}"));
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .unwrap();
            pool.install(|| run::run(cfg, &d, &opts(None), &mut Silent))
                .unwrap();
            d
        })
        .collect()
}

#[test]
fn thread_count_does_not_change_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = on_bed();
    let dirs = on_threads(&cfg, tmp.path(), &[1, 2, 4]);
    assert_same(&dirs[0], &dirs[1]);
    assert_same(&dirs[0], &dirs[2]);
    // stopped at the very first frame of the flow, then resumed
    let stop = Arc::new(AtomicBool::new(false));
    let mut obs = StopAtFlowStart(stop.clone());
    let d = tmp.path().join("first");
    let r = run::run(&cfg, &d, &opts(Some(stop)), &mut obs);
    assert!(matches!(r, Err(RunError::Interrupted)), "{r:?}");
    let (ck, _, _) = checkpoint::read_latest(&d).unwrap();
    assert_eq!((ck.phase_step, ck.frames), (0, 1));
    run::resume(&d, &opts(None), &mut Silent).unwrap();
    assert_same(&dirs[0], &d);
}

/// Sets the stop flag when the flow phase starts.
struct StopAtFlowStart(Arc<AtomicBool>);
impl Observer for StopAtFlowStart {
    fn phase_started(&mut self, phase: Phase, _: f64) {
        if phase == Phase::Flow {
            self.0.store(true, Ordering::SeqCst);
        }
    }
}

#[test]
fn rk4_resume_is_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = on_bed();
    cfg.time.integrator = IntegratorKind::Rk4;
    cfg.time.duration = 0.01;
    let a = tmp.path().join("a");
    run::run(&cfg, &a, &opts(None), &mut Silent).unwrap();
    let b = tmp.path().join("b");
    interrupt(&b, Some(&cfg), Phase::Flow, 8);
    run::resume(&b, &opts(None), &mut Silent).unwrap();
    assert_same(&a, &b);
}

fn bedload(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bedload"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn killed_at_random_moments_and_resumed_gives_the_same_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = on_bed();
    cfg.time.duration = 0.15;
    let cfg_path = tmp.path().join("crash.toml");
    std::fs::write(&cfg_path, cfg.to_commented_toml()).unwrap();
    let cfg_s = cfg_path.to_str().unwrap();
    let reference = tmp.path().join("ref");
    let t_ref = std::time::Instant::now();
    let (code, out) = bedload(&[
        "run",
        cfg_s,
        "--quiet",
        "--out",
        reference.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}");
    // kill moments scale with how long the run takes on this machine now
    let t_ref = t_ref.elapsed().as_secs_f64();
    let d = tmp.path().join("crash");
    let ds = d.to_str().unwrap();
    // CK_SEED=n changes the kill moments; CK_KEEP=1 keeps the directories
    let seed = std::env::var("CK_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2024);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut kills = 0;
    for round in 0..4 {
        // killed before the first checkpoint: `resume` would refuse; start again
        let resume = d.join(checkpoint::FILE).exists() || d.join(checkpoint::PREV_FILE).exists();
        let args: Vec<&str> = if resume {
            vec!["resume", ds, "--quiet", "--threads", "2"]
        } else {
            vec![
                "run",
                cfg_s,
                "--quiet",
                "--out",
                ds,
                "--threads",
                "2",
                "--force",
            ]
        };
        let mut child = Command::new(env!("CARGO_BIN_EXE_bedload"))
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        if round == 3 {
            let out = child.wait_with_output().unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            break;
        }
        std::thread::sleep(Duration::from_secs_f64(t_ref * rng.gen_range(0.05..0.3)));
        if child.try_wait().unwrap().is_some() {
            continue;
        }
        if round == 1 && Path::new("/bin/kill").exists() {
            // Ctrl-C: checkpoint at the next output frame, status interrupted, exit 130
            let pid = child.id().to_string();
            Command::new("/bin/kill")
                .args(["-INT", &pid])
                .status()
                .unwrap();
            let out = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            if out.status.code() == Some(0) {
                continue; // it finished first
            }
            assert_eq!(out.status.code(), Some(130), "{err}");
            assert_eq!(Manifest::read(&d).unwrap().status, Status::Interrupted);
            kills += 1;
            continue;
        }
        child.kill().unwrap(); // SIGKILL
        kills += 1;
        let status = child.wait().unwrap();
        assert!(status.code() != Some(2), "round {round}: exit 2");
    }
    if std::env::var("CK_KEEP").is_ok() {
        let _ = tmp.keep();
    }
    assert!(kills >= 2, "only {kills} of 3 kills hit a running process");
    assert_eq!(Manifest::read(&d).unwrap().status, Status::Finished);
    assert_same(&reference, &d);
}

#[test]
fn disk_full_stops_with_the_path_and_leaves_a_resumable_checkpoint() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let cfg = on_bed();
    let reference = tmp.path().join("ref");
    run::run(&cfg, &reference, &opts(None), &mut Silent).unwrap();
    let d = tmp.path().join("full");
    std::fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::symlink("/dev/full", d.join("series.csv")).unwrap();
    let e = run::run(&cfg, &d, &opts(None), &mut Silent).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, RunError::Io { .. })
            && msg.contains("series.csv")
            && msg.contains("No space left"),
        "{msg}"
    );
    let m = Manifest::read(&d).unwrap();
    assert_eq!(m.status, Status::Failed);
    assert!(m.reason.unwrap().contains("series.csv"));
    // the space comes back: resume from the checkpoint
    std::fs::remove_file(d.join("series.csv")).unwrap();
    checkpoint::read_latest(&d).unwrap();
    run::resume(&d, &opts(None), &mut Silent).unwrap();
    assert_same(&reference, &d);
}

#[test]
fn bad_input_exits_2_with_a_clear_message_and_touches_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path();
    // an interrupted run to damage in various ways
    let cfg = on_bed();
    let base = t.join("base");
    interrupt(&base, Some(&cfg), Phase::Flow, 12);
    type Damage = Box<dyn Fn(&Path)>;
    let ck = move |f: fn(&mut Vec<u8>)| -> Damage {
        Box::new(move |d: &Path| {
            let p = d.join(checkpoint::FILE);
            let mut b = std::fs::read(&p).unwrap();
            f(&mut b);
            std::fs::write(&p, b).unwrap();
        })
    };
    let cases: Vec<(&str, Damage, &str)> = vec![
        ("corrupt", ck(|b| b[200] ^= 0x10), "checksum mismatch"),
        ("truncated", ck(|b| b.truncate(b.len() / 2)), "truncated"),
        ("header", ck(|b| b.truncate(12)), "truncated"),
        ("magic", ck(|b| b[0] = b'X'), "not a bedload checkpoint"),
        ("version", ck(|b| b[9] = 99), "format version 99"),
        (
            "config",
            Box::new(|d: &Path| {
                let p = d.join("config.toml");
                let s = std::fs::read_to_string(&p).unwrap();
                std::fs::write(&p, s.replace("seed = 1", "seed = 2")).unwrap();
            }),
            "run directory from another config",
        ),
        (
            "no-checkpoint",
            Box::new(|d: &Path| {
                std::fs::remove_file(d.join(checkpoint::FILE)).unwrap();
                let _ = std::fs::remove_file(d.join(checkpoint::PREV_FILE));
            }),
            "no checkpoint",
        ),
        (
            "no-manifest",
            Box::new(|d: &Path| std::fs::remove_file(d.join("manifest.json")).unwrap()),
            "not a run directory that can be resumed",
        ),
        (
            "lost-frames",
            Box::new(|d: &Path| {
                let p = d.join("series.csv");
                let s = std::fs::read_to_string(&p).unwrap();
                let keep: Vec<&str> = s.lines().take(2).collect();
                std::fs::write(&p, keep.join("\n") + "\n").unwrap();
            }),
            "the checkpoint needs",
        ),
    ];
    for (name, damage, needle) in cases {
        let d = t.join(name);
        copy_tree(&base, &d);
        damage(&d);
        let before = tree(&d);
        let (code, out) = bedload(&["resume", d.to_str().unwrap(), "--quiet"]);
        assert_eq!(code, 2, "{name}: exit {code}: {out}");
        assert!(out.contains(needle), "{name}: `{needle}` not in: {out}");
        assert!(!out.contains("panicked"), "{name}: {out}");
        assert_eq!(tree(&d), before, "{name}: the run directory changed");
    }
    // the crash window between the renames: only checkpoint.prev.bin exists
    let d = t.join("prev-only");
    copy_tree(&base, &d);
    std::fs::rename(d.join(checkpoint::FILE), d.join(checkpoint::PREV_FILE)).unwrap();
    assert!(checkpoint::read_latest(&d)
        .unwrap()
        .2
        .ends_with(checkpoint::PREV_FILE));

    // bad beds and presets, over an existing run with --force: untouched
    std::fs::write(
        t.join("overlap.csv"),
        "x,y,z,d\n0.01,0.02,0.01,0.007\n0.011,0.02,0.01,0.007\n",
    )
    .unwrap();
    std::fs::write(t.join("outside.csv"), "x,y,z,d\n0.07,0.02,0.01,0.007\n").unwrap();
    std::fs::write(t.join("below.csv"), "x,y,z,d\n0.01,0.02,-0.01,0.007\n").unwrap();
    std::fs::write(t.join("nan.csv"), "x,y,z,d\n0.01,0.02,nan,0.007\n").unwrap();
    let done = t.join("done");
    copy_tree(&base, &done);
    let (code, out) = bedload(&["resume", done.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{out}");
    let before = tree(&done);
    let (code, out) = bedload(&["resume", done.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("already finished"), "{out}");
    assert_eq!(tree(&done), before);
    let cfg_s = done.join("config.toml");
    let cases: &[(&[&str], &str)] = &[
        (&["--set", "particles.bed=\"overlap.csv\""], "overlap"),
        (
            &["--set", "particles.bed=\"outside.csv\""],
            "outside the box",
        ),
        (&["--set", "particles.bed=\"below.csv\""], "below the wall"),
        (&["--set", "particles.bed=\"nan.csv\""], "not finite"),
    ];
    for (args, needle) in cases {
        let mut a = vec![
            "run",
            cfg_s.to_str().unwrap(),
            "--quiet",
            "--force",
            "--out",
            done.to_str().unwrap(),
        ];
        a.extend_from_slice(args);
        let out = Command::new(env!("CARGO_BIN_EXE_bedload"))
            .args(&a)
            .current_dir(t)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
        assert_eq!(tree(&done), before, "{args:?}: the run directory changed");
    }
    let (code, out) = bedload(&[
        "run",
        "paper-3c",
        "--out",
        done.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(code, 2);
    assert!(out.contains("did you mean `paper-3"), "{out}");
    assert_eq!(tree(&done), before);
}

#[test]
fn beyond_the_paper_models_keep_bits_across_threads_and_resume() {
    // lift, turbulent fluctuations and rolling resistance all on: their
    // state (fluctuations, rolling springs) is in the checkpoint and their
    // random numbers depend on the grain and the step only
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = on_bed();
    cfg.flow.lift.enabled = true;
    cfg.flow.turbulence.enabled = true;
    cfg.flow.turbulence.time_scale = 2e-3;
    cfg.contact.rolling_friction = 0.1;
    cfg.time.duration = 0.02;
    cfg.validate().unwrap();
    let dirs = on_threads(&cfg, tmp.path(), &[1, 2]);
    assert_same(&dirs[0], &dirs[1]);
    let b = tmp.path().join("b");
    interrupt(&b, Some(&cfg), Phase::Flow, 3);
    let (ck, _, _) = checkpoint::read_latest(&b).unwrap();
    assert_eq!(
        ck.fluctuation.len(),
        ck.len(),
        "fluctuations are checkpointed"
    );
    assert!(
        !ck.rolling.wall.is_empty(),
        "rolling springs are checkpointed"
    );
    run::resume(&b, &opts(None), &mut Silent).unwrap();
    assert_same(&dirs[0], &b);
    // and the models do act: the paper's run differs
    let mut paper = cfg.clone();
    paper.flow.lift.enabled = false;
    paper.flow.turbulence.enabled = false;
    paper.contact.rolling_friction = 0.0;
    let p = tmp.path().join("paper");
    run::run(&paper, &p, &opts(None), &mut Silent).unwrap();
    assert_ne!(
        std::fs::read(p.join("series.csv")).unwrap(),
        std::fs::read(dirs[0].join("series.csv")).unwrap()
    );
}

/// A run gives the same bits on a CPU without AVX2 and FMA. glibc picks
/// the code of `log`, `exp`, `pow`, ... at load time from the CPU's
/// features, and its FMA and SSE2 versions round some arguments
/// differently (1 in ~2e5 logarithms here), so a law written with `f64::ln`
/// gives other bits on another CPU generation, and a checkpoint does not
/// resume bit-identically there. bedload takes every transcendental function
/// of the physics from the pure-Rust `libm`. The older CPU is emulated with
/// glibc's tunables, which hide AVX2 and FMA from glibc's dispatch, and the
/// portable (SSE2) pair kernel on two threads; the reference is this CPU's
/// default kernel on one thread. With `f64::ln` in the log law (commit
/// 5998111) the snapshots of this 2000-step flow differ.
#[cfg(all(target_os = "linux", target_arch = "x86_64", target_env = "gnu"))]
#[test]
fn a_cpu_without_avx2_or_fma_gives_the_same_bits() {
    let tmp = tempfile::tempdir().unwrap();
    let bed = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/bed-3000.csv");
    let cfg = tmp.path().join("xcpu.toml");
    std::fs::write(
        &cfg,
        format!(
            "version = 1\nname = \"xcpu\"\n[particles]\nbed = \"{}\"\n[time]\n\
             integrator = \"verlet\"\nspinup = 0.0\nduration = 0.01\noutput_interval = 0.005\n",
            bed.display()
        ),
    )
    .unwrap();
    let run = |dir: &str, threads: &str, env: &[(&str, &str)]| {
        let out = tmp.path().join(dir);
        let mut c = Command::new(env!("CARGO_BIN_EXE_bedload"));
        c.args(["run", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()])
            .args(["--threads", threads])
            .env_remove("GLIBC_TUNABLES")
            .env_remove("BEDLOAD_KERNEL")
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        for (k, v) in env {
            c.env(k, v);
        }
        assert!(c.status().unwrap().success(), "{dir}: bedload run failed");
        out
    };
    let here = run("here", "1", &[]);
    let older = run(
        "older",
        "2",
        &[
            ("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX2,-FMA"),
            ("BEDLOAD_KERNEL", "portable"),
        ],
    );
    assert_same(&here, &older);
}

/// `neighbor.resort_every`: the grains are re-sorted in slabs at output
/// frames of the flow. The outputs stay in particle-id order (a fixed
/// grain's row never changes, and every row matches the run without
/// re-sorting to rounding), and the run stays bit-identical on any thread
/// count and after a resume, with the rolling springs and the turbulent
/// fluctuations (keyed by the grain's id) carried through the re-sorts.
#[test]
fn re_sorted_grains_keep_their_ids_and_the_bits() {
    use bedload::io::npy::read_f64;
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = on_bed();
    cfg.contact.rolling_friction = 0.1;
    cfg.flow.turbulence.enabled = true;
    cfg.flow.turbulence.time_scale = 2e-3;
    let plain = tmp.path().join("plain");
    run::run(&cfg, &plain, &opts(None), &mut Silent).unwrap();
    cfg.neighbor.resort_every = 1;
    cfg.validate().unwrap();
    let dirs = on_threads(&cfg, tmp.path(), &[1, 2]);
    assert_same(&dirs[0], &dirs[1]);
    // interrupted late in the flow, after the bed's order has changed
    let b = tmp.path().join("b");
    interrupt(&b, Some(&cfg), Phase::Flow, 40);
    let (ck, _, _) = checkpoint::read_latest(&b).unwrap();
    let moved = ck
        .id
        .iter()
        .enumerate()
        .filter(|&(k, &p)| k != p as usize)
        .count();
    assert!(moved > 0, "the re-sorts changed the order");
    assert_eq!(ck.rolling.wall.len(), ck.len());
    run::resume(&b, &opts(None), &mut Silent).unwrap();
    assert_same(&dirs[0], &b);
    // the rows are particle ids: the same diameters, fixed grains in place
    let snap = |d: &Path, f: &str| read_f64(&d.join("snapshots").join(f)).unwrap();
    assert_eq!(snap(&plain, "diameter.npy"), snap(&dirs[0], "diameter.npy"));
    let fixed = std::fs::read(plain.join("snapshots/fixed.npy")).unwrap();
    assert_eq!(
        fixed,
        std::fs::read(dirs[0].join("snapshots/fixed.npy")).unwrap()
    );
    let (shape, p0) = snap(&plain, "pos.npy");
    let (_, p1) = snap(&dirs[0], "pos.npy");
    let n = shape[1];
    let (_, flags) = snap(&plain, "fixed.npy");
    let mut worst = vec![0.0f64; shape[0]];
    for f in 0..shape[0] {
        for i in 0..n {
            let (a, b) = (&p0[(f * n + i) * 3..][..3], &p1[(f * n + i) * 3..][..3]);
            let d = (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max);
            if flags[i] != 0.0 {
                assert_eq!(a, b, "fixed grain {i} in frame {f}");
            }
            worst[f] = worst[f].max(d);
        }
    }
    // the first frame that differs (the first after a re-sort that changed
    // the order) differs by rounding, not by physics: a spring carried with
    // the wrong sign or to the wrong pair would move grains by ~1e-4 m in a
    // frame; later frames drift apart as any two realisations of a
    // granular flow do
    let first = worst
        .iter()
        .position(|&w| w > 0.0)
        .expect("the re-sorts change the sums");
    assert!(first > 0 && worst[first] < 1e-9, "{worst:?}");
}
