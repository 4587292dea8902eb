//! open_drawer: pull the bottom drawer of a chest of drawers open.
//!
//! **The task.** A chest of three drawers stands on the table; the robot grips the bottom
//! drawer's bar handle from the front and pulls it straight out (RLBench variation 0, "open the
//! bottom drawer"). The handle is not graspable: the drawer moves only through the pads' contact.
//!
//! **Randomized.** The task pose only: yaw in [-pi/8, pi/8] and a position that keeps the chest
//! and its pulled-out drawer inside the workspace.
//!
//! **Success.** The bottom drawer's prismatic joint has moved more than 0.15 m from where it
//! started.

use crate::frames::{grip, gripper_rotation};
use harness::conditions::{Check, Condition};
use harness::execute::Keyframe;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::World;
use rand_chacha::ChaCha8Rng;

pub struct OpenDrawer;

/// Height of the bottom drawer's handle and how far it stands out (prop file).
const HANDLE_Z: f64 = 0.159;
const HANDLE_Y: f64 = 0.215;

impl Task for OpenDrawer {
    fn name(&self) -> &'static str {
        "open_drawer"
    }

    fn description(&self) -> &'static str {
        "pull the bottom drawer of a chest open by its handle"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.2, -0.2], [0.2, 0.5])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-std::f64::consts::FRAC_PI_8, std::f64::consts::FRAC_PI_8)
    }

    fn build(&self, world: &mut World, t: &DPose3, _rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let chest = PropModel::builtin("chest_of_drawers.urdf")?;
        let prop = world.add_prop("chest", &chest, *t, true, &[], &[]);
        let joint = prop.joint("drawer_bottom_joint").expect("the chest has a bottom drawer").clone();
        // Approach along -y of T, pads above and below the horizontal bar.
        let rot = gripper_rotation(-DVec3::Y, DVec3::Z);
        let at = |y: f64| grip(t, [0.0, y, HANDLE_Z], rot);
        let grasp_y = HANDLE_Y + 0.005;
        Ok(Scene {
            checks: vec![Check::new("bottom drawer pulled out > 0.15 m", Condition::joint_moved(world, &joint, 0.15))],
            demo: vec![
                DemoStep::new("in front of the handle", Keyframe::planned(at(grasp_y + 0.087), 1.0, false)),
                DemoStep::new("on the handle", Keyframe::linear(at(grasp_y), 0.0, true)),
                DemoStep::new("pull out", Keyframe::linear(at(grasp_y + 0.237), 0.0, true)),
            ],
        })
    }
}
