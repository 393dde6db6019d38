//! Sweeps: many runs on one shared bed (the paper's Table 2).
//!
//! - [`spec`]: the sweep file (parsing, checks, the built-in `paper`) and
//!   the per-run requests;
//! - [`plan`](mod@plan): each run's resolved config, shared bed and state
//!   ([`Task`], [`PlanState`]);
//! - [`schedule`]: running, resuming and analysing the runs on worker
//!   threads and aggregating them ([`run_sweep`], [`RunOutcome`],
//!   `sweep.json`), reporting to a [`SweepObserver`]; and the stages a
//!   cluster runs as jobs ([`schedule::settle_beds`], [`schedule::run_task`],
//!   [`schedule::aggregate_only`]). Prints nothing.
//! - [`slurm`]: the `[slurm]` table, the job scripts and their submission
//!   with `sbatch` (docs/cluster.md).

pub mod plan;
pub mod schedule;
pub mod slurm;
pub mod spec;

pub use plan::{plan_tasks, PlanInput, PlanState, Redo, Task};
pub use schedule::{
    run_sweep, RunOutcome, ScheduleOptions, SilentSweep, SweepObserver, SweepRecord, SweepReport,
};
pub use spec::{plan, RunRequest, SweepSpec};
