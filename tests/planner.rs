//! RRT-connect on the standard problem: reach over a wall of boxes on the table.

use harness::execute::{Motion, PlanFailure};
use harness::math::{DPose3, DVec3};
use harness::planner::{edge_valid, path_valid, Problem};
use harness::scenarios::{wall_goal_pose, wall_problem, wall_scene, wall_start_pose};
use harness::scene::SceneBuilder;
use harness::world::{BodyKind, ObjectSpec, World, TABLE_TOP};

fn problem_parts(world: &harness::World) -> (Vec<f64>, Vec<f64>) {
    (world.robot.arm.chain.lower(&world.robot.model), world.robot.arm.chain.upper(&world.robot.model))
}

#[test]
fn the_wall_problem_needs_a_detour() {
    let world = wall_scene(0).unwrap();
    let (start, goal) = wall_problem(&world);
    assert!(world.collision_at(&start, false).is_none(), "start collides: {:?}", world.collision_at(&start, false));
    let (lower, upper) = problem_parts(&world);
    let valid = |q: &[f64]| world.collision_at(q, false).is_none();
    let problem = Problem { lower: &lower, upper: &upper, valid: &valid };
    assert!(!edge_valid(&problem, &start, &goal, 0.01), "a straight joint-space move already clears the wall");
}

#[test]
fn rrt_connect_reaches_over_the_wall() {
    let world = wall_scene(0).unwrap();
    let (start, goal) = wall_problem(&world);
    let (lower, upper) = problem_parts(&world);
    let valid = |q: &[f64]| world.collision_at(q, false).is_none();
    let problem = Problem { lower: &lower, upper: &upper, valid: &valid };
    let mut solved = 0;
    for seed in 0..100 {
        let Ok(path) = world.plan_joint(&start, &[goal.clone()], false, seed) else { continue };
        assert!(path.len() > 2, "seed {seed}: a straight path cannot clear the wall");
        // Re-check densely: 5x finer than the planner's own edge resolution (0.01 rad).
        assert!(path_valid(&problem, &path, 0.002), "seed {seed}: the path collides");
        assert_eq!(path.first().unwrap(), &start);
        assert_eq!(path.last().unwrap(), &goal);
        solved += 1;
    }
    assert!(solved >= 99, "solved {solved} of 100");
}

/// The start configuration of the wall problem, without the wall.
fn open_scene_start(world: &World) -> Vec<f64> {
    world.robot.ik(&wall_start_pose(), &world.robot.home).into_iter().next().expect("the start pose has an IK solution")
}

/// The wall goal pose has four IK solutions inside the joint limits: two hit the table, and of
/// the two free ones the planner takes the one on the start's branch (elbow sign, wrist flip).
/// A box that only that configuration's upper arm touches leaves the other branch, reached
/// with the shoulder turned about half a turn, as the only collision-free way to the pose.
#[test]
fn planning_to_a_pose_falls_back_to_another_ik_branch() {
    let goal = wall_goal_pose();
    let plain = World::with_default_robot(0).unwrap();
    let start = open_scene_start(&plain);
    let solutions = plain.robot.ik(&goal, &start);
    let free: Vec<&Vec<f64>> = solutions.iter().filter(|q| plain.collision_at(q, false).is_none()).collect();
    assert_eq!(free.len(), 2, "free IK solutions of the wall goal: {free:?}");
    let (first, other) = (free[0], free[1]);
    assert!(plain.robot.same_branch(first, &start) && !plain.robot.same_branch(other, &start));

    let mut builder = SceneBuilder::new(World::with_default_robot(0).unwrap());
    let mut blocker = ObjectSpec::cuboid(
        "blocker",
        DVec3::splat(0.04),
        DPose3::from_translation(DVec3::new(-0.10, 0.10, 1.0)),
        1.0,
        [0.2, 0.2, 0.8, 1.0],
    );
    blocker.kind = BodyKind::Fixed;
    blocker.graspable = false;
    builder.add_object(blocker);
    builder.set_arm_configuration(&start);
    let world = builder.finish();
    assert_eq!(world.collision_at(&start, false), None);
    let why = world.collision_at(first, false).expect("the blocker stops the start's branch");
    assert!(why.contains("blocker"), "{why}");
    assert_eq!(world.collision_at(other, false), None, "the blocker must leave the other branch free");

    let (lower, upper) = problem_parts(&world);
    let valid = |q: &[f64]| world.collision_at(q, false).is_none();
    let problem = Problem { lower: &lower, upper: &upper, valid: &valid };
    for seed in 0..10 {
        // Unblocked, the planner stays on the start's branch...
        let plan = plain.plan_to(&goal, Motion::Planned, false, seed).unwrap();
        assert_eq!(plan.path.last().unwrap(), first, "seed {seed}: unblocked, the start's branch is taken");
        // ...blocked, it reaches the same pose on the other branch, without ignoring the
        // blocker (which the fallback ignoring task objects would do).
        let plan = world.plan_to(&goal, Motion::Planned, false, seed).unwrap();
        assert!(!plan.ignored_collisions, "seed {seed}: reached only by ignoring the blocker");
        assert_eq!(plan.ik_solutions, solutions.len());
        let end = plan.path.last().unwrap();
        assert_eq!(end, other, "seed {seed}: the path ends on another IK solution");
        let reached = world.robot.tcp_pose(end);
        assert!((reached.translation - goal.translation).length() < 1e-6, "seed {seed}");
        assert!(harness::math::rotation_angle_between(reached.rotation, goal.rotation) < 1e-6, "seed {seed}");
        assert_eq!(plan.path.first().unwrap(), &start);
        assert!(path_valid(&problem, &plan.path, 0.002), "seed {seed}: the path collides");
    }
}

#[test]
fn the_same_seed_gives_the_same_path() {
    let world = wall_scene(3).unwrap();
    let (start, goal) = wall_problem(&world);
    let run = |seed| world.plan_joint(&start, &[goal.clone()], false, seed).unwrap();
    assert_eq!(run(17), run(17));
    assert_ne!(run(17), run(18), "different seeds should explore differently");
}

/// Under ignore_collisions task objects are skipped but the table is not. The tool centre lies
/// midway along the 40 mm finger pads, so a tool centre 1 cm above the table top is inside the
/// workspace box (whose floor is the table top) yet puts the pads 1 cm into the table: only the
/// table rule can refuse it. With the table rule off (`ignore_collisions_skips_table`, RLBench's
/// behaviour) the same problem is solved, and a goal 3 cm up is solved with it on.
#[test]
fn ignore_collisions_never_passes_through_the_table() {
    let mut world = wall_scene(0).unwrap();
    let at = |dz: f64| {
        let mut p = wall_goal_pose();
        p.translation.z = TABLE_TOP + dz;
        p
    };
    let (into, above) = (at(0.01), at(0.03));
    assert!(world.config.workspace.contains(into.translation));
    let (lower, upper) = problem_parts(&world);
    let reaches = |plan: &harness::execute::Plan, pose: &DPose3| {
        (world.robot.tcp_pose(plan.path.last().unwrap()).translation - pose.translation).length() < 1e-6
    };
    for motion in [Motion::Planned, Motion::Linear] {
        match world.plan_to(&into, motion, true, 0) {
            Err(PlanFailure::Planner(why)) => assert!(why.contains("hits the table"), "{motion:?}: {why}"),
            other => panic!("{motion:?}: pads into the table: {other:?}"),
        }
        // With task objects ignored, the wall no longer blocks a move to just above the table.
        let plan = world.plan_to(&above, motion, true, 0).unwrap_or_else(|e| panic!("{motion:?}: {e:?}"));
        assert!(reaches(&plan, &above), "{motion:?}");
        let valid_ignoring = |q: &[f64]| world.collision_at(q, true).is_none();
        let problem = Problem { lower: &lower, upper: &upper, valid: &valid_ignoring };
        assert!(path_valid(&problem, &plan.path, 0.002), "{motion:?}: the path collides");
    }
    // The table was the only obstacle: without the table rule the same goal is reached.
    world.config.ignore_collisions_skips_table = true;
    for motion in [Motion::Planned, Motion::Linear] {
        let plan = world.plan_to(&into, motion, true, 0).unwrap_or_else(|e| panic!("{motion:?}: {e:?}"));
        assert!(reaches(&plan, &into), "{motion:?}");
    }
    // Below the table top is the workspace rule's, table rule or not.
    let below = at(-0.05);
    assert_eq!(world.plan_to(&below, Motion::Planned, true, 0), Err(PlanFailure::OutsideWorkspace));
}
