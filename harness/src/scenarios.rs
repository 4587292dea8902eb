//! Built-in scenes used by the command line, the tests and the benchmarks before any task
//! exists: a block to pick, and a wall to reach over.

use crate::error::LoadError;
use crate::execute::Keyframe;
use crate::math::{DPose3, DQuat, DVec3};
use crate::robot::top_down;
use crate::world::{BodyKind, ObjectId, ObjectSpec, World, TABLE_TOP};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub const BLOCK_HALF: f64 = 0.02;

/// A 4 cm, 50 g red block at a seeded place and yaw in front of the robot, settled.
pub fn pick_scene(seed: u64) -> Result<(World, ObjectId), LoadError> {
    let mut world = World::with_default_robot(seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x = rng.random_range(0.15..0.45);
    let y = rng.random_range(-0.2..0.2);
    let yaw = rng.random_range(-std::f64::consts::FRAC_PI_4..std::f64::consts::FRAC_PI_4);
    let pose = DPose3::from_parts(DVec3::new(x, y, TABLE_TOP + BLOCK_HALF), DQuat::from_rotation_z(yaw));
    let block =
        world.add_object(ObjectSpec::cuboid("block", DVec3::splat(BLOCK_HALF), pose, 0.05, [0.85, 0.1, 0.1, 1.0]));
    world.settle(10).map_err(|e| LoadError::new(std::path::Path::new("pick_scene"), "", e.0))?;
    Ok((world, block))
}

/// Yaw of a pose's x axis about world z, folded into [-pi/4, pi/4] (a box is symmetric under
/// quarter turns, and the gripper under half turns).
pub fn box_grasp_yaw(pose: &DPose3) -> f64 {
    let x = pose.rotation * DVec3::X;
    let yaw = x.y.atan2(x.x);
    let q = std::f64::consts::FRAC_PI_2;
    yaw - (yaw / q).round() * q
}

/// Above the block, down onto it, close, lift 20 cm.
pub fn pick_keyframes(world: &World, block: ObjectId) -> Vec<Keyframe> {
    let p = world.object_pose(block);
    let rot = top_down(box_grasp_yaw(&p));
    let at = |dz: f64| DPose3::from_parts(p.translation + DVec3::new(0.0, 0.0, dz), rot);
    vec![
        Keyframe::planned(at(0.12), 1.0, false),
        Keyframe::linear(at(0.005), 0.0, true),
        Keyframe::linear(at(0.20), 0.0, false),
    ]
}

/// The standard planning problem: a wall of five fixed boxes, 25 cm tall, across the table
/// between the start and the goal, so the arm has to reach over it.
pub fn wall_scene(seed: u64) -> Result<World, LoadError> {
    let mut world = World::with_default_robot(seed)?;
    for i in 0..5 {
        let y = -0.24 + 0.12 * i as f64;
        let half = DVec3::new(0.02, 0.06, 0.125);
        let pose = DPose3::from_translation(DVec3::new(0.30, y, TABLE_TOP + half.z));
        let mut spec = ObjectSpec::cuboid(&format!("wall_{i}"), half, pose, 1.0, [0.6, 0.45, 0.3, 1.0]);
        spec.kind = BodyKind::Fixed;
        spec.graspable = false;
        world.add_object(spec);
    }
    let start = wall_start_pose();
    if let Some(q) = world.robot.ik(&start, &world.robot.home.clone()).into_iter().next() {
        world.set_arm_configuration(&q);
    }
    Ok(world)
}

/// Tool pose before the wall, top-down, 10 cm above the table.
pub fn wall_start_pose() -> DPose3 {
    DPose3::from_parts(DVec3::new(0.12, 0.0, TABLE_TOP + 0.10), top_down(0.0))
}

/// Tool pose behind the wall.
pub fn wall_goal_pose() -> DPose3 {
    DPose3::from_parts(DVec3::new(0.48, 0.05, TABLE_TOP + 0.10), top_down(0.0))
}

/// The wall problem in joint space: the start configuration and the collision-free goal
/// configuration on the same IK branch (the closest one). The straight joint-space line
/// between them runs through the wall, so only a detour over it solves the problem.
pub fn wall_problem(world: &World) -> (Vec<f64>, Vec<f64>) {
    let start = world.arm_q().to_vec();
    let goal = world
        .robot
        .ik(&wall_goal_pose(), &start)
        .into_iter()
        .find(|q| world.collision_at(q, false).is_none())
        .expect("the wall goal has a collision-free IK solution");
    (start, goal)
}

/// The built-in scene `kt render` draws before tasks exist: the robot at home, the table, and
/// three coloured blocks.
pub fn render_scene(seed: u64) -> Result<World, LoadError> {
    let mut world = World::with_default_robot(seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let colors = [[0.85, 0.1, 0.1, 1.0], [0.1, 0.7, 0.2, 1.0], [0.15, 0.3, 0.9, 1.0]];
    for (i, rgba) in colors.into_iter().enumerate() {
        let x = 0.1 + 0.15 * i as f64 + rng.random_range(-0.03..0.03);
        let y = rng.random_range(-0.25..0.25);
        let yaw = rng.random_range(-1.0..1.0);
        let pose = DPose3::from_parts(DVec3::new(x, y, TABLE_TOP + BLOCK_HALF), DQuat::from_rotation_z(yaw));
        world.add_object(ObjectSpec::cuboid(&format!("block_{i}"), DVec3::splat(BLOCK_HALF), pose, 0.05, rgba));
    }
    world.settle(10).map_err(|e| LoadError::new(std::path::Path::new("render_scene"), "", e.0))?;
    Ok(world)
}
