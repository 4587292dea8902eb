//! stack_blocks: stack two red blocks on the green pad.
//!
//! **The task.** Four red and four distractor blocks (5 cm cubes, 0.125 kg) lie around a pad;
//! the robot picks red blocks one at a time and drops them onto the pad, one on the other
//! (RLBench variation 0: two red blocks).
//!
//! **Randomized.** The task yaw (full turn) and position; all eight blocks over four spawn
//! areas around the pad (area-weighted choice, yaw +-180 deg, centres at least 0.10 m apart);
//! one random non-red colour shared by the four distractors.
//!
//! **Success.** At least two red blocks overlap a 1 x 1 cm column standing 20 cm tall on the
//! pad's centre, and the gripper holds nothing.

use crate::colors;
use crate::frames::{grip, top_down};
use crate::sampling::{spawn, SpawnArea};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::math::{DPose3, DQuat, DVec3};
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec, World};
use rand_chacha::ChaCha8Rng;

pub struct StackBlocks;

const HALF: f64 = 0.025;
const PAD_HALF: [f64; 3] = [0.0375, 0.0375, 0.025];
/// Blocks to stack in variation 0.
const STACK: usize = 2;

impl Task for StackBlocks {
    fn name(&self) -> &'static str {
        "stack_blocks"
    }

    fn description(&self) -> &'static str {
        "stack two red blocks on the pad"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.33, -0.43], [0.33, 0.43])
    }

    fn build(&self, world: &mut World, t: &DPose3, rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let mut pad = ObjectSpec::cuboid(
            "pad",
            DVec3::from_array(PAD_HALF),
            *t * DPose3::from_translation(DVec3::new(0.0, 0.0, PAD_HALF[2])),
            1.0,
            [0.1, 0.55, 0.1, 1.0],
        );
        pad.kind = BodyKind::Fixed;
        pad.graspable = false;
        world.add_object(pad);
        let areas = [
            SpawnArea { min: [-0.3, 0.045], max: [0.3, 0.405] },
            SpawnArea { min: [-0.3, -0.405], max: [0.3, -0.045] },
            SpawnArea { min: [0.05, -0.05], max: [0.3, 0.05] },
            SpawnArea { min: [-0.3, -0.05], max: [-0.05, 0.05] },
        ];
        let places = spawn(rng, &areas, 8, 0.10, &[[0.0, 0.0]]).ok_or_else(|| TaskError::Infeasible {
            task: self.name().into(),
            seed: 0,
            attempts: 1,
            last: "blocks do not fit".into(),
        })?;
        let distractor = colors::rgba(colors::other(rng, &[0]));
        let mut red = Vec::new();
        let mut red_places = Vec::new();
        for (i, (xy, yaw)) in places.iter().enumerate() {
            let is_red = i < 4;
            let pose = *t * DPose3::from_parts(DVec3::new(xy[0], xy[1], HALF), DQuat::from_rotation_z(*yaw));
            let name = if is_red { format!("red_block_{i}") } else { format!("distractor_{}", i - 4) };
            let id = world.add_object(ObjectSpec::cuboid(
                &name,
                DVec3::splat(HALF),
                pose,
                0.125,
                if is_red { colors::rgba(0) } else { distractor },
            ));
            if is_red {
                red.push(id);
                red_places.push((*xy, *yaw));
            }
        }
        let column = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(0.0, 0.0, 0.125)),
            DVec3::new(0.005, 0.005, 0.1),
        );
        let mut demo = Vec::new();
        for (k, (xy, yaw)) in red_places.iter().take(STACK).enumerate() {
            // Quarter turns of a cube look the same: grasp at the yaw nearest zero.
            let q = std::f64::consts::FRAC_PI_2;
            let grasp_yaw = yaw - (yaw / q).round() * q;
            let rot = top_down(grasp_yaw);
            let at = |z: f64| grip(t, [xy[0], xy[1], z], rot);
            let over_pad = 0.025 + 0.08 + 0.06 * k as f64 + 0.05;
            let pad_at = |z: f64| grip(t, [0.0, 0.0, z], top_down(0.0));
            demo.push(DemoStep::new(&format!("block {k}: above"), Keyframe::planned(at(HALF + 0.10), 1.0, false)));
            demo.push(DemoStep::new(&format!("block {k}: grasp"), Keyframe::planned(at(HALF), 0.0, true)));
            demo.push(DemoStep::new(&format!("block {k}: lift"), Keyframe::planned(at(HALF + 0.20), 0.0, true)));
            demo.push(DemoStep::new(
                &format!("block {k}: over the pad"),
                Keyframe::planned(pad_at(over_pad), 0.0, false),
            ));
            demo.push(DemoStep::new(
                &format!("block {k}: drop"),
                Keyframe::planned(pad_at(over_pad - 0.05), 1.0, true),
            ));
            if k + 1 < STACK {
                demo.push(DemoStep::new(
                    &format!("block {k}: back up"),
                    Keyframe::planned(pad_at(over_pad), 1.0, true),
                ));
            }
        }
        Ok(Scene {
            checks: vec![
                Check::new(
                    "two red blocks on the pad's centre column",
                    Condition::DetectedSeveral { objects: red, region: column, n: STACK },
                ),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo,
        })
    }
}
