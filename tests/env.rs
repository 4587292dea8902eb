//! The episode environment: RLBench's success timing, its motion semantics, actions, resets,
//! and the drivers (evaluation, demo recording, run-demo) agreeing with each other.

use harness::conditions::{Check, Condition, Region};
use harness::env::{rollout, Action, Env, EnvConfig, EnvError, Failure, NoRolloutHooks, StepHooks};
use harness::eval::{run_episode, ScriptedPolicy};
use harness::math::{DPose3, DQuat, DVec3};
use harness::scenarios::{pick_keyframes, BLOCK_HALF};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec, World, TABLE_TOP};
use harness::Keyframe;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Where a test task's success region lies.
#[derive(Clone, Copy, PartialEq)]
enum Goal {
    /// Around the block where the gripper lets it go, 20 cm above the table: the block is
    /// inside only while it falls, during the gripper's opening.
    AtReleaseHeight,
    /// Where the dropped block lands.
    OnTheTable,
    /// The fingers part-way between open and closed: true only while they move.
    FingersMoving,
    /// The fingers closed: true once the closing has finished.
    FingersClosed,
}

/// A block at the task frame's origin, picked, lifted 20 cm, carried 10 cm along x and dropped
/// (or, for the finger goals, the gripper closed on nothing above it).
struct DropBlock(Goal);

fn fingers_moving(w: &World) -> bool {
    let f = w.gripper_open_fraction();
    f > 0.05 && f < 0.95
}

fn fingers_closed(w: &World) -> bool {
    w.gripper_open_fraction() < 0.05
}

impl Task for DropBlock {
    fn name(&self) -> &'static str {
        "drop_block"
    }
    fn description(&self) -> &'static str {
        "drop a block"
    }
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.05, -0.05], [0.05, 0.05])
    }
    fn yaw_range(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn build(&self, scene: &mut SceneBuilder, t: &DPose3, _: usize, _: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let block_pose = *t * DPose3::from_translation(DVec3::new(0.0, 0.0, BLOCK_HALF));
        let block = scene.add_object(ObjectSpec::cuboid(
            "block",
            DVec3::splat(BLOCK_HALF),
            block_pose,
            0.05,
            [1.0, 0.0, 0.0, 1.0],
        ));
        let mut demo: Vec<DemoStep> =
            pick_keyframes(scene, block).into_iter().map(|k| DemoStep::new("pick", k)).collect();
        let mut carried = demo.last().unwrap().keyframe.pose;
        carried.translation += DVec3::X * 0.1;
        demo.push(DemoStep::new("carry", Keyframe::linear(carried, 0.0, false)));
        demo.push(DemoStep::new("release", Keyframe::linear(carried, 1.0, false)));
        let at = |dz: f64, half: DVec3| {
            Region::world_box(DPose3::from_translation(block_pose.translation + DVec3::new(0.1, 0.0, dz)), half)
        };
        let condition = match self.0 {
            Goal::AtReleaseHeight => Condition::All(vec![
                Condition::NothingGrasped,
                Condition::detected(block, at(0.195, DVec3::splat(0.03))),
            ]),
            Goal::OnTheTable => Condition::All(vec![
                Condition::NothingGrasped,
                Condition::detected(block, at(0.0, DVec3::new(0.06, 0.06, 0.015))),
            ]),
            Goal::FingersMoving => Condition::Custom { holds: fingers_moving },
            Goal::FingersClosed => Condition::Custom { holds: fingers_closed },
        };
        if matches!(self.0, Goal::FingersMoving | Goal::FingersClosed) {
            // Above the block, then close on nothing.
            let above = demo[0].keyframe.pose;
            demo = vec![
                DemoStep::new("above", Keyframe::planned(above, 1.0, false)),
                DemoStep::new("close", Keyframe::linear(above, 0.0, false)),
            ];
        }
        Ok(Scene { checks: vec![Check::new("goal", condition)], demo, descriptions: vec!["drop a block".into()] })
    }
}

fn scripted(goal: Goal, seed: u64) -> harness::env::Rollout {
    let mut env = Env::new(Arc::new(DropBlock(goal)), EnvConfig { render: false, ..Default::default() });
    rollout(&mut env, &mut ScriptedPolicy::default(), seed, 0, &mut NoRolloutHooks)
}

#[test]
fn a_success_that_holds_only_mid_release_does_not_count() {
    for seed in 0..3 {
        let r = scripted(Goal::AtReleaseHeight, seed);
        assert_eq!(r.steps.len(), 5, "seed {seed}: {:?}", r.info);
        assert!(!r.success, "seed {seed}: counted a block that only fell through the region");
        assert!(r.steps.iter().all(|s| !s.success));
        // The block did leave the gripper and land: the script ran, only the check differs.
        let z = r.info.object_poses.iter().find(|(n, _)| n == "block").unwrap().1.translation.z;
        assert!((z - (TABLE_TOP + BLOCK_HALF)).abs() < 0.01, "seed {seed}: block at z {z}");
    }
}

#[test]
fn a_success_that_holds_after_the_gripper_action_counts() {
    for seed in 0..3 {
        let r = scripted(Goal::OnTheTable, seed);
        assert!(r.success, "seed {seed}: {:?} {}", r.info.failure, r.info.evaluation);
        assert_eq!(r.steps.len(), 5, "the episode ends at the release");
        assert!(r.steps[4].success && !r.steps[3].success);
        assert_eq!(r.info.failure, None);
    }
}

#[test]
fn a_success_that_holds_only_while_the_fingers_move_does_not_count() {
    let r = scripted(Goal::FingersMoving, 0);
    assert!(!r.success, "{:?}", r.steps);
    assert_eq!(r.steps.len(), 2);
    let r = scripted(Goal::FingersClosed, 0);
    assert!(r.success && r.steps.len() == 2, "closing finished but did not count: {:?}", r.steps);
}

/// Records the tool centre after every physics step of the arm.
struct ToolTrace(Vec<DVec3>);

impl StepHooks for ToolTrace {
    fn arm_step(&mut self, world: &World) {
        self.0.push(world.tcp_pose().translation);
    }
}

fn distance_to_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
    (p - (a + (b - a) * t)).length()
}

/// An empty table, or one with a fixed 8 cm cube standing in the middle of the way.
struct Reach {
    blocked: bool,
}

const REACH_FROM: [f64; 3] = [0.35, -0.18, TABLE_TOP + 0.15];
const REACH_TO: [f64; 3] = [0.35, 0.18, TABLE_TOP + 0.15];

impl Task for Reach {
    fn name(&self) -> &'static str {
        "reach"
    }
    fn description(&self) -> &'static str {
        "reach"
    }
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.01, -0.01], [0.01, 0.01])
    }
    fn yaw_range(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
    fn build(&self, scene: &mut SceneBuilder, _: &DPose3, _: usize, _: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        if self.blocked {
            let mid = (DVec3::from_array(REACH_FROM) + DVec3::from_array(REACH_TO)) / 2.0;
            let mut wall = ObjectSpec::cuboid(
                "wall",
                DVec3::splat(0.04),
                DPose3::from_parts(mid, DQuat::IDENTITY),
                1.0,
                [0.5, 0.5, 0.5, 1.0],
            );
            wall.kind = BodyKind::Fixed;
            wall.graspable = false;
            scene.add_object(wall);
        }
        let start = DPose3::from_parts(DVec3::from_array(REACH_FROM), harness::robot::top_down(0.0));
        Ok(Scene {
            checks: vec![Check::new("never", Condition::Custom { holds: |_| false })],
            demo: vec![DemoStep::new("start", Keyframe::planned(start, 1.0, false))],
            descriptions: vec!["reach".into()],
        })
    }
}

/// Moves to the start with the script's planned keyframe, then takes one policy action to
/// the goal; returns the tool trace of that action and its outcome.
fn reach(blocked: bool) -> (Vec<DVec3>, harness::Outcome) {
    let mut env = Env::new(Arc::new(Reach { blocked }), EnvConfig { render: false, ..Default::default() });
    env.reset(0, 0).unwrap();
    let start = env.episode().unwrap().demo[0].keyframe.clone();
    env.step_keyframe(&start).unwrap();
    let q = harness::robot::top_down(0.0);
    let action = Action::from_slice(&[REACH_TO[0], REACH_TO[1], REACH_TO[2], q.x, q.y, q.z, q.w, 1.0, 0.0]).unwrap();
    let mut trace = ToolTrace(Vec::new());
    let r = env.step_keyframe_with(&action.keyframe(), &mut trace).unwrap();
    (trace.0, r.info.report.unwrap().outcome)
}

#[test]
fn a_target_in_straight_line_is_reached_along_the_line() {
    let (trace, outcome) = reach(false);
    assert_eq!(outcome, harness::Outcome::Reached);
    assert!(trace.len() > 50, "{} steps", trace.len());
    let (a, b) = (DVec3::from_array(REACH_FROM), DVec3::from_array(REACH_TO));
    let worst = trace.iter().map(|p| distance_to_segment(*p, a, b)).fold(0.0, f64::max);
    assert!(worst < 0.001, "the tool left the segment by {:.1} mm", worst * 1e3);
    assert!((*trace.last().unwrap() - b).length() < 0.001);
}

#[test]
fn a_blocked_straight_line_is_planned_around() {
    let (trace, outcome) = reach(true);
    assert_eq!(outcome, harness::Outcome::Reached);
    let (a, b) = (DVec3::from_array(REACH_FROM), DVec3::from_array(REACH_TO));
    let worst = trace.iter().map(|p| distance_to_segment(*p, a, b)).fold(0.0, f64::max);
    assert!(worst > 0.04, "the tool stayed within {:.1} cm of the blocked line", worst * 100.0);
    assert!((*trace.last().unwrap() - b).length() < 0.001);
}

#[test]
fn malformed_actions_are_refused_with_the_element_named() {
    assert!(Action::from_slice(&[0.0; 8]).unwrap_err().contains("9 numbers"));
    let e = Action::from_slice(&[0.3, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, f64::NAN, 0.0]).unwrap_err();
    assert!(e.contains("gripper_open"), "{e}");
    let e = Action::from_slice(&[0.3, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]).unwrap_err();
    assert!(e.contains("quaternion"), "{e}");
    let a = Action::from_slice(&[0.3, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 0.7, 0.2]).unwrap();
    assert_eq!(a.quaternion_xyzw, [0.0, 0.0, 0.0, 1.0]);
    assert_eq!((a.gripper_open, a.ignore_collisions), (1.0, false));
    let mut env = Env::new(Arc::new(Reach { blocked: false }), EnvConfig { render: false, ..Default::default() });
    assert_eq!(env.step(&a).unwrap_err(), EnvError::NotReset);
}

#[test]
fn an_episode_is_truncated_at_its_step_limit_and_then_refuses_steps() {
    let config = EnvConfig { render: false, max_steps: Some(3), ..Default::default() };
    let mut env = Env::new(Arc::new(Reach { blocked: false }), config);
    env.reset(0, 0).unwrap();
    let start = env.episode().unwrap().demo[0].keyframe.clone();
    for i in 1..=3 {
        let r = env.step_keyframe(&start).unwrap();
        assert!(!r.terminated);
        assert_eq!(r.truncated, i == 3, "step {i}");
        assert_eq!(r.observation.step, i);
    }
    assert_eq!(env.step_keyframe(&start).unwrap_err(), EnvError::EpisodeOver);
    assert_eq!(env.info(None).failure, Some(Failure::StepLimit));
}

#[test]
fn a_planner_failure_terminates_the_episode() {
    let mut env = Env::new(Arc::new(Reach { blocked: false }), EnvConfig { render: false, ..Default::default() });
    env.reset(0, 0).unwrap();
    let q = harness::robot::top_down(0.0);
    // Tool centre 5 mm above the table: the fingers would be in it.
    let a = Action::from_slice(&[0.3, 0.2, TABLE_TOP + 0.005, q.x, q.y, q.z, q.w, 1.0, 0.0]).unwrap();
    let r = env.step(&a).unwrap();
    assert!(r.terminated && !r.truncated && r.reward == 0.0);
    assert_eq!(r.info.failure, Some(Failure::PlannerFailure), "{}", r.info.detail);
}

#[test]
fn reset_twice_with_one_seed_gives_identical_observations() {
    let task = tasks::by_name("close_jar").unwrap();
    let mut env = Env::new(task, EnvConfig { render: true, image_size: 64, ..Default::default() });
    let (a, ia) = env.reset(11, 3).unwrap();
    // Move things, then reset again.
    let first = env.episode().unwrap().demo[0].keyframe.clone();
    env.step_keyframe(&first).unwrap();
    let (b, ib) = env.reset(11, 3).unwrap();
    assert_eq!(a.images.len(), 4);
    assert_eq!(a, b);
    assert_eq!(ia, ib);
    let (c, _) = env.reset(13, 3).unwrap();
    assert_ne!(a.images[0].rgb, c.images[0].rgb, "another seed, another scene");
    assert_eq!(ia.variation, 3);
    assert!(!ia.descriptions.is_empty());
}

/// Evaluation stops at success; a demo plays its whole script, as RLBench records demos; both
/// agree on the verdict, and the demo's actions begin with the evaluation's. `kt run-demo`
/// plays the script as the recorder does.
#[test]
fn evaluation_demo_recording_and_run_demo_agree() {
    use harness::demo::{record_episode, DemoConfig, Split};
    let mut renderer = harness::render::Renderer::new(32, 32, 4).expect("a wgpu adapter (mesa-vulkan-drivers)");
    let config = DemoConfig { image_size: 32, dense_every: 24 };
    for (name, seed, variation) in
        [("close_jar", 5, 0), ("push_buttons", 7, 2), ("stack_blocks", 9, 1), ("open_drawer", 3, 2)]
    {
        let task = tasks::by_name(name).unwrap();
        let mut env = Env::new(task.clone(), EnvConfig { render: false, ..Default::default() });
        let record = run_episode(&mut env, 0, seed, variation, &mut ScriptedPolicy::default());
        let demo = record_episode(task.clone(), seed, variation, Split::Test, &config, &mut renderer).unwrap();
        let label = format!("{name} seed {seed} v{variation}");
        assert!(record.success, "{label}: {:?}", record.failure);
        assert_eq!(record.success, demo.success, "{label}");
        assert!(
            record.keyframes <= demo.actions.len() && demo.actions.len() == task_script_len(&task, seed, variation)
        );
        for (a, b) in record.actions.iter().zip(&demo.actions) {
            assert_eq!(a.position, b.position, "{label}");
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_kt"))
            .args(["run-demo", "--task", name, "--seed", &seed.to_string(), "--variation", &variation.to_string()])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.success(), demo.success, "{label}: {text}");
        assert_eq!(text.matches(" -> success").count() >= 1, demo.success, "{label}: {text}");
        assert_eq!(
            text.lines().filter(|l| l.starts_with("  ") && l.contains(" steps, plan ")).count(),
            demo.actions.len()
        );
    }
}

fn task_script_len(task: &Arc<dyn Task>, seed: u64, variation: usize) -> usize {
    harness::task::instantiate(task.as_ref(), seed, variation).unwrap().demo.len()
}

/// A 20 x 20 cm post, 0.8 m tall, anywhere in the workspace: taller than the gripper stands at
/// home. With `reach_into`, the one scripted keyframe puts the tool centre inside the post's
/// top, a move that may not touch task objects.
struct Post {
    reach_into: bool,
    goals_clear: bool,
}

const POST_HALF: [f64; 3] = [0.1, 0.1, 0.4];

impl Task for Post {
    fn name(&self) -> &'static str {
        "post"
    }
    fn description(&self) -> &'static str {
        "a post"
    }
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-POST_HALF[0], -POST_HALF[1]], [POST_HALF[0], POST_HALF[1]])
    }
    fn build(&self, scene: &mut SceneBuilder, t: &DPose3, _: usize, _: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let centre = *t * DVec3::new(0.0, 0.0, POST_HALF[2]);
        let mut post = ObjectSpec::cuboid(
            "post",
            DVec3::from_array(POST_HALF),
            DPose3::from_parts(centre, t.rotation),
            1.0,
            [0.5, 0.5, 0.5, 1.0],
        );
        post.kind = BodyKind::Fixed;
        post.graspable = false;
        scene.add_object(post);
        let inside = DPose3::from_parts(*t * DVec3::new(0.0, 0.0, 0.3), harness::robot::top_down(0.0));
        let demo = if self.reach_into {
            vec![DemoStep::new("into the post", Keyframe::planned(inside, 1.0, false))]
        } else {
            vec![]
        };
        Ok(Scene { checks: vec![], demo, descriptions: vec!["stand".into()] })
    }
    fn demo_goals_clear_of_objects(&self) -> bool {
        self.goals_clear
    }
}

#[test]
fn a_scene_built_into_the_arm_at_home_is_sampled_again() {
    let task = Post { reach_into: false, goals_clear: false };
    let mut resampled = 0;
    for seed in 0..40 {
        let inst = harness::task::instantiate(&task, seed, 0).unwrap();
        let home = inst.world.robot.home.clone();
        assert_eq!(inst.world.collision_at(&home, false), None, "seed {seed}: the arm at home is in the post");
        resampled += usize::from(inst.resamples > 0);
    }
    // The post covers the gripper's place at home in about a fifth of the placements.
    assert!(resampled >= 3, "only {resampled} of 40 seeds met the post at home");
}

#[test]
fn a_keyframe_inside_an_object_is_infeasible_only_for_a_task_that_asks_for_clear_goals() {
    for seed in 0..3 {
        let lenient = Post { reach_into: true, goals_clear: false };
        assert!(harness::task::instantiate(&lenient, seed, 0).is_ok(), "RLBench's check ignores the post");
        let strict = Post { reach_into: true, goals_clear: true };
        match harness::task::instantiate(&strict, seed, 0) {
            Err(TaskError::Infeasible { last, .. }) => {
                assert!(last.contains("into the post: no arm configuration clear of the task's objects"), "{last}")
            }
            Err(e) => panic!("seed {seed}: {e}"),
            Ok(_) => panic!("seed {seed}: a keyframe inside the post was accepted"),
        }
    }
}
