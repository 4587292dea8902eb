//! The episode environment: one task, reset from a seed and a variation, stepped one keyframe
//! action at a time with RLBench's semantics, in Gymnasium's shape.
//!
//! Every episode of the project runs here: evaluation, demo recording and `kt run-demo` are
//! thin drivers over [`Env`] (see [`rollout`]), so they cannot drift apart.
//!
//! RLBench's semantics (peract branch: `MoveArmThenGripper`, `EndEffectorPoseViaPlanning`,
//! `Discrete`, `TaskEnvironment.step`):
//! - a policy action is 9 numbers: position, quaternion (xyzw), gripper open (> 0.5 opens),
//!   ignore_collisions (> 0.5), see [`Action`];
//! - the arm moves first, along a straight Cartesian line if one is free, else a planned path
//!   (PyRep's `get_path`); no plan ends the episode as a failure;
//! - success is checked after every physics step of the arm's path (the arm stops early on
//!   success), then the gripper action runs whole, then success is checked once more: that last
//!   check is the step's reward (1 or 0). Nothing is checked while the fingers move;
//! - the episode terminates on success or failure and is truncated after the task's
//!   `max_keyframes` actions (25).

use crate::camera::{rlbench_cameras, CameraSpec};
use crate::conditions::{evaluate, Evaluation};
use crate::execute::{Keyframe, KeyframeReport, Motion, Outcome, StepControl};
use crate::math::{DPose3, DQuat, DVec3};
use crate::observation::{capture, object_poses, Observation};
use crate::policy::Policy;
use crate::render::Renderer;
use crate::task::{instantiate_with, Task, TaskError, TaskInstance};
use crate::world::{World, WorldConfig};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// Render the four cameras into every observation.
    pub render: bool,
    /// Camera images are `image_size` x `image_size`.
    pub image_size: u32,
    /// Step limit; `None` takes the task's [`Task::max_keyframes`].
    pub max_steps: Option<usize>,
    /// Physics, planner and workspace settings of every episode's world.
    pub world: WorldConfig,
    /// Success stops the arm and terminates the episode (evaluation). Off, as RLBench's demo
    /// generation plays every waypoint to its end, success only sets the reward.
    pub stop_at_success: bool,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self { render: true, image_size: 128, max_steps: None, world: WorldConfig::default(), stop_at_success: true }
    }
}

/// A policy action as RLBench takes it: 9 numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub position: [f64; 3],
    /// Normalized on construction.
    pub quaternion_xyzw: [f64; 4],
    /// Open (1) or closed (0): RLBench's discrete gripper opens above 0.5.
    pub gripper_open: f64,
    pub ignore_collisions: bool,
}

impl Action {
    /// From RLBench's layout `[x, y, z, qx, qy, qz, qw, gripper_open, ignore_collisions]`.
    pub fn from_slice(v: &[f64]) -> Result<Self, String> {
        if v.len() != 9 {
            return Err(format!(
                "an action has 9 numbers (position, quaternion xyzw, gripper, ignore_collisions), got {}",
                v.len()
            ));
        }
        let names = ["x", "y", "z", "qx", "qy", "qz", "qw", "gripper_open", "ignore_collisions"];
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("action element {} ({}) is {}", i, names[i], v[i]));
        }
        let q = [v[3], v[4], v[5], v[6]];
        let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm < 1e-6 {
            return Err(format!("action quaternion {q:?} has no direction (norm {norm:.1e})"));
        }
        Ok(Self {
            position: [v[0], v[1], v[2]],
            quaternion_xyzw: q.map(|x| x / norm),
            gripper_open: if v[7] > 0.5 { 1.0 } else { 0.0 },
            ignore_collisions: v[8] > 0.5,
        })
    }

    pub fn to_array(&self) -> [f64; 9] {
        let (p, q) = (self.position, self.quaternion_xyzw);
        [p[0], p[1], p[2], q[0], q[1], q[2], q[3], self.gripper_open, self.ignore_collisions as u8 as f64]
    }

    pub fn pose(&self) -> DPose3 {
        let q = self.quaternion_xyzw;
        DPose3::from_parts(DVec3::from_array(self.position), DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize())
    }

    /// The keyframe the arm executes: RLBench's motion (straight line, else planned).
    pub fn keyframe(&self) -> Keyframe {
        Keyframe {
            pose: self.pose(),
            gripper_open: self.gripper_open,
            ignore_collisions: self.ignore_collisions,
            motion: Motion::LinearOrPlanned,
        }
    }
}

/// Why an episode ended without success. Serialized by these names everywhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    OutsideWorkspace,
    NoIk,
    PlannerFailure,
    PhysicsInstability,
    /// The step limit was reached without success.
    StepLimit,
    /// The policy gave no action.
    PolicyError,
    /// The policy's action was malformed (non-finite, zero quaternion).
    InvalidAction,
    /// Rendering or another part of the harness failed.
    Crash,
    /// No feasible scene for the seed.
    InfeasibleScene,
}

impl Failure {
    pub fn name(self) -> &'static str {
        match self {
            Failure::OutsideWorkspace => "outside_workspace",
            Failure::NoIk => "no_ik",
            Failure::PlannerFailure => "planner_failure",
            Failure::PhysicsInstability => "physics_instability",
            Failure::StepLimit => "step_limit",
            Failure::PolicyError => "policy_error",
            Failure::InvalidAction => "invalid_action",
            Failure::Crash => "crash",
            Failure::InfeasibleScene => "infeasible_scene",
        }
    }

    /// The failure a failed step outcome ends the episode with.
    pub fn of_outcome(o: Outcome) -> Option<Self> {
        match o {
            Outcome::Reached | Outcome::Stopped => None,
            Outcome::OutsideWorkspace => Some(Failure::OutsideWorkspace),
            Outcome::NoIkSolution => Some(Failure::NoIk),
            Outcome::PlannerFailure => Some(Failure::PlannerFailure),
            Outcome::PhysicsInstability => Some(Failure::PhysicsInstability),
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the task landed on the table: position of the task frame and its yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Placement {
    pub fn of(pose: &DPose3) -> Self {
        let yaw = pose.rotation.to_euler(crate::math::EulerRot::ZYX).0;
        Self { x: pose.translation.x, y: pose.translation.y, yaw }
    }
}

/// Privileged state, for logs, debugging and scripted baselines; never for a policy.
#[derive(Debug, Clone, PartialEq)]
pub struct Info {
    pub task: String,
    pub seed: u64,
    pub variation: usize,
    /// The variation's language goals.
    pub descriptions: Vec<String>,
    pub placement: Placement,
    /// Actions taken so far.
    pub step: usize,
    /// The named success conditions at the last check.
    pub evaluation: Evaluation,
    /// How this step's keyframe went (none at reset).
    pub report: Option<KeyframeReport>,
    /// Why the episode ended without success, once it has.
    pub failure: Option<Failure>,
    pub detail: String,
    /// Every object's world pose, by name.
    pub object_poses: Vec<(String, DPose3)>,
}

/// Gymnasium's step tuple.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResult {
    pub observation: Observation,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Info,
}

#[derive(Debug, Clone, PartialEq)]
pub enum EnvError {
    /// `step` before the first `reset`.
    NotReset,
    /// `step` after the episode terminated or was truncated.
    EpisodeOver,
    Task(TaskError),
    /// The renderer could not be created or failed.
    Render(String),
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::NotReset => write!(f, "step called before reset"),
            EnvError::EpisodeOver => write!(f, "step called after the episode ended: call reset"),
            EnvError::Task(e) => write!(f, "{e}"),
            EnvError::Render(e) => write!(f, "rendering failed: {e}"),
        }
    }
}

impl std::error::Error for EnvError {}

impl From<TaskError> for EnvError {
    fn from(e: TaskError) -> Self {
        EnvError::Task(e)
    }
}

/// Hooks a driver can hang on an episode.
pub trait StepHooks {
    /// After every physics step of the arm's path (before the success check).
    fn arm_step(&mut self, _world: &World) {}
}

struct NoHooks;
impl StepHooks for NoHooks {}

/// One task's episodes.
pub struct Env {
    task: Arc<dyn Task>,
    config: EnvConfig,
    cameras: Vec<CameraSpec>,
    renderer: Option<Renderer>,
    episode: Option<TaskInstance>,
    steps: usize,
    over: bool,
    evaluation: Evaluation,
    failure: Option<Failure>,
    detail: String,
}

impl Env {
    pub fn new(task: Arc<dyn Task>, config: EnvConfig) -> Self {
        let cameras = rlbench_cameras(config.image_size, config.image_size);
        Self {
            task,
            config,
            cameras,
            renderer: None,
            episode: None,
            steps: 0,
            over: false,
            evaluation: Evaluation { success: false, conditions: Vec::new() },
            failure: None,
            detail: String::new(),
        }
    }

    pub fn task(&self) -> &dyn Task {
        self.task.as_ref()
    }

    /// Switches to another task (the renderer is kept); the next call must be `reset`.
    pub fn set_task(&mut self, task: Arc<dyn Task>) {
        self.task = task;
        self.episode = None;
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    pub fn max_steps(&self) -> usize {
        self.config.max_steps.unwrap_or_else(|| self.task.max_keyframes())
    }

    /// The episode being run (privileged: the scripted oracle reads its demo from here).
    pub fn episode(&self) -> Option<&TaskInstance> {
        self.episode.as_ref()
    }

    /// The simulated world, read-only.
    pub fn world(&self) -> Option<&World> {
        self.episode.as_ref().map(|e| &e.world)
    }

    /// The renderer, created on first use.
    pub fn renderer(&mut self) -> Result<&mut Renderer, EnvError> {
        if self.renderer.is_none() {
            let s = self.config.image_size;
            self.renderer = Some(Renderer::new(s, s, self.cameras.len() as u32).map_err(|e| EnvError::Render(e.0))?);
        }
        Ok(self.renderer.as_mut().expect("just created"))
    }

    /// The adapter of the renderer this environment has drawn with (`Renderer::adapter_name`),
    /// or `None` when it has drawn nothing yet.
    pub fn renderer_name(&self) -> Option<String> {
        self.renderer.as_ref().map(Renderer::adapter_name)
    }

    /// Builds the episode of `variation` for `seed`: the same arguments give the same episode.
    pub fn reset(&mut self, seed: u64, variation: usize) -> Result<(Observation, Info), EnvError> {
        self.episode = None;
        self.steps = 0;
        self.over = false;
        self.failure = None;
        self.detail.clear();
        self.evaluation = Evaluation { success: false, conditions: Vec::new() };
        let inst = instantiate_with(self.task.as_ref(), seed, variation, &self.config.world)?;
        // RLBench checks nothing at reset: the conditions are shown on a copy, so no latched
        // sequence advances before the first action.
        let mut checks = inst.checks.clone();
        self.evaluation = evaluate(&mut checks, &inst.world);
        self.episode = Some(inst);
        let observation = self.observe()?;
        Ok((observation, self.info(None)))
    }

    /// One policy action with RLBench's semantics.
    pub fn step(&mut self, action: &Action) -> Result<StepResult, EnvError> {
        self.step_keyframe(&action.keyframe())
    }

    /// One keyframe: a policy action, or a scripted keyframe with a richer motion (a forced
    /// straight line, a partial closure), as RLBench's waypoint extensions allow.
    pub fn step_keyframe(&mut self, keyframe: &Keyframe) -> Result<StepResult, EnvError> {
        self.step_keyframe_with(keyframe, &mut NoHooks)
    }

    /// [`Env::step_keyframe`] with hooks on the arm's physics steps.
    pub fn step_keyframe_with(
        &mut self,
        keyframe: &Keyframe,
        hooks: &mut dyn StepHooks,
    ) -> Result<StepResult, EnvError> {
        let inst = self.episode.as_mut().ok_or(EnvError::NotReset)?;
        if self.over {
            return Err(EnvError::EpisodeOver);
        }
        self.steps += 1;
        let stop_at_success = self.config.stop_at_success;
        let TaskInstance { world, checks, .. } = inst;
        let report = world.execute_keyframe(keyframe, &mut |w| {
            hooks.arm_step(w);
            if evaluate(checks, w).success && stop_at_success {
                StepControl::Stop
            } else {
                StepControl::Continue
            }
        });
        // The one check that counts: after the whole gripper action (or where a failure left
        // the world).
        self.evaluation = inst.evaluate();
        if let Some(f) = Failure::of_outcome(report.outcome) {
            self.failure = Some(f);
            self.detail = report.detail.clone();
        }
        let success = self.evaluation.success && self.failure.is_none();
        let terminated = (success && self.config.stop_at_success) || self.failure.is_some();
        let truncated = !terminated && self.steps >= self.max_steps();
        if truncated {
            self.failure = Some(Failure::StepLimit);
            self.detail = format!("no success in {} steps", self.steps);
        }
        self.over = terminated || truncated;
        let observation = self.observe()?;
        Ok(StepResult {
            observation,
            reward: if success { 1.0 } else { 0.0 },
            terminated,
            truncated,
            info: self.info(Some(report)),
        })
    }

    /// Ends the episode as a failure the driver found (policy error, invalid action, crash).
    pub fn abort(&mut self, failure: Failure, detail: impl Into<String>) {
        self.failure = Some(failure);
        self.detail = detail.into();
        self.over = true;
    }

    pub fn is_over(&self) -> bool {
        self.over
    }

    fn observe(&mut self) -> Result<Observation, EnvError> {
        let steps = self.steps;
        if self.config.render {
            self.renderer()?;
        }
        let inst = self.episode.as_ref().ok_or(EnvError::NotReset)?;
        let renderer = if self.config.render { self.renderer.as_mut() } else { None };
        capture(&inst.world, renderer, &self.cameras, steps).map_err(|e| EnvError::Render(e.0))
    }

    /// The privileged state now.
    pub fn info(&self, report: Option<KeyframeReport>) -> Info {
        let inst = self.episode.as_ref();
        Info {
            task: self.task.name().to_string(),
            seed: inst.map_or(0, |e| e.seed),
            variation: inst.map_or(0, |e| e.variation),
            descriptions: inst.map(|e| e.descriptions.clone()).unwrap_or_default(),
            placement: inst.map_or(Placement { x: 0.0, y: 0.0, yaw: 0.0 }, |e| Placement::of(&e.task_pose)),
            step: self.steps,
            evaluation: self.evaluation.clone(),
            report,
            failure: self.failure,
            detail: self.detail.clone(),
            object_poses: inst.map(|e| object_poses(&e.world)).unwrap_or_default(),
        }
    }
}

/// One executed step of an episode, as records keep it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepLog {
    pub position: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub gripper_open: f64,
    pub ignore_collisions: bool,
    pub motion: Motion,
    pub outcome: Outcome,
    /// The task's checks held after this step.
    pub success: bool,
}

impl StepLog {
    pub fn new(kf: &Keyframe, outcome: Outcome, success: bool) -> Self {
        let q = kf.pose.rotation.normalize();
        Self {
            position: kf.pose.translation.to_array(),
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            gripper_open: kf.gripper_open,
            ignore_collisions: kf.ignore_collisions,
            motion: kf.motion,
            outcome,
            success,
        }
    }
}

/// A whole episode as a driver ran it.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    pub success: bool,
    pub steps: Vec<StepLog>,
    pub reports: Vec<KeyframeReport>,
    /// The info after the last step (or after reset).
    pub info: Info,
}

/// What a driver hears of an episode as it runs.
pub trait RolloutHooks: StepHooks {
    /// After `reset` (and before the first action).
    fn reset(&mut self, _env: &Env, _observation: &Observation) {}
    /// After each step, with the keyframe that was executed.
    fn step(&mut self, _env: &Env, _keyframe: &Keyframe, _result: &StepResult) {}
}

pub struct NoRolloutHooks;
impl StepHooks for NoRolloutHooks {}
impl RolloutHooks for NoRolloutHooks {}

/// Runs one episode of `policy` from `reset(seed, variation)` until it terminates or is
/// truncated. A policy error or malformed action ends it as a failure; a scene that cannot be
/// built is reported in the info as `infeasible_scene`, a renderer failure as `crash`.
pub fn rollout(
    env: &mut Env,
    policy: &mut dyn Policy,
    seed: u64,
    variation: usize,
    hooks: &mut dyn RolloutHooks,
) -> Rollout {
    let empty = |env: &Env, failure: Failure, detail: String| {
        let mut info = env.info(None);
        info.seed = seed;
        info.variation = variation;
        info.failure = Some(failure);
        info.detail = detail;
        Rollout { success: false, steps: Vec::new(), reports: Vec::new(), info }
    };
    let (mut observation, mut info) = match env.reset(seed, variation) {
        Ok(r) => r,
        Err(EnvError::Task(e)) => return empty(env, Failure::InfeasibleScene, e.to_string()),
        Err(e) => return empty(env, Failure::Crash, e.to_string()),
    };
    hooks.reset(env, &observation);
    if let Some(inst) = env.episode() {
        policy.reset(inst);
    }
    let mut steps = Vec::new();
    let mut reports = Vec::new();
    let mut success = false;
    while !env.is_over() {
        let keyframe = match policy.act(&observation) {
            Ok(k) => k,
            Err(e) => {
                env.abort(Failure::PolicyError, e);
                info = env.info(None);
                break;
            }
        };
        if !keyframe.pose.translation.is_finite() || !keyframe.pose.rotation.is_finite() {
            env.abort(Failure::InvalidAction, format!("non-finite pose {:?}", keyframe.pose));
            info = env.info(None);
            break;
        }
        match env.step_keyframe_with(&keyframe, hooks) {
            Ok(r) => {
                hooks.step(env, &keyframe, &r);
                let report = r.info.report.clone().expect("a step reports its keyframe");
                steps.push(StepLog::new(&keyframe, report.outcome, r.reward > 0.0));
                reports.push(report);
                success = r.reward > 0.0;
                observation = r.observation;
                info = r.info;
            }
            Err(e) => {
                env.abort(Failure::Crash, e.to_string());
                info = env.info(None);
                break;
            }
        }
    }
    Rollout { success, steps, reports, info }
}
