//! Evaluation: episodes of a policy on tasks, reset from test seeds, at most 25 keyframes each,
//! success checked after every physics step; result files, summaries, plots, shards.

pub mod baselines;
pub mod plot;
pub mod results;
pub mod runner;
pub mod stats;

pub use baselines::{RandomPolicy, ScriptedPolicy};
pub use results::{merge, EpisodeRecord, RunInfo, Summary, TaskSummary};
pub use runner::{run_batch, run_episode, BatchOptions, Shard};
