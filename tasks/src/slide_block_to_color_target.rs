//! slide_block_to_color_target: push the block onto the green target.
//!
//! **The task.** A red cube (5.6 cm, 0.356 kg, not graspable) stands among four flat coloured
//! squares; the robot lowers its half-closed gripper behind the cube and slides it along the
//! table onto the green square (RLBench variation 0; blue, pink and yellow squares are the
//! other variations' targets and stay as distractors).
//!
//! **Randomized.** The task pose only (yaw +-180 deg); the cube and the squares are fixed in the
//! task frame.
//!
//! **Success.** Some part of the cube is inside the 10 x 10 x 10 cm box standing on the green
//! square (the cube's centre within about 7.8 cm of the square's centre along each axis).
//!
//! The push is made with the pads half open and the closing axis across the push, so the two
//! pads touch the cube's back face near both edges and keep it from turning, as RLBench's
//! half-closed Panda fingers do.

use crate::colors;
use crate::frames::{grip, top_down, PAD_BELOW_TCP, PAD_HALF_WIDTH};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{ObjectSpec, World};
use rand_chacha::ChaCha8Rng;

pub struct SlideBlockToColorTarget;

const BLOCK: [f64; 2] = [0.025, -0.025];
const BLOCK_HALF: f64 = 0.028;
const SQUARE_HALF: f64 = 0.05;
/// Target centres in T and their colour indices: green (the target), blue, rose, yellow.
const SQUARES: [([f64; 2], usize); 4] =
    [([0.025, 0.150], 3), ([0.225, 0.075], 4), ([0.025, -0.300], 17), ([-0.219, -0.129], 6)];

impl Task for SlideBlockToColorTarget {
    fn name(&self) -> &'static str {
        "slide_block_to_color_target"
    }

    fn description(&self) -> &'static str {
        "slide the block onto the green target by pushing it"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.27, -0.35], [0.28, 0.20])
    }

    fn build(&self, world: &mut World, t: &DPose3, _rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let square = Geometry::Box { half_extents: DVec3::new(SQUARE_HALF, SQUARE_HALF, 0.0005) };
        for (xy, c) in SQUARES {
            world.add_marker(
                square.clone(),
                *t * DPose3::from_translation(DVec3::new(xy[0], xy[1], 0.0005)),
                colors::rgba(c),
            );
        }
        let block_pose = *t * DPose3::from_translation(DVec3::new(BLOCK[0], BLOCK[1], BLOCK_HALF));
        let mut block = ObjectSpec::cuboid("block", DVec3::splat(BLOCK_HALF), block_pose, 0.356, colors::rgba(0));
        block.graspable = false;
        let block = world.add_object(block);

        let green = SQUARES[0].0;
        let target = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(green[0], green[1], SQUARE_HALF)),
            DVec3::splat(SQUARE_HALF),
        );
        // The closing axis along T's x, across the push along +y.
        let push = top_down(0.0);
        // Pads' lower ends 1 cm above the table, 7.7 cm behind the cube's centre, then along +y
        // until the cube pushed ahead of the pads' front faces has its centre over the green
        // square's. RLBench starts at the cube's mid-height and sinks to 8 mm during the push;
        // with a kinematic arm that sinking presses the cube into the table, so the height stays.
        let z = 0.010 + PAD_BELOW_TCP;
        let start = [BLOCK[0], BLOCK[1] - 0.077, z];
        let end = [BLOCK[0], green[1] - BLOCK_HALF - PAD_HALF_WIDTH, z];
        Ok(Scene {
            checks: vec![Check::new("block on the green target", Condition::detected(block, target))],
            demo: vec![
                DemoStep::new("behind the block, pads half open", Keyframe::planned(grip(t, start, push), 0.5, false)),
                DemoStep::new("slide onto the green target", Keyframe::linear(grip(t, end, push), 0.5, true)),
            ],
        })
    }
}
