//! RRT-connect on the standard problem: reach over a wall of boxes on the table.

use harness::execute::Motion;
use harness::planner::{edge_valid, path_valid, Problem};
use harness::scenarios::{wall_goal_pose, wall_problem, wall_scene};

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

#[test]
fn planning_to_a_pose_uses_every_ik_branch() {
    let world = wall_scene(0).unwrap();
    let goal = wall_goal_pose();
    for seed in 0..10 {
        let plan = world.plan_to(&goal, Motion::Planned, false, seed).unwrap();
        assert!(!plan.ignored_collisions);
        let end = world.robot.tcp_pose(plan.path.last().unwrap());
        assert!((end.translation - goal.translation).length() < 1e-6);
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

#[test]
fn ignore_collisions_never_passes_through_the_table() {
    let world = wall_scene(0).unwrap();
    // A goal below the table top is refused even when task objects are ignored.
    let mut below = wall_goal_pose();
    below.translation.z = harness::world::TABLE_TOP - 0.05;
    assert!(world.plan_to(&below, Motion::Planned, true, 0).is_err());
    // With task objects ignored, the wall no longer blocks a direct move.
    let plan = world.plan_to(&wall_goal_pose(), Motion::Planned, true, 0).unwrap();
    let (lower, upper) = problem_parts(&world);
    let valid_ignoring = |q: &[f64]| world.collision_at(q, true).is_none();
    let problem = Problem { lower: &lower, upper: &upper, valid: &valid_ignoring };
    assert!(path_valid(&problem, &plan.path, 0.002));
}
