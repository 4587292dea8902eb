//! The `Task` trait, its variations, task placement and scene feasibility. Episodes run in
//! [`crate::env::Env`].

use crate::conditions::{evaluate, Check, Evaluation};
use crate::error::LoadError;
use crate::execute::Keyframe;
use crate::math::{DPose3, DQuat, DVec3};
use crate::scene::SceneBuilder;
use crate::world::{World, TABLE_TOP};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

/// What a task adds to a world: its success checks, its scripted demonstration, and the
/// variation's language goals (RLBench's `init_episode` return value).
pub struct Scene {
    pub checks: Vec<Check>,
    pub demo: Vec<DemoStep>,
    pub descriptions: Vec<String>,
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
    UnknownVariation {
        task: String,
        variation: usize,
        count: usize,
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
            TaskError::UnknownVariation { task, variation, count } => {
                write!(f, "task {task} has variations 0 to {} (got {variation})", count - 1)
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
    /// How many variations RLBench defines for the task (`variation_count`).
    fn variation_count(&self) -> usize {
        1
    }
    /// Adds the objects of `variation` (below [`Task::variation_count`]) with the task frame at
    /// `t`, drawing the task's own randomization from `rng`.
    fn build(
        &self,
        scene: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError>;
    /// The episode's step limit (policy actions).
    fn max_keyframes(&self) -> usize {
        MAX_KEYFRAMES
    }
    /// Whether a scene is also resampled when a scripted keyframe that may not touch task
    /// objects has no arm configuration clear of them. RLBench's scene check (every keyframe
    /// reachable, collisions ignored) lets such scenes through, and the move there is then
    /// planned ignoring task objects: the arm sweeps through them. A cluttered task opts in,
    /// as RLBench's demo collection discards a scene whose demo fails.
    fn demo_goals_clear_of_objects(&self) -> bool {
        false
    }
}

/// A built episode: the world, the checks, the demo, and how it was sampled.
pub struct TaskInstance {
    pub task: String,
    pub seed: u64,
    pub variation: usize,
    pub world: World,
    pub checks: Vec<Check>,
    pub demo: Vec<DemoStep>,
    /// The variation's language goals.
    pub descriptions: Vec<String>,
    pub task_pose: DPose3,
    /// Scenes sampled before this feasible one was found (RLBench resamples too).
    pub resamples: usize,
}

/// Yaw draws before a placement gives up (RLBench's `SpawnBoundary.MAX_SAMPLES`).
pub const PLACEMENT_TRIES: usize = 100;

/// A task pose as RLBench's `_place_task` draws it: a yaw uniform in the task's range, redrawn
/// until the footprint rotated by it fits strictly inside the workspace rectangle, then a
/// position uniform over the places where it lies inside. `None` after [`PLACEMENT_TRIES`]
/// yaws that do not fit (the caller resamples the scene).
pub fn place_task(task: &dyn Task, rng: &mut ChaCha8Rng) -> Option<DPose3> {
    let (lo, hi) = task.footprint();
    let (ymin, ymax) = task.yaw_range();
    let corners = [[lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]];
    for _ in 0..PLACEMENT_TRIES {
        let yaw = if ymax > ymin { rng.random_range(ymin..ymax) } else { ymin };
        let (s, c) = yaw.sin_cos();
        let rotated: Vec<[f64; 2]> = corners.iter().map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]]).collect();
        let mut range = [(0.0, 0.0); 2];
        for (a, r) in range.iter_mut().enumerate() {
            let (rmin, rmax) =
                rotated.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[a]), h.max(p[a])));
            *r = (
                WORKSPACE_CENTRE[a] - WORKSPACE_SIZE[a] / 2.0 - rmin,
                WORKSPACE_CENTRE[a] + WORKSPACE_SIZE[a] / 2.0 - rmax,
            );
        }
        if range.iter().any(|(l, h)| h <= l) {
            continue;
        }
        let centre = range.map(|(l, h)| rng.random_range(l..h));
        return Some(DPose3::from_parts(DVec3::new(centre[0], centre[1], TABLE_TOP), DQuat::from_rotation_z(yaw)));
    }
    None
}

fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed.wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Scenes sampled before giving up (RLBench retries `init_episode` 40 times).
pub const MAX_RESAMPLES: usize = 40;

/// Builds the episode of `variation` for `seed`: samples the task pose and the task's
/// randomization, resampling (deterministically) until the robot at home touches nothing and
/// every scripted keyframe is inside the workspace and has a plan, then lets objects settle
/// for 10 steps.
pub fn instantiate(task: &dyn Task, seed: u64, variation: usize) -> Result<TaskInstance, TaskError> {
    instantiate_with(task, seed, variation, &crate::world::WorldConfig::default())
}

/// [`instantiate`] in a world with `config`.
pub fn instantiate_with(
    task: &dyn Task,
    seed: u64,
    variation: usize,
    config: &crate::world::WorldConfig,
) -> Result<TaskInstance, TaskError> {
    if variation >= task.variation_count() {
        return Err(TaskError::UnknownVariation {
            task: task.name().to_string(),
            variation,
            count: task.variation_count(),
        });
    }
    let robot = crate::robot::Robot::ur5_robotiq()?;
    // The variation is mixed into the stream so two variations of one seed are two scenes.
    let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, 0x7661_7269 ^ variation as u64));
    if variation == 0 {
        // Variation 0 keeps the scenes it had before variations existed.
        rng = ChaCha8Rng::seed_from_u64(seed);
    }
    let mut last = String::new();
    for attempt in 0..MAX_RESAMPLES {
        let world = World::new(robot.clone(), config.clone(), mix(seed, attempt as u64));
        let Some(t) = place_task(task, &mut rng) else {
            last = format!("the footprint fits the workspace at none of {PLACEMENT_TRIES} yaws");
            continue;
        };
        let mut builder = SceneBuilder::new(world);
        // A crowded sample (objects that do not fit) is resampled like an unreachable one.
        let Scene { mut checks, demo, descriptions } = match task.build(&mut builder, &t, variation, &mut rng) {
            Ok(s) => s,
            Err(TaskError::Infeasible { last: why, .. }) => {
                last = why;
                continue;
            }
            Err(e) => return Err(e),
        };
        let mut world = builder.finish();
        // The episode starts with the arm at home: a scene built into it (a tall fixture where
        // the wrist is) would start in collision, and every plan from there is exempt from it.
        if let Some(why) = world.collision_at(&world.robot.home, false) {
            last = format!("the robot at home touches the scene: {why}");
            continue;
        }
        match infeasible_step(&world, &demo, task.demo_goals_clear_of_objects()) {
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
                    variation,
                    world,
                    checks,
                    demo,
                    descriptions,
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
/// collisions with task objects ignored (the table and the robot itself never are). With
/// `goals_clear`, a keyframe that may not touch task objects also needs an arm configuration
/// clear of them in the scene as built.
fn infeasible_step(world: &World, demo: &[DemoStep], goals_clear: bool) -> Option<String> {
    let mut q = world.robot.home.clone();
    for (i, step) in demo.iter().enumerate() {
        let kf = &step.keyframe;
        if goals_clear && !kf.ignore_collisions {
            // No IK solution at all is left to the plan below, which says so.
            let goals = world.robot.ik(&kf.pose, &q);
            if !goals.is_empty() && goals.iter().all(|g| world.collision_at(g, false).is_some()) {
                return Some(format!("{}: no arm configuration clear of the task's objects", step.name));
            }
        }
        match world.plan_from(&q, &kf.pose, kf.motion, true, i as u64) {
            Ok(plan) => q = plan.path.last().cloned().unwrap_or(q),
            Err(e) => return Some(format!("{}: {e:?}", step.name)),
        }
    }
    None
}

impl TaskInstance {
    /// Checks every success condition now (advancing latched ones).
    pub fn evaluate(&mut self) -> Evaluation {
        evaluate(&mut self.checks, &self.world)
    }

    /// The scripted demonstration's keyframes.
    pub fn demo_keyframes(&self) -> Vec<Keyframe> {
        self.demo.iter().map(|s| s.keyframe.clone()).collect()
    }
}
