//! place_wine_at_rack_location: lay the wine bottle in one slot of the rack.
//!
//! **The task.** A wine bottle stands on the table beside a rack with three slots; the robot
//! grasps the bottle by the neck from the side, turns it to lie horizontally, slides it over the
//! rack and lets it drop into the variation's slot. RLBench's three variations: 0 the middle
//! slot, 1 the left one (+x of the middle), 2 the right one (-x).
//!
//! **Randomized.** The task yaw in [-pi/4, pi/4] and position; bottle and rack are fixed in the
//! task frame.
//!
//! **Success.** The bottle touches a 2 cm-radius cylinder along the chosen slot's axis, and
//! the gripper holds nothing (each slot has such a cylinder; only the variation's counts).
//!
//! The bottle lies with its neck towards +y and its body over both cross bars; RLBench's
//! waypoints place the Panda's grip differently along the slot.

use crate::frames::{grip, gripper_rotation};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct PlaceWineAtRackLocation;

const BOTTLE_XY: [f64; 2] = [0.099, -0.284];
const BODY: (f64, f64) = (0.03, 0.18);
const NECK: (f64, f64) = (0.012, 0.073);
/// Height of the grasp on the neck, from the bottle's base.
const GRASP_HEIGHT: f64 = 0.222;
/// The slots by variation: name and x of the slot axis in T.
const SLOTS: [(&str, f64); 3] = [("middle", 0.051), ("left", 0.170), ("right", -0.065)];
const SLOT_AXIS_Z: f64 = 0.113;
const SLOT_Y: (f64, f64) = (0.175, 0.375);

impl Task for PlaceWineAtRackLocation {
    fn name(&self) -> &'static str {
        "place_wine_at_rack_location"
    }

    fn description(&self) -> &'static str {
        "lay the wine bottle in the named slot (middle, left or right) of the rack"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.13, -0.32], [0.23, 0.45])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_4)
    }

    fn variation_count(&self) -> usize {
        SLOTS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let (location, slot_x) = SLOTS[variation];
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
                    DVec3::new(slot_x, slot_centre_y, SLOT_AXIS_Z),
                    DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                ),
        };
        Ok(Scene {
            descriptions: vec![
                format!("stack the wine bottle to the {location} of the rack"),
                format!("slide the bottle onto the {location} part of the rack"),
                format!("put the wine on the {location}"),
                format!("leave the wine on the {location} section of the shelf"),
                format!("grasp the bottle and put it away on the {location}"),
            ],
            checks: vec![
                Check::new(format!("bottle in the {location} slot"), Condition::detected(bottle, slot)),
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
                    Keyframe::planned(grip(t, [slot_x, lay_y - 0.2, lay_z + 0.05], down), 0.0, true),
                ),
                DemoStep::new(
                    "slide over the slot",
                    Keyframe::linear(grip(t, [slot_x, lay_y, lay_z + 0.05], down), 0.0, true),
                ),
                DemoStep::new("lower and release", Keyframe::linear(grip(t, [slot_x, lay_y, lay_z], down), 1.0, true)),
            ],
        })
    }
}
