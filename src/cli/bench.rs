//! `bedload bench`: particle-steps per second of the stepper on a settled bed.

use anyhow::{Context, Result};
use bedload::config::Config;
use bedload::engine::stepper::{Stage, Stepper};
use bedload::protocol::run::initial_state;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Settled bed (particle CSV). Default: bench/bed-3000.csv.
    #[arg(long, default_value = "bench/bed-3000.csv")]
    bed: PathBuf,
    /// Steps per repetition.
    #[arg(long, default_value_t = 2000)]
    steps: u64,
    /// Untimed steps before the first repetition (at least 1 is taken).
    #[arg(long, default_value_t = 200)]
    warmup: u64,
    /// Repetitions (the median is reported).
    #[arg(long, default_value_t = 3)]
    reps: usize,
    /// Thread counts to measure, comma separated.
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    threads: Vec<usize>,
    /// Integrators to measure, comma separated (verlet, rk4).
    #[arg(long, default_value = "verlet,rk4", value_delimiter = ',')]
    integrators: Vec<String>,
    /// Fluid model on (drag, shielding, buoyancy, added mass, tracker) or off (contacts + gravity/buoyancy).
    #[arg(long, default_value = "on", value_parser = ["on", "off", "both"])]
    fluid: String,
    /// Config overrides (e.g. neighbor.skin_d50=0.2).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Write the state after the last repetition as a particle CSV (the
    /// format of bed.csv), to compare with another code run from the same
    /// bed for the same number of steps (bench/lammps/compare.sh). Needs a
    /// single integrator, fluid setting and thread count.
    #[arg(long, value_name = "CSV")]
    final_state: Option<PathBuf>,
    /// Re-sort the grains in slabs every this many steps (as
    /// `neighbor.resort_every` does at output frames of a run), its cost
    /// included in the timings; 0: never. With a bed whose order has worn
    /// down, it measures what the re-sort gains.
    #[arg(long, default_value_t = 0, value_name = "STEPS")]
    resort_every: u64,
}

pub fn run(a: BenchArgs) -> Result<()> {
    if !a.bed.exists() {
        anyhow::bail!(bedload::InputError::Other(format!(
            "bed file {} not found (run from the repository root, or pass --bed runs/<name>/bed.csv)",
            a.bed.display()
        )));
    }
    let fluids: Vec<bool> = match a.fluid.as_str() {
        "on" => vec![true],
        "off" => vec![false],
        _ => vec![false, true],
    };
    if a.final_state.is_some() && (a.integrators.len() * fluids.len() * a.threads.len() != 1) {
        anyhow::bail!(bedload::InputError::Other(
            "--final-state needs one integrator, one fluid setting and one thread count".into()
        ));
    }
    println!(
        "{:<8} {:<6} {:>7} {:>12} {:>10} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "integr.",
        "fluid",
        "threads",
        "p-steps/s",
        "us/step",
        "nbr%",
        "fluid%",
        "cont%",
        "integ%",
        "builds"
    );
    for integ in &a.integrators {
        match integ.as_str() {
            "verlet" | "rk4" => {}
            o => anyhow::bail!(bedload::InputError::Other(format!(
                "unknown integrator `{o}` (verlet, rk4)"
            ))),
        };
        for &fluid in &fluids {
            for &th in &a.threads {
                let mut set = a.set.clone();
                set.push(format!("particles.bed={:?}", a.bed.display().to_string()));
                set.push(format!("flow.enabled={fluid}"));
                set.push(format!("time.integrator={:?}", integ));
                let cfg = Config::load("paper-3", &set)?;
                let pool = rayon::ThreadPoolBuilder::new().num_threads(th).build()?;
                let (rates, times, builds) = pool.install(|| -> Result<_> {
                    let (mut st, _) = initial_state(&cfg).context("bed")?;
                    let mut stp = Stepper::from_config(&cfg, &st);
                    if fluid {
                        st.tracker
                            .update(5, cfg.domain.lx, &st.pos, &st.radius, |_| true);
                        st.flow.z_zero = st.tracker.z_bed - stp.forcing.flow.z1;
                        st.flow.drag_on = true;
                    }
                    stp.init_forces(&mut st);
                    for _ in 1..a.warmup {
                        stp.step(&mut st);
                    }
                    let stats = stp.step(&mut st);
                    tracing::info!(
                        pairs = stp.nl.pairs().len(),
                        contacts = stats.contacts,
                        "neighbour list"
                    );
                    eprintln!(
                        "  {} candidate pairs, {} contacts, pair kernel {} (BEDLOAD_KERNEL to force one)",
                        stp.nl.pairs().len(),
                        stats.contacts,
                        stp.kernel.name()
                    );
                    let mut rates = vec![];
                    let mut times = vec![];
                    let mut builds = 0;
                    let mut timed = 0u64;
                    let (lx, ly) = (cfg.domain.lx, cfg.domain.ly);
                    for _ in 0..a.reps {
                        stp.times = Default::default();
                        let b0 = stp.nl.builds;
                        let t0 = Instant::now();
                        for _ in 0..a.steps {
                            if a.resort_every > 0 && timed.is_multiple_of(a.resort_every) {
                                stp.resort(&mut st, lx, ly);
                            }
                            stp.step(&mut st);
                            timed += 1;
                        }
                        let el = t0.elapsed().as_secs_f64();
                        rates.push(a.steps as f64 * st.len() as f64 / el);
                        times.push(stp.times.clone());
                        builds = stp.nl.builds - b0;
                    }
                    if let Some(p) = &a.final_state {
                        bedload::protocol::setup::write_particle_csv(
                            p,
                            &st,
                            cfg.domain.lx,
                            cfg.domain.ly,
                        )
                        .with_context(|| format!("cannot write {}", p.display()))?;
                    }
                    Ok((rates, times, builds))
                })?;
                let mut idx: Vec<usize> = (0..rates.len()).collect();
                idx.sort_by(|&x, &y| rates[x].total_cmp(&rates[y]));
                let med = idx[idx.len() / 2];
                let t = &times[med];
                let tot = t.total().as_secs_f64().max(1e-12);
                let pct = |s: Stage| 100.0 * t.get(s).as_secs_f64() / tot;
                println!(
                    "{:<8} {:<6} {:>7} {:>12.3e} {:>10.1} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>8}",
                    integ,
                    if fluid { "on" } else { "off" },
                    th,
                    rates[med],
                    tot / a.steps as f64 * 1e6,
                    pct(Stage::Neighbor),
                    pct(Stage::Fluid),
                    pct(Stage::Contacts),
                    pct(Stage::Integrate),
                    builds
                );
            }
        }
    }
    Ok(())
}
