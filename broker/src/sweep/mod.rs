//! Monte Carlo sweeps (sweeps.md): thousands of seeded runs of a spec, their results in
//! one append-only file per folder, and the report that turns them into collision
//! probabilities with exact confidence intervals.
//!
//! Layout: [`spec`] (the spec file and its expansion into runs), [`run_id`] (canonical
//! run ids), [`results`] (`runs.jsonl`: append, resume, read), [`runner`] (`sweep run`:
//! the pool of runs), [`progress`], [`report`] (`sweep report`: merge, group, summarise),
//! [`interval`] (Clopper-Pearson) and [`figure`] (the SVG).

pub mod figure;
pub mod interval;
pub mod progress;
pub mod report;
pub mod results;
pub mod run_id;
pub mod runner;
pub mod spec;

pub use runner::{Shard, SweepError, SweepOptions, SweepOutcome};
pub use spec::SweepSpec;
