//! stack_blocks: stack two, three or four blocks of one colour on the pad.
//!
//! **The task.** Four target blocks of one colour and four distractor blocks (5 cm cubes,
//! 0.125 kg) lie around a pad; the robot picks target blocks one at a time and drops them onto
//! the pad, one on the other. RLBench's 60 variations: variation v stacks 2 + v % 3 blocks of
//! colour v / 3 of the colour list (variation 0: two red blocks).
//!
//! **Randomized.** The task yaw (full turn) and position; all eight blocks placed by the spawn
//! rules over four boundaries around the pad (area-weighted choice, yaw +-180 deg, centres at
//! least 0.10 m apart within a boundary, no overlaps); one random colour other than the
//! target's shared by the four distractors (RLBench draws two and, through
//! `color_choices[int(i / 4)]` with i < 4, uses only the first).
//!
//! **Success.** At least as many target blocks as the variation stacks overlap a 1 x 1 cm
//! column standing 20 cm tall on the pad's centre, and the gripper holds nothing.
//!
//! The scripted demo grasps a block near the pad with its closing axis square to the pad's
//! direction, so the open pads stay off the stack.

use crate::colors;
use crate::frames::{grip, top_down};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::math::{DPose3, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;

pub struct StackBlocks;

const HALF: f64 = 0.025;
const PAD_HALF: [f64; 3] = [0.0375, 0.0375, 0.025];
/// RLBench's `MAX_STACKED_BLOCKS`: each colour has variations stacking 2, 3 and 4 blocks.
const STACK_COUNTS: usize = 3;
const TARGETS: usize = 4;
const DISTRACTORS: usize = 4;
const BOUNDARIES: [Boundary; 4] = [
    Boundary::new([-0.3, 0.045], [0.3, 0.405]),
    Boundary::new([-0.3, -0.405], [0.3, -0.045]),
    Boundary::new([0.05, -0.05], [0.3, 0.05]),
    Boundary::new([-0.3, -0.05], [-0.05, 0.05]),
];
const NUMBERS: [&str; 5] = ["zero", "one", "two", "three", "four"];

/// Blocks whose centre is this close to the pad's are grasped with the pads clear of it.
const NEAR_PAD: f64 = 0.16;

/// The closing-axis yaw (in T) for grasping a block at `xy` turned by `yaw`. Quarter turns of a
/// cube look the same, so any of four will do: the one nearest zero, or, for a block near the
/// pad, the one whose closing axis is most nearly square to the direction of the pad, so the
/// open pads do not come down on the stack (or take a stacked block along).
fn grasp_yaw(xy: [f64; 2], yaw: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, PI};
    let base = yaw - (yaw / FRAC_PI_2).round() * FRAC_PI_2;
    if xy[0].hypot(xy[1]) >= NEAR_PAD {
        return base;
    }
    let to_pad = (-xy[1]).atan2(-xy[0]);
    let across = |c: f64| (c - to_pad).cos().abs();
    let best = if across(base + FRAC_PI_2) < across(base) { base + FRAC_PI_2 } else { base };
    // The closing axis has no sign: of the two yaws giving it, the one nearest zero.
    best - (best / PI).round() * PI
}

impl Task for StackBlocks {
    fn name(&self) -> &'static str {
        "stack_blocks"
    }

    fn description(&self) -> &'static str {
        "stack two to four blocks of the named colour on the pad"
    }

    /// The spawn planes' extent, 1 cm short of it in x on each side: the planes are exactly
    /// 0.60 m deep, as deep as the estimated workspace (rlbench18.md 1.1), so RLBench's strict
    /// fit could never place them; the blocks may lie up to 1 cm outside that estimate.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.29, -0.405], [0.29, 0.405])
    }

    fn variation_count(&self) -> usize {
        colors::COLORS.len() * STACK_COUNTS
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let color_index = variation / STACK_COUNTS;
        let stack = 2 + variation % STACK_COUNTS;
        let color = colors::COLORS[color_index].0;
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
        // RLBench colours the distractors before spawning: two distinct other colours, of which
        // every distractor takes the first.
        let first = colors::other(rng, &[color_index]);
        let _second = colors::other(rng, &[color_index, first]);
        let distractor = colors::rgba(first);
        let mut spawner = Spawner::new(&BOUNDARIES);
        let mut targets = Vec::new();
        let mut target_places = Vec::new();
        for i in 0..TARGETS + DISTRACTORS {
            let is_target = i < TARGETS;
            let place = spawner
                .sample(rng, Footprint::Rect([HALF, HALF]), FULL_TURN, 0.10)
                .map_err(|e| e.infeasible(self.name(), &format!("block {i}")))?;
            let name = if is_target { format!("{color}_block_{i}") } else { format!("distractor_{}", i - TARGETS) };
            let id = world.add_object(ObjectSpec::cuboid(
                &name,
                DVec3::splat(HALF),
                place.pose(t, HALF),
                0.125,
                if is_target { colors::rgba(color_index) } else { distractor },
            ));
            if is_target {
                targets.push(id);
                target_places.push((place.xy, place.yaw));
            }
        }
        let column = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(0.0, 0.0, 0.125)),
            DVec3::new(0.005, 0.005, 0.1),
        );
        let mut demo = Vec::new();
        for (k, (xy, yaw)) in target_places.iter().take(stack).enumerate() {
            let rot = top_down(grasp_yaw(*xy, *yaw));
            let at = |z: f64| grip(t, [xy[0], xy[1], z], rot);
            // RLBench's drop zone rises 6 cm per block already stacked.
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
            if k + 1 < stack {
                demo.push(DemoStep::new(
                    &format!("block {k}: back up"),
                    Keyframe::planned(pad_at(over_pad), 1.0, true),
                ));
            }
        }
        Ok(Scene {
            descriptions: vec![
                format!("stack {stack} {color} blocks"),
                format!("place {stack} of the {color} cubes on top of each other"),
                format!("pick up and set down {stack} {color} blocks on top of each other"),
                format!("build a tall tower out of {stack} {color} cubes"),
                format!("arrange {stack} {color} blocks in a vertical stack on the table top"),
                format!("set {stack} {color} cubes on top of each other"),
            ],
            checks: vec![
                Check::new(
                    format!("{} {color} blocks on the pad's centre column", NUMBERS[stack]),
                    Condition::DetectedSeveral { objects: targets, region: column, n: stack },
                ),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Whether `a` and `b` differ by a whole number of quarter turns.
    fn quarter_turns_apart(a: f64, b: f64) -> bool {
        let r = (a - b) / FRAC_PI_2;
        (r - r.round()).abs() < 1e-9
    }

    #[test]
    fn grasp_yaw_follows_the_block_and_keeps_the_pads_off_the_pad() {
        for &(xy, yaw) in &[([0.1, 0.0], 0.1), ([0.0, -0.09], -0.7), ([0.08, 0.08], 2.9), ([-0.12, 0.03], -3.0)] {
            let g = grasp_yaw(xy, yaw);
            assert!(quarter_turns_apart(g, yaw), "{g} is not a quarter turn of {yaw}");
            assert!(g.abs() <= FRAC_PI_2 + 1e-9, "{g} not the nearest zero of its axis");
            let to_pad = (-xy[1]).atan2(-xy[0]);
            assert!(
                (g - to_pad).cos().abs() <= (PI / 4.0).cos() + 1e-9,
                "closing axis {g} points at the pad ({to_pad})"
            );
        }
        // Away from the pad: the quarter turn nearest zero.
        assert!((grasp_yaw([0.25, 0.2], 1.4) - (1.4 - FRAC_PI_2)).abs() < 1e-12);
        assert!((grasp_yaw([0.25, 0.2], 0.3) - 0.3).abs() < 1e-12);
    }
}
