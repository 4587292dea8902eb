//! meat_off_grill: take the chicken or the steak off the grill and put it down beside it.
//!
//! **The task.** A grill stands on the table with a piece of chicken and a steak on its grate.
//! The robot picks the named piece up from above, carries it beside the grill and lets go about
//! 0.3 m above the table, so it drops the rest of the way. RLBench's two variations name the
//! piece: 0 chicken ("take the chicken off the grill"), 1 steak.
//!
//! **Randomized.** The task pose only: yaw over the full turn and a position that keeps the
//! grill and the place beside it inside the workspace (RLBench's default placement). The meat
//! lies at fixed places of the grate.
//!
//! **Success.** The named piece overlaps the 0.20 x 0.30 x 0.12 m box on the table beside the
//! grill (RLBench's `success` sensor), and the gripper holds nothing.
//!
//! The meat is modelled as boxes (chicken 0.12 x 0.06 x 0.05 m, 0.2 kg; steak 0.12 x 0.07 x 0.02
//! m, 0.15 kg): the spec's estimates, the steak 1 cm narrower so that the 2F-85's 85 mm opening
//! closes across it with room to spare. Both are graspable.

use crate::frames::{grip, top_down};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct MeatOffGrill;

/// The grate's top above the table (prop file).
const GRATE_TOP: f64 = 0.30;

/// A piece of meat: name, size (x across the grasp, y along it, z), mass, where it lies on the
/// grate (T), colour.
struct Meat {
    name: &'static str,
    size: [f64; 3],
    mass: f64,
    xy: [f64; 2],
    rgba: [f32; 4],
}

const MEAT: [Meat; 2] = [
    Meat { name: "chicken", size: [0.06, 0.12, 0.05], mass: 0.2, xy: [0.0, -0.12], rgba: [0.85, 0.62, 0.35, 1.0] },
    Meat { name: "steak", size: [0.07, 0.12, 0.02], mass: 0.15, xy: [0.0, 0.12], rgba: [0.55, 0.16, 0.12, 1.0] },
];

/// RLBench's `success` sensor: a box on the table beside the grill (centre and half extents in
/// T; the grill spans x -0.15 to 0.15).
const PLACE_CENTRE: [f64; 3] = [0.30, 0.0, 0.06];
const PLACE_HALF: [f64; 3] = [0.10, 0.15, 0.06];
/// The tool centre's height above the table at release: the meat falls the rest of the way.
const RELEASE_Z: f64 = 0.30;

impl Task for MeatOffGrill {
    fn name(&self) -> &'static str {
        "meat_off_grill"
    }

    fn description(&self) -> &'static str {
        "take the chicken or the steak off the grill and set it down beside it"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.16, -0.29], [0.41, 0.29])
    }

    fn variation_count(&self) -> usize {
        MEAT.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        _rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let grill = PropModel::builtin("grill.urdf")?;
        world.add_prop("grill", &grill, *t, true, &[], &[]);
        let mut ids = Vec::new();
        for m in &MEAT {
            let [sx, sy, sz] = m.size;
            ids.push(world.add_object(ObjectSpec {
                name: m.name.into(),
                parts: vec![(Geometry::Box { half_extents: DVec3::new(sx, sy, sz) * 0.5 }, DPose3::IDENTITY)],
                pose: *t * DPose3::from_translation(DVec3::new(m.xy[0], m.xy[1], GRATE_TOP + sz * 0.5)),
                kind: BodyKind::Dynamic,
                mass: m.mass,
                friction: 0.8,
                rgba: m.rgba,
                graspable: true,
            }));
        }
        let meat = &MEAT[variation];
        let beside = Region::world_box(
            *t * DPose3::from_translation(DVec3::from_array(PLACE_CENTRE)),
            DVec3::from_array(PLACE_HALF),
        );
        // Top-down, closing across the piece; the pads' lower ends 3 mm above the grate.
        let rot = top_down(0.0);
        let grasp_z = GRATE_TOP + 0.023;
        let above = GRATE_TOP + 0.15;
        let [mx, my] = meat.xy;
        let name = meat.name;
        Ok(Scene {
            descriptions: vec![
                format!("take the {name} off the grill"),
                format!("pick up the {name} and place it next to the grill"),
                format!("remove the {name} from the grill and set it down to the side"),
            ],
            checks: vec![
                Check::new(format!("the {name} beside the grill"), Condition::detected(ids[variation], beside)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new(
                    &format!("above the {name}"),
                    Keyframe::planned(grip(t, [mx, my, above], rot), 1.0, false),
                ),
                DemoStep::new(
                    &format!("grasp the {name}"),
                    Keyframe::linear(grip(t, [mx, my, grasp_z], rot), 0.0, true),
                ),
                DemoStep::new("lift", Keyframe::linear(grip(t, [mx, my, above], rot), 0.0, true)),
                DemoStep::new(
                    "beside the grill",
                    Keyframe::planned(grip(t, [PLACE_CENTRE[0], PLACE_CENTRE[1], RELEASE_Z + 0.10], rot), 0.0, false),
                ),
                DemoStep::new(
                    "down and release",
                    Keyframe::linear(grip(t, [PLACE_CENTRE[0], PLACE_CENTRE[1], RELEASE_Z], rot), 1.0, true),
                ),
                // The released piece is still falling when the gripper has opened: it lands
                // while the arm backs away (success is checked along the way).
                DemoStep::new(
                    "back away",
                    Keyframe::linear(grip(t, [PLACE_CENTRE[0], PLACE_CENTRE[1], RELEASE_Z + 0.10], rot), 1.0, false),
                ),
            ],
        })
    }
}
