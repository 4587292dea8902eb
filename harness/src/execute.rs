//! One keyframe, start to finish: workspace check, IK, planning, stepping the physics along
//! the timed path, then the gripper (rlbench18.md 1.6).

use crate::collision::RobotCollisionModel;
use crate::math::{rotation_angle_between, DPose3};
use crate::planner::{self, PlanError, Problem};
use crate::trajectory::Trajectory;
use crate::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// Collision-aware: a direct joint-space move if it is free, else RRT-connect.
    Planned,
    /// A straight line of the tool centre in Cartesian space.
    Linear,
    /// A straight line if one is free, else planned: PyRep's `get_path`, which RLBench's
    /// `EndEffectorPoseViaPlanning` uses for every policy action.
    LinearOrPlanned,
}

/// A keyframe action: where the tool centre goes, what the gripper does on arrival, and
/// whether the way there may touch task objects.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframe {
    /// Tool-centre pose in the world frame.
    pub pose: DPose3,
    /// Gripper open fraction after arriving: 1 open, 0 closed, values between close part-way.
    pub gripper_open: f64,
    pub ignore_collisions: bool,
    pub motion: Motion,
}

impl Keyframe {
    pub fn planned(pose: DPose3, gripper_open: f64, ignore_collisions: bool) -> Self {
        Self { pose, gripper_open, ignore_collisions, motion: Motion::Planned }
    }
    pub fn linear(pose: DPose3, gripper_open: f64, ignore_collisions: bool) -> Self {
        Self { pose, gripper_open, ignore_collisions, motion: Motion::Linear }
    }
}

/// How a keyframe ended. Planner failures are kept apart from the rest because evaluations
/// report success with and without them.
/// The one vocabulary of step outcomes, in episode records, demo files and reports alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum Outcome {
    #[serde(rename = "reached")]
    Reached,
    /// The step monitor stopped the arm early (the task succeeded mid-motion); the gripper
    /// action still ran.
    #[serde(rename = "stopped_at_success")]
    Stopped,
    #[serde(rename = "outside_workspace")]
    OutsideWorkspace,
    #[serde(rename = "no_ik")]
    NoIkSolution,
    #[serde(rename = "planner_failure")]
    PlannerFailure,
    #[serde(rename = "physics_instability")]
    PhysicsInstability,
}

impl Outcome {
    pub fn is_failure(self) -> bool {
        !matches!(self, Outcome::Reached | Outcome::Stopped)
    }

    /// The serialized name (`reached`, `planner_failure`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Stopped => "stopped_at_success",
            Outcome::OutsideWorkspace => "outside_workspace",
            Outcome::NoIkSolution => "no_ik",
            Outcome::PlannerFailure => "planner_failure",
            Outcome::PhysicsInstability => "physics_instability",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyframeReport {
    pub outcome: Outcome,
    pub detail: String,
    pub ik_solutions: usize,
    /// True when a collision-free plan failed and the motion was planned ignoring task objects.
    pub ignored_collisions: bool,
    pub waypoints: usize,
    pub plan_wall_seconds: f64,
    pub motion_seconds: f64,
    pub steps: usize,
    pub attached: Vec<String>,
    pub released: Vec<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepControl {
    Continue,
    Stop,
}

/// A joint-space path to a keyframe pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub path: Vec<Vec<f64>>,
    pub ik_solutions: usize,
    pub ignored_collisions: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlanFailure {
    OutsideWorkspace,
    NoIk,
    Planner(String),
}

/// Cartesian interpolation step of linear motions (m, rad).
const LINEAR_STEP: (f64, f64) = (0.005, 0.03);
/// A joint moving more than this between two linear-path samples means a flip of the IK
/// branch; the straight line is then not followable.
const LINEAR_MAX_JUMP: f64 = 0.25;
/// Halvings of a Cartesian step before a jump counts as a branch change (5 mm / 2^7 < 0.04 mm).
const LINEAR_MAX_BISECTIONS: usize = 7;

/// Validity of configurations against a snapshot of the world.
struct Checker<'a> {
    model: RobotCollisionModel,
    obstacles: Vec<crate::collision::Obstacle>,
    robot: &'a crate::robot::Robot,
    gripper: f64,
    ignore_objects: bool,
}

impl Checker<'_> {
    fn collision(&self, q: &[f64]) -> Option<String> {
        self.model.first_collision(&self.robot.link_poses(q, self.gripper), &self.obstacles, self.ignore_objects)
    }
    fn valid(&self, q: &[f64]) -> bool {
        self.collision(q).is_none()
    }
}

fn mix(seed: u64, k: u64) -> u64 {
    let mut z = seed ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl World {
    fn checker(&self, ignore_objects: bool) -> Checker<'_> {
        let mut obstacles = self.obstacles();
        if ignore_objects && self.config.ignore_collisions_skips_table {
            obstacles.retain(|o| o.class != crate::collision::ObstacleClass::Table);
        }
        Checker {
            model: self.robot_collision_model(),
            obstacles,
            robot: &self.robot,
            gripper: self.gripper_value(),
            ignore_objects,
        }
    }

    /// Why the configuration `q` collides in the current scene, if it does.
    pub fn collision_at(&self, q: &[f64], ignore_collisions: bool) -> Option<String> {
        self.checker(ignore_collisions).collision(q)
    }

    /// Plans from the current configuration to `target`. Without `ignore_collisions` a
    /// collision-free plan is tried first and, as RLBench does, a plan ignoring task objects
    /// next; the table and the robot itself are never ignored.
    pub fn plan_to(
        &self,
        target: &DPose3,
        motion: crate::execute::Motion,
        ignore_collisions: bool,
        seed: u64,
    ) -> Result<Plan, PlanFailure> {
        self.plan_from(self.arm_q(), target, motion, ignore_collisions, seed)
    }

    /// [`World::plan_to`] from another arm configuration, against the scene as it is now.
    pub fn plan_from(
        &self,
        start: &[f64],
        target: &DPose3,
        motion: crate::execute::Motion,
        ignore_collisions: bool,
        seed: u64,
    ) -> Result<Plan, PlanFailure> {
        if !self.config.workspace.contains(target.translation) {
            return Err(PlanFailure::OutsideWorkspace);
        }
        let start = start.to_vec();
        let goals = self.robot.ik(target, &start);
        if goals.is_empty() {
            return Err(PlanFailure::NoIk);
        }
        let modes: &[bool] = if ignore_collisions { &[true] } else { &[false, true] };
        let mut last = String::new();
        for &ignore in modes {
            let checker = self.checker(ignore);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let result = match motion {
                Motion::Planned => self.plan_joint_space(&checker, &start, &goals, &mut rng),
                Motion::Linear => self.plan_linear(&checker, &start, target),
                Motion::LinearOrPlanned => self.plan_linear(&checker, &start, target).or_else(|line| {
                    self.plan_joint_space(&checker, &start, &goals, &mut rng)
                        .map_err(|planned| format!("{line}; planned: {planned}"))
                }),
            };
            match result {
                Ok(path) => {
                    return Ok(Plan {
                        path,
                        ik_solutions: goals.len(),
                        ignored_collisions: ignore && !ignore_collisions,
                    })
                }
                Err(e) => last = if ignore { format!("{e} (ignoring task objects)") } else { e },
            }
        }
        Err(PlanFailure::Planner(last))
    }

    /// Plans in joint space from `start` to any of `goals` with the world's planner settings.
    pub fn plan_joint(
        &self,
        start: &[f64],
        goals: &[Vec<f64>],
        ignore_collisions: bool,
        seed: u64,
    ) -> Result<Vec<Vec<f64>>, String> {
        let checker = self.checker(ignore_collisions);
        self.plan_joint_space(&checker, start, goals, &mut ChaCha8Rng::seed_from_u64(seed))
    }

    fn plan_joint_space(
        &self,
        checker: &Checker,
        start: &[f64],
        goals: &[Vec<f64>],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Vec<f64>>, String> {
        let lower = self.robot.arm.chain.lower(&self.robot.model);
        let upper = self.robot.arm.chain.upper(&self.robot.model);
        let planning = planning_checker(checker, start);
        let checker = &planning;
        let valid = |q: &[f64]| checker.valid(q);
        let problem = Problem { lower: &lower, upper: &upper, valid: &valid };
        // Goals on the start's IK branch first, then on the home configuration's: staying on a
        // branch avoids sweeping swings (which ignore_collisions would let through objects),
        // and the home branch keeps following straight-line moves followable.
        for reference in [start, self.robot.home.as_slice()] {
            let preferred: Vec<Vec<f64>> =
                goals.iter().filter(|g| self.robot.same_branch(g, reference)).cloned().collect();
            if !preferred.is_empty() && preferred.len() < goals.len() {
                let mut branch_rng = rng.clone();
                if let Ok(path) = planner::plan(&problem, start, &preferred, &self.config.planner, &mut branch_rng) {
                    return Ok(path);
                }
            }
        }
        planner::plan(&problem, start, goals, &self.config.planner, rng).map_err(|e: PlanError| match e {
            PlanError::StartInvalid => {
                format!("the start configuration collides: {}", checker.collision(start).unwrap_or_default())
            }
            PlanError::NoValidGoal if goals.is_empty() => "no goal configuration to plan to".to_string(),
            PlanError::NoValidGoal => {
                format!(
                    "all {} IK solutions collide (first: {})",
                    goals.len(),
                    checker.collision(&goals[0]).unwrap_or_default()
                )
            }
            other => other.to_string(),
        })
    }

    fn plan_linear(&self, checker: &Checker, start: &[f64], target: &DPose3) -> Result<Vec<Vec<f64>>, String> {
        let from = self.robot.tcp_pose(start);
        let dist = (target.translation - from.translation).length();
        let angle = rotation_angle_between(from.rotation, target.rotation);
        let n = ((dist / LINEAR_STEP.0).max(angle / LINEAR_STEP.1).ceil() as usize).max(1);
        let planning = planning_checker(checker, start);
        let checker = &planning;
        let lower = self.robot.arm.chain.lower(&self.robot.model);
        let upper = self.robot.arm.chain.upper(&self.robot.model);
        let valid = |q: &[f64]| checker.valid(q);
        let problem = Problem { lower: &lower, upper: &upper, valid: &valid };
        let pose_at = |t: f64| {
            DPose3::from_parts(from.translation.lerp(target.translation, t), from.rotation.slerp(target.rotation, t))
        };
        let mut path = vec![start.to_vec()];
        for k in 1..=n {
            let (t0, t1) = ((k - 1) as f64 / n as f64, k as f64 / n as f64);
            let prev = path.last().unwrap().clone();
            let steps = self.follow_line(&pose_at, t0, t1, &prev, 0).ok_or_else(|| {
                format!(
                    "the straight line is not followable {:.0}% along (singularity or IK branch change)",
                    t1 * 100.0
                )
            })?;
            for q in steps {
                let last = path.last().unwrap();
                if !planner::edge_valid(&problem, last, &q, self.config.planner.edge_resolution) {
                    let why = checker.collision(&q).unwrap_or_else(|| "between samples".into());
                    return Err(format!("the straight line collides {:.0}% along: {why}", t1 * 100.0));
                }
                path.push(q);
            }
        }
        Ok(path)
    }

    /// IK solutions along the line from `t0` to `t1`, continuing from `prev`. A joint jump
    /// above [`LINEAR_MAX_JUMP`] is bisected: near a singularity the joints move fast but
    /// continuously and the halves' jumps shrink; a change of IK branch does not shrink.
    fn follow_line(
        &self,
        pose_at: &dyn Fn(f64) -> DPose3,
        t0: f64,
        t1: f64,
        prev: &[f64],
        depth: usize,
    ) -> Option<Vec<Vec<f64>>> {
        let q = self.robot.ik(&pose_at(t1), prev).into_iter().next()?;
        if q.iter().zip(prev).all(|(a, b)| (a - b).abs() <= LINEAR_MAX_JUMP) {
            return Some(vec![q]);
        }
        if depth >= LINEAR_MAX_BISECTIONS {
            return None;
        }
        let mid = (t0 + t1) / 2.0;
        let mut first = self.follow_line(pose_at, t0, mid, prev, depth + 1)?;
        let second = self.follow_line(pose_at, mid, t1, first.last().unwrap(), depth + 1)?;
        first.extend(second);
        Some(first)
    }

    /// Runs one keyframe: plan, move (calling `monitor` after every physics step of the arm's
    /// path; `Stop` ends the arm's motion there), then actuate the gripper, as RLBench's
    /// `MoveArmThenGripper` does even when the arm stopped early. Nothing is monitored while
    /// the fingers move: RLBench checks success only along the arm's path and after the whole
    /// gripper action, which is the caller's to check.
    pub fn execute_keyframe(
        &mut self,
        kf: &Keyframe,
        monitor: &mut dyn FnMut(&World) -> StepControl,
    ) -> KeyframeReport {
        let seed = mix(self.seed(), self.keyframes_run);
        self.keyframes_run += 1;
        let mut report = KeyframeReport {
            outcome: Outcome::Reached,
            detail: String::new(),
            ik_solutions: 0,
            ignored_collisions: false,
            waypoints: 0,
            plan_wall_seconds: 0.0,
            motion_seconds: 0.0,
            steps: 0,
            attached: Vec::new(),
            released: Vec::new(),
        };
        let t0 = std::time::Instant::now();
        let plan = self.plan_to(&kf.pose, kf.motion, kf.ignore_collisions, seed);
        report.plan_wall_seconds = t0.elapsed().as_secs_f64();
        let plan = match plan {
            Ok(p) => p,
            Err(f) => {
                (report.outcome, report.detail) = match f {
                    PlanFailure::OutsideWorkspace => (
                        Outcome::OutsideWorkspace,
                        format!("target {:?} is outside the workspace", kf.pose.translation.to_array()),
                    ),
                    PlanFailure::NoIk => (Outcome::NoIkSolution, "no IK solution inside the joint limits".into()),
                    PlanFailure::Planner(why) => (Outcome::PlannerFailure, why),
                };
                return report;
            }
        };
        report.ik_solutions = plan.ik_solutions;
        report.ignored_collisions = plan.ignored_collisions;
        report.waypoints = plan.path.len();

        let vmax: Vec<f64> =
            self.robot.arm_velocity_limits().iter().map(|v| v.min(10.0) * self.config.speed_scale).collect();
        let traj = Trajectory::new(plan.path, &vmax, self.config.accel);
        report.motion_seconds = traj.duration();
        let n = (traj.duration() / self.config.dt).ceil() as usize;
        let gripper = self.gripper_value();
        for k in 1..=n {
            let (q, qd) = traj.sample(k as f64 * self.config.dt);
            let qd = if k == n { vec![0.0; qd.len()] } else { qd };
            self.command(&q, &qd, gripper);
            report.steps += 1;
            if let Err(e) = self.step() {
                report.outcome = Outcome::PhysicsInstability;
                report.detail = e.0;
                return report;
            }
            if monitor(self) == StepControl::Stop {
                report.outcome = Outcome::Stopped;
                // The arm halts where it is, as a PyRep path stops being stepped.
                let q = self.arm_q().to_vec();
                self.command(&q, &vec![0.0; q.len()], gripper);
                break;
            }
        }
        match self.actuate_gripper(kf.gripper_open, &mut |_| {}) {
            Ok(g) => {
                report.steps += g.steps;
                report.attached = g.attached.iter().map(|&o| self.objects[o].name.clone()).collect();
                report.released = g.released.iter().map(|&o| self.objects[o].name.clone()).collect();
            }
            Err(e) => {
                report.outcome = Outcome::PhysicsInstability;
                report.detail = e.0;
            }
        }
        report
    }
}

/// The stricter checker a plan from `start` searches with (see
/// [`RobotCollisionModel::for_planning`]).
fn planning_checker<'a>(checker: &Checker<'a>, start: &[f64]) -> Checker<'a> {
    let poses = checker.robot.link_poses(start, checker.gripper);
    let model = checker.model.for_planning(&poses, &checker.obstacles, checker.ignore_objects);
    Checker { model, obstacles: checker.obstacles.clone(), ..*checker }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::{pick_keyframes, pick_scene};

    // Needs the rapier world's bodies, which only this crate may touch.
    #[test]
    fn a_runaway_body_is_reported_as_physics_instability() {
        let (mut world, block) = pick_scene(2).unwrap();
        let kf = pick_keyframes(&world, block)[0].clone();
        let body = world.objects[block].body;
        world.physics.bodies[body].set_linvel(rapier3d::math::Vec3::new(0.0, 0.0, 500.0), true);
        let r = world.execute_keyframe(&kf, &mut |_| StepControl::Continue);
        assert_eq!(r.outcome, Outcome::PhysicsInstability);
        assert!(r.detail.contains("block"), "{}", r.detail);
    }

    #[test]
    fn planning_to_no_goal_is_an_error_not_a_panic() {
        let (world, _) = pick_scene(2).unwrap();
        let r = world.plan_joint(world.arm_q(), &[], false, 0);
        assert_eq!(r, Err("no goal configuration to plan to".to_string()));
    }
}
