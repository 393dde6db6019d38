//! Progress of a run on stderr: an indicatif bar in a terminal, plain
//! time-stamped lines otherwise (`nohup`, `| tee`, CI, batch schedulers),
//! and the estimates both show (wall time left in the phase and in the run).

use bedload::engine::state::Phase;
use bedload::protocol::run::{Observer, Progress};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Default interval between plain progress lines, s.
pub const DEFAULT_EVERY: f64 = 30.0;

/// Environment variable that sets the interval when `--progress-every` is
/// not given.
pub const EVERY_ENV: &str = "BEDLOAD_PROGRESS_EVERY";

/// Wall time of a simulated second of the flow against one of the settle
/// phase at its latest pace: the flow adds the fluid forces, but the bed it
/// starts from is at rest and rebuilds its neighbour list less often than a
/// packing bed, and on the `demo` preset (paper-3's bed) it ran 1.14x
/// faster than the end of the settling (docs/performance.md, "How right the
/// ETA is over a run"; the 1.15x slower once assumed here put the run
/// estimate 31% long).
const FLOW_COST_VS_SETTLE: f64 = 1.0 / 1.14;

/// The interval between plain progress lines: `--progress-every`, else
/// `BEDLOAD_PROGRESS_EVERY`, else 30 s.
pub fn interval(flag: Option<f64>) -> Result<Duration, String> {
    let (v, what) = match flag {
        Some(v) => (v, "--progress-every"),
        None => match std::env::var(EVERY_ENV) {
            Ok(s) => (
                s.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("{EVERY_ENV} = `{s}` is not a number of seconds"))?,
                EVERY_ENV,
            ),
            Err(_) => (DEFAULT_EVERY, "the default"),
        },
    };
    if !(v.is_finite() && (0.0..=1e6).contains(&v)) {
        return Err(format!(
            "{what} = {v} must be a number of seconds in [0, 1e6]"
        ));
    }
    Ok(Duration::from_secs_f64(v))
}

/// What the estimator knows at one progress report.
#[derive(Debug, Clone, Copy, Default)]
pub struct Estimate {
    /// Expected simulated end of the phase, s (settle: from the decay of
    /// the kinetic energy; `None` while it still rises).
    pub end: Option<f64>,
    /// Wall seconds left in the phase and in the whole run.
    pub phase_left: Option<f64>,
    pub run_left: Option<f64>,
    /// Steps per wall second in this phase.
    pub steps_per_s: f64,
}

/// Estimates of the time left, from the progress seen so far.
#[derive(Debug, Default)]
pub struct Eta {
    /// Wall time, simulated time and step of the first report of the phase.
    origin: Option<(Instant, f64, u64)>,
    /// (wall seconds since the origin, simulated time), one a second.
    pace: Vec<(f64, f64)>,
    /// Simulated seconds per wall second in this phase, lately.
    rate: Option<f64>,
    /// The settle phase's latest rate, for the flow's share of the run
    /// estimate.
    settle_rate: Option<f64>,
    /// (simulated time, ln KE per particle) in the settle phase.
    ke: Vec<(f64, f64)>,
}

impl Eta {
    pub fn phase_started(&mut self) {
        self.settle_rate = self.settle_rate.or(self.rate);
        self.origin = None;
        self.pace.clear();
        self.rate = None;
        self.ke.clear();
    }

    /// The pace over the latest third of the phase (at least 10 s): the
    /// steps get slower as a settling bed packs.
    fn update_rate(&mut self, el: f64, t: f64) {
        if self.pace.last().is_none_or(|l| el - l.0 >= 1.0) {
            self.pace.push((el, t));
        }
        let from = el - (el / 3.0).max(10.0);
        let k = self.pace.partition_point(|s| s.0 < from);
        let (w0, t0) = self.pace[k.min(self.pace.len() - 1)];
        if el - w0 > 0.2 && t > t0 {
            self.rate = Some((t - t0) / (el - w0));
        }
    }

    /// Record a progress report and estimate.
    pub fn update(&mut self, p: &Progress) -> Estimate {
        let now = Instant::now();
        let (w0, _, s0) = *self.origin.get_or_insert((now, p.phase_time, p.step));
        let el = now.duration_since(w0).as_secs_f64();
        self.update_rate(el, p.phase_time);
        let steps_per_s = if el > 0.0 {
            (p.step - s0) as f64 / el
        } else {
            0.0
        };
        let end = match p.phase {
            Phase::Settle => {
                if p.ke_per_particle.is_finite() && p.ke_per_particle > 0.0 {
                    self.ke.push((p.phase_time, p.ke_per_particle.ln()));
                }
                settle_end(&self.ke, p)
            }
            _ => Some(p.phase_end),
        };
        let phase_left = match (end, self.rate) {
            (Some(e), Some(r)) => Some((e - p.phase_time).max(0.0) / r),
            _ => None,
        };
        let run_left = match (p.phase, phase_left, self.rate) {
            (Phase::Settle, Some(l), Some(r)) => Some(l + p.flow_end / r * FLOW_COST_VS_SETTLE),
            (Phase::Settle, _, _) => None,
            _ => phase_left,
        };
        Estimate {
            end,
            phase_left,
            run_left,
            steps_per_s,
        }
    }
}

/// Samples after the peak before the first estimate (on the `demo`
/// preset: 0.05 s after the peak, where the estimate of the time left is
/// 22% long, 15% one sample later, within 10% from 0.15 s on).
const MIN_DECAY_SAMPLES: usize = 5;

/// Ratio of the decay time scale to the time of the kinetic-energy peak.
const DECAY_SCALE: f64 = 1.4;

/// Expected simulated time at which the mean kinetic energy per particle
/// falls below `settle.ke_threshold`. The grains fall, land (the peak of
/// the kinetic energy, at t_p) and the bed then loses energy ever more
/// slowly: KE = KE_p (1 + (t - t_p)/tau)^-A with tau = 1.4 t_p follows the
/// paper bed's settling from the first samples after the peak to the end
/// within a few percent (fitted on the `demo` preset's settling, 0.45 s).
/// A is fitted by least squares to the samples after the peak; the end is
/// where the curve reaches the threshold, clamped to [`settle.min_time`,
/// `settle.max_time`]. `None` before [`MIN_DECAY_SAMPLES`] follow the peak.
pub fn settle_end(ke: &[(f64, f64)], p: &Progress) -> Option<f64> {
    let thr = p.ke_threshold;
    if !(thr.is_finite() && thr > 0.0) {
        return None;
    }
    let (peak, &(t_p, y_p)) = ke
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let decay = &ke[peak + 1..];
    if decay.len() < MIN_DECAY_SAMPLES {
        return None;
    }
    let tau = DECAY_SCALE * t_p.max(0.01);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(t, y) in decay {
        let x = (1.0 + (t - t_p) / tau).ln();
        sxy += x * (y_p - y);
        sxx += x * x;
    }
    let a = sxy / sxx;
    if !(a.is_finite() && a > 0.0) {
        return None;
    }
    let t_end = t_p + tau * (((y_p - thr.ln()) / a).min(700.0).exp() - 1.0);
    Some(
        t_end
            .max(p.phase_min)
            .max(p.phase_time)
            .min(p.phase_end.max(p.phase_time)),
    )
}

/// `1h 02m`, `4m 05s`, `12s`.
pub fn hms(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m {s:02}s"),
        (h, m, _) => format!("{h}h {m:02}m"),
    }
}

fn opt_hms(s: Option<f64>) -> String {
    s.map(hms).unwrap_or_else(|| "estimating".into())
}

/// The progress text (without the timestamp): phase, simulated time of
/// the phase's total, steps/s, q* or KE, and the two ETAs.
pub fn describe(p: &Progress, e: &Estimate) -> String {
    let of = match (p.phase, e.end) {
        (Phase::Settle, Some(end)) => format!("~{end:.3} s (est.)"),
        (Phase::Settle, None) => format!("<= {:.3} s", p.phase_end),
        _ => format!("{:.3} s", p.phase_end),
    };
    let what = match p.phase {
        Phase::Settle => format!(
            "KE/particle {:.2e} J (settled below {:.0e})",
            p.ke_per_particle, p.ke_threshold
        ),
        _ => format!("q* {:.4} | moving {}", p.q_star, p.moving),
    };
    format!(
        "{:<6} t = {:.3} of {of} | {:.0} steps/s | {what} | ETA phase {}, run {}",
        p.phase.name(),
        p.phase_time,
        e.steps_per_s,
        opt_hms(e.phase_left),
        opt_hms(e.run_left)
    )
}

/// `[2026-12-15T10:30:00Z] msg`.
fn stamped(msg: &str) -> String {
    format!("[{}] {msg}", bedload::io::output::now_rfc3339())
}

/// A message line on stderr, time-stamped when stderr is not a terminal
/// (as the progress lines are).
pub fn eline(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("{msg}");
    } else {
        eprintln!("{}", stamped(msg));
    }
}

enum Mode {
    Quiet,
    Bar(Option<ProgressBar>),
    Lines {
        every: Duration,
        last: Option<Instant>,
    },
}

/// The observer of `bedload run` and `bedload resume`.
pub struct Reporter {
    mode: Mode,
    eta: Eta,
    last: Option<(Progress, Estimate)>,
}

impl Reporter {
    /// A bar when stderr is a terminal, else a line every `every`; nothing
    /// when `quiet`.
    pub fn new(quiet: bool, every: Duration) -> Self {
        let mode = if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bar(None)
        } else {
            Mode::Lines { every, last: None }
        };
        Reporter {
            mode,
            eta: Eta::default(),
            last: None,
        }
    }

    /// End of the run: a finished bar stays full; a stopped or failed run's
    /// bar stays where it was, marked as such (not 100%).
    pub fn finish(&mut self, outcome: Option<&str>) {
        match (&mut self.mode, outcome) {
            (Mode::Bar(b), None) => {
                if let Some(b) = b.take() {
                    b.finish();
                }
            }
            (Mode::Bar(b), Some(why)) => {
                if let Some(b) = b.take() {
                    b.abandon_with_message(format!("{why} at t = {:.3} s", self.t_now()));
                }
            }
            (Mode::Lines { .. }, Some(why)) => {
                eprintln!(
                    "{}",
                    stamped(&format!("{why} at t = {:.3} s", self.t_now()))
                );
            }
            _ => {}
        }
    }

    fn t_now(&self) -> f64 {
        self.last.as_ref().map(|(p, _)| p.phase_time).unwrap_or(0.0)
    }
}

fn bar_for(phase: Phase, expected: f64) -> ProgressBar {
    let b = ProgressBar::new((expected * 1000.0).round().max(1.0) as u64);
    b.set_style(
        ProgressStyle::with_template(
            "{prefix:>7} [{bar:30.cyan/blue}] {pos}/{len} ms simulated | {msg} | elapsed {elapsed_precise}",
        )
        .expect("template")
        .progress_chars("=> "),
    );
    b.set_prefix(phase.name());
    b
}

impl Observer for Reporter {
    fn phase_started(&mut self, phase: Phase, expected: f64) {
        self.eta.phase_started();
        match &mut self.mode {
            Mode::Bar(b) => {
                if let Some(old) = b.take() {
                    // the settle phase ends before its maximum: show where
                    if let Some((p, _)) = &self.last {
                        old.set_length(old.position().max((p.phase_time * 1e3) as u64));
                    }
                    old.finish();
                }
                *b = Some(bar_for(phase, expected));
            }
            Mode::Lines { last, .. } => {
                *last = None;
                eprintln!("{}", stamped(&format!("{} phase started", phase.name())));
            }
            Mode::Quiet => {}
        }
        self.last = None;
    }

    fn progress(&mut self, p: &Progress) {
        let e = self.eta.update(p);
        match &mut self.mode {
            Mode::Bar(Some(b)) => {
                if let (Phase::Settle, Some(end)) = (p.phase, e.end) {
                    b.set_length((end * 1e3).round().max(1.0) as u64);
                }
                b.set_position((p.phase_time * 1e3).round() as u64);
                let msg = describe(p, &e);
                // the bar shows the phase and the time already
                let msg = msg.split_once(" | ").map(|x| x.1).unwrap_or(&msg);
                b.set_message(msg.to_string());
            }
            Mode::Lines { every, last } => {
                let due = match last {
                    None => true,
                    Some(t) => t.elapsed() >= *every,
                };
                if due {
                    *last = Some(Instant::now());
                    eprintln!("{}", stamped(&describe(p, &e)));
                }
            }
            _ => {}
        }
        self.last = Some((p.clone(), e));
    }

    fn note(&mut self, msg: &str) {
        match &self.mode {
            Mode::Bar(Some(b)) => b.println(format!("  {msg}")),
            Mode::Bar(None) => eprintln!("  {msg}"),
            Mode::Lines { .. } => eprintln!("{}", stamped(msg)),
            Mode::Quiet => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn progress(t: f64, ke: f64) -> Progress {
        Progress {
            phase: Phase::Settle,
            phase_time: t,
            phase_end: 5.0,
            step: 0,
            ke_per_particle: ke,
            q_star: f64::NAN,
            moving: 0,
            ke_threshold: 1e-9,
            phase_min: 0.2,
            flow_end: 3.0,
        }
    }

    #[test]
    fn settle_end_extrapolates_the_decay() {
        // KE rises to 1e-5 J at t_p = 0.1 s, then follows the model with
        // tau = 0.14 s and A = 6: the threshold 1e-9 J is reached where
        // (1 + (t - 0.1)/0.14)^6 = 1e4, t = 0.1 + 0.14 (10^(2/3) - 1) = 0.6098 s
        let ke = |t: f64| {
            if t <= 0.1 {
                1e-5 * t / 0.1
            } else {
                1e-5 * (1.0 + (t - 0.1) / 0.14).powf(-6.0)
            }
        };
        let mut s = vec![];
        for i in 1..=16 {
            let t = i as f64 * 0.01;
            s.push((t, ke(t).ln()));
            let end = settle_end(&s, &progress(t, ke(t)));
            if i <= 14 {
                // peak at sample 10; fewer than five samples after it
                assert_eq!(end, None, "t = {t}");
            } else {
                assert!((end.unwrap() - 0.6098).abs() < 1e-3, "{end:?}");
            }
        }
        // never before min_time (0.2 s), never after max_time (5 s)
        let p = progress(0.1, 1e-9);
        let fast: Vec<(f64, f64)> = (0..10)
            .map(|i| (0.01 * (i + 1) as f64, (1e-3 * (-5.0 * i as f64).exp()).ln()))
            .collect();
        assert_eq!(settle_end(&fast, &p), Some(0.2));
        let slow: Vec<(f64, f64)> = (0..10)
            .map(|i| (0.01 * (i + 1) as f64, (1e-3 * (1.0 - 1e-4 * i as f64)).ln()))
            .collect();
        assert_eq!(settle_end(&slow, &p), Some(5.0));
    }

    /// Mean kinetic energy per particle (J) of the `demo` preset's settling
    /// (seed 1, Verlet), every 0.01 s from 0.01 s to 0.45 s, where it first
    /// falls below 1e-9 J (`bedload run demo`, 2026-12-15).
    const DEMO_KE: [f64; 45] = [
        5.49e-7, 2.13e-6, 4.49e-6, 7.26e-6, 9.89e-6, 1.18e-5, 1.21e-5, 1.04e-5, 6.19e-6, 2.90e-6,
        1.66e-6, 1.10e-6, 7.43e-7, 5.09e-7, 3.61e-7, 2.63e-7, 1.82e-7, 1.36e-7, 1.00e-7, 7.48e-8,
        5.69e-8, 4.20e-8, 3.77e-8, 3.15e-8, 2.31e-8, 1.65e-8, 1.32e-8, 1.25e-8, 9.94e-9, 8.84e-9,
        8.15e-9, 7.15e-9, 6.99e-9, 6.30e-9, 4.14e-9, 3.20e-9, 2.92e-9, 1.80e-9, 1.76e-9, 1.97e-9,
        1.28e-9, 1.28e-9, 1.78e-9, 1.73e-9, 9.87e-10,
    ];

    #[test]
    fn the_demo_settling_time_left_is_right_within_20_percent() {
        let mut s = vec![];
        for (i, &ke) in DEMO_KE.iter().enumerate() {
            let t = 0.01 * (i + 1) as f64;
            s.push((t, ke.ln()));
            let end = settle_end(&s, &progress(t, ke));
            // peak at 0.07 s: no estimate before five samples follow it
            assert_eq!(end.is_some(), i >= 11, "t = {t}: {end:?}");
            // from 0.13 s (a minute into the phase on two cores) the time
            // left is within 20% until the last few hundredths
            if (0.125..0.40).contains(&t) {
                let err = (end.unwrap() - t) / (0.45 - t) - 1.0;
                assert!(err.abs() < 0.2, "t = {t}: end {end:?}, {err:+.2}");
            }
        }
    }

    #[test]
    fn durations_read_well() {
        assert_eq!(hms(12.4), "12s");
        assert_eq!(hms(245.0), "4m 05s");
        assert_eq!(hms(3720.0), "1h 02m");
        assert_eq!(hms(f64::NAN), "?");
    }
}
