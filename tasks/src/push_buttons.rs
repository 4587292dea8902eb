//! push_buttons: press one, two or three coloured buttons in order.
//!
//! **The task.** Three push buttons stand on the table, each a coloured base with a red cap;
//! the robot closes its gripper almost fully and presses the named buttons' caps straight down,
//! one after the other. Each cap rides on a sprung prismatic joint and pops back up when
//! released. RLBench's 50 variations: the button colours come from its own 18-colour list (the
//! colour list without red and lime), taken as the ordered triples of `itertools.permutations`;
//! variation v colours the buttons with triple v / 3 and asks for the first 1 + v % 3 of them
//! in order (variation 0: the maroon button alone).
//!
//! **Randomized.** The task yaw (full turn) and position; the three buttons placed by the spawn
//! rules in a 0.516 x 0.678 m boundary (yaw +-180 deg, centres at least 0.10 m apart, no
//! overlaps); the colours of the buttons not to be pressed, distinct colours drawn from the 18
//! without the ones to press.
//!
//! **Success.** A latched sequence: each button to press has had its cap pressed more than 1 mm
//! below its start at some success check (after each physics step of the arm's path), in the
//! named order (a momentary press counts; a press out of order is not counted).
//!
//! The scripted press goes 8 mm down, inside the cap's 10 mm travel; RLBench's waypoint goes
//! 13 mm, which with this kinematic arm would push against the joint's end stop. RLBench turns
//! a pressed button's cap green; here the colours are fixed when the scene is built.

use crate::colors;
use crate::frames::{grip, top_down, PAD_BELOW_TCP};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition};
use harness::execute::Keyframe;
use harness::math::DPose3;
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub struct PushButtons;

const CAP_TOP: f64 = 0.029;
/// The base's half width (the cap lies inside it).
const BASE_HALF: f64 = 0.05;
const MAX_TARGET_BUTTONS: usize = 3;
const MAX_VARIATIONS: usize = 50;
/// RLBench's push_buttons colour list, as indices into [`colors::COLORS`]: all but red and lime.
const BUTTON_COLORS: [usize; 18] = [1, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19];
const CAP_RED: [f32; 4] = [1.0, 0.0, 0.0, 1.0];

/// The `index`-th ordered triple of distinct entries of [`BUTTON_COLORS`], in the order of
/// Python's `itertools.permutations(colors, 3)`.
fn permutation(index: usize) -> [usize; 3] {
    let n = BUTTON_COLORS.len();
    let mut left: Vec<usize> = BUTTON_COLORS.to_vec();
    let mut rest = index % (n * (n - 1) * (n - 2));
    let mut out = [0; 3];
    for (k, o) in out.iter_mut().enumerate() {
        // Triples sharing this position's choice: the completions of the later positions.
        let block: usize = (k + 1..3).map(|j| n - j).product();
        *o = left.remove(rest / block);
        rest %= block;
    }
    out
}

impl Task for PushButtons {
    fn name(&self) -> &'static str {
        "push_buttons"
    }

    fn description(&self) -> &'static str {
        "push the named buttons down, in order"
    }

    /// The spawn plane (0.516 x 0.678 m): the buttons are spawned wholly inside it, so it is the
    /// task model's extent that RLBench fits into the workspace.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.258, -0.339], [0.258, 0.339])
    }

    fn variation_count(&self) -> usize {
        let n = BUTTON_COLORS.len();
        (n * (n - 1) * (n - 2) * MAX_TARGET_BUTTONS).min(MAX_VARIATIONS)
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let model = PropModel::builtin("push_button.urdf")?;
        let to_push = 1 + variation % MAX_TARGET_BUTTONS;
        let mut button_colors = permutation(variation / MAX_TARGET_BUTTONS);
        let mut spawner = Spawner::new(&[Boundary::new([-0.258, -0.339], [0.258, 0.339])]);
        let mut places = Vec::new();
        for i in 0..3 {
            let p = spawner
                .sample(rng, Footprint::Rect([BASE_HALF, BASE_HALF]), FULL_TURN, 0.10)
                .map_err(|e| e.infeasible(self.name(), &format!("button {i}")))?;
            places.push(p);
        }
        // The buttons not to press get distinct random colours from those not to be pressed.
        let mut spare: Vec<usize> =
            BUTTON_COLORS.iter().copied().filter(|c| !button_colors[..to_push].contains(c)).collect();
        for c in button_colors.iter_mut().skip(to_push) {
            *c = spare.remove(rng.random_range(0..spare.len()));
        }
        let names: Vec<&str> = button_colors.iter().map(|&c| colors::COLORS[c].0).collect();
        let mut joints = Vec::new();
        for (i, p) in places.iter().enumerate() {
            let base = colors::rgba(button_colors[i]);
            let prop = world.add_prop(
                &format!("button_{i}"),
                &model,
                p.pose(t, 0.0),
                true,
                &[],
                &[("base", base), ("cap", CAP_RED)],
            );
            joints.push(prop.joint("cap_joint").expect("the button has a cap joint").clone());
        }
        let rot = top_down(0.0);
        let mut demo = Vec::new();
        for (k, p) in places.iter().take(to_push).enumerate() {
            let above = grip(t, [p.xy[0], p.xy[1], 0.092], rot);
            let pressed = grip(t, [p.xy[0], p.xy[1], CAP_TOP - 0.008 + PAD_BELOW_TCP], rot);
            // The first approach may ignore the buttons, as RLBench's; from a pressed cap to the
            // next button the planner keeps the fingers off the others.
            demo.push(DemoStep::new(
                &format!("above the {} button, close to 0.1", names[k]),
                Keyframe::planned(above, 0.1, k == 0),
            ));
            demo.push(DemoStep::new(&format!("press the {} button", names[k]), Keyframe::linear(pressed, 0.1, true)));
        }
        let mut rtn = [
            format!("push the {} button", names[0]),
            format!("press the {} button", names[0]),
            format!("push down the button with the {} base", names[0]),
        ];
        for name in names.iter().take(to_push).skip(1) {
            rtn[0] += &format!(", then push the {name} button");
            rtn[1] += &format!(", then press the {name} button");
            rtn[2] += &format!(", then the {name} one");
        }
        let order = names[..to_push].join(", then ");
        let members = joints.iter().take(to_push).map(|j| Condition::joint_moved(world, j, 0.001)).collect();
        Ok(Scene {
            descriptions: rtn.to_vec(),
            checks: vec![Check::new(
                if to_push == 1 {
                    format!("{order} button pressed > 1 mm (latched)")
                } else {
                    format!("buttons pressed > 1 mm in order: {order} (latched)")
                },
                Condition::sequence(members),
            )],
            demo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutations_follow_itertools_order() {
        let name = |p: [usize; 3]| p.map(|c| colors::COLORS[c].0);
        assert_eq!(name(permutation(0)), ["maroon", "green", "blue"]);
        assert_eq!(name(permutation(1)), ["maroon", "green", "navy"]);
        assert_eq!(name(permutation(15)), ["maroon", "green", "white"]);
        assert_eq!(name(permutation(16)), ["maroon", "blue", "green"]);
        assert_eq!(name(permutation(17)), ["maroon", "blue", "navy"]);
        // 17 * 16 triples start with maroon; the next starts with green, then maroon, blue.
        assert_eq!(name(permutation(272)), ["green", "maroon", "blue"]);
        assert_eq!(name(permutation(18 * 17 * 16 - 1)), ["white", "black", "rose"]);
        let all: std::collections::HashSet<[usize; 3]> = (0..18 * 17 * 16).map(permutation).collect();
        assert_eq!(all.len(), 18 * 17 * 16);
    }

    #[test]
    fn fifty_variations() {
        assert_eq!(PushButtons.variation_count(), 50);
    }
}
