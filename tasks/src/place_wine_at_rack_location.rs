//! place_wine_at_rack_location: lay the wine bottle in the rack's middle slot.
//!
//! **The task.** A wine bottle stands on the table beside a rack with three slots; the robot
//! grasps the bottle by the neck from the side, turns it to lie horizontally, slides it over the
//! rack and lets it drop into the middle slot (RLBench variation 0: the middle slot).
//!
//! **Randomized.** The task yaw in [-pi/4, pi/4] and position; bottle and rack are fixed in the
//! task frame.
//!
//! **Success.** The bottle touches a 2 cm-radius cylinder along the middle slot's axis, and the
//! gripper holds nothing.
//!
//! The bottle lies with its neck towards +y and its body over both cross bars; RLBench's
//! waypoints place the Panda's grip differently along the slot.

use crate::frames::{grip, gripper_rotation};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec, World};
use rand_chacha::ChaCha8Rng;

pub struct PlaceWineAtRackLocation;

const BOTTLE_XY: [f64; 2] = [0.099, -0.284];
const BODY: (f64, f64) = (0.03, 0.18);
const NECK: (f64, f64) = (0.012, 0.073);
/// Height of the grasp on the neck, from the bottle's base.
const GRASP_HEIGHT: f64 = 0.222;
const MIDDLE_SLOT_X: f64 = 0.051;
const SLOT_AXIS_Z: f64 = 0.113;
const SLOT_Y: (f64, f64) = (0.175, 0.375);

impl Task for PlaceWineAtRackLocation {
    fn name(&self) -> &'static str {
        "place_wine_at_rack_location"
    }

    fn description(&self) -> &'static str {
        "lay the wine bottle in the middle slot of the rack"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.13, -0.32], [0.23, 0.45])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4)
    }

    fn build(&self, world: &mut World, t: &DPose3, _rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let rack = PropModel::builtin("wine_rack.urdf")?;
        world.add_prop("rack", &rack, *t, true, &[], &[]);
        let bottle = world.add_object(ObjectSpec {
            name: "bottle".into(),
            parts: vec![
                (
                    Geometry::Cylinder { radius: BODY.0, half_length: BODY.1 / 2.0 },
                    DPose3::from_translation(DVec3::new(0.0, 0.0, BODY.1 / 2.0)),
                ),
                (
                    Geometry::Cylinder { radius: NECK.0, half_length: NECK.1 / 2.0 },
                    DPose3::from_translation(DVec3::new(0.0, 0.0, BODY.1 + NECK.1 / 2.0)),
                ),
            ],
            pose: *t * DPose3::from_translation(DVec3::new(BOTTLE_XY[0], BOTTLE_XY[1], 0.0)),
            kind: BodyKind::Dynamic,
            mass: 0.543,
            friction: 0.8,
            rgba: [0.1, 0.35, 0.15, 1.0],
            graspable: true,
        });
        // Grasp from the side (approach +x), pads closing along y; then top-down with the
        // closing axis along -x, which lays the bottle along +y.
        let side = gripper_rotation(DVec3::X, DVec3::Y);
        let down = gripper_rotation(-DVec3::Z, -DVec3::X);
        let body_centre_from_grasp = GRASP_HEIGHT - BODY.1 / 2.0;
        let slot_centre_y = (SLOT_Y.0 + SLOT_Y.1) / 2.0;
        let lay_y = slot_centre_y + body_centre_from_grasp;
        let lay_z = SLOT_AXIS_Z + 0.02;
        let slot = Region {
            volume: harness::conditions::Volume::Cylinder { radius: 0.02, half_length: (SLOT_Y.1 - SLOT_Y.0) / 2.0 },
            frame: harness::conditions::Frame::World,
            pose: *t
                * DPose3::from_parts(
                    DVec3::new(MIDDLE_SLOT_X, slot_centre_y, SLOT_AXIS_Z),
                    DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                ),
        };
        Ok(Scene {
            checks: vec![
                Check::new("bottle in the middle slot", Condition::detected(bottle, slot)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new(
                    "beside the neck",
                    Keyframe::planned(grip(t, [BOTTLE_XY[0] - 0.05, BOTTLE_XY[1], GRASP_HEIGHT], side), 1.0, false),
                ),
                DemoStep::new(
                    "grasp the neck",
                    Keyframe::linear(grip(t, [BOTTLE_XY[0], BOTTLE_XY[1], GRASP_HEIGHT], side), 0.0, true),
                ),
                DemoStep::new(
                    "lift",
                    Keyframe::linear(grip(t, [BOTTLE_XY[0], BOTTLE_XY[1], GRASP_HEIGHT + 0.025], side), 0.0, true),
                ),
                DemoStep::new(
                    "lay it down before the rack",
                    Keyframe::planned(grip(t, [MIDDLE_SLOT_X, lay_y - 0.2, lay_z + 0.05], down), 0.0, true),
                ),
                DemoStep::new(
                    "slide over the slot",
                    Keyframe::linear(grip(t, [MIDDLE_SLOT_X, lay_y, lay_z + 0.05], down), 0.0, true),
                ),
                DemoStep::new(
                    "lower and release",
                    Keyframe::linear(grip(t, [MIDDLE_SLOT_X, lay_y, lay_z], down), 1.0, true),
                ),
            ],
        })
    }
}
