//! stack_cups: stack the other two cups into the cup of the named colour.
//!
//! **The task.** Three tapered cups stand upright on the table. The robot pinches the rim
//! wall of one of the other two from above (one pad inside the cup, one outside), lifts it over
//! the named cup, lets it go 3 cm above where it will nest and it falls in, and rises out of it;
//! then the same for the third cup, into the second (11 keyframes; RLBench's demo has 10,
//! without the rise). RLBench's 20 variations name the base cup's colour by the
//! colour list (variation v: colour v, 0 red); the other two cups take random other colours,
//! each drawn on its own (they may be equal).
//!
//! **Randomized.** The task yaw (full turn) and position; the three cups, base cup first,
//! placed by the spawn rules in the 0.40 x 0.60 m boundary (not turned, 5 cm apart at least);
//! the other two cups' colours.
//!
//! **Success.** Both other cups overlap RLBench's `success` sensor, a cylinder of radius 2 cm
//! and 10 cm tall standing on the base cup's inner bottom and moving with it, and the gripper
//! holds nothing.
//!
//! A cup is a compound: a bottom disc and 12 wall slats 3 mm thick, tilted with the taper, so it
//! is hollow and nests (a convex hull would be a solid cone). Nested, a cup rests on the wall of
//! the one below it, [`NEST_RISE`] higher. Of eight rim points, the grasp takes the one whose
//! open pads land farthest from the other cups.

use crate::colors;
use crate::frames::{grip, open_pad_clearance, straight_else_planned, top_down};
use crate::sampling::{Boundary, Footprint, Placed, Spawner};
use harness::conditions::{Check, Condition, Frame, Region, Volume};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DQuat, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

pub struct StackCups;

/// The cup (rlbench18.md 2.17): height, the wall's middle at the rim and at the bottom, wall
/// and bottom thickness, slats, mass. The rim's outer diameter is the spec's 0.094 m plus
/// the wall; the bottom's radius [est] gives a 6 degree taper, as a paper cup's.
const CUP_HEIGHT: f64 = 0.139;
const RIM_RADIUS: f64 = 0.047;
const BOTTOM_RADIUS: f64 = 0.033;
const WALL: f64 = 0.003;
const BOTTOM: f64 = 0.003;
const SLATS: usize = 12;
/// Where the slats' lower ends stand, above the underside: their tilted corners then stay
/// above the table.
const SLAT_FOOT: f64 = BOTTOM + 0.001;
const CUP_MASS: f64 = 0.053;
/// How much higher a cup nested in another stands than that one, measured (4.2 to 4.8 cm over
/// the test seeds; `tests/tasks.rs` checks it). A smooth cone of this taper and wall would nest
/// 3.0 cm apart (the height over which its radius grows by one wall thickness); the 12-sided
/// cups nest higher, the inner cup's slat edges meeting the outer cup's slat faces.
pub const NEST_RISE: f64 = 0.045;
const BOUNDARY: Boundary = Boundary::new([-0.21, -0.30], [0.19, 0.30]);
const SPACING: f64 = 0.05;
/// RLBench's sensor: radius and height, on the inner bottom.
const SENSOR_RADIUS: f64 = 0.02;
const SENSOR_HEIGHT: f64 = 0.10;
/// The tool centre pinches the wall this far below the rim (RLBench's 1.8 cm), on the wall's
/// middle there.
const GRIP_BELOW_RIM: f64 = 0.019;
/// Above the grasp before it (RLBench's w0 is 6.8 cm over w1), and the carrying height of the
/// cup's bottom over the table.
const ABOVE_GRASP: f64 = 0.07;
const CARRY_BOTTOM: f64 = 0.30;
/// The cup is let go with its bottom this far above where it will nest: the outer pad, below
/// the held cup's rim, then stays above the rim of the cup it goes into.
const RELEASE_ABOVE_NEST: f64 = 0.03;
/// How far the gripper rises after letting the first cup go.
const RETREAT: f64 = 0.08;
/// Rim points the grasp may take, and the open pads' outer faces' reach from the tool centre
/// (for the clearance to the other cups).
const GRASP_DIRECTIONS: usize = 8;
const OPEN_PAD_REACH: f64 = 0.05;

/// The wall's middle radius at height `z` above the cup's bottom.
fn wall_radius(z: f64) -> f64 {
    BOTTOM_RADIUS + (RIM_RADIUS - BOTTOM_RADIUS) * z / CUP_HEIGHT
}

/// The cup's parts in its frame (origin on its underside's centre).
fn cup_parts() -> Vec<(Geometry, DPose3)> {
    let taper = ((RIM_RADIUS - BOTTOM_RADIUS) / CUP_HEIGHT).atan();
    // The slats stand on the bottom disc, clear of the table: only the disc touches it (one
    // contact pair per cup rather than one per slat).
    let slant = (CUP_HEIGHT - SLAT_FOOT) / taper.cos();
    // Wide enough to meet its neighbours at the rim, where they are farthest apart.
    let width = 2.0 * (RIM_RADIUS + WALL / 2.0) * (std::f64::consts::PI / SLATS as f64).tan();
    let mut parts = vec![(
        Geometry::Cylinder { radius: BOTTOM_RADIUS + WALL / 2.0, half_length: BOTTOM / 2.0 },
        DPose3::from_translation(DVec3::new(0.0, 0.0, BOTTOM / 2.0)),
    )];
    let z_middle = (CUP_HEIGHT + SLAT_FOOT) / 2.0;
    let middle = wall_radius(z_middle);
    for k in 0..SLATS {
        let a = TAU * k as f64 / SLATS as f64;
        // The slat's x is radial, y tangential, z along the wall: turned about the tangent
        // so that its top leans outwards.
        let rotation = DQuat::from_rotation_z(a) * DQuat::from_rotation_y(taper);
        parts.push((
            Geometry::Box { half_extents: DVec3::new(WALL / 2.0, width / 2.0, slant / 2.0) },
            DPose3::from_parts(DVec3::new(middle * a.cos(), middle * a.sin(), z_middle), rotation),
        ));
    }
    parts
}

/// How close the open pads come to the other cups' walls with the grasp at direction `a`
/// on the cup at `at`.
fn pad_clearance(at: &Placed, a: f64, others: &[Placed]) -> f64 {
    let r = wall_radius(CUP_HEIGHT - GRIP_BELOW_RIM);
    let grasp = [at.xy[0] + r * a.cos(), at.xy[1] + r * a.sin()];
    let discs: Vec<([f64; 2], f64)> = others.iter().map(|o| (o.xy, RIM_RADIUS + WALL / 2.0)).collect();
    open_pad_clearance(grasp, a, OPEN_PAD_REACH, &discs)
}

impl Task for StackCups {
    fn name(&self) -> &'static str {
        "stack_cups"
    }

    fn description(&self) -> &'static str {
        "stack the other two cups into the cup of the named colour"
    }

    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        (BOUNDARY.min, BOUNDARY.max)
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
        let target = colors::COLORS[variation].0;
        let others = [colors::other(rng, &[variation]), colors::other(rng, &[variation])];
        // RLBench's order: cup2 (the base), cup1, cup3.
        let mut spawner = Spawner::new(&[BOUNDARY]);
        let mut places = Vec::new();
        for name in ["cup2", "cup1", "cup3"] {
            let p = spawner
                .sample(rng, Footprint::Disc(RIM_RADIUS + WALL / 2.0), (0.0, 0.0), SPACING)
                .map_err(|e| e.infeasible(self.name(), name))?;
            places.push(p);
        }
        let [base_at, first_at, second_at] = [places[0], places[1], places[2]];
        let mut cup = |name: &str, at: &Placed, color: usize| {
            world.add_object(ObjectSpec {
                name: name.into(),
                parts: cup_parts(),
                pose: at.pose(t, 0.0),
                kind: BodyKind::Dynamic,
                mass: CUP_MASS,
                friction: 0.5,
                rgba: colors::rgba(color),
                graspable: true,
            })
        };
        let base = cup("cup2", &base_at, variation);
        let first = cup("cup1", &first_at, others[0]);
        let second = cup("cup3", &second_at, others[1]);
        let in_base = Region {
            volume: Volume::Cylinder { radius: SENSOR_RADIUS, half_length: SENSOR_HEIGHT / 2.0 },
            frame: Frame::Object(base),
            pose: DPose3::from_translation(DVec3::new(0.0, 0.0, BOTTOM + SENSOR_HEIGHT / 2.0)),
        };

        let grip_z = CUP_HEIGHT - GRIP_BELOW_RIM;
        let grip_r = wall_radius(grip_z);
        let mut demo = Vec::new();
        for (i, (at, label)) in [(first_at, "the first cup"), (second_at, "the second cup")].into_iter().enumerate() {
            let neighbours: Vec<Placed> = places.iter().filter(|p| p.xy != at.xy).copied().collect();
            let a = (0..GRASP_DIRECTIONS)
                .map(|k| TAU * k as f64 / GRASP_DIRECTIONS as f64)
                .max_by(|&x, &y| pad_clearance(&at, x, &neighbours).total_cmp(&pad_clearance(&at, y, &neighbours)))
                .expect("there are grasp directions");
            let rot = top_down(a);
            let offset = [grip_r * a.cos(), grip_r * a.sin()];
            let [gx, gy] = [at.xy[0] + offset[0], at.xy[1] + offset[1]];
            let [bx, by] = [base_at.xy[0] + offset[0], base_at.xy[1] + offset[1]];
            // The cup goes in with its bottom this high once nested: one rise per cup below it.
            let nest = NEST_RISE * (i + 1) as f64;
            let release_z = nest + RELEASE_ABOVE_NEST + grip_z;
            if i == 1 {
                // Out of the first cup before moving on: the inner pad is inside its rim, and a
                // plan from there is exempt from that contact, so it may sweep through the cup.
                let released = demo.last().map(|s: &DemoStep| s.keyframe.pose).expect("the first cup was let go");
                let up = DPose3::from_parts(released.translation + t.rotation * DVec3::Z * RETREAT, released.rotation);
                demo.push(DemoStep::new("up out of the first cup", Keyframe::linear(up, 1.0, true)));
            }
            demo.extend([
                DemoStep::new(
                    &format!("above {label}'s rim"),
                    Keyframe::planned(grip(t, [gx, gy, grip_z + ABOVE_GRASP], rot), 1.0, false),
                ),
                DemoStep::new(
                    &format!("pinch {label}'s rim"),
                    straight_else_planned(grip(t, [gx, gy, grip_z], rot), 0.0),
                ),
                DemoStep::new(
                    &format!("lift {label}"),
                    straight_else_planned(grip(t, [gx, gy, CARRY_BOTTOM + grip_z], rot), 0.0),
                ),
                DemoStep::new(
                    &format!("{label} over the {target} cup"),
                    Keyframe::planned(grip(t, [bx, by, CARRY_BOTTOM + grip_z], rot), 0.0, false),
                ),
                DemoStep::new(
                    &format!("lower {label} and let go"),
                    Keyframe::linear(grip(t, [bx, by, release_z], rot), 1.0, true),
                ),
            ]);
        }
        Ok(Scene {
            descriptions: vec![
                format!("stack the other cups on top of the {target} cup"),
                "place two of the cups onto the odd cup out".into(),
                format!("put the remaining two cups on top of the {target} cup"),
                format!("pick up and set the cups down into the {target} cup"),
                format!("create a stack of cups with the {target} cup as its base"),
                format!("keeping the {target} cup on the table, stack the other two onto it"),
            ],
            checks: vec![
                Check::new(format!("the first cup in the {target} cup"), Condition::detected(first, in_base.clone())),
                Check::new(format!("the second cup in the {target} cup"), Condition::detected(second, in_base)),
                Check::new("nothing grasped", Condition::NothingGrasped),
            ],
            demo,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cup_is_hollow_tapered_and_its_slats_close_the_wall() {
        let parts = cup_parts();
        assert_eq!(parts.len(), SLATS + 1);
        for (g, pose) in &parts[1..] {
            let Geometry::Box { half_extents } = g else { panic!("a slat is a box") };
            // The slat's outer face, at the rim and at the bottom, on the taper.
            let top = pose.translation + pose.rotation * DVec3::new(half_extents.x, 0.0, half_extents.z);
            let bottom = pose.translation + pose.rotation * DVec3::new(half_extents.x, 0.0, -half_extents.z);
            let r = |p: DVec3| p.x.hypot(p.y);
            assert!((top.z - CUP_HEIGHT).abs() < 1e-3, "{top:?}");
            assert!((r(top) - (RIM_RADIUS + WALL / 2.0)).abs() < 1e-3, "{}", r(top));
            assert!((r(bottom) - (wall_radius(SLAT_FOOT) + WALL / 2.0)).abs() < 1e-3, "{}", r(bottom));
            assert!(bottom.z > 0.0 && bottom.z < BOTTOM + 0.002, "{bottom:?}");
            // Neighbouring slats meet at the rim: no gap a pad could pass.
            assert!(2.0 * half_extents.y >= TAU * (RIM_RADIUS + WALL / 2.0) / SLATS as f64);
        }
        // The inside is open: the bottom disc does not reach the wall's inner face at the rim.
        let Geometry::Cylinder { radius, .. } = parts[0].0 else { panic!("the bottom is a disc") };
        assert!(radius < RIM_RADIUS - WALL);
    }

    #[test]
    fn the_grasp_keeps_the_pads_off_a_neighbour() {
        let at = Placed { xy: [0.0, 0.0], yaw: 0.0, footprint: Footprint::Disc(0.05), boundary: 0 };
        // A neighbour 10 cm along +x: the grasp at +x would put the outer pad against it.
        let n = [Placed { xy: [0.10, 0.0], yaw: 0.0, footprint: Footprint::Disc(0.05), boundary: 0 }];
        assert!(pad_clearance(&at, 0.0, &n) < 0.0);
        assert!(pad_clearance(&at, std::f64::consts::PI, &n) > 0.04);
    }
}
