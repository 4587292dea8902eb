//! The renderer against a ray-cast reference, the camera model's projection, and voxels.

use harness::camera::{raycast_depth, rlbench_cameras, CameraSpec};
use harness::math::{DPose3, DQuat, DVec3};
use harness::pointcloud::PointCloud;
use harness::render::{CameraImage, DepthReadback, Renderer};
use harness::robot::{top_down, Robot};
use harness::scenarios;
use harness::scene::SceneBuilder;
use harness::voxel::{VoxelGrid, CH_OCCUPANCY, CH_RGB, SCENE_MAX, SCENE_MIN};
use harness::world::{BodyKind, ObjectSpec, World, WorldConfig, TABLE_TOP};
use std::sync::Mutex;

/// One renderer for the whole file: device creation is the slow part.
static RENDERER: Mutex<Option<Renderer>> = Mutex::new(None);

fn render(world: &World, cams: &[CameraSpec]) -> Vec<CameraImage> {
    let mut guard = RENDERER.lock().unwrap_or_else(|e| e.into_inner());
    let r = guard.get_or_insert_with(|| Renderer::new(128, 128, 4).expect("a wgpu adapter (mesa-vulkan-drivers)"));
    r.render(world, cams).unwrap()
}

/// Fraction of non-silhouette pixels where rendered and ray-cast depth agree within 1 mm.
/// A pixel is on a silhouette when any 8-neighbour of it, in the reference, is 2 cm or more
/// nearer or farther.
fn agreement(img: &CameraImage, reference: &[f32]) -> (f64, usize) {
    let (w, h) = (img.width as i64, img.height as i64);
    let (mut good, mut total) = (0usize, 0usize);
    for v in 0..h {
        for u in 0..w {
            let d = reference[(v * w + u) as usize];
            let mut edge = false;
            for dv in -1..=1 {
                for du in -1..=1 {
                    let (x, y) = (u + du, v + dv);
                    if x >= 0 && y >= 0 && x < w && y < h && (reference[(y * w + x) as usize] - d).abs() >= 0.02 {
                        edge = true;
                    }
                }
            }
            if edge {
                continue;
            }
            total += 1;
            if (img.depth[(v * w + u) as usize] - d).abs() <= 0.001 {
                good += 1;
            }
        }
    }
    (good as f64 / total.max(1) as f64, total)
}

fn assert_depth_matches(world: &World, label: &str) {
    let cams = rlbench_cameras(128, 128);
    let images = render(world, &cams);
    for (img, cam) in images.iter().zip(&cams) {
        let reference = raycast_depth(world, cam);
        let (frac, n) = agreement(img, &reference);
        eprintln!("{label}, {}: {:.2}% of {n} non-silhouette pixels within 1 mm", cam.name, frac * 100.0);
        assert!(frac >= 0.99, "{label}, {}: only {:.2}% of {n} pixels within 1 mm", cam.name, frac * 100.0);
    }
}

#[test]
fn depth_matches_ray_casting_on_the_table_scene() {
    assert_depth_matches(&scenarios::render_scene(1).unwrap(), "table with blocks");
}

#[test]
fn depth_matches_ray_casting_with_the_robot_in_view() {
    let mut world = SceneBuilder::new(scenarios::render_scene(2).unwrap());
    // The arm reaching forward and low, in front of every fixed camera.
    let target = DPose3::from_parts(DVec3::new(0.35, -0.1, TABLE_TOP + 0.15), top_down(0.4));
    let q = world.robot.ik(&target, &world.robot.home.clone())[0].clone();
    world.set_arm_configuration(&q);
    assert_depth_matches(&world, "robot in view");
}

#[test]
fn depth_matches_ray_casting_with_the_wrist_camera_close_to_an_object() {
    let (world, block) = scenarios::pick_scene(5).unwrap();
    let mut world = SceneBuilder::new(world);
    let p = world.object_pose(block).translation;
    let target = DPose3::from_parts(p + DVec3::new(0.0, 0.0, 0.06), top_down(0.0));
    let q = world.robot.ik(&target, &world.robot.home.clone())[0].clone();
    world.set_arm_configuration(&q);
    assert_depth_matches(&world, "wrist close to a block");
    // The block fills a good part of the wrist image.
    let wrist = &render(&world, &rlbench_cameras(128, 128))[3];
    let near = wrist.depth.iter().filter(|&&d| d < 0.2).count();
    assert!(near > 1000, "only {near} wrist pixels nearer than 20 cm");
}

/// Depth read from the depth buffer and depth written into a second target by the shader
/// (the way for adapters that cannot copy a depth buffer): each matches ray casting, they give
/// the same colours, and pixels that hit nothing are `far` in both.
#[test]
fn both_depth_readbacks_match_ray_casting_and_each_other() {
    let mut world = SceneBuilder::new(scenarios::render_scene(3).unwrap());
    let target = DPose3::from_parts(DVec3::new(0.3, 0.1, TABLE_TOP + 0.2), top_down(-0.3));
    let q = world.robot.ik(&target, &world.robot.home.clone())[0].clone();
    world.set_arm_configuration(&q);
    let cams = rlbench_cameras(128, 128);
    let mut images = Vec::new();
    for readback in [DepthReadback::DepthBuffer, DepthReadback::ValueTarget] {
        let mut r = match Renderer::with_depth_readback(128, 128, 4, Some(readback)) {
            Ok(r) => r,
            // An adapter that cannot copy a depth buffer (wgpu's GL backend) refuses the first,
            // naming the other; the second is then what every other test here uses.
            Err(e) if readback == DepthReadback::DepthBuffer => {
                assert!(e.to_string().contains("ValueTarget"), "{e}");
                continue;
            }
            Err(e) => panic!("{e}"),
        };
        assert_eq!(r.depth_readback(), readback);
        let views = r.render(&world, &cams).unwrap();
        for (img, cam) in views.iter().zip(&cams) {
            let (frac, n) = agreement(img, &raycast_depth(&world, cam));
            assert!(frac >= 0.99, "{readback:?}, {}: only {:.2}% of {n} pixels within 1 mm", cam.name, frac * 100.0);
        }
        images.push(views);
    }
    if images.len() < 2 {
        return;
    }
    for (a, b) in images[0].iter().zip(&images[1]) {
        assert!(a.rgb == b.rgb, "{}: the colours differ between the readbacks", a.name);
        let far = a.far as f32;
        let misses: Vec<bool> = a.depth.iter().map(|&d| d == far).collect();
        assert_eq!(misses, b.depth.iter().map(|&d| d == far).collect::<Vec<_>>(), "{}: misses differ", a.name);
        let close = a.depth.iter().zip(&b.depth).filter(|(x, y)| (*x - *y).abs() <= 1e-4).count();
        assert!(close * 1000 >= a.depth.len() * 999, "{}: only {close} pixels agree within 0.1 mm", a.name);
    }
    // The front camera looks over the table's far edge: some of its pixels hit nothing.
    let front = images[0].iter().find(|i| i.name == "front").unwrap();
    assert!(front.depth.iter().any(|&d| d == front.far as f32), "no front pixel hits nothing");
}

/// A robot standing far from the table, so the scene bounds hold only the table and what is
/// placed on it.
fn empty_table() -> SceneBuilder {
    let mut robot = Robot::ur5_robotiq().unwrap();
    robot.base_pose = DPose3::from_translation(DVec3::new(-4.0, 3.0, 0.0));
    SceneBuilder::new(World::new(robot, WorldConfig::default(), 0))
}

fn green_box(world: &mut SceneBuilder, centre: DVec3, half: DVec3) {
    let mut spec =
        ObjectSpec::cuboid("green_box", half, DPose3::from_parts(centre, DQuat::IDENTITY), 0.1, [0.0, 1.0, 0.0, 1.0]);
    spec.kind = BodyKind::Fixed;
    world.add_object(spec);
}

#[test]
fn a_box_appears_where_the_camera_model_projects_it_in_its_colour() {
    let mut world = empty_table();
    let centre = DVec3::new(0.3, 0.1, TABLE_TOP + 0.05);
    green_box(&mut world, centre, DVec3::splat(0.05));
    let cams = rlbench_cameras(128, 128);
    let images = render(&world, &cams);
    for (img, cam) in images.iter().zip(&cams).take(3) {
        // The top-face centre, projected with the intrinsics and extrinsics the image carries.
        let top = centre + DVec3::new(0.0, 0.0, 0.05);
        let p = img.pose.inverse() * top;
        let k = img.intrinsics;
        let (u, v) = ((k.fx * p.x / p.z + k.cx) as usize, (k.fy * p.y / p.z + k.cy) as usize);
        let i = v * 128 + u;
        let rgb = &img.rgb[3 * i..3 * i + 3];
        assert!(rgb[1] > 100 && rgb[0] < 30 && rgb[2] < 30, "{}: pixel ({u},{v}) is {rgb:?}", cam.name);
        assert!((img.depth[i] as f64 - p.z).abs() < 0.01, "{}: depth {} vs {}", cam.name, img.depth[i], p.z);
        // And nothing green far from it.
        let green_far = (0..128 * 128).filter(|&j| {
            let (x, y) = ((j % 128) as i64, (j / 128) as i64);
            let c = &img.rgb[3 * j..3 * j + 3];
            c[1] > 100 && c[0] < 30 && ((x - u as i64).abs() > 30 || (y - v as i64).abs() > 30)
        });
        assert_eq!(green_far.count(), 0, "{}: green pixels away from the box", cam.name);
    }
}

fn scene_grid(world: &World, res: usize) -> VoxelGrid {
    let images = render(world, &rlbench_cameras(128, 128));
    VoxelGrid::from_points(&PointCloud::fuse(&images), res, SCENE_MIN, SCENE_MAX)
}

/// The first voxel layer wholly above the table top.
fn above_table(grid: &VoxelGrid) -> usize {
    let s = grid.voxel_size()[2];
    ((TABLE_TOP as f32 - grid.min[2]) / s).floor() as usize + 2
}

#[test]
fn voxelizing_a_known_box_fills_exactly_its_voxels() {
    let mut world = empty_table();
    let (centre, half) = (DVec3::new(0.25, -0.1, TABLE_TOP + 0.06), DVec3::new(0.05, 0.08, 0.06));
    green_box(&mut world, centre, half);
    let grid = scene_grid(&world, 100);
    let s = grid.voxel_size();
    let lo = [centre.x - half.x, centre.y - half.y, centre.z - half.z];
    let hi = [centre.x + half.x, centre.y + half.y, centre.z + half.z];
    let mut top_cells = 0;
    for ix in 0..100 {
        for iy in 0..100 {
            for iz in above_table(&grid)..100 {
                let c = [ix, iy, iz];
                let c_lo = [0, 1, 2].map(|a| grid.min[a] as f64 + c[a] as f64 * s[a] as f64);
                let c_hi = [0, 1, 2].map(|a| c_lo[a] + s[a] as f64);
                let touches_box = (0..3).all(|a| c_hi[a] > lo[a] - 1e-6 && c_lo[a] < hi[a] + 1e-6);
                if grid.occupied(ix, iy, iz) {
                    assert!(touches_box, "voxel {c:?} is occupied outside the box");
                    let [r, g, b] = [0, 1, 2].map(|k| grid.get(CH_RGB + k, ix, iy, iz));
                    assert!(g > r + 0.3 && g > b + 0.3, "voxel {c:?} is not green: {:?}", [r, g, b]);
                }
                // Voxels inside the top face (one voxel in from its edges) are all seen.
                let inside_top = (0..2).all(|a| c_lo[a] > lo[a] + s[a] as f64 && c_hi[a] < hi[a] - s[a] as f64)
                    && c_lo[2] <= hi[2]
                    && c_hi[2] > hi[2];
                if inside_top {
                    top_cells += 1;
                    assert!(grid.occupied(ix, iy, iz), "top-face voxel {c:?} is empty");
                }
            }
        }
    }
    assert!(top_cells > 50, "only {top_cells} top-face voxels checked");
}

#[test]
fn an_empty_table_gives_an_empty_grid_above_it() {
    let world = empty_table();
    for res in [24, 48, 100] {
        let grid = scene_grid(&world, res);
        let first = above_table(&grid);
        for ix in 0..res {
            for iy in 0..res {
                for iz in first..res {
                    assert_eq!(grid.get(CH_OCCUPANCY, ix, iy, iz), 0.0, "res {res}: voxel {:?} occupied", [ix, iy, iz]);
                }
            }
        }
        assert!(grid.occupied_count() > 0, "res {res}: the table top itself should be seen");
    }
}

#[test]
fn hundreds_of_parts_keep_their_own_poses_and_colours_across_batches() {
    // The renderer binds the parts' poses 128 at a time: 300 boxes span three such batches
    // (after the table and the robot's visuals).
    let mut world = empty_table();
    let (rows, cols) = (15, 20);
    let centre_of =
        |i: usize| DVec3::new(0.05 + 0.03 * (i / cols) as f64, -0.3 + 0.03 * (i % cols) as f64, TABLE_TOP + 0.01);
    for i in 0..rows * cols {
        // Each box's colour encodes its index, so a box drawn with another's pose or colour shows.
        let rgba = [(i % 7) as f32 / 6.0, 1.0 - (i % 5) as f32 / 4.0, (i / 7 % 3) as f32 / 2.0, 1.0];
        let mut spec = ObjectSpec::cuboid(
            &format!("box_{i}"),
            DVec3::splat(0.01),
            DPose3::from_translation(centre_of(i)),
            0.01,
            rgba,
        );
        spec.kind = BodyKind::Fixed;
        world.add_object(spec);
    }
    assert_depth_matches(&world, "300 boxes");
    let cams = rlbench_cameras(128, 128);
    let front = &render(&world, &cams)[0];
    let mut checked = 0;
    for i in [0, 131, 150, 260, rows * cols - 1] {
        let top = centre_of(i) + DVec3::new(0.0, 0.0, 0.01);
        let p = front.pose.inverse() * top;
        let k = front.intrinsics;
        let (u, v) = ((k.fx * p.x / p.z + k.cx) as usize, (k.fy * p.y / p.z + k.cy) as usize);
        let px = &front.rgb[3 * (v * 128 + u)..3 * (v * 128 + u) + 3];
        let want = [(i % 7) as f32 / 6.0, 1.0 - (i % 5) as f32 / 4.0, (i / 7 % 3) as f32 / 2.0];
        // Shading scales the colour by 0.35 to 1: compare hue, not brightness.
        let brightest = px.iter().copied().max().unwrap().max(1) as f32;
        let peak = want.iter().copied().fold(0.0, f32::max);
        for c in 0..3 {
            let got = px[c] as f32 / brightest;
            assert!((got - want[c] / peak).abs() < 0.12, "box {i} at ({u},{v}) is {px:?}, its colour is {want:?}");
        }
        checked += 1;
    }
    assert_eq!(checked, 5);
}

#[test]
fn several_worlds_in_one_frame_give_each_world_its_own_images() {
    // Two scenes with their blocks in different places, and the wrist camera seeing the robot.
    let a = scenarios::render_scene(0).unwrap();
    let mut b = SceneBuilder::new(scenarios::render_scene(1).unwrap());
    let mut moved = b.arm_q().to_vec();
    moved[0] += 0.4;
    moved[2] -= 0.3;
    b.set_arm_configuration(&moved);
    let b = b.finish();
    let cams = rlbench_cameras(128, 128);
    let alone_a = render(&a, &cams);
    let alone_b = render(&b, &cams);
    assert_ne!(alone_a[0].rgb, alone_b[0].rgb, "the two scenes must differ for this test to mean anything");

    // Three frames' worth of slots, and a world given twice: each copy in its own slots.
    let mut shared = Renderer::new(128, 128, 12).expect("a wgpu adapter (mesa-vulkan-drivers)");
    for order in [[&a, &b, &a], [&b, &a, &b]] {
        let frame: Vec<(&World, &[CameraSpec])> = order.iter().map(|w| (*w, cams.as_slice())).collect();
        let images = shared.render_worlds(&frame).unwrap();
        assert_eq!(images.len(), 3);
        for (world, views) in order.iter().zip(&images) {
            let alone = if std::ptr::eq(*world, &a) { &alone_a } else { &alone_b };
            assert_eq!(views.len(), cams.len());
            for (got, want) in views.iter().zip(alone.iter()) {
                assert_eq!(got.name, want.name);
                assert_eq!(got.pose, want.pose, "{}", got.name);
                // The same triangles at another atlas offset: interpolated shading may round a
                // channel to the next level on a few pixels, nothing more.
                let rgb_off: Vec<i32> = got
                    .rgb
                    .iter()
                    .zip(&want.rgb)
                    .map(|(x, y)| (*x as i32 - *y as i32).abs())
                    .filter(|d| *d > 0)
                    .collect();
                assert!(
                    rgb_off.iter().all(|d| *d <= 1) && rgb_off.len() * 1000 <= got.rgb.len(),
                    "{}: {} rgb values differ from its own frame, by up to {:?}",
                    got.name,
                    rgb_off.len(),
                    rgb_off.iter().max()
                );
                let depth_off = got.depth.iter().zip(&want.depth).filter(|(x, y)| (**x - **y).abs() > 1e-4).count();
                assert_eq!(depth_off, 0, "{}: depth values that differ from its own frame", got.name);
            }
        }
    }

    // A world with no cameras takes no slots; the next world's images are still its own.
    let none: &[CameraSpec] = &[];
    let images = shared.render_worlds(&[(&a, none), (&b, cams.as_slice())]).unwrap();
    assert!(images[0].is_empty());
    assert_eq!(images[1][3].depth, alone_b[3].depth);
    assert!(shared.render_worlds(&[]).unwrap().is_empty());

    // More cameras than slots is refused, naming both counts.
    let frame: Vec<(&World, &[CameraSpec])> = (0..4).map(|_| (&a, cams.as_slice())).collect();
    let err = shared.render_worlds(&frame).unwrap_err().to_string();
    assert!(err.contains("16 cameras") && err.contains("12 slots"), "{err}");
}
