//! `kt bench world`: timings of the world's hot paths, printed as a table.

use crate::camera::CameraSpec;
use crate::execute::Motion;
use crate::math::{DPose3, DVec3};
use crate::scenarios;
use crate::world::{ObjectSpec, World, TABLE_TOP};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

pub struct BenchRow {
    pub name: String,
    pub value: String,
    pub detail: String,
}

/// Runs every world benchmark; `plans` sets how many seeds the planning benchmark uses.
pub fn world_benchmarks(
    plans: usize,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<BenchRow>, crate::error::LoadError> {
    let mut rows = Vec::new();
    let world = World::with_default_robot(0)?;
    let robot = &world.robot;
    let mut rng = ChaCha8Rng::seed_from_u64(1);

    progress("IK");
    let targets: Vec<DPose3> = (0..2000)
        .map(|_| {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-3.1..3.1)).collect();
            robot.tcp_pose(&q)
        })
        .collect();
    let t = Instant::now();
    let mut found = 0usize;
    for target in &targets {
        found += robot.ik(target, &robot.home).len();
    }
    let per = t.elapsed().as_secs_f64() / targets.len() as f64;
    rows.push(BenchRow {
        name: "IK, all solutions (analytic UR5)".into(),
        value: format!("{:.2} us/call", per * 1e6),
        detail: format!("{} poses, {:.2} solutions each", targets.len(), found as f64 / targets.len() as f64),
    });

    progress("collision checks");
    let wall = scenarios::wall_scene(0)?;
    let model = wall.robot_collision_model();
    let obstacles = wall.obstacles();
    let lower = wall.robot.arm.chain.lower(&wall.robot.model);
    let upper = wall.robot.arm.chain.upper(&wall.robot.model);
    let configs: Vec<Vec<f64>> =
        (0..5000).map(|_| (0..6).map(|i| rng.random_range(lower[i]..upper[i])).collect()).collect();
    let t = Instant::now();
    let mut free = 0;
    for q in &configs {
        if model.first_collision(&wall.robot.link_poses(q, wall.gripper_value()), &obstacles, false).is_none() {
            free += 1;
        }
    }
    let per = t.elapsed().as_secs_f64() / configs.len() as f64;
    rows.push(BenchRow {
        name: "collision check per configuration".into(),
        value: format!("{:.2} us", per * 1e6),
        detail: format!(
            "wall scene, {} obstacles, FK included, {:.0}% free",
            obstacles.len(),
            100.0 * free as f64 / configs.len() as f64
        ),
    });

    progress("planning");
    let (start, goal) = scenarios::wall_problem(&wall);
    let mut times = Vec::new();
    let mut solved = 0;
    let mut waypoints = 0;
    for seed in 0..plans as u64 {
        let t = Instant::now();
        let result = wall.plan_joint(&start, &[goal.clone()], false, seed);
        times.push(t.elapsed().as_secs_f64());
        if let Ok(path) = result {
            solved += 1;
            waypoints += path.len();
        }
    }
    let max = times.iter().copied().fold(0.0, f64::max);
    let plan = Timings::of(times);
    rows.push(BenchRow {
        name: "RRT-connect over the wall".into(),
        value: format!("{:.1} ms median", plan.median * 1e3),
        detail: format!(
            "{solved}/{plans} solved, max {:.1} ms, {:.1} waypoints after shortcutting",
            max * 1e3,
            waypoints as f64 / solved.max(1) as f64
        ),
    });
    let mut pose_times = Vec::new();
    for seed in 0..plans as u64 {
        let t = Instant::now();
        let _ = wall.plan_to(&scenarios::wall_goal_pose(), Motion::Planned, false, seed);
        pose_times.push(t.elapsed().as_secs_f64());
    }
    rows.push(BenchRow {
        name: "plan to the wall goal pose (all IK branches)".into(),
        value: format!("{:.1} ms median", Timings::of(pose_times).median * 1e3),
        detail: "IK, goal checks, direct move or RRT-connect".into(),
    });

    progress("physics");
    let mut world = World::with_default_robot(0)?;
    for i in 0..20 {
        let (x, y) = (0.05 + 0.1 * (i % 5) as f64, -0.2 + 0.1 * (i / 5) as f64);
        let pose = DPose3::from_translation(DVec3::new(x, y, TABLE_TOP + 0.0201));
        world.add_object(ObjectSpec::cuboid(&format!("box_{i}"), DVec3::splat(0.02), pose, 0.05, [0.2, 0.5, 0.8, 1.0]));
    }
    world.settle(240).ok();
    let n = 2400;
    let t = Instant::now();
    for _ in 0..n {
        world.step().ok();
    }
    let per = t.elapsed().as_secs_f64() / n as f64;
    rows.push(BenchRow {
        name: "physics step, 20 boxes resting on the table".into(),
        value: format!("{:.1} us", per * 1e6),
        detail: format!(
            "dt 1/{:.0} s, {:.0} steps/s, objects never sleep, robot links kinematic",
            1.0 / world.config.dt,
            1.0 / per
        ),
    });
    Ok(rows)
}

/// Median, minimum and mean of repeated timings (s): on a shared machine the mean follows
/// whatever else runs, the median and the minimum much less.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timings {
    pub median: f64,
    pub min: f64,
    pub mean: f64,
}

impl Timings {
    /// Of `samples`; all zero when there are none.
    pub fn of(mut samples: Vec<f64>) -> Self {
        if samples.is_empty() {
            return Self { median: 0.0, min: 0.0, mean: 0.0 };
        }
        samples.sort_by(f64::total_cmp);
        let mid = samples.len() / 2;
        let median = if samples.len() % 2 == 1 { samples[mid] } else { (samples[mid - 1] + samples[mid]) / 2.0 };
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        Self { median, min: samples[0], mean }
    }
}

/// The wall time of each of `repeats` calls of `f` (given the call's index), at least one.
pub fn repeat_times(repeats: usize, mut f: impl FnMut(usize)) -> Timings {
    Timings::of(
        (0..repeats.max(1))
            .map(|i| {
                let start = Instant::now();
                f(i);
                start.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// The process's peak resident set (Linux `VmHWM`), if the platform reports it.
pub fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

pub fn format_table(rows: &[BenchRow]) -> String {
    let w0 = rows.iter().map(|r| r.name.len()).max().unwrap_or(0).max(9);
    let w1 = rows.iter().map(|r| r.value.len()).max().unwrap_or(0).max(5);
    let mut out = format!("{:<w0$}  {:>w1$}  {}\n", "benchmark", "value", "detail");
    out += &format!("{}  {}  {}\n", "-".repeat(w0), "-".repeat(w1), "-".repeat(6));
    for r in rows {
        out += &format!("{:<w0$}  {:>w1$}  {}\n", r.name, r.value, r.detail);
    }
    out
}

/// `kt bench render`: four-view frames with readback, point fusion, voxelization.
pub fn render_benchmarks(size: u32, frames: usize) -> Result<Vec<BenchRow>, Box<dyn std::error::Error + Send + Sync>> {
    use crate::camera::rlbench_cameras;
    use crate::pointcloud::PointCloud;
    use crate::render::Renderer;
    use crate::voxel::{VoxelGrid, SCENE_MAX, SCENE_MIN};
    let mut world = scenarios::render_scene(0)?;
    let cameras = rlbench_cameras(size, size);
    let t = Instant::now();
    let mut renderer = Renderer::new(size, size, cameras.len() as u32)?;
    let init = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut images = renderer.render(&world, &cameras)?;
    let first = t.elapsed().as_secs_f64();
    let mut rows = vec![BenchRow {
        name: "renderer start, first frame".into(),
        value: format!("{:.0} ms, {:.0} ms", init * 1e3, first * 1e3),
        detail: renderer.adapter_name(),
    }];
    // Each frame after a physics step, as an episode renders; only the rendering is timed.
    let mut times = Vec::with_capacity(frames.max(1));
    let mut stages: [Vec<f64>; 3] = Default::default();
    for _ in 0..frames.max(1) {
        world.step()?;
        let t = Instant::now();
        images = renderer.render(&world, &cameras)?;
        times.push(t.elapsed().as_secs_f64());
        let s = renderer.last_frame_stages();
        for (list, d) in stages.iter_mut().zip([s.submit, s.wait, s.convert]) {
            list.push(d.as_secs_f64());
        }
    }
    let n = times.len();
    let frame = Timings::of(times);
    rows.push(BenchRow {
        name: format!("4-view {size}x{size} RGB-D frame, readback included"),
        value: format!("{:.2} ms", frame.median * 1e3),
        detail: format!(
            "median of {n} frames; min {:.2} ms, mean {:.2} ms; a physics step between frames, not timed",
            frame.min * 1e3,
            frame.mean * 1e3
        ),
    });
    for (list, (name, what)) in stages.into_iter().zip([
        ("submit", "poses and camera matrices written, the pass encoded and submitted"),
        ("wait", "drawing and the copies to the readback buffer (the CPU's work on a software adapter)"),
        ("convert", "the mapped readback into RGB8 and metric depth images"),
    ]) {
        let t = Timings::of(list);
        rows.push(BenchRow {
            name: format!("  frame stage: {name}"),
            value: format!("{:.2} ms", t.median * 1e3),
            detail: format!("median; mean {:.2} ms; {what}", t.mean * 1e3),
        });
    }
    // Several worlds in one frame (one pass, one readback), as a pool of environments could
    // share a renderer: the cost per world of the four views.
    for worlds_per_frame in [2usize, 4, 8] {
        let mut worlds = (0..worlds_per_frame as u64).map(scenarios::render_scene).collect::<Result<Vec<_>, _>>()?;
        let mut shared = Renderer::new(size, size, (cameras.len() * worlds_per_frame) as u32)?;
        fn frame_of<'a>(worlds: &'a [World], cameras: &'a [CameraSpec]) -> Vec<(&'a World, &'a [CameraSpec])> {
            worlds.iter().map(|w| (w, cameras)).collect()
        }
        shared.render_worlds(&frame_of(&worlds, &cameras))?;
        let mut times = Vec::new();
        for _ in 0..(frames / worlds_per_frame).max(3) {
            for w in &mut worlds {
                w.step()?;
            }
            let t = Instant::now();
            shared.render_worlds(&frame_of(&worlds, &cameras))?;
            times.push(t.elapsed().as_secs_f64());
        }
        let n = times.len();
        let frame = Timings::of(times);
        rows.push(BenchRow {
            name: format!("{worlds_per_frame} worlds x 4 views in one frame, per world"),
            value: format!("{:.2} ms", frame.median * 1e3 / worlds_per_frame as f64),
            detail: format!(
                "median of {n} frames of {:.2} ms; min {:.2} ms; one pass and one readback for {} views",
                frame.median * 1e3,
                frame.min * 1e3,
                cameras.len() * worlds_per_frame
            ),
        });
    }
    let t = Instant::now();
    let mut cloud = PointCloud::default();
    for _ in 0..frames {
        cloud = PointCloud::fuse(&images);
    }
    let per = t.elapsed().as_secs_f64() / frames as f64;
    rows.push(BenchRow {
        name: "fuse 4 views into a point cloud".into(),
        value: format!("{:.2} ms", per * 1e3),
        detail: format!("{} points", cloud.len()),
    });
    for res in [24usize, 48, 96, 100] {
        let t = Instant::now();
        let mut occupied = 0;
        for _ in 0..frames.min(50) {
            occupied = VoxelGrid::from_points(&cloud, res, SCENE_MIN, SCENE_MAX).occupied_count();
        }
        let per = t.elapsed().as_secs_f64() / frames.min(50) as f64;
        rows.push(BenchRow {
            name: format!("voxelize {res}^3"),
            value: format!("{:.2} ms", per * 1e3),
            detail: format!("{occupied} occupied voxels, 7 channels"),
        });
    }
    Ok(rows)
}

/// Steps, wall seconds and successes of the scripted oracle driven through [`crate::env::Env`]
/// on `episodes` test seeds of `task` (variation 0), as `kt eval` seeds them.
pub struct EnvRate {
    pub steps: usize,
    pub seconds: f64,
    pub successes: usize,
}

/// Times the episode loop itself: reset, then the scripted keyframes one `step` at a time,
/// with or without rendering the four cameras into every observation.
pub fn env_step_rate(
    task: std::sync::Arc<dyn crate::task::Task>,
    episodes: u64,
    render: bool,
    image_size: u32,
) -> Result<EnvRate, crate::env::EnvError> {
    use crate::env::{Env, EnvConfig};
    let mut env = Env::new(task, EnvConfig { render, image_size, ..Default::default() });
    if render {
        // The renderer's start-up is not a step.
        env.renderer()?;
    }
    let (mut steps, mut successes) = (0, 0);
    let t = Instant::now();
    for i in 0..episodes {
        let seed = crate::demo::Split::Test.episode_seed(0, i);
        env.reset(seed, 0)?;
        let demo: Vec<_> =
            env.episode().map(|e| e.demo.iter().map(|s| s.keyframe.clone()).collect()).unwrap_or_default();
        for k in &demo {
            let r = env.step_keyframe(k)?;
            steps += 1;
            if r.terminated || r.truncated {
                successes += (r.reward > 0.0) as usize;
                break;
            }
        }
    }
    Ok(EnvRate { steps, seconds: t.elapsed().as_secs_f64(), successes })
}

#[cfg(test)]
mod tests {
    use super::Timings;

    #[test]
    fn timings_take_the_middle_of_odd_and_even_counts_and_survive_none() {
        let odd = Timings::of(vec![5.0, 1.0, 3.0]);
        assert_eq!((odd.median, odd.min, odd.mean), (3.0, 1.0, 3.0));
        // Even: the mean of the two middle values, not either of them.
        let even = Timings::of(vec![4.0, 1.0, 2.0, 10.0]);
        assert_eq!((even.median, even.min, even.mean), (3.0, 1.0, 4.25));
        assert_eq!(Timings::of(vec![]), Timings { median: 0.0, min: 0.0, mean: 0.0 });
    }
}
