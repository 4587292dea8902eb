//! sweep_to_dustpan_of_size: sweep the five bits of dirt into the named dustpan with the broom.
//!
//! **The task.** A broom leans on a heavy holder block; five 1 cm cubes of dirt lie on the
//! table, and two dustpans (drawn only: RLBench's are not respondable) lie on either side of
//! them, a tall one towards -y and a short one towards +y. The robot grasps the broom's handle
//! from above, moves the broom so its head lies beyond the dirt, and sweeps it across the table,
//! the head 4 mm above it, pushing the dirt into the dustpan. RLBench's 2 variations name the
//! dustpan: 0 tall, 1 short. For the short one the head is carried over the dirt first.
//!
//! **Randomized.** The task pose only (yaw +-180 deg, RLBench's default); everything else is
//! fixed in the task frame.
//!
//! **Success.** All five cubes overlap the named dustpan's success box on the table (RLBench's
//! `success_tall`: x in [-0.125, 0.125], y in [-0.35, -0.20], 5 cm tall; `success_short` is not
//! in the spec and is estimated from that dustpan's footprint the same way). RLBench asks nothing
//! else: the broom is still held at the end.
//!
//! The broom is a compound of its head (0.262 x 0.038 x 0.038 m) and handle (0.011 x 0.011 x
//! 0.60 m), 0.445 kg, leaning 24 degrees with its handle on the holder's top edge. The dirt
//! weighs 1 g a cube (RLBench's 5e-7 kg is numerically fragile) and has continuous collision
//! detection on, so that a fast head cannot pass over it within a step.

use crate::frames::{gripper_rotation, in_t};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct SweepToDustpanOfSize;

const HEAD_HALF: [f64; 3] = [0.131, 0.019, 0.019];
const HANDLE_HALF: [f64; 3] = [0.0055, 0.0055, 0.30];
const BROOM_MASS: f64 = 0.445;
/// The broom's lean from the vertical, towards +y of T.
const LEAN_DEG: f64 = 24.0;
/// The holder: centre on the table, half extents, mass (rlbench18.md 2.3).
const HOLDER_XY: [f64; 2] = [-0.175, 0.376];
const HOLDER_HALF: [f64; 3] = [0.05, 0.05, 0.25];
const HOLDER_MASS: f64 = 5.0;
/// The head's centre x (the broom spans x -0.30 to -0.04).
const HEAD_X: f64 = -0.17;
const DIRT: [[f64; 2]; 5] = [[0.050, -0.050], [0.025, 0.000], [0.000, -0.050], [0.050, 0.000], [0.000, -0.075]];
const DIRT_HALF: f64 = 0.005;
const DIRT_MASS: f64 = 0.001;
/// RLBench spawns the dirt 2 cm above the table; it drops while the scene settles.
const DIRT_DROP: f64 = 0.02;
/// The tool centre on the handle's axis at this height, approached along RLBench's axis
/// (tilted 20 degrees from straight down towards +y), after sliding this far along +y onto it.
const GRASP_Z: f64 = 0.325;
const APPROACH: [f64; 3] = [0.0, 0.34, -0.94];
const SLIDE_ON: f64 = 0.083;
/// The broom lifted by this much while held: its head's lowest edge then runs this far above
/// the table.
const HEAD_CLEARANCE: f64 = 0.003;
/// Where the head's centre sweeps, in x: over the middle of the dirt (x 0 to 0.05).
const HEAD_OVER_DIRT_X: f64 = 0.025;
/// Over the dirt, for the short dustpan, the head is lifted this high.
const OVER_THE_DIRT: f64 = 0.06;

/// One dustpan: its name, its footprint and success box (x and y ranges in T), where the
/// sweep starts and ends (the head's centre y), and whether the head must pass over the dirt
/// to start.
struct Dustpan {
    name: &'static str,
    footprint: ([f64; 2], [f64; 2]),
    success: ([f64; 2], [f64; 2]),
    sweep: (f64, f64),
    over_the_dirt: bool,
}

const DUSTPANS: [Dustpan; 2] = [
    // RLBench's w2 to w4: the head from behind the dirt 0.375 m towards -y.
    Dustpan {
        name: "tall",
        footprint: ([-0.14, 0.14], [-0.41, -0.19]),
        success: ([-0.125, 0.125], [-0.35, -0.20]),
        sweep: (0.134, -0.241),
        over_the_dirt: false,
    },
    // [est] The box inset from the footprint as the tall one's is (1.5 cm at the sides, its
    // mouth 1 cm in, 9 cm deep); the sweep from before the dirt to 2.5 cm short of the box's
    // far side.
    Dustpan {
        name: "short",
        footprint: ([-0.04, 0.13], [0.14, 0.27]),
        success: ([-0.025, 0.115], [0.15, 0.24]),
        sweep: (-0.11, 0.19),
        over_the_dirt: true,
    },
];

/// The broom's pose in T: leaning on the holder's top edge, its head's lowest edge on the
/// table. Its frame's origin is the head's centre, z along the handle.
fn broom_pose() -> DPose3 {
    let lean = LEAN_DEG.to_radians();
    let rotation = DQuat::from_rotation_x(-lean);
    let up = rotation * DVec3::Z;
    let across = rotation * DVec3::Y;
    // The head's lowest point, below its centre.
    let head_z = HEAD_HALF[1] * across.z.abs() + HEAD_HALF[2] * up.z.abs();
    // The handle's underside rests on the holder's top -y edge: its axis passes the edge one
    // half-thickness away along the underside's normal (+y, down).
    let edge = DVec3::new(0.0, HOLDER_XY[1] - HOLDER_HALF[1], 2.0 * HOLDER_HALF[2]);
    let axis_at_edge = edge - across * HANDLE_HALF[0];
    let along = (axis_at_edge.z - head_z) / up.z;
    let head_y = axis_at_edge.y - along * up.y;
    DPose3::from_parts(DVec3::new(HEAD_X, head_y, head_z + 0.001), rotation)
}

fn broom_parts() -> Vec<(Geometry, DPose3)> {
    vec![
        (Geometry::Box { half_extents: DVec3::from_array(HEAD_HALF) }, DPose3::IDENTITY),
        (
            Geometry::Box { half_extents: DVec3::from_array(HANDLE_HALF) },
            DPose3::from_translation(DVec3::new(0.0, 0.0, HEAD_HALF[2] + HANDLE_HALF[2])),
        ),
    ]
}

impl Task for SweepToDustpanOfSize {
    fn name(&self) -> &'static str {
        "sweep_to_dustpan_of_size"
    }

    fn description(&self) -> &'static str {
        "sweep the dirt into the tall or the short dustpan with the broom"
    }

    /// The broom and its holder, the dirt, and both dustpans.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.30, -0.41], [0.14, 0.426])
    }

    fn variation_count(&self) -> usize {
        DUSTPANS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let pan = &DUSTPANS[variation];
        let broom_at = broom_pose();
        world.add_object(ObjectSpec {
            name: "holder".into(),
            parts: vec![(Geometry::Box { half_extents: DVec3::from_array(HOLDER_HALF) }, DPose3::IDENTITY)],
            pose: in_t(t, [HOLDER_XY[0], HOLDER_XY[1], HOLDER_HALF[2]], DQuat::IDENTITY),
            kind: BodyKind::Dynamic,
            mass: HOLDER_MASS,
            friction: 0.8,
            rgba: [0.35, 0.3, 0.28, 1.0],
            graspable: false,
        });
        world.add_object(ObjectSpec {
            name: "broom".into(),
            parts: broom_parts(),
            pose: *t * broom_at,
            kind: BodyKind::Dynamic,
            mass: BROOM_MASS,
            friction: 0.8,
            rgba: [0.75, 0.55, 0.25, 1.0],
            graspable: true,
        });
        let mut dirt = Vec::new();
        for (i, [x, y]) in DIRT.iter().enumerate() {
            let id = world.add_object(ObjectSpec {
                name: format!("dirt{i}"),
                parts: vec![(Geometry::Box { half_extents: DVec3::splat(DIRT_HALF) }, DPose3::IDENTITY)],
                pose: in_t(t, [*x, *y, DIRT_HALF + DIRT_DROP], DQuat::IDENTITY),
                kind: BodyKind::Dynamic,
                mass: DIRT_MASS,
                friction: 0.5,
                rgba: [0.3, 0.22, 0.12, 1.0],
                graspable: false,
            });
            world.enable_ccd(id);
            dirt.push(id);
        }
        // Both dustpans, drawn only: a flat pan and, for the tall one, its upright handle.
        for p in &DUSTPANS {
            let ([x0, x1], [y0, y1]) = p.footprint;
            let half = DVec3::new((x1 - x0) / 2.0, (y1 - y0) / 2.0, 0.002);
            world.add_marker(
                Geometry::Box { half_extents: half },
                in_t(t, [(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.002], DQuat::IDENTITY),
                [0.2, 0.45, 0.3, 1.0],
            );
        }
        let ([x0, x1], [y0, _]) = DUSTPANS[0].footprint;
        world.add_marker(
            Geometry::Box { half_extents: DVec3::new(0.01, 0.01, 0.34) },
            in_t(t, [(x0 + x1) / 2.0, y0 + 0.02, 0.34], DQuat::IDENTITY),
            [0.2, 0.45, 0.3, 1.0],
        );
        let ([sx0, sx1], [sy0, sy1]) = pan.success;
        let in_pan = Region::world_box(
            in_t(t, [(sx0 + sx1) / 2.0, (sy0 + sy1) / 2.0, 0.025], DQuat::IDENTITY),
            DVec3::new((sx1 - sx0) / 2.0, (sy1 - sy0) / 2.0, 0.025),
        );

        // The grasp: on the handle's axis at GRASP_Z, closing across it (along x).
        let lean = LEAN_DEG.to_radians();
        let up = DQuat::from_rotation_x(-lean) * DVec3::Z;
        let on_axis = broom_at.translation + up * ((GRASP_Z - broom_at.translation.z) / up.z);
        let rot = gripper_rotation(DVec3::from_array(APPROACH), DVec3::X);
        let grasp = [HEAD_X, on_axis.y, GRASP_Z];
        let head_below = on_axis.y - broom_at.translation.y;
        // The held broom, lifted by HEAD_CLEARANCE, its head centre at x = 0 over the dirt.
        let sweep_z = GRASP_Z + HEAD_CLEARANCE;
        // The tool centre is over the head's centre in x.
        let at_head = |head_y: f64, z: f64| in_t(t, [HEAD_OVER_DIRT_X, head_y + head_below, z], rot);
        let mut demo = vec![
            DemoStep::new(
                "before the handle",
                Keyframe::planned(in_t(t, [grasp[0], grasp[1] - SLIDE_ON, grasp[2]], rot), 1.0, false),
            ),
            DemoStep::new("onto the handle and grasp", Keyframe::linear(in_t(t, grasp, rot), 0.0, true)),
        ];
        let (from, to) = pan.sweep;
        if pan.over_the_dirt {
            let lifted = sweep_z + OVER_THE_DIRT;
            demo.extend([
                DemoStep::new(
                    "lift the broom",
                    Keyframe::linear(in_t(t, [grasp[0], grasp[1], lifted], rot), 0.0, true),
                ),
                DemoStep::new("the head over the dirt", Keyframe::linear(at_head(from, lifted), 0.0, true)),
            ]);
        }
        demo.extend([
            DemoStep::new("the head behind the dirt", Keyframe::linear(at_head(from, sweep_z), 0.0, true)),
            DemoStep::new(
                &format!("sweep into the {} dustpan", pan.name),
                Keyframe::linear(at_head(to, sweep_z), 0.0, true),
            ),
        ]);
        let name = pan.name;
        Ok(Scene {
            descriptions: vec![
                format!("sweep dirt to the {name} dustpan"),
                format!("sweep the dirt up into the {name} dustpan"),
                format!("use the broom to brush the dirt into the {name} dustpan"),
                format!("clean up the dirt with the {name} pan"),
            ],
            checks: dirt
                .iter()
                .enumerate()
                .map(|(i, &d)| {
                    Check::new(format!("dirt {i} in the {name} dustpan"), Condition::detected(d, in_pan.clone()))
                })
                .collect(),
            demo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_broom_leans_on_the_holders_edge_with_its_head_on_the_table() {
        let pose = broom_pose();
        let parts = broom_parts();
        // The head's lowest corner 1 mm above the table.
        let corners = [-1.0, 1.0].iter().flat_map(|&a| [-1.0, 1.0].map(move |b| (a, b)));
        let lowest = corners
            .map(|(a, b)| (pose * DVec3::new(0.0, a * HEAD_HALF[1], b * HEAD_HALF[2])).z)
            .fold(f64::INFINITY, f64::min);
        assert!((lowest - 0.001).abs() < 1e-9, "{lowest}");
        // The handle's top reaches past the holder's top edge, and its axis passes the edge
        // one half-thickness away.
        let handle = parts[1].1;
        let top = pose * (handle.translation + DVec3::Z * HANDLE_HALF[2]);
        assert!(top.z > 2.0 * HOLDER_HALF[2] && top.z < 0.62, "{top:?}");
        let edge = DVec3::new(HEAD_X, HOLDER_XY[1] - HOLDER_HALF[1], 2.0 * HOLDER_HALF[2]);
        let up = pose.rotation * DVec3::Z;
        let from_axis = (edge - pose.translation) - up * (edge - pose.translation).dot(up);
        assert!((from_axis.length() - HANDLE_HALF[0]).abs() < 1e-3, "{}", from_axis.length());
        // The spec's span: y from about 0.08 to 0.37, x from -0.30 to -0.04.
        assert!((pose.translation.y - HEAD_HALF[1] - 0.08).abs() < 0.02, "{:?}", pose.translation);
        assert!((top.y - 0.37).abs() < 0.02, "{top:?}");
    }

    #[test]
    fn each_sweep_ends_with_the_head_past_the_dirt_inside_its_dustpan() {
        for pan in &DUSTPANS {
            let (from, to) = pan.sweep;
            let ([_, _], [y0, y1]) = pan.success;
            let dirt_y: Vec<f64> = DIRT.iter().map(|d| d[1]).collect();
            let (lo, hi) = dirt_y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
            // Half the leaning head's extent along y: its square section turned 24 degrees.
            let lean = LEAN_DEG.to_radians();
            let half_depth = HEAD_HALF[1] * (lean.cos() + lean.sin());
            if to < from {
                // Swept towards -y: it starts at least 3 mm beyond the dirt's +y side, and
                // the dirt pushed before its front ends inside the box.
                assert!(from - half_depth - 0.003 > hi + DIRT_HALF, "{}", pan.name);
                let front = to - half_depth;
                assert!(front < y1 && front - 2.0 * DIRT_HALF > y0, "{}", pan.name);
            } else {
                assert!(from + half_depth + 0.003 < lo - DIRT_HALF, "{}", pan.name);
                let front = to + half_depth;
                assert!(front > y0 && front + 2.0 * DIRT_HALF < y1, "{}", pan.name);
            }
        }
    }
}
