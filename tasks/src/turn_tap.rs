//! turn_tap: turn the left or the right handle of a tap a quarter turn.
//!
//! **The task.** A tap stands on the table: a plinth with a spout and two lever handles, each on
//! a revolute joint with a vertical axis. The robot comes down on the chosen handle from above,
//! closes its pads across the lever, and turns its wrist about the handle's axis, taking the
//! lever round with it. RLBench's two variations choose the handle: 0 left ("turn left tap"), 1
//! right. The handle is not graspable: it turns only through the pads' contact.
//!
//! **Randomized.** The task pose only: yaw over the full turn and a position that keeps the tap
//! inside the workspace (RLBench's default placement).
//!
//! **Success.** The chosen handle's joint has turned more than 1.57 rad from where it started,
//! either way (RLBench's `JointCondition(joint, 1.57)`); the other handle does not matter.

use crate::frames::{grip, top_down};
use harness::conditions::{Check, Condition};
use harness::execute::Keyframe;
use harness::math::{DPose3, DQuat};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use rand_chacha::ChaCha8Rng;

pub struct TurnTap;

/// The handles by variation: name, joint, and where its axis stands in T (prop file).
const HANDLES: [(&str, &str, f64); 2] = [("left", "left_joint", 0.12), ("right", "right_joint", -0.12)];
/// The tool centre's height in T when gripping a lever (its top is at 0.15 m): the pads cover
/// the lever's 20 mm height and end 5 mm under it, above the hub.
const GRIP_Z: f64 = 0.145;
/// The scripted turn: past RLBench's 1.57 rad threshold with 0.17 rad to spare.
const TURN: f64 = 1.745;

impl Task for TurnTap {
    fn name(&self) -> &'static str {
        "turn_tap"
    }

    fn description(&self) -> &'static str {
        "turn the left or right handle of a tap by a quarter turn"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.06, -0.19], [0.10, 0.19])
    }

    fn variation_count(&self) -> usize {
        HANDLES.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let (option, joint_name, handle_y) = HANDLES[variation];
        let tap = PropModel::builtin("tap.urdf")?;
        let prop = world.add_prop("tap", &tap, *t, true, &[], &[]);
        let joint = prop.joint(joint_name).expect("the tap has two handles").clone();
        // Top-down, the pads closing across the lever (the lever lies along T's x).
        let across = top_down(std::f64::consts::FRAC_PI_2);
        let turned = DQuat::from_rotation_z(TURN) * across;
        let at = |z: f64, rotation: DQuat| grip(t, [0.0, handle_y, z], rotation);
        Ok(Scene {
            descriptions: vec![
                format!("turn {option} tap"),
                format!("rotate the {option} tap"),
                format!("grasp the {option} tap and turn it"),
            ],
            checks: vec![Check::new(
                format!("the {option} handle turned > 1.57 rad"),
                Condition::joint_moved(world, &joint, 1.57),
            )],
            demo: vec![
                DemoStep::new("above the handle", Keyframe::planned(at(GRIP_Z + 0.10, across), 1.0, false)),
                DemoStep::new("on the handle", Keyframe::linear(at(GRIP_Z, across), 0.0, true)),
                DemoStep::new("turn", Keyframe::linear(at(GRIP_Z, turned), 0.0, true)),
            ],
        })
    }
}
