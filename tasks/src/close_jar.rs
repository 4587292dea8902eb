//! close_jar: put the lid on the red jar.
//!
//! **The task.** Two open jars and a lid stand on the table; the robot picks up the lid, puts
//! it on the red jar, gives it a quarter twist and lets go (RLBench variation 0: the red jar).
//!
//! **Randomized.** The task yaw in [-0.6 pi, 0.6 pi] and position; both jars' places in a
//! 0.33 x 0.37 m area (yaw +-180 deg, not overlapping); the other jar's colour (any but red).
//! The lid stands at a fixed place of the task frame.
//!
//! **Success.** The lid overlaps a 5 x 5 x 2 cm box straddling the red jar's rim, and the
//! gripper holds nothing. The lid only has to sit on the jar: there is no thread.
//!
//! RLBench's lid weighs 1.0 kg; here it is 0.1 kg, a plausible plastic lid (it is carried
//! attached, so only the drop onto the rim sees the mass).

use crate::colors;
use crate::frames::{grip, top_down};
use crate::sampling::{spawn, SpawnArea};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec, World};
use rand_chacha::ChaCha8Rng;

pub struct CloseJar;

const RIM: f64 = 0.106;
const LID_RADIUS: f64 = 0.037;
const LID_HALF_HEIGHT: f64 = 0.0105;
const LID_XY: [f64; 2] = [0.043, 0.277];
const JAR_RADIUS: f64 = 0.0455;

impl Task for CloseJar {
    fn name(&self) -> &'static str {
        "close_jar"
    }

    fn description(&self) -> &'static str {
        "put the lid on the red jar"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.22, -0.33], [0.22, 0.33])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-0.6 * std::f64::consts::PI, 0.6 * std::f64::consts::PI)
    }

    fn build(&self, world: &mut World, t: &DPose3, rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let model = PropModel::builtin("jar.urdf")?;
        let area = SpawnArea { min: [-0.166, -0.275], max: [0.166, 0.097] };
        let places = spawn(rng, &[area], 2, 2.0 * JAR_RADIUS + 0.01, &[[LID_XY[0], LID_XY[1]]]).ok_or_else(|| {
            TaskError::Infeasible { task: self.name().into(), seed: 0, attempts: 1, last: "jars do not fit".into() }
        })?;
        let other = colors::rgba(colors::other(rng, &[0]));
        let mut target = None;
        for (i, (xy, yaw)) in places.iter().enumerate() {
            let pose = *t * DPose3::from_parts(DVec3::new(xy[0], xy[1], 0.0), DQuat::from_rotation_z(*yaw));
            let color = if i == 0 { colors::rgba(0) } else { other };
            world.add_prop(&format!("jar_{i}"), &model, pose, true, &[], &[("jar", color)]);
            if i == 0 {
                target = Some(*xy);
            }
        }
        let jar = target.expect("two jars placed");
        let lid = world.add_object(ObjectSpec {
            name: "lid".into(),
            parts: vec![(Geometry::Cylinder { radius: LID_RADIUS, half_length: LID_HALF_HEIGHT }, DPose3::IDENTITY)],
            pose: *t * DPose3::from_translation(DVec3::new(LID_XY[0], LID_XY[1], LID_HALF_HEIGHT)),
            kind: BodyKind::Dynamic,
            mass: 0.1,
            friction: 0.8,
            rgba: [0.85, 0.85, 0.2, 1.0],
            graspable: true,
        });
        let on_rim = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(jar[0], jar[1], RIM + 0.005)),
            DVec3::new(0.025, 0.025, 0.01),
        );
        // The pads' lower ends 4 mm above the table; the held lid's underside is then 24 mm
        // below the tool centre.
        let grasp_z = 0.024;
        let lid_under_tcp = grasp_z;
        let place_z = RIM + lid_under_tcp + 0.005;
        let lid_rot = top_down(0.0);
        Ok(Scene {
            checks: vec![
                Check::new("lid on the red jar's rim", Condition::detected(lid, on_rim)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new(
                    "above the lid",
                    Keyframe::planned(grip(t, [LID_XY[0], LID_XY[1], 0.177], lid_rot), 1.0, false),
                ),
                DemoStep::new(
                    "grasp the lid",
                    Keyframe::linear(grip(t, [LID_XY[0], LID_XY[1], grasp_z], lid_rot), 0.0, true),
                ),
                DemoStep::new("lift", Keyframe::linear(grip(t, [LID_XY[0], LID_XY[1], 0.177], lid_rot), 0.0, true)),
                DemoStep::new(
                    "above the red jar",
                    Keyframe::planned(grip(t, [jar[0], jar[1], RIM + 0.125], lid_rot), 0.0, false),
                ),
                DemoStep::new("onto the rim", Keyframe::linear(grip(t, [jar[0], jar[1], place_z], lid_rot), 0.0, true)),
                DemoStep::new(
                    "twist and release",
                    Keyframe::linear(
                        grip(t, [jar[0], jar[1], place_z], top_down(std::f64::consts::FRAC_PI_2)),
                        1.0,
                        true,
                    ),
                ),
            ],
        })
    }
}
