//! Pick-and-lift with the real planner, physics and gripper.

use harness::scenarios::{pick_keyframes, pick_scene, BLOCK_HALF};
use harness::world::TABLE_TOP;
use harness::{Outcome, StepControl};

fn block_bottom(world: &harness::World, block: usize) -> f64 {
    world.object_pose(block).translation.z - BLOCK_HALF - TABLE_TOP
}

#[test]
fn pick_lift_and_drop() {
    for seed in 0..10 {
        let (mut world, block) = pick_scene(seed).unwrap();
        assert!(block_bottom(&world, block).abs() < 0.002, "seed {seed}: block not resting on the table");
        let keyframes = pick_keyframes(&world, block);
        for (i, kf) in keyframes.iter().enumerate() {
            let report = world.execute_keyframe(kf, &mut |_| StepControl::Continue);
            assert_eq!(report.outcome, Outcome::Reached, "seed {seed} keyframe {i}: {}", report.detail);
            if i == 1 {
                assert_eq!(
                    report.attached,
                    vec!["block".to_string()],
                    "seed {seed}: the grasp did not attach the block"
                );
            }
        }
        let lifted = block_bottom(&world, block);
        assert!(world.held_objects().contains(&block));
        assert!(lifted >= 0.10, "seed {seed}: block only {lifted:.3} m above the table");
        // The gripper stopped on the block: the pads are a block width apart, less the few
        // millimetres they press in.
        let gap = 2.0 * (world.robot.closed_value - world.gripper_value());
        let width = 2.0 * BLOCK_HALF;
        assert!(gap > width - 0.008 && gap < width + 0.001, "seed {seed}: pads {gap:.4} m apart on a 4 cm block");

        world.open_gripper(&mut |_| {}).unwrap();
        assert!(world.held_objects().is_empty());
        world.settle(240).unwrap();
        let after = block_bottom(&world, block);
        assert!(after.abs() < 0.005, "seed {seed}: released block rests {after:.3} m above the table");
    }
}

#[test]
fn closing_on_nothing_stops_at_the_requested_fraction() {
    let (mut world, _) = pick_scene(0).unwrap();
    let report = world.close_gripper(0.5, &mut |_| {}).unwrap();
    assert_eq!(report.closed, Some(harness::gripper::CloseStop::Limit));
    assert!(report.attached.is_empty());
    assert!((world.gripper_open_fraction() - 0.5).abs() < 1e-9);
    world.open_gripper(&mut |_| {}).unwrap();
    assert!((world.gripper_open_fraction() - 1.0).abs() < 1e-9);
}

#[test]
fn a_block_outside_the_pads_is_not_grasped() {
    let (mut world, block) = pick_scene(1).unwrap();
    let mut keyframes = pick_keyframes(&world, block);
    // Grasp 6 cm beside the block: the fingers close on air.
    for kf in keyframes.iter_mut() {
        kf.pose.translation.x += 0.06;
        kf.pose.translation.y += 0.06;
    }
    for kf in &keyframes {
        let report = world.execute_keyframe(kf, &mut |_| StepControl::Continue);
        assert_eq!(report.outcome, Outcome::Reached, "{}", report.detail);
    }
    assert!(world.held_objects().is_empty());
    assert!(block_bottom(&world, block).abs() < 0.005);
}

#[test]
fn the_same_seed_gives_the_same_episode() {
    let run = |seed| {
        let (mut world, block) = pick_scene(seed).unwrap();
        for kf in pick_keyframes(&world, block) {
            world.execute_keyframe(&kf, &mut |_| StepControl::Continue);
        }
        world.open_gripper(&mut |_| {}).unwrap();
        world.settle(60).unwrap();
        let p = world.object_pose(block);
        (p.translation.to_array(), p.rotation.to_array(), world.arm_q().to_vec())
    };
    assert_eq!(run(4), run(4));
}

#[test]
fn targets_outside_the_workspace_and_unreachable_ones_are_told_apart() {
    let (mut world, block) = pick_scene(0).unwrap();
    let mut kf = pick_keyframes(&world, block)[0].clone();
    kf.pose.translation.x = 2.0;
    let r = world.execute_keyframe(&kf, &mut |_| StepControl::Continue);
    assert_eq!(r.outcome, Outcome::OutsideWorkspace);
    // Inside the sanity box but beyond the UR5's reach.
    kf.pose.translation = harness::math::DVec3::new(0.74, 0.69, TABLE_TOP + 0.01);
    let r = world.execute_keyframe(&kf, &mut |_| StepControl::Continue);
    assert_eq!(r.outcome, Outcome::NoIkSolution, "{}", r.detail);
}

#[test]
fn a_target_that_would_put_the_fingers_in_the_table_is_a_planner_failure() {
    let (mut world, block) = pick_scene(0).unwrap();
    let mut kf = pick_keyframes(&world, block)[0].clone();
    kf.pose.translation = harness::math::DVec3::new(0.2, 0.25, TABLE_TOP + 0.005);
    let r = world.execute_keyframe(&kf, &mut |_| StepControl::Continue);
    assert_eq!(r.outcome, Outcome::PlannerFailure, "{}", r.detail);
    assert!(r.detail.contains("table"), "{}", r.detail);
}

#[test]
fn a_monitor_can_stop_a_motion() {
    let (mut world, block) = pick_scene(2).unwrap();
    let kf = pick_keyframes(&world, block)[0].clone();
    let mut seen = 0;
    let r = world.execute_keyframe(&kf, &mut |_| {
        seen += 1;
        if seen == 10 {
            StepControl::Stop
        } else {
            StepControl::Continue
        }
    });
    assert_eq!(r.outcome, Outcome::Stopped);
    assert_eq!(r.steps, 10);
}

#[test]
fn an_object_off_the_table_stays_on_the_floor_far_from_it() {
    // Knocked off the table, a bottle on its side rolls on (rapier has no rolling resistance):
    // metres from the table it must still lie on the floor, not fall past its edge until the
    // run-away check ends the episode as a physics instability.
    use harness::math::{DPose3, DVec3};
    use harness::world::{ObjectSpec, World};
    let mut scene = harness::scene::SceneBuilder::new(World::with_default_robot(0).unwrap());
    let half = DVec3::splat(0.02);
    let spots = [DVec3::new(1.5, 0.0, 0.3), DVec3::new(20.0, 0.0, 0.3), DVec3::new(-3.0, -60.0, 0.3)];
    let ids: Vec<_> = spots
        .iter()
        .enumerate()
        .map(|(i, p)| {
            scene.add_object(ObjectSpec::cuboid(&format!("box_{i}"), half, DPose3::from_translation(*p), 0.1, [1.0; 4]))
        })
        .collect();
    let mut world = scene.finish();
    // Falling from 0.3 m takes 0.25 s; off a floor's edge the fall reaches 25 m/s in 2.6 s.
    while world.time() < 4.0 {
        world.step().unwrap_or_else(|e| panic!("at {:.2} s: {e}", world.time()));
    }
    for (id, p) in ids.iter().zip(spots) {
        let at = world.object_pose(*id).translation;
        assert!((at.z - half.z).abs() < 0.003, "the box dropped at {p:?} is at {at:?}, not resting on the floor");
        assert!((at.x - p.x).abs() < 0.01 && (at.y - p.y).abs() < 0.01, "the box dropped at {p:?} moved to {at:?}");
    }
}
