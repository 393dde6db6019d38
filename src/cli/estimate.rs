//! How long a run will take on this machine: a short calibration of the
//! stepper (a few hundred steps on the bench bed, each integrator) gives
//! particle-steps per second; a run's wall time is then its steps x N over
//! that rate. An estimate: a busy machine, a taller bed or much transport
//! change it.

use bedload::config::{Config, IntegratorKind};
use bedload::engine::stepper::Stepper;
use bedload::protocol::run::initial_state;
use std::path::PathBuf;
use std::time::Instant;

/// Simulated settling time assumed for a filled bed, s (docs/performance.md:
/// 0.42-0.45 s for the paper's 3000 grains; taller beds take longer, which
/// the estimate ignores).
pub const SETTLE_TIME: f64 = 0.45;

/// Particle-steps per second, fluid on (the flow phase), per integrator.
#[derive(Debug, Clone)]
pub struct Rate {
    pub verlet: f64,
    pub rk4: f64,
    /// Where the rates come from, for the printed note.
    pub source: String,
}

/// Rates of docs/performance.md (one thread, quiet machine), used when the
/// bench bed is not found.
const DOC_RATE: (f64, f64) = (3.85e6, 8.82e5);

fn bench_bed() -> Option<PathBuf> {
    [
        PathBuf::from("bench/bed-3000.csv"),
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("bench/bed-3000.csv"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

fn measure(bed: &str, integrator: &str, steps: usize) -> anyhow::Result<f64> {
    let set = vec![
        format!("particles.bed={bed:?}"),
        format!("time.integrator={integrator:?}"),
    ];
    let cfg = Config::load("paper-3", &set)?;
    let (mut st, _) = initial_state(&cfg)?;
    let mut stp = Stepper::from_config(&cfg, &st);
    st.tracker
        .update(5, cfg.domain.lx, &st.pos, &st.radius, |_| true);
    st.flow.z_zero = st.tracker.z_bed - stp.forcing.flow.z1;
    st.flow.drag_on = true;
    stp.init_forces(&mut st);
    for _ in 0..10 {
        stp.step(&mut st);
    }
    let t0 = Instant::now();
    for _ in 0..steps {
        stp.step(&mut st);
    }
    Ok(steps as f64 * st.len() as f64 / t0.elapsed().as_secs_f64().max(1e-9))
}

/// Measure the rates on `threads` threads (about a second in all), or fall
/// back to the documented ones.
pub fn calibrate(threads: usize) -> Rate {
    let measured = bench_bed().and_then(|bed| {
        let bed = bed.display().to_string();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .ok()?;
        pool.install(|| {
            Some((
                measure(&bed, "verlet", 300).ok()?,
                measure(&bed, "rk4", 60).ok()?,
            ))
        })
    });
    match measured {
        Some((verlet, rk4)) => Rate {
            verlet,
            rk4,
            source: format!(
                "measured now: {verlet:.2e} (Verlet) and {rk4:.2e} (RK4) particle-steps/s on {threads} thread(s), a few hundred steps on bench/bed-3000.csv with the fluid on"
            ),
        },
        None => {
            let mut r = documented();
            r.source = format!("bench/bed-3000.csv not found: {}", r.source);
            r
        }
    }
}

/// The rates of docs/performance.md (one thread, quiet machine): a
/// conservative estimate for a machine not measured.
pub fn documented() -> Rate {
    Rate {
        verlet: DOC_RATE.0,
        rk4: DOC_RATE.1,
        source: format!(
            "rates of docs/performance.md, {:.2e} (Verlet) and {:.2e} (RK4) particle-steps/s on one thread",
            DOC_RATE.0, DOC_RATE.1
        ),
    }
}

/// Expected wall seconds of one output frame of the flow (one thread, the
/// documented rates): how long a run may take to reach its next checkpoint
/// after it was told to stop.
pub fn frame_seconds(cfg: &Config) -> f64 {
    let r = documented();
    let rate = match cfg.time.integrator {
        IntegratorKind::Verlet => r.verlet,
        IntegratorKind::Rk4 => r.rk4,
    };
    cfg.time.output_interval / cfg.time.dt * cfg.particles.n as f64 / rate
}

/// Steps of a run: settling (assumed [`SETTLE_TIME`] for a filled bed, the
/// `settle.min_time` at least) and the flow, t_s + T.
pub fn run_steps(cfg: &Config) -> f64 {
    let p = &cfg.particles;
    let settles =
        (p.bed.is_empty() && p.initial.is_empty()) || (!p.initial.is_empty() && cfg.settle.enabled);
    let settle = if settles {
        SETTLE_TIME
            .max(cfg.settle.min_time)
            .min(cfg.settle.max_time)
    } else {
        0.0
    };
    (settle + cfg.time.spinup + cfg.time.duration) / cfg.time.dt
}

/// Expected wall seconds of a run of `n` particles.
pub fn run_seconds(cfg: &Config, n: usize, rate: &Rate) -> f64 {
    let r = match cfg.time.integrator {
        IntegratorKind::Verlet => rate.verlet,
        IntegratorKind::Rk4 => rate.rk4,
    };
    run_steps(cfg) * n as f64 / r
}

/// `~4.3 h`, `~9 min`, `~40 s`.
pub fn approx(s: f64) -> String {
    if s >= 2.0 * 3600.0 {
        format!("~{:.1} h", s / 3600.0)
    } else if s >= 120.0 {
        format!("~{:.0} min", s / 60.0)
    } else {
        format!("~{:.0} s", s.max(1.0))
    }
}

/// The expected wall time of each run of a sweep's plan and of the whole
/// sweep (`jobs` runs at a time, `threads` each), on stderr.
pub fn print_sweep_plan<'a>(
    runs: impl Iterator<Item = (&'a str, &'a Config, bool)>,
    jobs: usize,
    threads: usize,
) {
    let rate = calibrate(threads);
    let mut total = 0.0;
    let mut line = String::new();
    for (label, cfg, finished) in runs {
        if finished {
            continue;
        }
        let t = run_seconds(cfg, cfg.particles.n, &rate);
        total += t;
        line.push_str(&format!(" {label} {};", approx(t)));
    }
    line.pop();
    eprintln!(
        "expected wall time per run:{line}\nexpected wall time of the sweep: {} ({jobs} at a time; {})",
        approx(total / jobs.max(1) as f64),
        rate.source
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_3_takes_its_steps_over_the_rate() {
        let c = Config::preset("paper-3").unwrap();
        // (0.45 + 2.5 + 20) / 5e-6 = 4 590 000 steps
        assert!((run_steps(&c) - 4.59e6).abs() < 1.0);
        let r = Rate {
            verlet: 3.85e6,
            rk4: 8.82e5,
            source: String::new(),
        };
        // 4.59e6 x 3000 / 8.82e5 = 15 612 s = 4.3 h (docs/performance.md)
        let s = run_seconds(&c, 3000, &r);
        assert!((s - 15_612.2).abs() < 1.0, "{s}");
        assert_eq!(approx(s), "~4.3 h");
        let d = Config::preset("demo").unwrap();
        // (0.45 + 1 + 2) / 5e-6 x 3000 / 3.85e6 = 537.7 s
        assert_eq!(approx(run_seconds(&d, 3000, &r)), "~9 min");
    }
}
