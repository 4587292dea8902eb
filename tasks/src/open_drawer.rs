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
pub(crate) const DRAWERS: [(&str, &str, f64, f64, f64); 3] = [
    ("bottom", "drawer_bottom_joint", 0.159, 0.0, 0.237),
    ("middle", "drawer_middle_joint", 0.279, -30.0, 0.20),
    ("top", "drawer_top_joint", 0.399, 0.0, 0.237),
];
/// How far the handles stand out in front of the chest's centre (prop file).
const HANDLE_Y: f64 = 0.215;
/// How far in front of the bar's axis the tool centre grips it.
const GRIP_SHORT_OF_BAR: f64 = 0.005;

/// The scripted pull of `variation`'s drawer from a chest with its frame at `t` (shared with
/// put_item_in_drawer): in front of the handle, on it, pulled out. The approach is turned
/// `turn` degrees about z from T's -y, and the tool centre stops `short_of_bar` in front of
/// the bar's axis (along T's y: the drawer's line of motion).
pub(crate) fn pull_steps(t: &DPose3, variation: usize, turn: f64, short_of_bar: f64) -> Vec<DemoStep> {
    let (_, _, handle_z, _, pull) = DRAWERS[variation];
    let turn = turn.to_radians();
    let approach = DVec3::new(-turn.sin(), -turn.cos(), 0.0);
    // Pads above and below the horizontal bar.
    let rot = gripper_rotation(approach, DVec3::Z);
    let on_bar = DVec3::new(0.0, HANDLE_Y + short_of_bar, handle_z);
    let at = |p: DVec3| grip(t, p.to_array(), rot);
    vec![
        DemoStep::new("in front of the handle", Keyframe::planned(at(on_bar + DVec3::Y * 0.087), 1.0, false)),
        DemoStep::new("on the handle", Keyframe::linear(at(on_bar), 0.0, true)),
        DemoStep::new("pull out", Keyframe::linear(at(on_bar + DVec3::Y * pull), 0.0, true)),
    ]
}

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
        let (option, joint_name, ..) = DRAWERS[variation];
        let chest = PropModel::builtin("chest_of_drawers.urdf")?;
        let prop = world.add_prop("chest", &chest, *t, true, &[], &[]);
        let joint = prop.joint(joint_name).expect("the chest has three drawers").clone();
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
            demo: pull_steps(t, variation, DRAWERS[variation].3, GRIP_SHORT_OF_BAR),
        })
    }
}
