//! Inputs of the policy: the in-hand crop of a rendered scene, augmentation consistency, and
//! the self-supervised mask labels.

use harness::camera::rlbench_cameras;
use harness::math::{DPose3, DQuat, DVec3};
use harness::pointcloud::PointCloud;
use harness::render::Renderer;
use harness::voxel::{VoxelGrid, CH_OCCUPANCY, CH_OFFSET, SCENE_MAX, SCENE_MIN};
use policy::data::{crop_at, input_channels, mask_labels};
use policy::sampling::inhand_crop;
use policy::{KeyframeTransporterConfig, TrainingConfig, Transporter};
use rand::SeedableRng;

fn tiny() -> KeyframeTransporterConfig {
    KeyframeTransporterConfig::new(2, 16, 5, 0, 8, vec![8, 16])
}

#[test]
fn with_nothing_held_the_in_hand_crop_shows_the_gripper_alone() {
    let world = harness::scenarios::render_scene(0).unwrap();
    let mut renderer = Renderer::new(128, 128, 4).expect("a wgpu adapter (mesa-vulkan-drivers)");
    let images = renderer.render(&world, &rlbench_cameras(128, 128)).unwrap();
    let cloud = PointCloud::fuse(&images);
    for name in TrainingConfig::PRESETS {
        let config = TrainingConfig::preset(name).unwrap().model;
        let grid = VoxelGrid::from_points(&cloud, config.scene_res, SCENE_MIN, SCENE_MAX);
        crop_shows_the_gripper_alone(name, &config, &grid, &world.tcp_pose());
    }
}

fn crop_shows_the_gripper_alone(name: &str, config: &KeyframeTransporterConfig, grid: &VoxelGrid, tcp: &DPose3) {
    let crop = crop_at(config, grid, tcp);
    let q = config.crop_res;
    let n = q * q * q;
    let cell = config.cell(config.levels - 1);
    let c = (q as f64 - 1.0) / 2.0;
    let (mut inside, mut outside) = (0, 0);
    for x in 0..q {
        for y in 0..q {
            for z in 0..q {
                if crop[CH_OCCUPANCY * n + (x * q + y) * q + z] < 0.5 {
                    continue;
                }
                let p = [(x as f64 - c) * cell, (y as f64 - c) * cell, (z as f64 - c) * cell];
                // The 2F-85 in its tool frame: pads around the centre, body up to 14 cm behind.
                if p[0].abs() < 0.06 && p[1].abs() < 0.08 && p[2] > -0.17 && p[2] < 0.04 {
                    inside += 1;
                } else {
                    outside += 1;
                }
            }
        }
    }
    assert!(inside >= 10, "{name}: only {inside} gripper voxels in the crop");
    // Beyond the gripper the crop reaches only the wrist behind it.
    assert!(outside <= inside, "{name}: {outside} occupied voxels away from the gripper, {inside} on it");
}

fn normalized_dot(a: &[f32], b: &[f32]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| (*x as f64) * (*y as f64)).sum();
    let na: f64 = a.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    dot / (na * nb).max(1e-12)
}

#[test]
fn augmentation_keeps_the_crop_matching_the_scene_at_the_moved_action() {
    use rand::Rng;
    let config = KeyframeTransporterConfig::new(1, 32, 9, 1, 8, vec![8]);
    let t = Transporter::new(TrainingConfig::new(config.clone()), 0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let cell = config.cell(0);
    let res = config.scene_res;
    let n = res * res * res;
    let occupancy = |v: &[f32]| v[CH_OCCUPANCY * 729..(CH_OCCUPANCY + 1) * 729].to_vec();
    let offsets = |v: &[f32]| v[CH_OFFSET * 729..(CH_OFFSET + 3) * 729].to_vec();
    for trial in 0..5 {
        // Boxes clustered around the middle of the workspace, where the action is.
        let mut grid = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
        for _ in 0..6 {
            let lo: [usize; 3] = [0, 1, 2].map(|_| rng.random_range(12..18));
            let size: [usize; 3] = [0, 1, 2].map(|_| rng.random_range(1..4));
            for x in lo[0]..lo[0] + size[0] {
                for y in lo[1]..lo[1] + size[1] {
                    for z in lo[2]..lo[2] + size[2] {
                        let i = (x * res + y) * res + z;
                        grid.data[CH_OCCUPANCY * n + i] = 1.0;
                        // One offset vector per voxel, varying over the grid.
                        grid.data[(CH_OFFSET) * n + i] = 0.3;
                        grid.data[(CH_OFFSET + 1) * n + i] = 0.1 * (x as f32 - 15.0);
                        grid.data[(CH_OFFSET + 2) * n + i] = -0.2;
                    }
                }
            }
        }
        let action = DPose3::from_parts(
            DVec3::splat(0.5),
            DQuat::from_rotation_y(0.4 * trial as f64) * DQuat::from_rotation_z(0.3),
        );
        let crop = input_channels(&config, inhand_crop(&grid, &action, config.crop_res, cell), config.crop_res);
        let label = t.label_for(&action, [0.0; 3], true, false).unwrap();
        let scene = input_channels(&config, grid.data.clone(), res);
        let s =
            policy::TrainSample { scene, crop, proprio: [1.0, 1.0], label, action, mask_labels: None, keyframe: true };
        let a = t.augment(&s, [0.0; 3], &mut rng);
        assert_ne!(a.action, s.action);
        let mut moved = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
        // The augmented scene holds the input channels, the first ones of a grid.
        moved.data[..a.scene.len()].copy_from_slice(&a.scene);
        let at_action = inhand_crop(&moved, &a.action, config.crop_res, cell);
        let elsewhere = inhand_crop(
            &moved,
            &(DPose3::from_translation(DVec3::new(0.06, -0.05, 0.04)) * a.action),
            config.crop_res,
            cell,
        );
        let good = normalized_dot(&occupancy(&at_action), &occupancy(&a.crop));
        let bad = normalized_dot(&occupancy(&elsewhere), &occupancy(&a.crop));
        assert!(
            good > 0.75 && good > bad + 0.2,
            "trial {trial}: match {good:.2} at the moved action, {bad:.2} elsewhere"
        );
        // The offset vectors agree too: turned with the scene by g1 and with the crop by g2.
        let good = normalized_dot(&offsets(&at_action), &offsets(&a.crop));
        assert!(good > 0.75, "trial {trial}: offsets match {good:.2} at the moved action");
        assert_eq!(Some(a.label.clone()), t.label_for(&a.action, [0.0; 3], true, false));
    }
}

#[test]
fn mask_labels_mark_what_moves_with_the_gripper_and_what_stays() {
    let config = tiny();
    let res = config.scene_res;
    let n = res * res * res;
    // A world 1 m across: a static block, and a held block that moves with the tool.
    let fill = |grid: &mut VoxelGrid, lo: [usize; 3], hi: [usize; 3]| {
        for x in lo[0]..hi[0] {
            for y in lo[1]..hi[1] {
                for z in lo[2]..hi[2] {
                    grid.data[CH_OCCUPANCY * n + (x * res + y) * res + z] = 1.0;
                }
            }
        }
    };
    let cell = config.cell(1);
    let mut now = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
    let mut next = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
    // A static block in cells z 5..6, under the held block in cells 7..8 at t, which moves 3
    // cells along y by t+1, with the tool (at cell centres).
    fill(&mut now, [6, 6, 5], [9, 9, 7]);
    fill(&mut next, [6, 6, 5], [9, 9, 7]);
    fill(&mut now, [7, 7, 7], [9, 9, 9]);
    fill(&mut next, [7, 10, 7], [9, 12, 9]);
    let tool_now = DPose3::from_parts(DVec3::splat(7.5 * cell), DQuat::IDENTITY);
    let tool_next = DPose3::from_parts(DVec3::new(7.5 * cell, 10.5 * cell, 7.5 * cell), DQuat::IDENTITY);
    let labels = mask_labels(&config, (&now, &tool_now), (&next, &tool_next));
    let q = config.crop_res;
    let at = |x: usize, y: usize, z: usize| labels[(x * q + y) * q + z];
    // Crop centre (2, 2, 2) is cell 7: the held block. Crop z 0..1 are cells 5..6: the
    // static block, which the crop has left by t+1.
    assert_eq!(at(2, 2, 2), 1);
    assert_eq!(at(3, 3, 3), 1);
    assert_eq!(at(2, 2, 0), 0);
    assert_eq!(at(1, 1, 1), 0);
    // Nothing at either time: unknown.
    assert_eq!(at(0, 4, 4), -1);
    assert!(labels.iter().filter(|&&v| v == -1).count() > labels.len() / 2);
}

#[test]
fn a_flat_static_surface_under_a_gripper_moving_over_it_is_unknown() {
    let config = tiny();
    let res = config.scene_res;
    let n = res * res * res;
    let cell = config.cell(1);
    let mut now = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
    let mut next = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
    for grid in [&mut now, &mut next] {
        // A table top filling cell layer z = 6 of the whole world, at both times.
        for x in 0..res {
            for y in 0..res {
                grid.data[CH_OCCUPANCY * n + (x * res + y) * res + 6] = 1.0;
            }
        }
    }
    // A held block at the tool centre, carried 2 cells along y.
    now.data[CH_OCCUPANCY * n + (7 * res + 7) * res + 7] = 1.0;
    next.data[CH_OCCUPANCY * n + (7 * res + 9) * res + 7] = 1.0;
    let tool_now = DPose3::from_parts(DVec3::splat(7.5 * cell), DQuat::IDENTITY);
    let tool_next = DPose3::from_parts(DVec3::new(7.5 * cell, 9.5 * cell, 7.5 * cell), DQuat::IDENTITY);
    let labels = mask_labels(&config, (&now, &tool_now), (&next, &tool_next));
    let q = config.crop_res;
    // Crop z index 1 is the table's layer: in the gripper's frame at both times and in the
    // world's at both times, so it may be either (the paper's ambiguous case).
    for x in 0..q {
        for y in 0..q {
            assert_eq!(labels[(x * q + y) * q + 1], -1, "table cell ({x}, {y}) of the crop");
        }
    }
    assert_eq!(labels[(2 * q + 2) * q + 2], 1, "the held block");
}

#[test]
fn the_proprio_inputs_are_the_gripper_state_and_rlbench_time() {
    let world = harness::scenarios::render_scene(0).unwrap();
    let mut obs = harness::observation::capture(&world, None, &[], 0).unwrap();
    obs.gripper_open = true;
    assert_eq!(policy::data::proprio(&obs), [1.0, 1.0]);
    obs.gripper_open = false;
    obs.step = 12;
    assert_eq!(policy::data::proprio(&obs), [-1.0, 0.0]);
    obs.step = 24;
    assert_eq!(policy::data::proprio(&obs), [-1.0, -1.0]);
    // Past the protocol's 25 steps the time stays at its end.
    obs.step = 40;
    assert_eq!(policy::data::proprio(&obs), [-1.0, -1.0]);
}

#[test]
fn the_in_hand_crop_holds_the_offsets_in_the_gripper_frame() {
    let res = 16;
    let n = res * res * res;
    let mut grid = VoxelGrid::empty(res, [0.0; 3], [1.0; 3]);
    let cell = 1.0 / res as f64;
    // One occupied voxel whose points sit towards world +x.
    let v = [9usize, 7, 8];
    let i = (v[0] * res + v[1]) * res + v[2];
    grid.data[CH_OCCUPANCY * n + i] = 1.0;
    grid.data[CH_OFFSET * n + i] = 0.3;
    // The tool one voxel below it along world y, turned a quarter about world z: the gripper's
    // +x is world +y, so the voxel is the crop cell at gripper +x and world +x is gripper -y.
    let centre = |a: usize| (a as f64 + 0.5) * cell;
    let tool = DPose3::from_parts(
        DVec3::new(centre(v[0]), centre(v[1] - 1), centre(v[2])),
        DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
    );
    let q = 5;
    let crop = inhand_crop(&grid, &tool, q, cell);
    let q3 = q * q * q;
    let at = (3 * q + 2) * q + 2;
    assert!((crop[CH_OCCUPANCY * q3 + at] - 1.0).abs() < 1e-4, "the voxel is at gripper +x");
    let offset = [0, 1, 2].map(|a| crop[(CH_OFFSET + a) * q3 + at]);
    for (got, want) in offset.iter().zip([0.0, -0.3, 0.0]) {
        assert!((got - want).abs() < 1e-4, "offset {offset:?} in the gripper frame, expected [0, -0.3, 0]");
    }
}
