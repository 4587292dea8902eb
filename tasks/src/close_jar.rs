//! close_jar: put the lid on the jar of the variation's colour.
//!
//! **The task.** Two open jars and a lid stand on the table; the robot picks up the lid, puts
//! it on the target jar, gives it a quarter twist and lets go. RLBench's 20 variations name the
//! target jar's colour by the colour list (variation v: colour v, 0 red); the target is the
//! first jar in even variations and the second in odd ones, as RLBench's `jars[v % 2]`.
//!
//! **Randomized.** The task yaw in [-0.6 pi, 0.6 pi] and position; both jars placed by the spawn
//! rules in a 0.333 x 0.373 m boundary (yaw +-180 deg, not overlapping, centres 1 cm apart at
//! least); the other jar's colour (any but the target's). The lid stands at a fixed place of
//! the task frame.
//!
//! **Success.** The lid overlaps a 5 x 5 x 2 cm box straddling the target jar's rim, and the
//! gripper holds nothing. The lid only has to sit on the jar: there is no thread.
//!
//! RLBench's lid weighs 1.0 kg; here it is 0.1 kg, a plausible plastic lid (it is carried
//! attached, so only the drop onto the rim sees the mass).

use crate::colors;
use crate::frames::{grip, top_down};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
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
        "put the lid on the jar of the named colour"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.22, -0.33], [0.22, 0.33])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-0.6 * std::f64::consts::PI, 0.6 * std::f64::consts::PI)
    }

    fn variation_count(&self) -> usize {
        colors::COLORS.len()
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let model = PropModel::builtin("jar.urdf")?;
        let mut spawner = Spawner::new(&[Boundary::new([-0.166, -0.275], [0.166, 0.097])]);
        let mut places = Vec::new();
        for i in 0..2 {
            let p = spawner
                .sample(rng, Footprint::Disc(JAR_RADIUS), FULL_TURN, 0.01)
                .map_err(|e| e.infeasible(self.name(), &format!("jar {i}")))?;
            places.push(p);
        }
        let target_index = variation % 2;
        let color_name = colors::COLORS[variation].0;
        let distractor = colors::other(rng, &[variation]);
        for (i, p) in places.iter().enumerate() {
            let color = colors::rgba(if i == target_index { variation } else { distractor });
            world.add_prop(&format!("jar_{i}"), &model, p.pose(t, 0.0), true, &[], &[("jar", color)]);
        }
        let jar = places[target_index].xy;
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
            descriptions: vec![
                format!("close the {color_name} jar"),
                format!("screw on the {color_name} jar lid"),
                format!("grasping the lid, lift it from the table and use it to seal the {color_name} jar"),
                format!("pick up the lid from the table and put it on the {color_name} jar"),
            ],
            checks: vec![
                Check::new(format!("lid on the {color_name} jar's rim"), Condition::detected(lid, on_rim)),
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
                    &format!("above the {color_name} jar"),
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
