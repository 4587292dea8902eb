//! put_item_in_drawer: open a drawer of the chest and put the block lying on the chest into it.
//!
//! **The task.** The chest of drawers of open_drawer stands on the table with a 4 cm block on
//! its top. The robot pulls the chosen drawer open by its handle, lets go and backs off, picks
//! the block up from above and drops it into the opened drawer. RLBench's three variations
//! choose the drawer: 0 bottom ("put the item in the bottom drawer"), 1 middle, 2 top.
//!
//! **Randomized.** The task pose only (RLBench's `base_rotation_bounds`): yaw in [-pi/8, pi/8]
//! and a position that keeps the chest and its pulled-out drawer inside the workspace. The block
//! lies at a fixed place on the chest's top.
//!
//! **Success.** The block overlaps the 0.30 x 0.30 x 0.075 m box standing on the chosen
//! drawer's floor and moving with it (RLBench's `success_<drawer>` sensor). RLBench asks
//! nothing more: the gripper may still hold the block.

use crate::frames::{grip, gripper_rotation};
use crate::open_drawer::{pull_steps, OpenDrawer, DRAWERS};
use harness::conditions::{Check, Condition, Frame, Region, Volume};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct PutItemInDrawer;

/// The block: a 4 cm cube of 0.064 kg (RLBench's `item`), lying on the chest's top at this
/// place of T (the chest's frame; the top plate's upper face is 0.466 m above the table).
const ITEM_SIZE: f64 = 0.04;
const ITEM_XY: [f64; 2] = [0.025, 0.025];
const CHEST_TOP: f64 = 0.466;
/// How far a drawer's floor lies below its joint origin (its upper face; prop file).
const FLOOR_BELOW_JOINT: f64 = 0.051;
/// The success box on each drawer's floor: half extents, and its centre in the drawer's frame.
const BOX_HALF: [f64; 3] = [0.15, 0.15, 0.0375];
/// Where the block is let go, in T: over the pulled-out drawer, 12.5 cm in front of the chest
/// (RLBench's w10, chest-relative), and how far the tool centre is above the drawer's floor
/// there (RLBench's 9.3 cm: the block falls about 6 cm).
const DROP_Y: f64 = 0.32;
const DROP_ABOVE_FLOOR: f64 = 0.093;
/// How far the gripper backs off after letting go of the handle (RLBench's w4).
const BACK_OFF: f64 = 0.11;
/// The pull's approach, turned this far (degrees) about z from square on. Square on, the
/// UR5's upper arm passes low over the drawer's near side and, the drawer pulled out, sinks
/// into it; once the handle is let go, the contact's depenetration shoots the drawer shut at
/// over 1 m/s (71 of 100 test seeds succeeded so). Turned 30 deg, the elbow stands clear of the
/// drawer (open_drawer's middle drawer needs the same turn).
const PULL_TURN: f64 = -30.0;
/// Where the tool centre grips the bar: 12 mm in front of its axis, where open_drawer grips at
/// 5 mm. The drawer overruns the gripper by about a centimetre when the pull stops, and with
/// the deeper grip the pads' corners (the approach is turned) press into the drawer's front;
/// letting go then kicks the drawer back shut at about 0.4 m/s (12 cm in one scene, seed 12).
/// open_drawer ends at the pull, so only this task meets it. Over 100 test seeds of variation 0
/// the demo succeeded 98 times at 8 mm and 100 times at 12 mm.
const PULL_SHORT_OF_BAR: f64 = 0.012;
/// The block's grasp, tilted this far (degrees) from top-down towards +x of T (away from the
/// robot): the chest's top is 0.47 m above the table, and a top-down UR5 with the 2F-85 does not
/// reach it anywhere the chest may stand (RLBench's Panda does); tilted 40 deg it does.
const BLOCK_TILT: f64 = 40.0;

impl Task for PutItemInDrawer {
    fn name(&self) -> &'static str {
        "put_item_in_drawer"
    }

    fn description(&self) -> &'static str {
        "open a drawer (bottom, middle or top) and put the block from the chest's top into it"
    }

    /// open_drawer's chest, placed as open_drawer places it.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        OpenDrawer.footprint()
    }

    fn yaw_range(&self) -> (f64, f64) {
        OpenDrawer.yaw_range()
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
        let (option, joint_name, handle_z, ..) = DRAWERS[variation];
        let chest = PropModel::builtin("chest_of_drawers.urdf")?;
        let prop = world.add_prop("chest", &chest, *t, true, &[], &[]);
        let link_name = joint_name.trim_end_matches("_joint");
        let drawer = prop.link(link_name).expect("the chest has three drawers");
        let item = world.add_object(ObjectSpec {
            name: "item".into(),
            parts: vec![(Geometry::Box { half_extents: DVec3::splat(ITEM_SIZE / 2.0) }, DPose3::IDENTITY)],
            pose: *t * DPose3::from_translation(DVec3::new(ITEM_XY[0], ITEM_XY[1], CHEST_TOP + ITEM_SIZE / 2.0)),
            kind: BodyKind::Dynamic,
            mass: 0.064,
            friction: 0.8,
            rgba: [0.15, 0.45, 0.85, 1.0],
            graspable: true,
        });
        let in_drawer = Region {
            volume: Volume::Box(DVec3::from_array(BOX_HALF)),
            frame: Frame::Object(drawer),
            pose: DPose3::from_translation(DVec3::new(0.0, 0.0, -FLOOR_BELOW_JOINT + BOX_HALF[2])),
        };

        let mut demo = pull_steps(t, variation, PULL_TURN, PULL_SHORT_OF_BAR);
        // Let go of the handle where the pull ends, then back straight off it.
        let pulled = demo.last().expect("a pull has steps").keyframe.clone();
        demo.last_mut().unwrap().keyframe.gripper_open = 1.0;
        let away = t.rotation * DVec3::Y * BACK_OFF;
        let back_off = DPose3::from_parts(pulled.pose.translation + away, pulled.pose.rotation);
        demo.push(DemoStep::new("back off the handle", Keyframe::linear(back_off, 1.0, false)));
        // The block from above, tilted away from the robot, the pads closing across T's y.
        let tilt = BLOCK_TILT.to_radians();
        let rot = gripper_rotation(DVec3::new(tilt.sin(), 0.0, -tilt.cos()), DVec3::Y);
        let [ix, iy] = ITEM_XY;
        let grasp_z = CHEST_TOP + ITEM_SIZE / 2.0 + 0.011;
        let drop_z = handle_z - FLOOR_BELOW_JOINT + DROP_ABOVE_FLOOR;
        demo.extend([
            DemoStep::new("above the block", Keyframe::planned(grip(t, [ix, iy, grasp_z + 0.075], rot), 1.0, false)),
            DemoStep::new("grasp the block", Keyframe::linear(grip(t, [ix, iy, grasp_z], rot), 0.0, true)),
            DemoStep::new("lift the block", Keyframe::linear(grip(t, [ix, iy, grasp_z + 0.075], rot), 0.0, true)),
            DemoStep::new(
                &format!("over the {option} drawer"),
                Keyframe::planned(grip(t, [0.0, DROP_Y, drop_z + 0.12], rot), 0.0, false),
            ),
            DemoStep::new("down and release", Keyframe::linear(grip(t, [0.0, DROP_Y, drop_z], rot), 1.0, false)),
        ]);
        Ok(Scene {
            descriptions: vec![
                format!("put the item in the {option} drawer"),
                format!("put the block away in the {option} drawer"),
                format!("open the {option} drawer and place the block inside of it"),
                format!("leave the block in the {option} drawer"),
            ],
            checks: vec![Check::new(format!("the block in the {option} drawer"), Condition::detected(item, in_drawer))],
            demo,
        })
    }
}
