//! put_money_in_safe: take the stack of notes off the safe's roof and put it on the named shelf.
//!
//! **The task.** A safe stands on the table, its door open, three shelves inside and a stack of
//! bank notes lying on its roof. The robot grasps the stack from above with the wrist tilted
//! 42 degrees, brings it in front of the chosen shelf and slides it in along the safe's axis,
//! then lets go. RLBench's three variations choose the shelf: 0 bottom ("put the money away in
//! the safe on the bottom shelf"), 1 middle, 2 top.
//!
//! **Randomized.** The task yaw in [0, pi/2] (RLBench's `base_rotation_bounds`) and a position
//! that keeps the safe inside the workspace; the stack anywhere on the roof's spawn plane
//! (0.283 x 0.223 m) with its yaw in [0, pi/2] relative to the safe.
//!
//! **Success.** The stack overlaps the chosen shelf's 0.20 x 0.20 x 0.01 m box lying on the
//! shelf (RLBench's `success_detector<shelf>`), and the gripper holds nothing.
//!
//! The stack is 0.066 x 0.136 x 0.032 m, 0.5 kg: the spec's length, thickness and mass, and a
//! note's width instead of the spec's 0.093 m, which is more than the 2F-85's 85 mm stroke (it
//! is grasped across its width).

use crate::frames::{grip, gripper_rotation};
use crate::sampling::{Boundary, Footprint, Spawner};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

pub struct PutMoneyInSafe;

/// The safe's frame S in T: RLBench's safe stands at (-0.048, -0.25) of T, turned so that its
/// opening faces 110 degrees from T's x (20 degrees past T's y).
const SAFE_XY: [f64; 2] = [-0.048, -0.25];
const SAFE_YAW_DEG: f64 = 20.0;
/// The roof's upper face above the table, and the spawn plane on it (S).
const ROOF_TOP: f64 = 0.494;
const ROOF_PLANE: Boundary = Boundary::new([-0.1415, -0.1115], [0.1415, 0.1115]);
/// The stack of notes: width (x), length (y), thickness (z), mass.
const MONEY_SIZE: [f64; 3] = [0.066, 0.136, 0.032];
const MONEY_MASS: f64 = 0.5;
/// The shelves by variation: name and the height of its floor above the table (prop file).
const SHELVES: [(&str, f64); 3] = [("bottom", 0.019), ("middle", 0.164), ("top", 0.319)];
/// The success box on each shelf: centre in S (x, y; its bottom on the shelf) and half extents.
const TARGET_XY: [f64; 2] = [0.0, 0.0];
const TARGET_HALF: [f64; 3] = [0.10, 0.10, 0.005];
/// How far below horizontal the tool points, along the safe's axis (RLBench's approach axis
/// (0.26, -0.70, -0.67) in T).
const TILT_DEG: f64 = 42.0;
/// The tool centre above the stack's centre when it holds it (RLBench's 6 mm).
const GRASP_ABOVE_CENTRE: f64 = 0.006;
/// Where the stack is let go, in S: the tool centre's distance in front of the safe's centre,
/// and how far the stack is held above the shelf then (it drops onto it).
const RELEASE_Y: f64 = 0.05;
const RELEASE_DROP: f64 = 0.005;
/// The pre-insertion pose: this much further out along S's y, a little higher (RLBench's w3 is
/// 12.6 cm in front of w4).
const INSERT_TRAVEL: f64 = 0.126;

impl Task for PutMoneyInSafe {
    fn name(&self) -> &'static str {
        "put_money_in_safe"
    }

    fn description(&self) -> &'static str {
        "take the money off the safe's roof and put it on the bottom, middle or top shelf"
    }

    /// The safe's outline in T (rlbench18.md 2.11); the open door reaches past it.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.234, -0.414], [0.138, -0.086])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (0.0, FRAC_PI_2)
    }

    fn variation_count(&self) -> usize {
        SHELVES.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let (shelf, floor) = SHELVES[variation];
        let s = *t
            * DPose3::from_parts(
                DVec3::new(SAFE_XY[0], SAFE_XY[1], 0.0),
                DQuat::from_rotation_z(SAFE_YAW_DEG.to_radians()),
            );
        let safe = PropModel::builtin("safe.urdf")?;
        world.add_prop("safe", &safe, s, true, &[], &[]);
        let [wx, ly, th] = MONEY_SIZE;
        let placed = Spawner::new(&[ROOF_PLANE])
            .sample(rng, Footprint::Rect([wx / 2.0, ly / 2.0]), (0.0, FRAC_PI_2), 0.0)
            .map_err(|e| e.infeasible(self.name(), "money"))?;
        let money_pose = placed.pose(&s, ROOF_TOP + th / 2.0);
        let money = world.add_object(ObjectSpec {
            name: "money".into(),
            parts: vec![(Geometry::Box { half_extents: DVec3::from_array(MONEY_SIZE) * 0.5 }, DPose3::IDENTITY)],
            pose: money_pose,
            kind: BodyKind::Dynamic,
            mass: MONEY_MASS,
            friction: 0.8,
            rgba: [0.45, 0.62, 0.42, 1.0],
            graspable: true,
        });
        let target = Region::world_box(
            s * DPose3::from_translation(DVec3::new(TARGET_XY[0], TARGET_XY[1], floor + TARGET_HALF[2])),
            DVec3::from_array(TARGET_HALF),
        );

        // The tool points along the stack's length, tilted down, the pads closing across its
        // width. Of the two directions along the length, the one nearer to pointing into the
        // safe (-y of S), so the wrist turns less on the way to the shelf.
        let tilt = TILT_DEG.to_radians();
        let pointing = |heading: f64| {
            let horizontal = DVec3::new(heading.cos(), heading.sin(), 0.0);
            gripper_rotation(horizontal * tilt.cos() - DVec3::Z * tilt.sin(), DVec3::Z.cross(horizontal))
        };
        let along = placed.yaw + FRAC_PI_2;
        let into_safe = -FRAC_PI_2;
        let turn =
            |h: f64| (h - into_safe + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let heading = if turn(along).abs() <= turn(along + std::f64::consts::PI).abs() {
            along
        } else {
            along + std::f64::consts::PI
        };
        let grasp_rot = pointing(heading);
        let approach = grasp_rot * DVec3::Z; // in S
        let [mx, my] = placed.xy;
        let grasp = [mx, my, ROOF_TOP + th / 2.0 + GRASP_ABOVE_CENTRE];
        let from_grasp = |d: f64| {
            let p = DVec3::from_array(grasp) - approach * d;
            [p.x, p.y, p.z]
        };
        let insert_rot = pointing(into_safe);
        let release_z = floor + th / 2.0 + GRASP_ABOVE_CENTRE + RELEASE_DROP;
        let release = [TARGET_XY[0], RELEASE_Y, release_z];
        let before = [TARGET_XY[0], RELEASE_Y + INSERT_TRAVEL, release_z + 0.005];
        Ok(Scene {
            descriptions: vec![
                format!("put the money away in the safe on the {shelf} shelf"),
                format!("leave the money on the {shelf} shelf on the safe"),
                format!("place the stack of bank notes on the {shelf} shelf of the safe"),
            ],
            checks: vec![
                Check::new(format!("the money on the {shelf} shelf"), Condition::detected(money, target)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new("above the money", Keyframe::planned(grip(&s, from_grasp(0.125), grasp_rot), 1.0, false)),
                DemoStep::new("grasp the money", Keyframe::linear(grip(&s, grasp, grasp_rot), 0.0, true)),
                // Back out along the tool axis (up and towards the wrist), as RLBench's w2
                // withdraws: straight up would take the arm further out, near the end of its reach.
                DemoStep::new(
                    "withdraw with the money",
                    Keyframe::linear(grip(&s, from_grasp(0.10), grasp_rot), 0.0, true),
                ),
                DemoStep::new(
                    &format!("in front of the {shelf} shelf"),
                    Keyframe::planned(grip(&s, before, insert_rot), 0.0, false),
                ),
                DemoStep::new("slide in and release", Keyframe::linear(grip(&s, release, insert_rot), 1.0, false)),
            ],
        })
    }
}
