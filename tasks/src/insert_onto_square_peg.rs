//! insert_onto_square_peg: put the square ring onto the peg of the named colour.
//!
//! **The task.** Three square pegs stand in a row on a bar; a square ring (a frame of four
//! 1 cm bars, 5 cm across, with a 3 cm hole) lies on the table. The robot grasps the ring from
//! above across two opposite sides, lifts it over the named peg, turns it square to the peg,
//! lowers it until its hole is about 1 cm down over the peg's top and lets go; the ring slides
//! down the peg by its own weight. The hole leaves 2.5 mm of play on each side, so the ring
//! goes on only when it is square to the peg to within a few degrees. RLBench's 20 variations
//! name the peg's colour by the colour list (variation v: colour v, 0 red).
//!
//! **Randomized.** The task yaw (full turn) and position; which of the three pegs has the
//! variation's colour (uniform, every episode, as RLBench's `np.random.choice(spokes)`); the
//! other two pegs' colours (two distinct colours other than the target's); the ring anywhere
//! in the 0.40 x 0.20 m boundary in front of the bar, its yaw +-180 deg.
//!
//! **Success.** RLBench's four success detectors all see the ring: four 0.04 x 0.01 x 0.05 m
//! boxes standing on the table 2 cm from the target peg's axis, one on each side. The ring
//! overlaps all four only when it encircles the peg below 5 cm, that is, when it has slid down
//! to the bar (whose top is 2 cm up).

use crate::colors;
use crate::frames::{grip, top_down, PAD_BELOW_TCP};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

pub struct InsertOntoSquarePeg;

/// The bar's centre in T (the prop's origin) and the pegs' x positions along it.
const BASE_XY: [f64; 2] = [0.0, -0.075];
const PEG_X: [f64; 3] = [-0.125, 0.0, 0.125];
/// The bar's top, where the pegs stand, and the pegs' tops.
const BASE_TOP: f64 = 0.02;
const PEG_TOP: f64 = 0.14;
/// The ring: outer side, bar width (the hole is OUTER - 2 BAR) and height; 20 g.
const RING_OUTER: f64 = 0.05;
const RING_BAR: f64 = 0.01;
const RING_HEIGHT: f64 = 0.01;
const RING_MASS: f64 = 0.02;
/// Plastic on lacquered wood: low enough that the ring slides down the peg when it touches
/// one of its faces on the way.
const RING_FRICTION: f64 = 0.3;
const RING_BOUNDARY: Boundary = Boundary::new([-0.2, 0.0], [0.2, 0.2]);
/// RLBench's success detectors: each 0.04 m along the peg's side, 0.01 m across, standing
/// 0.05 m tall on the table, their centres 0.02 m from the peg's axis.
const DETECTOR_HALF: [f64; 3] = [0.02, 0.005, 0.025];
const DETECTOR_OFFSET: f64 = 0.02;
/// The tool centre above the table when holding the ring: the pads' lower ends 4 mm up.
const GRASP_Z: f64 = PAD_BELOW_TCP + 0.004;
/// How far the ring's lower face is lowered below the peg's top before it is let go
/// (RLBench's w4 leaves it about 1 cm down).
const RELEASE_DEPTH: f64 = 0.01;
/// The carrying height of the tool centre (RLBench's w2 and w3, 0.22 m).
const CARRY_Z: f64 = 0.22;

/// The ring's four bars in its own frame: two full-length sides along x, two shorter ones
/// along y between them, so the corners are not counted twice in the mass.
fn ring_parts() -> Vec<(Geometry, DPose3)> {
    let mid = (RING_OUTER - RING_BAR) / 2.0;
    let inner = RING_OUTER - 2.0 * RING_BAR;
    let bar = |hx: f64, hy: f64, x: f64, y: f64| {
        (
            Geometry::Box { half_extents: DVec3::new(hx, hy, RING_HEIGHT / 2.0) },
            DPose3::from_translation(DVec3::new(x, y, 0.0)),
        )
    };
    vec![
        bar(RING_OUTER / 2.0, RING_BAR / 2.0, 0.0, mid),
        bar(RING_OUTER / 2.0, RING_BAR / 2.0, 0.0, -mid),
        bar(RING_BAR / 2.0, inner / 2.0, mid, 0.0),
        bar(RING_BAR / 2.0, inner / 2.0, -mid, 0.0),
    ]
}

/// The closing-axis yaw for grasping a ring turned by `yaw`: the ring looks the same after a
/// quarter turn, so of the four yaws square to its sides the one nearest zero. The wrist then
/// turns by at most 45 degrees to bring the ring square to the pegs (closing axis along T's x).
fn grasp_yaw(yaw: f64) -> f64 {
    yaw - (yaw / FRAC_PI_2).round() * FRAC_PI_2
}

impl Task for InsertOntoSquarePeg {
    fn name(&self) -> &'static str {
        "insert_onto_square_peg"
    }

    fn description(&self) -> &'static str {
        "put the square ring onto the peg of the named colour"
    }

    /// The bar (0.40 x 0.10 m) and the ring's boundary in front of it, with the ring's reach.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.236, -0.125], [0.236, 0.236])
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
        let base = PropModel::builtin("peg_base.urdf")?;
        let peg = PropModel::builtin("square_peg.urdf")?;
        world.add_prop(
            "peg_base",
            &base,
            *t * DPose3::from_translation(DVec3::new(BASE_XY[0], BASE_XY[1], 0.0)),
            true,
            &[],
            &[],
        );
        let target = rng.random_range(0..PEG_X.len());
        let first_other = colors::other(rng, &[variation]);
        let second_other = colors::other(rng, &[variation, first_other]);
        let mut others = [first_other, second_other].into_iter();
        for (i, x) in PEG_X.iter().enumerate() {
            let color = if i == target { variation } else { others.next().expect("two other pegs") };
            world.add_prop(
                &format!("peg_{i}"),
                &peg,
                *t * DPose3::from_translation(DVec3::new(*x, BASE_XY[1], BASE_TOP)),
                true,
                &[],
                &[("peg", colors::rgba(color))],
            );
        }

        let half = RING_OUTER / 2.0;
        let placed = Spawner::new(&[RING_BOUNDARY])
            .sample(rng, Footprint::Rect([half, half]), FULL_TURN, 0.0)
            .map_err(|e| e.infeasible(self.name(), "square ring"))?;
        let ring = world.add_object(ObjectSpec {
            name: "square_ring".into(),
            parts: ring_parts(),
            pose: placed.pose(t, RING_HEIGHT / 2.0),
            kind: BodyKind::Dynamic,
            mass: RING_MASS,
            friction: RING_FRICTION,
            rgba: [0.2, 0.55, 0.85, 1.0],
            graspable: true,
        });

        let color_name = colors::COLORS[variation].0;
        let peg_xy = [PEG_X[target], BASE_XY[1]];
        let detector = |side: &str, dx: f64, dy: f64| {
            let along_y = dx != 0.0;
            let h = if along_y {
                DVec3::new(DETECTOR_HALF[1], DETECTOR_HALF[0], DETECTOR_HALF[2])
            } else {
                DVec3::from_array(DETECTOR_HALF)
            };
            let centre = DVec3::new(peg_xy[0] + dx, peg_xy[1] + dy, DETECTOR_HALF[2]);
            Check::new(
                format!("ring on the {color_name} peg's {side} side"),
                Condition::detected(ring, Region::world_box(*t * DPose3::from_translation(centre), h)),
            )
        };
        let d = DETECTOR_OFFSET;
        let checks =
            vec![detector("+x", d, 0.0), detector("-x", -d, 0.0), detector("+y", 0.0, d), detector("-y", 0.0, -d)];

        let [rx, ry] = placed.xy;
        let grasp_rot = top_down(grasp_yaw(placed.yaw));
        let peg_rot = top_down(0.0);
        // The held ring's lower face is GRASP_Z below the tool centre.
        let release_z = PEG_TOP - RELEASE_DEPTH + GRASP_Z;
        Ok(Scene {
            descriptions: vec![
                format!("put the ring on the {color_name} spoke"),
                format!("slide the ring onto the {color_name} colored spoke"),
                format!("place the ring onto the {color_name} spoke"),
            ],
            checks,
            demo: vec![
                DemoStep::new(
                    "above the ring",
                    Keyframe::planned(grip(t, [rx, ry, 0.10 + GRASP_Z], grasp_rot), 1.0, false),
                ),
                DemoStep::new("grasp the ring", Keyframe::linear(grip(t, [rx, ry, GRASP_Z], grasp_rot), 0.0, false)),
                DemoStep::new("lift", Keyframe::linear(grip(t, [rx, ry, CARRY_Z], grasp_rot), 0.0, true)),
                DemoStep::new(
                    &format!("above the {color_name} peg"),
                    Keyframe::planned(grip(t, [peg_xy[0], peg_xy[1], CARRY_Z], peg_rot), 0.0, true),
                ),
                DemoStep::new(
                    "onto the peg and release",
                    Keyframe::linear(grip(t, [peg_xy[0], peg_xy[1], release_z], peg_rot), 1.0, true),
                ),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grasp_yaw_is_a_quarter_turn_of_the_ring_within_45_degrees_of_zero() {
        for &yaw in &[0.0, 0.3, -0.3, 0.78, 0.8, 1.6, -1.6, 2.4, 3.1, -3.1] {
            let g = grasp_yaw(yaw);
            let turns = (yaw - g) / FRAC_PI_2;
            assert!((turns - turns.round()).abs() < 1e-9, "{g} is not a quarter turn of {yaw}");
            assert!(g.abs() <= std::f64::consts::FRAC_PI_4 + 1e-12, "{g} from {yaw}");
        }
    }

    #[test]
    fn the_ring_has_a_3cm_hole() {
        // Every part lies outside the central 3 x 3 cm square and inside the 5 x 5 cm one.
        for (g, pose) in ring_parts() {
            let Geometry::Box { half_extents: h } = g else { panic!("ring parts are boxes") };
            let c = pose.translation;
            let inner_x = c.x.abs() - h.x;
            let inner_y = c.y.abs() - h.y;
            assert!(inner_x >= 0.015 - 1e-12 || inner_y >= 0.015 - 1e-12, "part at {c:?} enters the hole");
            assert!(c.x.abs() + h.x <= 0.025 + 1e-12 && c.y.abs() + h.y <= 0.025 + 1e-12);
        }
    }
}
