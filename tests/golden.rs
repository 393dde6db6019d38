//! Golden hashes: the SHA-256 of every output of a short demo-like run
//! (fill, settle, roughen, flow; velocity Verlet and RK4; 1 and 2 threads),
//! of its analysis, of a two-run sweep's tables and of its validation
//! report (`bedload report`), against
//! `tests/golden/hashes.txt`.
//!
//! A refactor or a speed-up must not change one bit. When a stated physics
//! or format change does, regenerate the file with
//! `BEDLOAD_BLESS=1 cargo test --release --test golden` and say in the
//! commit which change moved which file.
//!
//! What is hashed, and how:
//! * every file of the run directories and the sweep directory, byte for
//!   byte, after the temporary directory's path is replaced by `<TMP>`;
//! * `manifest.json` and `summary.json` without the fields that record the
//!   wall clock, the program revision or the command line;
//! * PNG figures by their decoded pixels (so that the encoder may change);
//! * not `timing.json` (wall-clock times) nor the checkpoints: they hold the
//!   wall time spent so far, and their layout is a restart format, not a
//!   result (`tests/reliability.rs` checks that resuming from them gives
//!   these same outputs bit for bit).

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn bedload(args: &[&str], cwd: &Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_bedload"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "bedload {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// ~300 grains in a small box; outputs every 10 ms, 20 ms spin-up and 40 ms
/// of statistics; checkpoints every 20 ms.
const GOLDEN: &str = r#"
version = 1
name = "golden"
seed = 11
[domain]
lx = 0.06
ly = 0.04
[particles]
n = 300
[flow]
tau_star = 0.2
[time]
spinup = 0.02
duration = 0.04
output_interval = 0.01
[settle]
min_time = 0.1
max_time = 2.0
ke_threshold = 1e-8
[output]
precision = "f64"
checkpoint_interval = 0.02
"#;

const SWEEP: &str = r#"
version = 1
name = "mini"
base = "golden.toml"
[[run]]
label = "hi"
set = { "flow.tau_star" = 0.2, "time.integrator" = "verlet" }
[[run]]
label = "lo"
set = { "flow.tau_star" = 0.15, "time.integrator" = "verlet" }
"#;

/// JSON keys that record the wall clock, the revision, the command line or
/// how the run was executed (threads, resumptions).
const VOLATILE: &[&str] = &[
    "started",
    "ended",
    "git_revision",
    "wall_seconds",
    "command",
    "threads",
    "version",
    "revision",
    "program",
    "resumed",
];

fn strip_volatile(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            for k in VOLATILE {
                m.remove(*k);
            }
            for (_, x) in m.iter_mut() {
                strip_volatile(x);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(strip_volatile),
        _ => {}
    }
}

fn png_pixels(bytes: &[u8]) -> Vec<u8> {
    let dec = png::Decoder::new(bytes);
    let mut r = dec.read_info().expect("a PNG");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("PNG frame");
    let mut out = format!(
        "{}x{} {:?} {:?}\n",
        info.width, info.height, info.color_type, info.bit_depth
    )
    .into_bytes();
    out.extend_from_slice(&buf[..info.buffer_size()]);
    out
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// The hashes of every output below `root`, keyed by relative path.
fn hashes(root: &Path, tmp: &Path) -> BTreeMap<String, String> {
    let tmp_s = tmp.display().to_string();
    let mut m = BTreeMap::new();
    for p in files(root) {
        let rel = p.strip_prefix(tmp).unwrap().display().to_string();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name == "timing.json"
            || name.ends_with(".bin")
            || name == "golden.toml"
            || name == "mini.toml"
        {
            continue;
        }
        let bytes = std::fs::read(&p).unwrap();
        let data: Vec<u8> = if name.ends_with(".png") {
            png_pixels(&bytes)
        } else if name.ends_with(".json") {
            let mut v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
            strip_volatile(&mut v);
            serde_json::to_string_pretty(&v)
                .unwrap()
                .replace(&tmp_s, "<TMP>")
                .into_bytes()
        } else if name.ends_with(".npy") {
            bytes
        } else {
            String::from_utf8_lossy(&bytes)
                .replace(&tmp_s, "<TMP>")
                .into_bytes()
        };
        m.insert(rel, format!("{:x}", Sha256::digest(&data)));
    }
    m
}

#[test]
fn outputs_match_the_golden_hashes() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().canonicalize().unwrap();
    std::fs::write(d.join("golden.toml"), GOLDEN).unwrap();
    std::fs::write(d.join("mini.toml"), SWEEP).unwrap();
    for integ in ["verlet", "rk4"] {
        for threads in ["1", "2"] {
            let out = format!("run-{integ}-t{threads}");
            let set = format!("time.integrator=\"{integ}\"");
            bedload(
                &[
                    "run",
                    "golden.toml",
                    "--set",
                    &set,
                    "--out",
                    &out,
                    "--threads",
                    threads,
                    "--quiet",
                ],
                &d,
            );
        }
    }
    bedload(&["analyze", "run-verlet-t1", "--entrain-dt", "0.02"], &d);
    bedload(
        &[
            "sweep",
            "mini.toml",
            "--out",
            "sw",
            "--threads",
            "1",
            "--entrain-dt",
            "0.02",
        ],
        &d,
    );
    // the validation report of the sweep (intervals and verdicts included)
    bedload(&["report", "sw", "--out", "report"], &d);

    let mut got = BTreeMap::new();
    for sub in [
        "run-verlet-t1",
        "run-verlet-t2",
        "run-rk4-t1",
        "run-rk4-t2",
        "sw",
        "report",
    ] {
        got.extend(hashes(&d.join(sub), &d));
    }
    // the thread count changes no bit
    for integ in ["verlet", "rk4"] {
        for (k, v) in got
            .iter()
            .filter(|(k, _)| k.starts_with(&format!("run-{integ}-t1/")))
        {
            if k.contains("/analysis/") {
                continue;
            }
            let k2 = k.replacen("-t1/", "-t2/", 1);
            assert_eq!(Some(v), got.get(&k2), "{k} differs between 1 and 2 threads");
        }
    }

    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.txt");
    let text: String = got.iter().map(|(k, v)| format!("{v}  {k}\n")).collect();
    if std::env::var_os("BEDLOAD_BLESS").is_some() {
        std::fs::write(&file, &text).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&file).expect("tests/golden/hashes.txt");
    let want: BTreeMap<&str, &str> = want
        .lines()
        .filter_map(|l| l.split_once("  ").map(|(h, p)| (p, h)))
        .collect();
    let mut diffs = Vec::new();
    for (k, v) in &got {
        match want.get(k.as_str()) {
            Some(h) if *h == v.as_str() => {}
            Some(_) => diffs.push(format!("changed: {k}")),
            None => diffs.push(format!("new: {k}")),
        }
    }
    for k in want.keys() {
        if !got.contains_key(*k) {
            diffs.push(format!("missing: {k}"));
        }
    }
    assert!(
        diffs.is_empty(),
        "outputs differ from tests/golden/hashes.txt:\n{}",
        diffs.join("\n")
    );
}
