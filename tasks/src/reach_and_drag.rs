//! reach_and_drag: use a stick to drag the cube onto the target square.
//!
//! **The task.** A heavy cube (8 cm, 0.512 kg, not graspable) sits beside a target square and
//! three distractor squares; the robot picks up a 36 cm stick, lowers its free end behind the
//! cube and drags the cube onto the target. RLBench's 20 variations colour the squares: the
//! target gets colour v of the colour list, the distractors colours v+5, v+6 and v+7 (modulo
//! 20); variation 0 is a red target among navy, yellow and cyan. The places never change.
//!
//! **Randomized.** The task pose only (yaw +-180 deg); every object is fixed in the task frame.
//!
//! **Success.** The cube overlaps a 10 x 10 x 1 cm box centred on the target square at table
//! height (the distractors do not matter).
//!
//! The stick lies on the table and is held horizontally at its end, its long part swung
//! across the cube's far side, so it pushes low on the cube; RLBench's waypoints (a rolled
//! wrist lowering the stick's tip) belong to the Panda's geometry and its stick pose.

use crate::colors;
use crate::frames::{grip, top_down};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::ObjectSpec;
use rand_chacha::ChaCha8Rng;

pub struct ReachAndDrag;

const CUBE: [f64; 2] = [0.106, -0.150];
const CUBE_HALF: f64 = 0.04;
const TARGET: [f64; 2] = [-0.137, -0.154];
const SQUARE_HALF: f64 = 0.065;
/// The distractor squares and their colour offsets from the variation's colour.
const DISTRACTORS: [([f64; 2], usize); 3] = [([0.088, 0.121], 5), ([0.088, -0.379], 6), ([0.253, -0.153], 7)];
const STICK_HALF: [f64; 3] = [0.18, 0.0065, 0.0065];
const STICK_CENTRE: [f64; 2] = [0.12, 0.10];

impl Task for ReachAndDrag {
    fn name(&self) -> &'static str {
        "reach_and_drag"
    }

    fn description(&self) -> &'static str {
        "pick up the stick and drag the cube onto the coloured target with it"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.21, -0.45], [0.32, 0.19])
    }

    fn variation_count(&self) -> usize {
        colors::COLORS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let color = colors::COLORS[variation].0;
        let flat = |xy: [f64; 2]| *t * DPose3::from_translation(DVec3::new(xy[0], xy[1], 0.0005));
        let square = Geometry::Box { half_extents: DVec3::new(SQUARE_HALF, SQUARE_HALF, 0.0005) };
        world.add_marker(square.clone(), flat(TARGET), colors::rgba(variation));
        for (xy, offset) in DISTRACTORS {
            world.add_marker(square.clone(), flat(xy), colors::rgba((variation + offset) % colors::COLORS.len()));
        }
        let cube_pose = *t
            * DPose3::from_parts(DVec3::new(CUBE[0], CUBE[1], CUBE_HALF), DQuat::from_rotation_z(-80f64.to_radians()));
        let mut cube = ObjectSpec::cuboid("cube", DVec3::splat(CUBE_HALF), cube_pose, 0.512, [0.85, 0.85, 0.85, 1.0]);
        cube.graspable = false;
        cube.friction = 0.5;
        let cube = world.add_object(cube);
        let stick_pose = *t * DPose3::from_translation(DVec3::new(STICK_CENTRE[0], STICK_CENTRE[1], STICK_HALF[2]));
        world.add_object(ObjectSpec::cuboid(
            "stick",
            DVec3::from_array(STICK_HALF),
            stick_pose,
            0.059,
            [0.55, 0.35, 0.15, 1.0],
        ));

        // Hold the stick 4 cm from its +x end, across it; pads' lower ends 4 mm above the table.
        let grasp_xy = [STICK_CENTRE[0] + STICK_HALF[0] - 0.04, STICK_CENTRE[1]];
        let grasp_z = 0.024;
        let pick = top_down(std::f64::consts::FRAC_PI_2);
        // A quarter turn clockwise swings the stick's long part from -x to +y of the gripper.
        let drag = top_down(0.0);
        // Behind the cube (its +x side, clear of its corners), the long part spanning its y.
        let behind_x = CUBE[0] + CUBE_HALF * 1.2 + STICK_HALF[1] + 0.012;
        let start_y = CUBE[1] - (STICK_HALF[0] * 2.0 - 0.04) + CUBE_HALF + 0.04;
        let low = 0.035;
        let end_x = TARGET[0] + CUBE_HALF + STICK_HALF[1] + 0.004;
        let target = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(TARGET[0], TARGET[1], 0.0)),
            DVec3::new(0.05, 0.05, 0.005),
        );
        Ok(Scene {
            descriptions: vec![
                format!("use the stick to drag the cube onto the {color} target"),
                format!("pick up the stick and use it to push or pull the cube onto the {color} target"),
                format!("drag the block towards the {color} square on the table top"),
                format!(
                    "grasping the stick by one end, pick it up and use the its other end to move the block onto the \
                     {color} target"
                ),
            ],
            checks: vec![Check::new(format!("cube on the {color} target"), Condition::detected(cube, target))],
            demo: vec![
                DemoStep::new(
                    "above the stick",
                    Keyframe::planned(grip(t, [grasp_xy[0], grasp_xy[1], 0.178], pick), 1.0, false),
                ),
                DemoStep::new(
                    "grasp the stick",
                    Keyframe::linear(grip(t, [grasp_xy[0], grasp_xy[1], grasp_z], pick), 0.0, true),
                ),
                DemoStep::new("lift", Keyframe::linear(grip(t, [grasp_xy[0], grasp_xy[1], 0.178], pick), 0.0, true)),
                DemoStep::new(
                    "above behind the cube",
                    Keyframe::planned(grip(t, [behind_x, start_y, 0.15], drag), 0.0, false),
                ),
                DemoStep::new("lower the stick", Keyframe::linear(grip(t, [behind_x, start_y, low], drag), 0.0, true)),
                DemoStep::new(
                    "drag onto the target",
                    Keyframe::linear(grip(t, [end_x, start_y, low], drag), 0.0, true),
                ),
            ],
        })
    }
}
