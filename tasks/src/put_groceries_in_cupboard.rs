//! put_groceries_in_cupboard: put the named grocery on the cupboard's bottom shelf.
//!
//! **The task.** A cupboard with two shelves and no doors stands on the table, its opening
//! towards the robot, and nine groceries stand around it: a crackers box, chocolate and
//! strawberry jello boxes, soup, tuna and coffee cans, a spam tin, a mustard bottle and a sugar
//! box. The robot grasps the named grocery from the side, the tool tilted 30 degrees down (a box
//! at one of its narrow ends with the pads across its thin side, a can across its middle),
//! lifts it, carries it before the bottom compartment, pushes it in standing upright and lets
//! go 1 cm above the shelf. RLBench's 9 variations name the grocery in that order (0 crackers).
//!
//! **Randomized.** The cupboard's yaw in [-1, 1] rad and its position in the workspace (RLBench
//! places the task by the proxy `boundary_root`, the cupboard's footprint here); all nine
//! groceries by the spawn rules over the whole workspace rectangle (RLBench's `workspace`), yaw
//! +-180 deg, 10 cm apart at least. They are also kept off the cupboard and off the 15 cm before
//! its opening, which RLBench's sampling does not ask: there a grocery would stand inside the
//! cupboard's model, or in the way of every insertion.
//!
//! **Success.** The named grocery overlaps the box on the bottom shelf (RLBench's `success`
//! sensor: here the compartment's inside from 5 cm behind the opening, 0.10 m up from the
//! shelf), and the gripper holds nothing.
//!
//! Of a grocery's approach directions (a box's two narrow ends; for a can, directions within
//! 60 degrees of pointing away from the robot's base, nearest first), the demo takes the first
//! whose gripper corridor, 19 cm long and 13 cm wide, is clear of the other groceries and of the
//! cupboard. A scene where none is clear, where the named grocery stands behind the cupboard as
//! seen from the robot's base, or where a scripted move that may not touch task objects has no
//! arm configuration clear of them (`Task::demo_goals_clear_of_objects`), is sampled again, as
//! RLBench's demo collection retries a scene whose demo fails. Without these, RLBench's scene
//! check (reachability, collisions ignored) let scenes through in which the move before the
//! grocery was planned ignoring task objects and knocked groceries over.
//!
//! The cupboard (`scenes/props/cupboard.urdf`) is 0.50 m tall, lower than the spec's estimate
//! of RLBench's: the UR5 holds its gripper 0.53 m above the table at home, and a taller
//! cupboard placed under it would start the episode inside the arm. Its bottom shelf is a 2 cm
//! floor board under a 0.25 m compartment. The groceries' sizes are nominal YCB sizes (the
//! spec's estimates), except two cans narrowed to 75 mm so that the 2F-85's 85 mm opening
//! passes them.

use crate::frames::{gripper_rotation, straight_else_planned};
use crate::sampling::{resample, Boundary, Footprint, Placed, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::props::PropModel;
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError, WORKSPACE_CENTRE, WORKSPACE_SIZE};
use harness::world::{BodyKind, ObjectSpec, TABLE_TOP};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

pub struct PutGroceriesInCupboard;

/// A grocery's collision shape, standing on the table with its origin at its centre: a box
/// (x its long side, y its thin side, z up) or an upright can.
#[derive(Debug, Clone, Copy)]
enum Body {
    Box([f64; 3]),
    Can { radius: f64, height: f64 },
}

struct Grocery {
    name: &'static str,
    body: Body,
    mass: f64,
    rgba: [f32; 4],
}

/// RLBench's `GROCERY_NAMES`, in its order (the variation index).
const GROCERIES: [Grocery; 9] = [
    Grocery { name: "crackers", body: Body::Box([0.16, 0.06, 0.21]), mass: 0.41, rgba: [0.78, 0.14, 0.1, 1.0] },
    Grocery { name: "chocolate jello", body: Body::Box([0.085, 0.03, 0.07]), mass: 0.1, rgba: [0.36, 0.2, 0.1, 1.0] },
    Grocery {
        name: "strawberry jello",
        body: Body::Box([0.10, 0.035, 0.08]),
        mass: 0.13,
        rgba: [0.9, 0.35, 0.45, 1.0],
    },
    Grocery { name: "soup", body: Body::Can { radius: 0.033, height: 0.10 }, mass: 0.35, rgba: [0.9, 0.45, 0.2, 1.0] },
    // The spec's 85 mm tuna can and 100 mm coffee can would not pass between the open pads.
    Grocery {
        name: "tuna",
        body: Body::Can { radius: 0.0375, height: 0.033 },
        mass: 0.17,
        rgba: [0.62, 0.66, 0.7, 1.0],
    },
    Grocery { name: "spam", body: Body::Box([0.10, 0.05, 0.08]), mass: 0.34, rgba: [0.2, 0.45, 0.75, 1.0] },
    Grocery {
        name: "coffee",
        body: Body::Can { radius: 0.0375, height: 0.14 },
        mass: 0.41,
        rgba: [0.1, 0.15, 0.35, 1.0],
    },
    Grocery { name: "mustard", body: Body::Box([0.095, 0.058, 0.19]), mass: 0.6, rgba: [0.95, 0.8, 0.1, 1.0] },
    Grocery { name: "sugar", body: Body::Box([0.09, 0.04, 0.175]), mass: 0.51, rgba: [0.95, 0.95, 0.9, 1.0] },
];

/// The cupboard (prop file), in its frame C: the open front's lower edge at the origin, x into
/// the cupboard. Outer depth and half width; the bottom compartment's inside (depth, half
/// width, the shelf's upper face, height).
const CUPBOARD_DEPTH: f64 = 0.30;
const CUPBOARD_HALF_WIDTH: f64 = 0.20;
const INSIDE_DEPTH: f64 = 0.285;
const INSIDE_HALF_WIDTH: f64 = 0.185;
const SHELF_TOP: f64 = 0.02;
const SUCCESS_HEIGHT: f64 = 0.10;
/// The success box starts this far behind the opening: a grocery let go at the opening, its
/// end a few centimetres in, is not on the shelf.
const SUCCESS_BEHIND_FRONT: f64 = 0.05;
/// RLBench's spacing of the groceries.
const SPACING: f64 = 0.10;
/// The strip before the opening, and the margin around the cupboard, kept free of groceries.
const KEEP_CLEAR_FRONT: f64 = 0.15;
const KEEP_CLEAR_MARGIN: f64 = 0.02;
/// The approach's tilt below the horizontal: the gripper's base and the wrist then stay above
/// a low grocery's top and above the table.
const TILT_DEG: f64 = 30.0;
/// How far the tool centre is inside a box's end face: the pads then cover its first 3 to 37 mm,
/// and the gripper's base stays 8 mm clear of the face.
const GRIP_IN: f64 = 0.02;
/// The tool centre's height: this far below a grocery's top, at least this far above the
/// table (the tilted pads' lower corners then stay 2.5 mm clear of it), and for a box at most
/// this high (a lower grasp keeps the wrist lower in the compartment; a can is grasped near its
/// top so that the gripper's base, closer to its axis, passes over it).
const GRIP_BELOW_TOP: f64 = 0.025;
const GRIP_MIN_HEIGHT: f64 = 0.022;
const BOX_GRIP_MAX_HEIGHT: f64 = 0.09;
/// The pre-grasp, this far back along the tool axis; the lift, straight up.
const PRE_GRASP_BACK: f64 = 0.10;
const LIFT: f64 = 0.08;
/// At release the tool centre is this far inside the opening, 1 cm higher than at the grasp
/// over the shelf; the insertion starts this far before that.
const TCP_INSIDE: f64 = 0.06;
const RELEASE_ABOVE_SHELF: f64 = 0.01;
const INSERTION: f64 = 0.16;
/// The gripper's corridor along an approach: from this far behind the tool centre to this far
/// ahead of it, this wide either side (the open fingers' outer faces are 6.25 cm out).
const CORRIDOR_BEHIND: f64 = 0.17;
const CORRIDOR_AHEAD: f64 = 0.02;
const CORRIDOR_HALF_WIDTH: f64 = 0.065;
/// Half the width of the strip the arm reaches over (the forearm's radius, about).
const REACH_HALF_WIDTH: f64 = 0.04;
/// A can's approach directions: turned from pointing away from the robot by these steps.
const CAN_APPROACH_STEP_DEG: f64 = 15.0;
const CAN_APPROACH_STEPS: i32 = 4;

impl Body {
    fn height(&self) -> f64 {
        match *self {
            Body::Box(s) => s[2],
            Body::Can { height, .. } => height,
        }
    }

    fn footprint(&self) -> Footprint {
        match *self {
            Body::Box(s) => Footprint::Rect([s[0] / 2.0, s[1] / 2.0]),
            Body::Can { radius, .. } => Footprint::Disc(radius),
        }
    }

    fn geometry(&self) -> Geometry {
        match *self {
            Body::Box(s) => Geometry::Box { half_extents: DVec3::from_array(s) / 2.0 },
            Body::Can { radius, height } => Geometry::Cylinder { radius, half_length: height / 2.0 },
        }
    }

    /// The tool centre's height above the table when grasping.
    fn grip_height(&self) -> f64 {
        let below_top = (self.height() - GRIP_BELOW_TOP).max(GRIP_MIN_HEIGHT);
        match self {
            Body::Box(_) => below_top.min(BOX_GRIP_MAX_HEIGHT),
            Body::Can { .. } => below_top,
        }
    }

    /// The approach directions (yaws of the tool axis, world frame) to try, in order, and the
    /// tool centre's horizontal position for each, for the grocery placed at `at` and the
    /// direction `outward` pointing away from the robot's base.
    fn approaches(&self, at: &Placed, outward: f64) -> Vec<(f64, [f64; 2])> {
        match *self {
            Body::Box(s) => {
                let mut ends = [at.yaw, at.yaw + PI];
                ends.sort_by(|a, b| (b - outward).cos().total_cmp(&(a - outward).cos()));
                ends.iter()
                    .map(|&a| {
                        let back = s[0] / 2.0 - GRIP_IN;
                        (a, [at.xy[0] - back * a.cos(), at.xy[1] - back * a.sin()])
                    })
                    .collect()
            }
            Body::Can { .. } => (0..=2 * CAN_APPROACH_STEPS)
                .map(|k| {
                    // 0, +1, -1, +2, -2, ... steps.
                    let step = if k % 2 == 1 { (k + 1) / 2 } else { -(k / 2) };
                    (outward + (step as f64 * CAN_APPROACH_STEP_DEG).to_radians(), at.xy)
                })
                .collect(),
        }
    }
}

/// The rectangle the open gripper sweeps when it comes in along `yaw` to the tool centre `tcp`.
fn corridor(tcp: [f64; 2], yaw: f64) -> Placed {
    let middle = (CORRIDOR_AHEAD - CORRIDOR_BEHIND) / 2.0;
    Placed {
        xy: [tcp[0] + middle * yaw.cos(), tcp[1] + middle * yaw.sin()],
        yaw,
        footprint: Footprint::Rect([(CORRIDOR_AHEAD + CORRIDOR_BEHIND) / 2.0, CORRIDOR_HALF_WIDTH]),
        boundary: 0,
    }
}

/// The strip over which the arm reaches from its base to a grocery. Where it crosses the
/// cupboard, the grocery stands behind it, and every arm configuration grasping it passes
/// through the cupboard (the scene check, which ignores task objects as RLBench's does, lets
/// such a scene through, and the arm then sweeps through the groceries).
fn reach(base: &[f64; 2], to: &[f64; 2]) -> Placed {
    let (dx, dy) = (to[0] - base[0], to[1] - base[1]);
    Placed {
        xy: [(base[0] + to[0]) / 2.0, (base[1] + to[1]) / 2.0],
        yaw: dy.atan2(dx),
        footprint: Footprint::Rect([(dx * dx + dy * dy).sqrt() / 2.0, REACH_HALF_WIDTH]),
        boundary: 0,
    }
}

/// The tool rotation approaching along the yaw `a`, tilted down, the pads closing horizontally.
fn approach_rotation(a: f64) -> DQuat {
    let tilt = TILT_DEG.to_radians();
    gripper_rotation(
        DVec3::new(a.cos() * tilt.cos(), a.sin() * tilt.cos(), -tilt.sin()),
        DVec3::new(-a.sin(), a.cos(), 0.0),
    )
}

fn yaw_of(pose: &DPose3) -> f64 {
    let x = pose.rotation * DVec3::X;
    x.y.atan2(x.x)
}

/// The world-frame placement of a rectangle given in the cupboard's frame.
fn in_cupboard(t: &DPose3, x: (f64, f64), half_width: f64) -> (DVec3, f64, [f64; 2]) {
    let centre = *t * DVec3::new((x.0 + x.1) / 2.0, 0.0, 0.0);
    (centre, yaw_of(t), [(x.1 - x.0) / 2.0, half_width])
}

impl Task for PutGroceriesInCupboard {
    fn name(&self) -> &'static str {
        "put_groceries_in_cupboard"
    }

    fn description(&self) -> &'static str {
        "put the named grocery on the cupboard's bottom shelf"
    }

    /// The cupboard (RLBench's `boundary_root`); the groceries spawn over the workspace itself.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([0.0, -CUPBOARD_HALF_WIDTH], [CUPBOARD_DEPTH, CUPBOARD_HALF_WIDTH])
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-1.0, 1.0)
    }

    fn variation_count(&self) -> usize {
        GROCERIES.len()
    }

    /// Nine groceries 10 cm apart leave many scenes where the arm cannot stand before the named
    /// one without touching a neighbour or the cupboard.
    fn demo_goals_clear_of_objects(&self) -> bool {
        true
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        world.add_prop("cupboard", &PropModel::builtin("cupboard.urdf")?, *t, true, &[], &[]);

        // The groceries are placed in the world frame, on the workspace rectangle.
        let table = DPose3::from_translation(DVec3::new(0.0, 0.0, TABLE_TOP));
        let half = [WORKSPACE_SIZE[0] / 2.0, WORKSPACE_SIZE[1] / 2.0];
        let workspace = Boundary::new(
            [WORKSPACE_CENTRE[0] - half[0], WORKSPACE_CENTRE[1] - half[1]],
            [WORKSPACE_CENTRE[0] + half[0], WORKSPACE_CENTRE[1] + half[1]],
        );
        let mut spawner = Spawner::new(&[workspace]);
        let (centre, yaw, half_extents) = in_cupboard(
            t,
            (-KEEP_CLEAR_FRONT, CUPBOARD_DEPTH + KEEP_CLEAR_MARGIN),
            CUPBOARD_HALF_WIDTH + KEEP_CLEAR_MARGIN,
        );
        spawner.keep_clear([centre.x, centre.y], yaw, half_extents);
        let mut places = Vec::new();
        for g in &GROCERIES {
            let p = spawner
                .sample(rng, g.body.footprint(), FULL_TURN, SPACING)
                .map_err(|e| e.infeasible(self.name(), &format!("the {}", g.name)))?;
            places.push(p);
        }
        let mut ids = Vec::new();
        for (g, p) in GROCERIES.iter().zip(&places) {
            ids.push(world.add_object(ObjectSpec {
                name: g.name.replace(' ', "_"),
                parts: vec![(g.body.geometry(), DPose3::IDENTITY)],
                pose: p.pose(&table, g.body.height() / 2.0),
                kind: BodyKind::Dynamic,
                mass: g.mass,
                friction: 0.6,
                rgba: g.rgba,
                graspable: true,
            }));
        }

        let target = &GROCERIES[variation];
        let at = places[variation];
        let (centre, yaw, half_extents) = in_cupboard(t, (0.0, CUPBOARD_DEPTH), CUPBOARD_HALF_WIDTH);
        let cupboard = Placed { xy: [centre.x, centre.y], yaw, footprint: Footprint::Rect(half_extents), boundary: 0 };
        let obstacles: Vec<Placed> =
            places.iter().enumerate().filter(|&(i, _)| i != variation).map(|(_, p)| *p).chain([cupboard]).collect();
        let base = world.robot.base_pose.translation;
        let outward = (at.xy[1] - base.y).atan2(at.xy[0] - base.x);
        if reach(&[base.x, base.y], &at.xy).overlaps(&cupboard) {
            return Err(resample(self.name(), format!("the {} stands behind the cupboard", target.name)));
        }
        let (approach, tcp_xy) = target
            .body
            .approaches(&at, outward)
            .into_iter()
            .find(|&(a, tcp)| !obstacles.iter().any(|o| o.overlaps(&corridor(tcp, a))))
            .ok_or_else(|| resample(self.name(), format!("no approach to the {} clear of the others", target.name)))?;

        let grasp_rotation = approach_rotation(approach);
        let grasp_at = DVec3::new(tcp_xy[0], tcp_xy[1], TABLE_TOP + target.body.grip_height());
        let back = grasp_rotation * DVec3::Z * -PRE_GRASP_BACK;
        // Carried in, the grocery keeps its place in the hand: the tool turns about the vertical
        // from the approach's yaw to the cupboard's, so the grocery stays upright.
        let insert_rotation = DQuat::from_rotation_z(yaw_of(t) - approach) * grasp_rotation;
        let release_z = SHELF_TOP + RELEASE_ABOVE_SHELF + target.body.grip_height();
        let release = *t * DVec3::new(TCP_INSIDE, 0.0, release_z);
        let entry = *t * DVec3::new(TCP_INSIDE - INSERTION, 0.0, release_z);
        let pose = |p: DVec3, r: DQuat| DPose3::from_parts(p, r);
        let name = target.name;

        let depth = INSIDE_DEPTH - SUCCESS_BEHIND_FRONT;
        let on_shelf = Region::world_box(
            *t * DPose3::from_translation(DVec3::new(
                SUCCESS_BEHIND_FRONT + depth / 2.0,
                0.0,
                SHELF_TOP + SUCCESS_HEIGHT / 2.0,
            )),
            DVec3::new(depth / 2.0, INSIDE_HALF_WIDTH, SUCCESS_HEIGHT / 2.0),
        );
        Ok(Scene {
            descriptions: vec![
                format!("put the {name} in the cupboard"),
                format!("pick up the {name} and place it in the cupboard"),
                format!("move the {name} to the bottom shelf"),
                format!("put away the {name} in the cupboard"),
            ],
            checks: vec![
                Check::new(format!("the {name} on the bottom shelf"), Condition::detected(ids[variation], on_shelf)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo: vec![
                DemoStep::new(
                    &format!("before the {name}"),
                    Keyframe::planned(pose(grasp_at + back, grasp_rotation), 1.0, false),
                ),
                DemoStep::new(&format!("grasp the {name}"), straight_else_planned(pose(grasp_at, grasp_rotation), 0.0)),
                DemoStep::new(
                    &format!("lift the {name}"),
                    straight_else_planned(pose(grasp_at + DVec3::Z * LIFT, grasp_rotation), 0.0),
                ),
                DemoStep::new("before the bottom shelf", Keyframe::planned(pose(entry, insert_rotation), 0.0, false)),
                DemoStep::new(
                    "onto the bottom shelf and release",
                    straight_else_planned(pose(release, insert_rotation), 1.0),
                ),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tallest grocery, standing on the shelf as released, and the grasp's tool centre
    /// fit under the middle shelf with room for the gripper above it.
    #[test]
    fn every_grocery_fits_the_bottom_compartment_and_the_open_gripper() {
        const COMPARTMENT: f64 = 0.25;
        const OPEN_WIDTH: f64 = 0.085;
        for g in &GROCERIES {
            let top = RELEASE_ABOVE_SHELF + g.body.height();
            assert!(top < COMPARTMENT - 0.02, "the {} reaches {top} of the compartment's {COMPARTMENT}", g.name);
            let across = match g.body {
                Body::Box(s) => s[1],
                Body::Can { radius, .. } => 2.0 * radius,
            };
            assert!(across <= OPEN_WIDTH - 0.01, "the {} is {across} across the pads", g.name);
            let h = g.body.grip_height();
            assert!(h >= GRIP_MIN_HEIGHT && h < g.body.height(), "the {} is grasped at {h}", g.name);
        }
    }

    #[test]
    fn a_box_is_approached_at_its_end_facing_away_from_the_robot_first() {
        let crackers = GROCERIES[0].body;
        let at = Placed { xy: [0.3, 0.1], yaw: 0.2, footprint: crackers.footprint(), boundary: 0 };
        let options = crackers.approaches(&at, 0.0);
        assert_eq!(options.len(), 2);
        assert!((options[0].0 - 0.2).abs() < 1e-12, "{options:?}");
        // The tool centre 2 cm inside the near (-x) end: 0.06 m behind the centre.
        let tcp = options[0].1;
        assert!(
            (tcp[0] - (0.3 - 0.06 * 0.2f64.cos())).abs() < 1e-12
                && (tcp[1] - (0.1 - 0.06 * 0.2f64.sin())).abs() < 1e-12
        );
        // Facing the robot, the other end comes first.
        let options = crackers.approaches(&at, PI);
        assert!((options[0].0 - (0.2 + PI)).abs() < 1e-12, "{options:?}");
    }

    #[test]
    fn a_can_is_approached_nearest_outward_first_and_within_60_degrees() {
        let soup = GROCERIES[3].body;
        let at = Placed { xy: [0.2, -0.1], yaw: 1.0, footprint: soup.footprint(), boundary: 0 };
        let yaws: Vec<f64> = soup.approaches(&at, 0.5).iter().map(|o| o.0 - 0.5).collect();
        assert_eq!(yaws.len(), 9);
        assert!(yaws[0].abs() < 1e-12);
        for pair in yaws.windows(2) {
            assert!(pair[1].abs() >= pair[0].abs() - 1e-12, "{yaws:?}");
        }
        assert!(yaws.iter().all(|y| y.abs() <= 60f64.to_radians() + 1e-12));
        assert!(soup.approaches(&at, 0.5).iter().all(|o| o.1 == at.xy), "the tool centre on the can's axis");
    }

    #[test]
    fn the_corridor_reaches_behind_the_tool_centre_and_a_little_ahead() {
        let c = corridor([0.0, 0.0], 0.0);
        let probe = |x: f64, y: f64| Placed { xy: [x, y], yaw: 0.0, footprint: Footprint::Disc(0.001), boundary: 0 };
        assert!(c.overlaps(&probe(-0.16, 0.06)));
        assert!(c.overlaps(&probe(0.015, -0.06)));
        assert!(!c.overlaps(&probe(0.03, 0.0)), "more than 2 cm ahead");
        assert!(!c.overlaps(&probe(-0.18, 0.0)), "more than 17 cm behind");
        assert!(!c.overlaps(&probe(-0.1, 0.07)), "beside the fingers");
    }

    #[test]
    fn a_grocery_behind_the_cupboard_seen_from_the_base_is_out_of_reach() {
        // The cupboard 0.3 m in front of the base, square to it.
        let cupboard = Placed { xy: [0.2, 0.0], yaw: 0.0, footprint: Footprint::Rect([0.15, 0.2]), boundary: 0 };
        let base = [-0.28, 0.0];
        assert!(reach(&base, &[0.5, 0.1]).overlaps(&cupboard), "straight behind it");
        assert!(reach(&base, &[0.5, 0.45]).overlaps(&cupboard), "behind its corner");
        assert!(!reach(&base, &[0.3, 0.5]).overlaps(&cupboard), "beside it");
        assert!(!reach(&base, &[0.0, -0.1]).overlaps(&cupboard), "in front of it");
        // The strip has the forearm's width: a line passing 1.7 cm outside the corner is
        // blocked.
        assert!(reach(&base, &[0.5, 0.52]).overlaps(&cupboard));
    }

    #[test]
    fn the_approach_is_tilted_30_degrees_down_and_closes_horizontally() {
        for a in [0.0, 1.0, -2.5, PI] {
            let r = approach_rotation(a);
            let z = r * DVec3::Z;
            let y = r * DVec3::Y;
            assert!((z.z + 0.5).abs() < 1e-12, "{z:?}");
            assert!((z.y.atan2(z.x) - a).sin().abs() < 1e-12 && (z.y.atan2(z.x) - a).cos() > 0.0);
            assert!(y.z.abs() < 1e-12 && y.dot(z).abs() < 1e-12);
        }
    }
}
