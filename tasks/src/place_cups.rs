//! place_cups: hang one, two or three mugs by their handles on the spokes of a mug tree.
//!
//! **The task.** A mug tree (a pole with four spokes rising 20 degrees) stands on the table
//! with a fourth mug already hanging on one spoke; three mugs stand on the table. The robot
//! pinches a mug's rim wall from above (one pad inside the mug), lifts it, turns it so that the
//! handle's hole lines up with a free spoke, threads the handle onto the spoke from its tip
//! until the spoke sits in the hole's upper inner corner, lets go, and backs the pad out of the
//! rim. RLBench's 3 variations ask for 1, 2 or 3 mugs (variation v: mugs 0 to v, each
//! onto any of spokes 0 to 2). The demo hangs the asked mugs nearest the tree first, onto
//! spokes 0, 2 and 1 in turn, and rises clear of the tree before fetching the next.
//!
//! **Randomized.** The task yaw in [-pi/2, pi/2] (RLBench's `base_rotation_bounds`) and
//! position; the three mugs placed by the spawn rules in the 0.476 x 0.314 m boundary (yaw
//! +-180 deg, 10 cm apart at least).
//!
//! **Success.** Each of the asked mugs overlaps one of the spoke sensors of spokes 0 to 2
//! (RLBench's: a cylinder of radius 7 mm along the spoke, from 5 cm behind to 4.5 cm before its
//! middle; the spoke's radius is 6.5 mm, so a handle resting on it overlaps), and the gripper
//! holds nothing.
//!
//! The mug is a compound: a bottom disc, 12 wall slats (so a pad fits inside its rim), and a
//! handle of three bars around a 22 x 44 mm hole. The mug tree is built here from cylinders
//! rather than read from a prop file, so that the spokes the sensors and the demo use are the
//! very ones that collide. The fourth mug, on spoke 3, is fixed where it hangs (RLBench's is
//! dynamic): it only has to stay out of the way. Of the two ways a mug can be threaded onto a
//! spoke (its body on either side of the spoke), the demo takes one the arm can reach.

use crate::frames::{open_pad_clearance, straight_else_planned, top_down};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Frame, Region, Volume};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DMat3, DPose3, DQuat, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

pub struct PlaceCups;

/// The mug (rlbench18.md 2.18: body 0.066 m across, 0.084 m tall, 1.25 kg): in its frame M,
/// origin under the body's centre, z up, the handle towards +x.
const MUG_RADIUS: f64 = 0.033;
const MUG_HEIGHT: f64 = 0.084;
const MUG_WALL: f64 = 0.004;
const MUG_BOTTOM: f64 = 0.005;
const MUG_SLATS: usize = 12;
const MUG_MASS: f64 = 1.25;
/// The handle [est]: bars 8 mm thick and 12 mm wide around a hole from the body's surface to
/// 22 mm out and from 22 to 66 mm up; the hole's middle, and the top bar's underside.
const HANDLE_BAR: f64 = 0.008;
const HANDLE_WIDTH: f64 = 0.012;
const HOLE_OUT: f64 = 0.022;
const HOLE_Z: (f64, f64) = (0.022, 0.066);
/// The mug tree: its place and yaw in T, base disc, pole, and spokes (radius, length, rise,
/// the heights of their middles: spokes 0 and 2 higher, 1 and 3 lower, a quarter turn apart).
const TREE_XY: [f64; 2] = [0.030, -0.149];
const TREE_YAW_DEG: f64 = 49.0;
const BASE_RADIUS: f64 = 0.077;
const BASE_HEIGHT: f64 = 0.019;
const POLE_RADIUS: f64 = 0.016;
const POLE_TOP: f64 = 0.316;
const SPOKE_RADIUS: f64 = 0.0065;
const SPOKE_LENGTH: f64 = 0.095;
const SPOKE_RISE_DEG: f64 = 20.0;
const SPOKE_Z: [f64; 4] = [0.210, 0.149, 0.210, 0.149];
/// RLBench's sensor along each spoke: radius, and its extent behind and before the middle.
const SENSOR_RADIUS: f64 = 0.007;
const SENSOR_BEHIND: f64 = 0.05;
const SENSOR_BEFORE: f64 = 0.045;
const MUG_BOUNDARY: Boundary = Boundary::new([-0.263, 0.063], [0.213, 0.377]);
const SPACING: f64 = 0.10;
/// The pinch: the tool centre this far below the rim (RLBench's grasp is 2.5 cm below it);
/// before it, ABOVE_GRIP higher; after it, lifted by LIFT.
const GRIP_BELOW_RIM: f64 = 0.025;
/// The pinch closes from this far outside the wall's middle: the open fingers' backs reach
/// about 60 mm from the tool centre, and the far wall is 62 mm from the near one, so a pinch
/// centred on the wall starts with the inner finger pressed into the far wall (a stall at once,
/// the fingers left 99% open). From here the inner pad meets the wall first and draws the mug
/// the 10 mm to the middle between the pads.
const PINCH_OUTWARD: f64 = 0.010;
const ABOVE_GRIP: f64 = 0.10;
const LIFT: f64 = 0.15;
/// Along the spoke (from its middle, outwards): where the threading starts, with the spoke's
/// axis through the hole's middle, and where it ends and the mug is let go, with the axis in
/// the hole's upper inner corner, RELEASE_GAP from the top bar and the body. One straight move
/// between the two: the spoke drifts 11.5 mm up the 44 mm hole on the way, and a stop between
/// threading and settling the handle is one that PerAct's keyframe heuristic passes over.
const THREAD_FROM: f64 = 0.085;
const THREAD_TO: f64 = 0.03;
const RELEASE_GAP: f64 = 0.004;
/// The spokes the demo hangs mugs 0, 1 and 2 on (success takes any of spokes 0 to 2).
const SPOKE_ORDER: [usize; 3] = [0, 2, 1];
/// Where on the rim a mug may be pinched (azimuths in M, the handle at 0), and the open pads'
/// outer faces' reach from the tool centre.
const PINCH_AZIMUTHS_DEG: [f64; 5] = [180.0, 135.0, 225.0, 90.0, 270.0];
const OPEN_PAD_REACH: f64 = 0.05;
/// After letting a mug go, the gripper backs out of its rim this far along the tool axis: the
/// open pad left inside the tilted mug would otherwise keep holding it up off the spoke.
const BACK_OUT: f64 = 0.08;
/// With another mug to fetch, the gripper then rises this far, clear of the hung mugs, so that
/// the plan to the next mug starts above the tree rather than among its spokes.
const RISE_AWAY: f64 = 0.12;

fn mug_parts() -> Vec<(Geometry, DPose3)> {
    let middle = MUG_RADIUS - MUG_WALL / 2.0;
    let width = 2.0 * MUG_RADIUS * (PI / MUG_SLATS as f64).tan();
    let mut parts = vec![(
        Geometry::Cylinder { radius: MUG_RADIUS, half_length: MUG_BOTTOM / 2.0 },
        DPose3::from_translation(DVec3::new(0.0, 0.0, MUG_BOTTOM / 2.0)),
    )];
    let wall_h = MUG_HEIGHT - MUG_BOTTOM - 0.001;
    for k in 0..MUG_SLATS {
        let a = TAU * (k as f64 + 0.5) / MUG_SLATS as f64;
        parts.push((
            Geometry::Box { half_extents: DVec3::new(MUG_WALL / 2.0, width / 2.0, wall_h / 2.0) },
            DPose3::from_parts(
                DVec3::new(middle * a.cos(), middle * a.sin(), MUG_HEIGHT - wall_h / 2.0),
                DQuat::from_rotation_z(a),
            ),
        ));
    }
    // The handle: top and bottom bars from inside the wall out to the outer bar.
    let out = MUG_RADIUS + HOLE_OUT;
    let bar_len = out + HANDLE_BAR - (MUG_RADIUS - MUG_WALL);
    let bar_x = MUG_RADIUS - MUG_WALL + bar_len / 2.0;
    let half = |x: f64, z: f64| DVec3::new(x / 2.0, HANDLE_WIDTH / 2.0, z / 2.0);
    parts.push((
        Geometry::Box { half_extents: half(bar_len, HANDLE_BAR) },
        DPose3::from_translation(DVec3::new(bar_x, 0.0, HOLE_Z.1 + HANDLE_BAR / 2.0)),
    ));
    parts.push((
        Geometry::Box { half_extents: half(bar_len, HANDLE_BAR) },
        DPose3::from_translation(DVec3::new(bar_x, 0.0, HOLE_Z.0 - HANDLE_BAR / 2.0)),
    ));
    parts.push((
        Geometry::Box { half_extents: half(HANDLE_BAR, HOLE_Z.1 - HOLE_Z.0) },
        DPose3::from_translation(DVec3::new(out + HANDLE_BAR / 2.0, 0.0, (HOLE_Z.0 + HOLE_Z.1) / 2.0)),
    ));
    parts
}

/// The hole's middle in M.
fn hole_middle() -> DVec3 {
    DVec3::new(MUG_RADIUS + HOLE_OUT / 2.0, 0.0, (HOLE_Z.0 + HOLE_Z.1) / 2.0)
}

/// Spoke `k` in the tree's frame: its middle and its outward unit axis.
fn spoke(k: usize) -> (DVec3, DVec3) {
    let a = FRAC_PI_2 * k as f64;
    let rise = SPOKE_RISE_DEG.to_radians();
    let axis = DVec3::new(rise.cos() * a.cos(), rise.cos() * a.sin(), rise.sin());
    let horizontal = DVec3::new(a.cos(), a.sin(), 0.0);
    let middle = horizontal * (POLE_RADIUS + SPOKE_LENGTH / 2.0 * rise.cos()) + DVec3::Z * SPOKE_Z[k];
    (middle, axis)
}

/// A rotation taking z to `axis`.
fn z_to(axis: DVec3) -> DQuat {
    DQuat::from_rotation_arc(DVec3::Z, axis.normalize())
}

fn tree_parts() -> Vec<(Geometry, DPose3)> {
    let mut parts = vec![
        (
            Geometry::Cylinder { radius: BASE_RADIUS, half_length: BASE_HEIGHT / 2.0 },
            DPose3::from_translation(DVec3::new(0.0, 0.0, BASE_HEIGHT / 2.0)),
        ),
        (
            Geometry::Cylinder { radius: POLE_RADIUS, half_length: (POLE_TOP - BASE_HEIGHT) / 2.0 },
            DPose3::from_translation(DVec3::new(0.0, 0.0, (POLE_TOP + BASE_HEIGHT) / 2.0)),
        ),
    ];
    for k in 0..4 {
        let (middle, axis) = spoke(k);
        parts.push((
            Geometry::Cylinder { radius: SPOKE_RADIUS, half_length: SPOKE_LENGTH / 2.0 },
            DPose3::from_parts(middle, z_to(axis)),
        ));
    }
    parts
}

/// The mug's centre of mass in M (its parts' volumes weighted alike, as the world spreads a
/// body's mass).
fn mug_centre_of_mass() -> DVec3 {
    let parts = mug_parts();
    let total: f64 = parts.iter().map(|(g, _)| g.volume()).sum();
    parts.iter().map(|(g, p)| p.translation * g.volume()).sum::<DVec3>() / total
}

/// Where the spoke's axis passes through M when the mug hangs: in the hole's upper inner
/// corner, under the top bar and against the body, RELEASE_GAP clear of both.
fn hanging_spoke_in_mug() -> DVec3 {
    let clear = SPOKE_RADIUS + RELEASE_GAP;
    DVec3::new(MUG_RADIUS + clear, 0.0, HOLE_Z.1 - clear)
}

/// The mug's pose (in the tree's frame) on spoke `k`, the spoke's axis passing through the M
/// point `through` at `along` from the spoke's middle. M's y runs along the spoke (`side` +1
/// or -1: the body on one side of the spoke or the other), and the mug is turned about it so
/// that its centre of mass hangs straight below where it hangs from the spoke: let go there,
/// it does not swing.
fn mug_on_spoke(k: usize, side: f64, along: f64, through: DVec3) -> DPose3 {
    let (middle, axis) = spoke(k);
    let y = axis * side;
    let z = (DVec3::Z - axis * axis.z).normalize();
    let x = y.cross(z);
    let upright = DQuat::from_mat3(&DMat3::from_cols(x, y, z));
    let from_mass = hanging_spoke_in_mug() - mug_centre_of_mass();
    let rotation = upright * DQuat::from_rotation_y(-from_mass.x.atan2(from_mass.z));
    let on_axis = middle + axis * along;
    DPose3::from_parts(on_axis - rotation * through, rotation)
}

/// The tool pose pinching the mug's wall at `azimuth`, in M, `outward` of the wall's middle.
/// Closed, the pads centre the wall between them: the mug is then held at `outward` 0.
fn pinch_in_mug(azimuth: f64, outward: f64) -> DPose3 {
    let r = MUG_RADIUS - MUG_WALL / 2.0 + outward;
    DPose3::from_parts(DVec3::new(r * azimuth.cos(), r * azimuth.sin(), MUG_HEIGHT - GRIP_BELOW_RIM), top_down(azimuth))
}

/// How close the open pads, pinching the mug at `at` (yaw `yaw`) at `azimuth` in M, come to
/// the other mugs standing at `others` (each within its handle's reach of its centre).
fn pad_clearance(at: [f64; 2], yaw: f64, azimuth: f64, others: &[[f64; 2]]) -> f64 {
    let r = MUG_RADIUS - MUG_WALL / 2.0 + PINCH_OUTWARD;
    let a = yaw + azimuth;
    let reach = MUG_RADIUS + HOLE_OUT + HANDLE_BAR;
    let discs: Vec<([f64; 2], f64)> = others.iter().map(|&o| (o, reach)).collect();
    open_pad_clearance([at[0] + r * a.cos(), at[1] + r * a.sin()], a, OPEN_PAD_REACH, &discs)
}

impl Task for PlaceCups {
    fn name(&self) -> &'static str {
        "place_cups"
    }

    fn description(&self) -> &'static str {
        "hang one, two or three mugs by their handles on the mug tree's spokes"
    }

    /// The mugs' boundary and the mug tree's base.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([MUG_BOUNDARY.min[0], TREE_XY[1] - BASE_RADIUS], MUG_BOUNDARY.max)
    }

    fn yaw_range(&self) -> (f64, f64) {
        (-FRAC_PI_2, FRAC_PI_2)
    }

    fn variation_count(&self) -> usize {
        3
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let tree = *t
            * DPose3::from_parts(
                DVec3::new(TREE_XY[0], TREE_XY[1], 0.0),
                DQuat::from_rotation_z(TREE_YAW_DEG.to_radians()),
            );
        world.add_object(ObjectSpec {
            name: "mug_tree".into(),
            parts: tree_parts(),
            pose: tree,
            kind: BodyKind::Fixed,
            mass: 0.0,
            friction: 0.6,
            rgba: [0.55, 0.4, 0.25, 1.0],
            graspable: false,
        });
        // The fourth mug, hanging on spoke 3 with its handle resting on it.
        world.add_object(ObjectSpec {
            name: "mug3".into(),
            parts: mug_parts(),
            pose: tree * mug_on_spoke(3, 1.0, THREAD_TO, hanging_spoke_in_mug()),
            kind: BodyKind::Fixed,
            mass: 0.0,
            friction: 0.6,
            rgba: [0.85, 0.85, 0.8, 1.0],
            graspable: false,
        });
        let mut spawner = Spawner::new(&[MUG_BOUNDARY]);
        let mut mugs = Vec::new();
        let mut places = Vec::new();
        for i in 0..3 {
            let p = spawner
                .sample(rng, Footprint::Disc(MUG_RADIUS + HOLE_OUT + HANDLE_BAR), FULL_TURN, SPACING)
                .map_err(|e| e.infeasible(self.name(), &format!("mug {i}")))?;
            places.push(p);
            mugs.push(world.add_object(ObjectSpec {
                name: format!("mug{i}"),
                parts: mug_parts(),
                pose: p.pose(t, 0.0),
                kind: BodyKind::Dynamic,
                mass: MUG_MASS,
                friction: 0.6,
                rgba: [0.85, 0.85, 0.8, 1.0],
                graspable: true,
            }));
        }
        let sensors: Vec<Region> = (0..3)
            .map(|k| {
                let (middle, axis) = spoke(k);
                let centre = middle + axis * (SENSOR_BEFORE - SENSOR_BEHIND) / 2.0;
                Region {
                    volume: Volume::Cylinder {
                        radius: SENSOR_RADIUS,
                        half_length: (SENSOR_BEFORE + SENSOR_BEHIND) / 2.0,
                    },
                    frame: Frame::World,
                    pose: tree * DPose3::from_parts(centre, z_to(axis)),
                }
            })
            .collect();

        let mut demo = Vec::new();
        // The asked mugs, nearest the tree first: a mug hung on the tree crowds the arm's way
        // to a mug standing beside it, not to one farther off.
        let mut order: Vec<usize> = (0..=variation).collect();
        let from_tree = |i: usize| (places[i].xy[0] - TREE_XY[0]).hypot(places[i].xy[1] - TREE_XY[1]);
        order.sort_by(|&a, &b| from_tree(a).total_cmp(&from_tree(b)));
        for (n, &i) in order.iter().enumerate() {
            let at = &places[i];
            let mug_now = at.pose(t, 0.0);
            let k = SPOKE_ORDER[n];
            // The mugs still on the table beside this one.
            let others: Vec<[f64; 2]> =
                (0..places.len()).filter(|j| !order[..=n].contains(j)).map(|j| places[j].xy).collect();
            let mut pinches: Vec<f64> = PINCH_AZIMUTHS_DEG.iter().map(|d| d.to_radians()).collect();
            pinches.sort_by(|&a, &b| {
                pad_clearance(at.xy, at.yaw, b, &others).total_cmp(&pad_clearance(at.xy, at.yaw, a, &others))
            });
            // Of the pinches, the clearest; of the two sides of the spoke, one whose threaded
            // poses the arm can reach.
            let home = world.robot.home.clone();
            let tool_at = |pinch: &DPose3, side: f64, along: f64, through: DVec3| {
                tree * mug_on_spoke(k, side, along, through) * *pinch
            };
            let reachable = |pinch: &DPose3, side: f64| {
                [
                    tool_at(pinch, side, THREAD_FROM, hole_middle()),
                    tool_at(pinch, side, THREAD_TO, hanging_spoke_in_mug()),
                ]
                .iter()
                .all(|p| !world.robot.ik(p, &home).is_empty())
            };
            let (azimuth, side) = pinches
                .iter()
                .flat_map(|&a| [(a, 1.0), (a, -1.0)])
                .find(|&(a, s)| reachable(&pinch_in_mug(a, 0.0), s))
                .ok_or_else(|| TaskError::Infeasible {
                    task: self.name().into(),
                    seed: 0,
                    attempts: 1,
                    last: format!("spoke {k} cannot be reached with mug {i}"),
                })?;
            let held = pinch_in_mug(azimuth, 0.0);
            let tool_at = |side: f64, along: f64, through: DVec3| tool_at(&held, side, along, through);
            let grasp = mug_now * pinch_in_mug(azimuth, PINCH_OUTWARD);
            let above = DPose3::from_parts(grasp.translation + DVec3::Z * ABOVE_GRIP, grasp.rotation);
            let lifted = DPose3::from_parts(grasp.translation + DVec3::Z * LIFT, grasp.rotation);
            let released = tool_at(side, THREAD_TO, hanging_spoke_in_mug());
            let backed_out =
                DPose3::from_parts(released.translation - released.rotation * DVec3::Z * BACK_OUT, released.rotation);
            demo.extend([
                DemoStep::new(&format!("above mug {i}'s rim"), Keyframe::planned(above, 1.0, false)),
                DemoStep::new(&format!("pinch mug {i}'s rim"), straight_else_planned(grasp, 0.0)),
                DemoStep::new(&format!("lift mug {i}"), straight_else_planned(lifted, 0.0)),
                DemoStep::new(
                    &format!("mug {i}'s handle before spoke {k}"),
                    Keyframe::planned(tool_at(side, THREAD_FROM, hole_middle()), 0.0, false),
                ),
                DemoStep::new(
                    &format!("thread mug {i} onto spoke {k} and let go"),
                    Keyframe::linear(released, 1.0, true),
                ),
                DemoStep::new(&format!("back out of mug {i}"), Keyframe::linear(backed_out, 1.0, true)),
            ]);
            if n + 1 < order.len() {
                demo.push(DemoStep::new(
                    &format!("up away from mug {i}"),
                    Keyframe::linear(
                        DPose3::from_parts(backed_out.translation + DVec3::Z * RISE_AWAY, backed_out.rotation),
                        1.0,
                        false,
                    ),
                ));
            }
        }
        let count = variation + 1;
        let descriptions = if variation == 0 {
            vec![
                "place 1 cup on the cup holder".into(),
                "pick up one cup and put it on the mug tree".into(),
                "move 1 mug from the table to the cup holder".into(),
                "pick up one cup and slide its handle onto a spoke on the mug holder".into(),
            ]
        } else {
            vec![
                format!("place {count} cups on the cup holder"),
                format!("pick up {count} cups and place them on the holder"),
                format!("move {count} cups from the table to the mug tree"),
                format!("pick up {count} mugs and slide their handles onto the cup holder spokes"),
            ]
        };
        let mut checks = vec![Check::new("nothing grasped", Condition::NothingGrasped)];
        for (i, &mug) in mugs.iter().enumerate().take(count) {
            checks.push(Check::new(
                format!("mug {i} on a spoke"),
                Condition::Any(sensors.iter().map(|s| Condition::detected(mug, s.clone())).collect()),
            ));
        }
        Ok(Scene { descriptions, checks, demo })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spokes_rise_20_degrees_from_the_pole_a_quarter_turn_apart() {
        for k in 0..4 {
            let (middle, axis) = spoke(k);
            assert!((axis.z - 20f64.to_radians().sin()).abs() < 1e-12);
            // The spoke's inner end meets the pole's surface.
            let inner = middle - axis * SPOKE_LENGTH / 2.0;
            assert!((inner.x.hypot(inner.y) - POLE_RADIUS).abs() < 1e-9, "{inner:?}");
            let (_, next) = spoke((k + 1) % 4);
            assert!((axis.x * next.x + axis.y * next.y).abs() < 1e-12, "not a quarter turn apart");
        }
    }

    #[test]
    fn threaded_the_spoke_passes_through_the_hole_and_hangs_the_mug_plumb() {
        let (middle, axis) = spoke(0);
        let off_axis = |p: DVec3| ((p - middle) - axis * (p - middle).dot(axis)).length();
        for side in [1.0, -1.0] {
            let pose = mug_on_spoke(0, side, THREAD_TO, hole_middle());
            // The hole's middle on the spoke's axis, and M's y along the spoke.
            assert!(off_axis(pose * hole_middle()) < 1e-9);
            assert!(((pose.rotation * DVec3::Y).dot(axis) - side).abs() < 1e-9);
            // Hanging, the centre of mass lies straight below the spoke (square to it).
            let hung = mug_on_spoke(0, side, THREAD_TO, hanging_spoke_in_mug());
            let mass = hung * mug_centre_of_mass();
            let spoke_point = hung * hanging_spoke_in_mug();
            let d = (mass - spoke_point) - axis * (mass - spoke_point).dot(axis);
            let plumb = (DVec3::Z - axis * axis.z).normalize();
            assert!(d.normalize().dot(-plumb) > 1.0 - 1e-9, "{d:?}");
        }
        // The hole leaves the spoke room: 4.5 mm across, 15.5 mm up and down; hanging, it is
        // 4 mm from the top bar and from the body.
        assert!(HOLE_OUT / 2.0 - SPOKE_RADIUS > 0.004 && (HOLE_Z.1 - HOLE_Z.0) / 2.0 - SPOKE_RADIUS > 0.015);
        let h = hanging_spoke_in_mug();
        assert!((HOLE_Z.1 - h.z - SPOKE_RADIUS - RELEASE_GAP).abs() < 1e-12);
        assert!((h.x - MUG_RADIUS - SPOKE_RADIUS - RELEASE_GAP).abs() < 1e-12);
        assert!(h.x + SPOKE_RADIUS < MUG_RADIUS + HOLE_OUT, "clear of the outer bar");
    }

    #[test]
    fn the_handle_makes_a_closed_loop_around_the_hole() {
        let parts = mug_parts();
        assert_eq!(parts.len(), 1 + MUG_SLATS + 3);
        let hole = hole_middle();
        // Every handle bar lies outside the hole; the hole is walled on four sides.
        let boxes: Vec<(DVec3, DVec3)> = parts[1 + MUG_SLATS..]
            .iter()
            .map(|(g, p)| match g {
                Geometry::Box { half_extents } => (p.translation, *half_extents),
                _ => panic!("handle bars are boxes"),
            })
            .collect();
        let inside = |q: DVec3| boxes.iter().any(|(c, h)| (q - *c).abs().cmple(*h).all());
        assert!(!inside(hole));
        assert!(inside(hole + DVec3::Z * ((HOLE_Z.1 - HOLE_Z.0) / 2.0 + HANDLE_BAR / 2.0)), "top bar");
        assert!(inside(hole - DVec3::Z * ((HOLE_Z.1 - HOLE_Z.0) / 2.0 + HANDLE_BAR / 2.0)), "bottom bar");
        assert!(inside(hole + DVec3::X * (HOLE_OUT / 2.0 + HANDLE_BAR / 2.0)), "outer bar");
    }
}
