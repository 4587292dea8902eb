//! push_buttons: press the maroon button.
//!
//! **The task.** Three push buttons stand on the table; the robot closes its gripper almost
//! fully and presses the maroon one straight down (RLBench variation 0: one button, maroon).
//! Each cap rides on a sprung prismatic joint and pops back up when released.
//!
//! **Randomized.** The task yaw (full turn) and position; the three buttons' places inside a
//! 0.516 x 0.678 m area (yaw +-180 deg, at least 0.10 m apart); the colours of the two other
//! buttons, two distinct colours drawn from RLBench's list without red, lime and maroon.
//!
//! **Success.** The maroon cap has been pressed more than 1 mm below its start at any physics
//! step (a latched sequence: a momentary press counts).
//!
//! The scripted press goes 8 mm down, inside the cap's 10 mm travel; RLBench's waypoint goes
//! 13 mm, which with this kinematic arm would push against the joint's end stop.

use crate::colors;
use crate::frames::{grip, top_down, PAD_BELOW_TCP};
use crate::sampling::{spawn, SpawnArea};
use harness::conditions::{Check, Condition};
use harness::execute::Keyframe;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::World;
use rand_chacha::ChaCha8Rng;

pub struct PushButtons;

const CAP_TOP: f64 = 0.029;

impl Task for PushButtons {
    fn name(&self) -> &'static str {
        "push_buttons"
    }

    fn description(&self) -> &'static str {
        "push the maroon button down"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.31, -0.39], [0.31, 0.39])
    }

    fn build(&self, world: &mut World, t: &DPose3, rng: &mut ChaCha8Rng) -> Result<Scene, TaskError> {
        let model = PropModel::builtin("push_button.urdf")?;
        let area = SpawnArea { min: [-0.258, -0.339], max: [0.258, 0.339] };
        let places = spawn(rng, &[area], 3, 0.10, &[]).ok_or_else(|| TaskError::Infeasible {
            task: self.name().into(),
            seed: 0,
            attempts: 1,
            last: "buttons do not fit".into(),
        })?;
        let first = colors::other(rng, &[0, 1, 2]);
        let second = colors::other(rng, &[0, 1, 2, first]);
        let mut target_joint = None;
        let mut target_xy = [0.0; 2];
        for (i, (xy, yaw)) in places.iter().enumerate() {
            let color = colors::rgba([1, first, second][i]);
            let pose = *t * DPose3::from_parts(DVec3::new(xy[0], xy[1], 0.0), DQuat::from_rotation_z(*yaw));
            let prop = world.add_prop(&format!("button_{i}"), &model, pose, true, &[], &[("cap", color)]);
            if i == 0 {
                target_joint = prop.joint("cap_joint").cloned();
                target_xy = *xy;
            }
        }
        let joint = target_joint.expect("the button has a cap joint");
        let rot = top_down(0.0);
        let above = grip(t, [target_xy[0], target_xy[1], 0.092], rot);
        let pressed = grip(t, [target_xy[0], target_xy[1], CAP_TOP - 0.008 + PAD_BELOW_TCP], rot);
        Ok(Scene {
            checks: vec![Check::new(
                "maroon button pressed > 1 mm (latched)",
                Condition::sequence(vec![Condition::joint_moved(world, &joint, 0.001)]),
            )],
            demo: vec![
                DemoStep::new("above the maroon button, close to 0.1", Keyframe::planned(above, 0.1, true)),
                DemoStep::new("press down", Keyframe::linear(pressed, 0.1, true)),
            ],
        })
    }
}
