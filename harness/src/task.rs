//! The `Task` trait, task placement and scene feasibility, and running keyframes against a
//! task's success checks.

use crate::conditions::{evaluate, Check, Evaluation};
use crate::error::LoadError;
use crate::execute::{Keyframe, KeyframeReport, Outcome, StepControl};
use crate::math::{DPose3, DQuat, DVec3};
use crate::world::{World, TABLE_TOP};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::fmt;

/// RLBench's episode limit (rlbench18.md 1.7).
pub const MAX_KEYFRAMES: usize = 25;

/// Centre and size of RLBench's workspace rectangle on the table (rlbench18.md 1.1).
pub const WORKSPACE_CENTRE: [f64; 2] = [0.25, 0.0];
pub const WORKSPACE_SIZE: [f64; 2] = [0.60, 1.00];

/// One scripted keyframe with a name for reports.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoStep {
    pub name: String,
    pub keyframe: Keyframe,
}

impl DemoStep {
    pub fn new(name: &str, keyframe: Keyframe) -> Self {
        Self { name: name.to_string(), keyframe }
    }
}

/// What a task adds to a world: its success checks and its scripted demonstration.
pub struct Scene {
    pub checks: Vec<Check>,
    pub demo: Vec<DemoStep>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum TaskError {
    Load(LoadError),
    /// No feasible scene in the allowed number of resamples.
    Infeasible {
        task: String,
        seed: u64,
        attempts: usize,
        last: String,
    },
    UnknownTask {
        name: String,
        known: Vec<String>,
    },
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TaskError::Load(e) => write!(f, "{e}"),
            TaskError::Infeasible { task, seed, attempts, last } => {
                write!(f, "task {task}, seed {seed}: no feasible scene in {attempts} samples (last: {last})")
            }
            TaskError::UnknownTask { name, known } => {
                write!(f, "unknown task \"{name}\" (known: {})", known.join(", "))
            }
        }
    }
}

impl std::error::Error for TaskError {}

impl From<LoadError> for TaskError {
    fn from(e: LoadError) -> Self {
        TaskError::Load(e)
    }
}

/// A task: a seeded scene, a success check on simulator state, a scripted demonstration.
pub trait Task: Send + Sync {
    fn name(&self) -> &'static str;
    fn description(&self) -> &'static str;
    /// The task model's extent in its own frame T (x, y), used to keep it inside the workspace.
    fn footprint(&self) -> ([f64; 2], [f64; 2]);
    /// Range of the task yaw about world z.
    fn yaw_range(&self) -> (f64, f64) {
        (-std::f64::consts::PI, std::f64::consts::PI)
    }
    /// Adds the task's objects to `world` with the task frame at `t`, drawing its own
    /// randomization from `rng`.
    fn build(&self, world: &mut World, t: &DPose3, rng: &mut ChaCha8Rng) -> Result<Scene, TaskError>;
    fn max_keyframes(&self) -> usize {
        MAX_KEYFRAMES
    }
}

/// A built episode: the world, the checks, the demo, and how it was sampled.
pub struct TaskInstance {
    pub task: String,
    pub seed: u64,
    pub world: World,
    pub checks: Vec<Check>,
    pub demo: Vec<DemoStep>,
    pub task_pose: DPose3,
    /// Scenes sampled before this feasible one was found (RLBench resamples too).
    pub resamples: usize,
}

/// A task pose: yaw drawn from the task's range, position uniform such that the rotated
/// footprint lies inside the workspace rectangle (RLBench's `_place_task`).
pub fn place_task(task: &dyn Task, rng: &mut ChaCha8Rng) -> DPose3 {
    let (lo, hi) = task.footprint();
    let (ymin, ymax) = task.yaw_range();
    let yaw = if ymax > ymin { rng.random_range(ymin..ymax) } else { ymin };
    let (s, c) = yaw.sin_cos();
    let corners = [[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]];
    let rotated: Vec<[f64; 2]> = corners.iter().map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]]).collect();
    let mut centre = [0.0; 2];
    for a in 0..2 {
        let (rmin, rmax) =
            rotated.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[a]), h.max(p[a])));
        let lo_c = WORKSPACE_CENTRE[a] - WORKSPACE_SIZE[a] / 2.0 - rmin;
        let hi_c = WORKSPACE_CENTRE[a] + WORKSPACE_SIZE[a] / 2.0 - rmax;
        centre[a] = if hi_c > lo_c { rng.random_range(lo_c..hi_c) } else { (lo_c + hi_c) / 2.0 };
    }
    DPose3::from_parts(DVec3::new(centre[0], centre[1], TABLE_TOP), DQuat::from_rotation_z(yaw))
}

fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed.wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Scenes sampled before giving up (RLBench retries `init_episode` 40 times).
pub const MAX_RESAMPLES: usize = 40;

/// Builds the episode for `seed`: samples the task pose and the task's randomization,
/// resampling (deterministically) until every scripted keyframe is inside the workspace and
/// has an IK solution, then lets objects settle for 10 steps.
pub fn instantiate(task: &dyn Task, seed: u64) -> Result<TaskInstance, TaskError> {
    let robot = crate::robot::Robot::ur5_robotiq()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut last = String::new();
    for attempt in 0..MAX_RESAMPLES {
        let mut world = World::new(robot.clone(), crate::world::WorldConfig::default(), mix(seed, attempt as u64));
        let t = place_task(task, &mut rng);
        // A crowded sample (objects that do not fit) is resampled like an unreachable one.
        let Scene { mut checks, demo } = match task.build(&mut world, &t, &mut rng) {
            Ok(s) => s,
            Err(TaskError::Infeasible { last: why, .. }) => {
                last = why;
                continue;
            }
            Err(e) => return Err(e),
        };
        match infeasible_step(&world, &demo) {
            Some(why) => {
                last = why;
                continue;
            }
            None => {
                if let Err(e) = world.settle(10) {
                    last = e.to_string();
                    continue;
                }
                for c in &mut checks {
                    c.condition.rebase(&world);
                }
                return Ok(TaskInstance {
                    task: task.name().to_string(),
                    seed,
                    world,
                    checks,
                    demo,
                    task_pose: t,
                    resamples: attempt,
                });
            }
        }
    }
    Err(TaskError::Infeasible { task: task.name().to_string(), seed, attempts: MAX_RESAMPLES, last })
}

/// The first scripted keyframe that cannot be reached, as RLBench checks its waypoints: in
/// order from the home configuration, each one must lie inside the workspace and have a path,
/// collisions with task objects ignored (the table and the robot itself never are).
fn infeasible_step(world: &World, demo: &[DemoStep]) -> Option<String> {
    let mut q = world.robot.home.clone();
    for (i, step) in demo.iter().enumerate() {
        let kf = &step.keyframe;
        match world.plan_from(&q, &kf.pose, kf.motion, true, i as u64) {
            Ok(plan) => q = plan.path.last().cloned().unwrap_or(q),
            Err(e) => return Some(format!("{}: {e:?}", step.name)),
        }
    }
    None
}

/// How an episode ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    pub success: bool,
    pub keyframes_used: usize,
    pub reports: Vec<KeyframeReport>,
    pub evaluation: Evaluation,
    /// The outcome that ended a failed episode early (planner failure, no IK, ...), if any.
    pub failure: Option<Outcome>,
}

impl TaskInstance {
    pub fn evaluate(&mut self) -> Evaluation {
        evaluate(&mut self.checks, &self.world)
    }

    /// Executes keyframes, checking success after every physics step and after each
    /// keyframe; stops at success, at a failed keyframe, or after `limit` keyframes.
    pub fn run(
        &mut self,
        keyframes: impl IntoIterator<Item = Keyframe>,
        limit: usize,
        on_keyframe: &mut dyn FnMut(usize, &KeyframeReport),
    ) -> EpisodeResult {
        self.run_with(keyframes, limit, true, &mut |_| {}, on_keyframe)
    }

    /// [`TaskInstance::run`] with a hook on every physics step, and the choice to go on after
    /// success (demo recording plays the whole script; success then means it was reached at
    /// some check).
    pub fn run_with(
        &mut self,
        keyframes: impl IntoIterator<Item = Keyframe>,
        limit: usize,
        stop_at_success: bool,
        on_step: &mut dyn FnMut(&World),
        on_keyframe: &mut dyn FnMut(usize, &KeyframeReport),
    ) -> EpisodeResult {
        let mut reports = Vec::new();
        let mut evaluation = self.evaluate();
        let mut reached = evaluation.success;
        let mut failure = None;
        if !(reached && stop_at_success) {
            for (i, kf) in keyframes.into_iter().take(limit).enumerate() {
                let Self { world, checks, .. } = self;
                let report = world.execute_keyframe(&kf, &mut |w| {
                    on_step(w);
                    if evaluate(checks, w).success {
                        reached = true;
                    }
                    if reached && stop_at_success {
                        StepControl::Stop
                    } else {
                        StepControl::Continue
                    }
                });
                on_keyframe(i, &report);
                let failed = report.outcome.is_failure().then_some(report.outcome);
                reports.push(report);
                evaluation = self.evaluate();
                reached |= evaluation.success;
                if reached && stop_at_success {
                    break;
                }
                if failed.is_some() {
                    failure = failed;
                    break;
                }
            }
        }
        evaluation.success = reached;
        EpisodeResult { success: reached, keyframes_used: reports.len(), reports, evaluation, failure }
    }

    /// Runs the scripted demonstration.
    pub fn run_demo(&mut self, on_keyframe: &mut dyn FnMut(usize, &KeyframeReport)) -> EpisodeResult {
        let keyframes: Vec<Keyframe> = self.demo.iter().map(|s| s.keyframe.clone()).collect();
        let limit = MAX_KEYFRAMES;
        self.run(keyframes, limit, on_keyframe)
    }
}
