//! open_drawer: pull one drawer of a chest of drawers open.
//!
//! **The task.** A chest of three drawers stands on the table; the robot grips the chosen
//! drawer's bar handle from the front and pulls it straight out. RLBench's three variations
//! choose the drawer: 0 bottom ("open the bottom drawer"), 1 middle, 2 top. The handle is not
//! graspable: the drawer moves only through the pads' contact.
//!
//! **Randomized.** The task pose only: yaw in [-pi/8, pi/8] and a position that keeps the chest
//! and its pulled-out drawer inside the workspace.
//!
//! **Success.** The chosen drawer's prismatic joint has moved more than 0.15 m from where it
//! started (the other drawers do not matter).

use crate::frames::{grip, gripper_rotation};
use harness::conditions::{Check, Condition};
use harness::execute::Keyframe;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use rand_chacha::ChaCha8Rng;

pub struct OpenDrawer;

/// The drawers by variation: name, joint, the height of its handle (prop file), and the
/// scripted grip: the approach's turn about z from T's -y (degrees) and the pull's length.
///
/// The middle drawer's near side, slid out, meets the UR5's upper arm when the handle is
/// approached square on from a chest standing close to the robot (about 1 scene in 7); an
/// approach turned 30 deg puts the elbow elsewhere, and the shorter pull (still 5 cm past the
/// 0.15 m threshold) stays clear of the wrist singularity that turn brings nearer.
const DRAWERS: [(&str, &str, f64, f64, f64); 3] = [
    ("bottom", "drawer_bottom_joint", 0.159, 0.0, 0.237),
    ("middle", "drawer_middle_joint", 0.279, -30.0, 0.20),
    ("top", "drawer_top_joint", 0.399, 0.0, 0.237),
];
/// How far the handles stand out in front of the chest's centre (prop file).
const HANDLE_Y: f64 = 0.215;

impl Task for OpenDrawer {
    fn name(&self) -> &'static str {
        "open_drawer"
    }

    fn description(&self) -> &'static str {
        "pull a drawer (bottom, middle or top) of a chest open by its handle"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.2, -0.2], [0.2, 0.5])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-std::f64::consts::FRAC_PI_8, std::f64::consts::FRAC_PI_8)
    }

    fn variation_count(&self) -> usize {
        DRAWERS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let (option, joint_name, handle_z, turn, pull) = DRAWERS[variation];
        let chest = PropModel::builtin("chest_of_drawers.urdf")?;
        let prop = world.add_prop("chest", &chest, *t, true, &[], &[]);
        let joint = prop.joint(joint_name).expect("the chest has three drawers").clone();
        // Approach along -y of T (turned by `turn` about z), pads above and below the
        // horizontal bar.
        let turn = turn.to_radians();
        let rot = gripper_rotation(DVec3::new(-turn.sin(), -turn.cos(), 0.0), DVec3::Z);
        let at = |y: f64| grip(t, [0.0, y, handle_z], rot);
        let grasp_y = HANDLE_Y + 0.005;
        Ok(Scene {
            descriptions: vec![
                format!("open the {option} drawer"),
                format!("grip the {option} handle and pull the {option} drawer open"),
                format!("slide the {option} drawer open"),
            ],
            checks: vec![Check::new(
                format!("the {option} drawer pulled out > 0.15 m"),
                Condition::joint_moved(world, &joint, 0.15),
            )],
            demo: vec![
                DemoStep::new("in front of the handle", Keyframe::planned(at(grasp_y + 0.087), 1.0, false)),
                DemoStep::new("on the handle", Keyframe::linear(at(grasp_y), 0.0, true)),
                DemoStep::new("pull out", Keyframe::linear(at(grasp_y + pull), 0.0, true)),
            ],
        })
    }
}
