//! `bedload._native`: the Rust library behind the `bedload` Python package
//! (python/bedload/). A thin layer: configs are built and checked by
//! `bedload::config` (the CLI's own code, hence its error messages), runs go
//! through `bedload::protocol::run` with the GIL released, and the
//! analysis through `bedload::analysis`. Results cross as JSON text (turned
//! into dicts by the Python side) or as NumPy arrays.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use bedload::analysis::{self, AnalysisParams};
use bedload::config::Config;
use bedload::engine::stage::Stage;
use bedload::error::{InputError, RunError};
use bedload::io::output::read_series;
use bedload::protocol::preflight;
use bedload::protocol::run::{self as driver, RunOptions, RunSummary, Silent};
use numpy::PyArray1;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Bad input: a `ValueError` with the CLI's message.
fn input_err(e: InputError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A run's error as the matching Python exception (bad input: `ValueError`,
/// I/O: `OSError`, interrupted: `KeyboardInterrupt`, blow-up: `RuntimeError`).
fn run_err(e: RunError) -> PyErr {
    match e {
        RunError::Input(e) => input_err(e),
        RunError::Io { .. } => PyOSError::new_err(e.to_string()),
        RunError::Interrupted => PyKeyboardInterrupt::new_err(
            "interrupted: checkpoint written; continue with bedload.resume(dir)",
        ),
        RunError::BlowUp { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A resolved, validated configuration (`bedload.Config` wraps it).
#[pyclass(name = "Config", module = "bedload._native", frozen)]
struct PyConfig {
    cfg: Config,
    /// The preset name or config path it was loaded from.
    #[pyo3(get)]
    source: String,
    /// The `key=value` overrides applied.
    #[pyo3(get)]
    overrides: Vec<String>,
}

#[pymethods]
impl PyConfig {
    /// Load a preset or a TOML file and apply `key=value` overrides (values
    /// in TOML syntax), exactly as `bedload config PRESET --set k=v` does.
    #[new]
    #[pyo3(signature = (preset_or_path = "demo", overrides = Vec::new()))]
    fn new(preset_or_path: &str, overrides: Vec<String>) -> PyResult<Self> {
        let cfg = Config::load(preset_or_path, &overrides).map_err(input_err)?;
        Ok(PyConfig {
            cfg,
            source: preset_or_path.to_string(),
            overrides,
        })
    }

    /// A config from TOML text (`name` stands for the file in messages;
    /// relative paths in it are kept as written).
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>", overrides = Vec::new()))]
    fn from_toml(text: &str, name: &str, overrides: Vec<String>) -> PyResult<Self> {
        let cfg = Config::from_toml_str(text, name, &overrides).map_err(input_err)?;
        Ok(PyConfig {
            cfg,
            source: name.to_string(),
            overrides,
        })
    }

    /// Every check a run makes before it starts (the CLI's `bedload
    /// config`); returns the time-step note, if any.
    fn check(&self) -> PyResult<Option<String>> {
        let pre = preflight::check(&self.cfg).map_err(input_err)?;
        Ok(pre.dt_note(&self.cfg))
    }

    /// The complete, commented TOML file (what a run writes as config.toml).
    fn to_toml(&self) -> String {
        self.cfg.to_commented_toml()
    }

    /// Every key as JSON text.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.cfg).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }

    /// The config's `name`.
    #[getter]
    fn name(&self) -> String {
        self.cfg.name.clone()
    }

    /// Shields number tau* of the config.
    #[getter]
    fn tau_star(&self) -> f64 {
        self.cfg.tau_star()
    }
}

/// A run summary as JSON text.
fn summary_json(s: &RunSummary) -> String {
    let times: serde_json::Map<String, serde_json::Value> = Stage::ALL
        .iter()
        .map(|st| (st.name().to_string(), s.times.get(*st).as_secs_f64().into()))
        .collect();
    serde_json::json!({
        "dir": s.dir,
        "n": s.n,
        "fixed": s.fixed,
        "tau_star": s.tau_star,
        "u_tau": s.u_tau,
        "u_th": s.u_th,
        "settle_time": s.settle_time,
        "q_star_mean": s.q_star_mean,
        "q_star_std": s.q_star_std,
        "frames_in_window": s.frames_in_window,
        "z_bed": s.z_bed,
        "moving_mean": s.moving_mean,
        "steps": s.steps,
        "wall_seconds": s.wall_seconds,
        "stage_seconds": times,
        "particle_steps_per_s": s.particle_steps_per_s,
        "d50_realised": s.d50_realised,
        "neighbor_builds": s.neighbor_builds,
        "already_finished": s.already_finished,
        "text": s.to_text(),
    })
    .to_string()
}

/// Run `f` (a run or a resume, given its stop flag) on a rayon pool of
/// `threads` threads with the GIL released. Every 50 ms the calling thread
/// takes the GIL to let Python handle signals: on Ctrl-C (any exception a
/// signal handler raises) the stop flag is set, the run writes a checkpoint
/// at its next output frame and stops, and the handler's exception is
/// raised here.
fn drive<F>(py: Python<'_>, threads: Option<usize>, f: F) -> PyResult<String>
where
    F: FnOnce(usize, Arc<AtomicBool>) -> Result<RunSummary, RunError> + Send,
{
    let n = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if n == 0 {
        return Err(PyValueError::new_err("threads must be >= 1"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| PyRuntimeError::new_err(format!("thread pool: {e}")))?;
    let stop = Arc::new(AtomicBool::new(false));
    let mut signal: Option<PyErr> = None;
    let res = py.allow_threads(|| {
        std::thread::scope(|s| {
            let flag = stop.clone();
            let h = s.spawn(move || pool.install(|| f(n, flag)));
            while !h.is_finished() {
                std::thread::sleep(Duration::from_millis(50));
                if signal.is_none() {
                    if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                        stop.store(true, Ordering::SeqCst);
                        signal = Some(e);
                    }
                }
            }
            h.join()
        })
    });
    let res = res.map_err(|_| PyRuntimeError::new_err("the run panicked (a bug in bedload)"))?;
    if let Some(e) = signal {
        return Err(e);
    }
    res.map(|s| summary_json(&s)).map_err(run_err)
}

/// Run `config` into `out`; the summary as JSON text.
#[pyfunction]
#[pyo3(signature = (config, out, threads = None, force = false))]
fn run(
    py: Python<'_>,
    config: &PyConfig,
    out: PathBuf,
    threads: Option<usize>,
    force: bool,
) -> PyResult<String> {
    let cfg = &config.cfg;
    preflight::check(cfg).map_err(input_err)?;
    let mut command = format!("python: bedload.run({:?}", config.source);
    for o in &config.overrides {
        command.push_str(&format!(", {o:?}"));
    }
    command.push(')');
    let scale_note = cfg.window_note(&config.source);
    drive(py, threads, move |n, stop| {
        let opts = RunOptions {
            force,
            threads: n,
            command,
            stop: Some(stop),
            scale_note,
            stop_after_bed: false,
        };
        driver::run(cfg, &out, &opts, &mut Silent)
    })
}

/// Continue the run in `dir` from its latest checkpoint; the summary as JSON.
#[pyfunction]
#[pyo3(signature = (dir, threads = None))]
fn resume(py: Python<'_>, dir: PathBuf, threads: Option<usize>) -> PyResult<String> {
    let command = format!("python: bedload.resume({:?})", dir.display().to_string());
    drive(py, threads, move |n, stop| {
        let opts = RunOptions {
            force: false,
            threads: n,
            command,
            stop: Some(stop),
            scale_note: None,
            stop_after_bed: false,
        };
        driver::resume(&dir, &opts, &mut Silent)
    })
}

/// Analyse a run directory into `out` (default RUN/analysis) with the
/// analysis parameters as JSON (the keys of `summary.json`'s `params`;
/// unknown keys are an error); the summary as JSON text.
#[pyfunction]
#[pyo3(signature = (dir, out = None, params_json = "{}"))]
fn analyze(
    py: Python<'_>,
    dir: PathBuf,
    out: Option<PathBuf>,
    params_json: &str,
) -> PyResult<String> {
    let params: AnalysisParams = serde_json::from_str(params_json)
        .map_err(|e| PyValueError::new_err(format!("analysis parameters: {e}")))?;
    if !dir.join("manifest.json").is_file() {
        return Err(PyValueError::new_err(format!(
            "{} is not a run directory: it has no manifest.json",
            dir.display()
        )));
    }
    let out = out.unwrap_or_else(|| dir.join("analysis"));
    py.allow_threads(|| {
        analysis::RunData::load(&dir)
            .and_then(|run| analysis::analyze_data_to(&run, &params, &out))
            .map_err(|e| format!("analysis of {}: {e:#}", dir.display()))
            .and_then(|s| serde_json::to_string(&s).map_err(|e| e.to_string()))
    })
    .map_err(PyValueError::new_err)
}

/// `series.csv` read by the library's reader (either header version) as a
/// dict of NumPy arrays keyed by the current column names.
#[pyfunction]
fn read_series_csv<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let rows = read_series(&path).map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    let d = PyDict::new(py);
    let col = |f: fn(&bedload::io::output::SeriesRow) -> f64| -> Vec<f64> {
        rows.iter().map(f).collect()
    };
    d.set_item("time_s", PyArray1::from_vec(py, col(|r| r.time)))?;
    d.set_item("q_m2_s", PyArray1::from_vec(py, col(|r| r.q)))?;
    d.set_item("q_star", PyArray1::from_vec(py, col(|r| r.q_star)))?;
    d.set_item("z_bed_m", PyArray1::from_vec(py, col(|r| r.z_bed)))?;
    let moving: Vec<i64> = rows.iter().map(|r| r.moving as i64).collect();
    d.set_item("moving", PyArray1::from_vec(py, moving))?;
    d.set_item(
        "kinetic_energy_j",
        PyArray1::from_vec(py, col(|r| r.kinetic_energy)),
    )?;
    d.set_item(
        "max_overlap_d50",
        PyArray1::from_vec(py, col(|r| r.max_overlap_d50)),
    )?;
    let contacts: Vec<i64> = rows.iter().map(|r| r.contacts as i64).collect();
    d.set_item("contacts", PyArray1::from_vec(py, contacts))?;
    Ok(d)
}

/// The built-in presets: (name, description).
#[pyfunction]
fn presets() -> Vec<(String, String)> {
    bedload::config::PRESETS
        .iter()
        .map(|(n, d)| (n.to_string(), d.to_string()))
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyConfig>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(resume, m)?)?;
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(read_series_csv, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
