//! Evaluation: episodes of a policy on tasks, run in [`crate::env::Env`] from test seeds;
//! result files, summaries, plots, shards, and the reference policies.

pub mod baselines;
pub mod plot;
pub mod results;
pub mod runner;
pub mod stats;

pub use baselines::{RandomPolicy, ReplayPolicy, ScriptedPolicy};
pub use results::{merge, EpisodeRecord, RunInfo, Summary, TaskSummary};
pub use runner::{
    available_cores, record_of, run_batch, run_batch_until, run_episode, BatchOptions, PolicyFactory, Shard, Variations,
};
