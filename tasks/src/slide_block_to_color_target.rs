//! slide_block_to_color_target: push the block onto one of four coloured targets.
//!
//! **The task.** A red cube (5.6 cm, 0.356 kg, not graspable) stands among four flat coloured
//! squares; the robot lowers its half-closed gripper behind the cube and slides it along the
//! table onto the variation's square: 0 green, 1 blue, 2 pink, 3 yellow (RLBench's order; the
//! other three squares stay as distractors). Green and pink lie straight ahead of the cube
//! (one push); blue and yellow lie diagonally away, so their demos go around, as RLBench's
//! five-waypoint paths for variations 1 and 3 do: a push along x, a lift, a move over to the
//! cube's new back side, down, and a push along y (six keyframes).
//!
//! **Randomized.** The task pose only (yaw +-180 deg); the cube and the squares are fixed in the
//! task frame.
//!
//! **Success.** Some part of the cube is inside the 10 x 10 x 10 cm box standing on the
//! variation's square (the cube's centre within about 7.8 cm of the square's centre along each
//! axis). Each square owns such a box; only the variation's counts.
//!
//! A push is made with the pads half open and the closing axis across the push, so the two
//! pads touch the cube's back face near both edges and keep it from turning, as RLBench's
//! half-closed Panda fingers do.

use crate::colors;
use crate::frames::{grip, top_down, PAD_BELOW_TCP, PAD_HALF_WIDTH};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::ObjectSpec;
use rand_chacha::ChaCha8Rng;

pub struct SlideBlockToColorTarget;

const BLOCK: [f64; 2] = [0.025, -0.025];
const BLOCK_HALF: f64 = 0.028;
const SQUARE_HALF: f64 = 0.05;
/// The targets in variation order: name, centre in T, colour index (green, blue, rose, yellow).
const SQUARES: [(&str, [f64; 2], usize); 4] = [
    ("green", [0.025, 0.150], 3),
    ("blue", [0.225, 0.075], 4),
    ("pink", [0.025, -0.300], 17),
    ("yellow", [-0.219, -0.129], 6),
];
/// How far behind the cube's centre the tool centre starts a push.
const BEHIND: f64 = 0.077;
/// Height of the tool centre over the cube when moving over to the next push.
const OVER_Z: f64 = 0.10;

/// One straight push: the cube's centre from `from` to `to`, along an axis of T.
struct Leg {
    from: [f64; 2],
    to: [f64; 2],
}

impl Leg {
    fn direction(&self) -> [f64; 2] {
        let d = [self.to[0] - self.from[0], self.to[1] - self.from[1]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt();
        [d[0] / n, d[1] / n]
    }
    /// Closing axis across the push: along x for a push along y (yaw 0), along y for one
    /// along x.
    fn yaw(&self) -> f64 {
        let d = self.direction();
        if d[0].abs() > d[1].abs() {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        }
    }
    /// Tool centre (x, y) behind the cube at the leg's start.
    fn start(&self) -> [f64; 2] {
        let d = self.direction();
        [self.from[0] - d[0] * BEHIND, self.from[1] - d[1] * BEHIND]
    }
    /// Tool centre (x, y) at the leg's end: the cube pushed ahead of the pads' front faces
    /// with its centre over `to`.
    fn end(&self) -> [f64; 2] {
        let d = self.direction();
        let back = BLOCK_HALF + PAD_HALF_WIDTH;
        [self.to[0] - d[0] * back, self.to[1] - d[1] * back]
    }
}

/// The pushes of a variation: straight ahead, or along x and then along y.
fn legs(target: [f64; 2]) -> Vec<Leg> {
    if (target[0] - BLOCK[0]).abs() < 1e-9 || (target[1] - BLOCK[1]).abs() < 1e-9 {
        vec![Leg { from: BLOCK, to: target }]
    } else {
        let corner = [target[0], BLOCK[1]];
        vec![Leg { from: BLOCK, to: corner }, Leg { from: corner, to: target }]
    }
}

impl Task for SlideBlockToColorTarget {
    fn name(&self) -> &'static str {
        "slide_block_to_color_target"
    }

    fn description(&self) -> &'static str {
        "slide the block onto the coloured target (green, blue, pink or yellow) by pushing it"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.27, -0.35], [0.28, 0.20])
    }

    fn variation_count(&self) -> usize {
        SQUARES.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let square = Geometry::Box { half_extents: DVec3::new(SQUARE_HALF, SQUARE_HALF, 0.0005) };
        for (_, xy, c) in SQUARES {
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

        let (color, goal, _) = SQUARES[variation];
        let target = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(goal[0], goal[1], SQUARE_HALF)),
            DVec3::splat(SQUARE_HALF),
        );
        // Pads' lower ends 1 cm above the table, 7.7 cm behind the cube's centre, then along
        // the push until the cube ahead of the pads' front faces has its centre over the
        // target's. RLBench starts at the cube's mid-height and sinks to 8 mm during the push;
        // with a kinematic arm that sinking presses the cube into the table, so the height stays.
        let z = 0.010 + PAD_BELOW_TCP;
        let at = |xy: [f64; 2], z: f64, yaw: f64| grip(t, [xy[0], xy[1], z], top_down(yaw));
        let mut demo = Vec::new();
        let legs = legs(goal);
        for (k, leg) in legs.iter().enumerate() {
            let (start, end, yaw) = (leg.start(), leg.end(), leg.yaw());
            let last = k + 1 == legs.len();
            if k == 0 {
                demo.push(DemoStep::new(
                    "behind the block, pads half open",
                    Keyframe::planned(at(start, z, yaw), 0.5, false),
                ));
            } else {
                // Straight up off the cube, over to its new back side (the planner keeps the
                // fingers clear of it), and down behind it. Planning the move over straight
                // from the pads' contact lands on other IK branches, whose next straight line
                // is often not followable.
                let prev = &legs[k - 1];
                demo.push(DemoStep::new(
                    "lift off the block",
                    Keyframe::linear(at(prev.end(), OVER_Z, prev.yaw()), 0.5, true),
                ));
                demo.push(DemoStep::new(
                    "over to the block's other side",
                    Keyframe::planned(at(start, OVER_Z, yaw), 0.5, false),
                ));
                demo.push(DemoStep::new("down behind the block", Keyframe::linear(at(start, z, yaw), 0.5, true)));
            }
            let name = if last { format!("slide onto the {color} target") } else { "slide along x".to_string() };
            demo.push(DemoStep::new(&name, Keyframe::linear(at(end, z, yaw), 0.5, true)));
        }
        Ok(Scene {
            descriptions: vec![
                format!("slide the block to {color} target"),
                format!("slide the block onto the {color} square"),
                format!("push the block until it is sitting on top of the {color} target"),
                format!("slide the block towards the {color} plane"),
                format!("cover the {color} target with the block by pushing the block in its direction"),
            ],
            checks: vec![Check::new(format!("block on the {color} target"), Condition::detected(block, target))],
            demo,
        })
    }
}
