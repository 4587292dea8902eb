//! place_shape_in_shape_sorter: drop the named shape through its hole in the sorter's lid.
//!
//! **The task.** A shape sorter (a box with five shaped holes in its lid) stands on the table,
//! and five wooden shapes lie in front of it: a cube, a cylinder, a triangular prism, a star
//! and a moon. The robot grasps the named shape from above, carries it over its hole, turns it
//! to the hole's orientation and lets it fall through. The holes leave 2 mm of play around
//! each shape, so the yaw must be right to within a few degrees (modulo the shape's symmetry:
//! a quarter turn for the cube, a third for the prism, a fifth for the star, none for the
//! moon). RLBench's 5 variations name the shape: 0 cube, 1 cylinder, 2 triangular prism,
//! 3 star, 4 moon.
//!
//! **Randomized.** The task yaw (full turn) and position; all five shapes placed by the spawn
//! rules in the 0.421 x 0.301 m boundary in front of the sorter (yaw +-180 deg, 5 cm apart at
//! least).
//!
//! **Success.** The named shape overlaps RLBench's box inside the sorter (0.16 x 0.16 m, from
//! the table to 0.10 m up, under the lid). RLBench checks nothing else: a shape that has
//! fallen in is there whether or not the gripper has let go of anything since.
//!
//! The star and the moon are concave: each is a compound of convex prisms (the star a pentagon
//! and five points, the moon eight pieces along its arc). The sorter is built here from boxes
//! rather than read from a prop file: its lid is cut into strips around holes that are the very
//! outlines the shapes are built from, grown by the clearance (`outline::plate_with_holes`),
//! so a hole and its shape cannot drift apart. The pads close along an axis of the shape's
//! mirror symmetry, of the symmetric choices the one whose open pads land farthest from the
//! other shapes; the shape is let 1 cm into its hole and falls through. The shapes weigh what wood of their size would
//! (RLBench's model gives the cube 6.6 kg); they are carried attached, so only the fall sees
//! the mass.

use crate::frames::{grip, open_pad_clearance, top_down, PAD_BELOW_TCP, PAD_HALF_WIDTH};
use crate::outline::{grown, hull, placed, plate_with_holes, y_range_in_strip, Convex, Point};
use crate::sampling::{Boundary, Footprint, Spawner, FULL_TURN};
use harness::conditions::{Check, Condition, Region};
use harness::execute::Keyframe;
use harness::geometry::Geometry;
use harness::math::{DPose3, DVec3};
use harness::scene::SceneBuilder;
use harness::task::{DemoStep, Scene, Task, TaskError};
use harness::world::{BodyKind, ObjectSpec};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{PI, TAU};

pub struct PlaceShapeInShapeSorter;

/// The sorter's centre in T, its outer half width, and its lid (z from and to).
const SORTER_XY: [f64; 2] = [0.0, -0.150];
const SORTER_HALF: f64 = 0.089;
/// The walls are thin (5 mm) so that the moon's hole, its centre 3.7 cm from the sorter's edge
/// as in RLBench, stays clear of them.
const WALL: f64 = 0.005;
const LID_Z: (f64, f64) = (0.131, 0.143);
/// Strip width of the lid's boxes: a hole's edge is widened by less than this.
const LID_STRIP: f64 = 0.001;
/// Play between a shape and its hole, on every side.
const CLEARANCE: f64 = 0.002;
const SHAPE_BOUNDARY: Boundary = Boundary::new([-0.211, -0.025], [0.211, 0.275]);
const SHAPE_SPACING: f64 = 0.05;
/// RLBench's success box inside the sorter: 0.16 x 0.16 x 0.10 m standing on the table.
const SUCCESS_HALF: [f64; 3] = [0.08, 0.08, 0.05];
/// Wood, for the shapes' masses.
const DENSITY: f64 = 700.0;
/// How far the held shape's underside is let into its hole before it is let go: most of the
/// lid's 12 mm, so that the hole's sides guide its fall (let go higher, the kick of the pads
/// opening puts some on the hole's edge).
const DROP_DEPTH: f64 = 0.010;
/// The carrying height above the drop (RLBench's w3, 5 cm over the drop point).
const ABOVE_DROP: f64 = 0.05;

/// One of the five shapes: its outline as convex pieces in its own frame (origin at the
/// centre of its footprint, on its underside's plane turned to the middle of its height),
/// height, the quarter/third/fifth turn that maps it onto itself (None: any turn, the
/// cylinder), where and along what axis the pads close on it, and its hole in the lid.
struct ShapeKind {
    name: &'static str,
    pieces: Vec<Convex>,
    /// The cylinder collides as a true cylinder; its outline is a circumscribed polygon.
    cylinder: Option<f64>,
    height: f64,
    symmetry: Option<usize>,
    /// The closing axes' yaws in the shape's frame; the turns that map the shape onto itself
    /// give the other ways to grasp it.
    grasp_yaws: Vec<f64>,
    /// Centre of the hole, in the sorter's frame, and how the hole is turned there.
    hole_xy: Point,
    hole_yaw: f64,
    rgba: [f32; 4],
}

/// A regular polygon of `n` corners at radius `r`, the first at angle `start`.
fn regular(n: usize, r: f64, start: f64) -> Convex {
    (0..n).map(|k| start + TAU * k as f64 / n as f64).map(|a| [r * a.cos(), r * a.sin()]).collect()
}

fn shapes() -> Vec<ShapeKind> {
    let cube = 0.042 / 2.0;
    // The cylinder's outline circumscribes its circle, so its hole clears the true cylinder.
    let cyl_r = 0.0225;
    let cyl_outline = regular(32, cyl_r / (PI / 32.0).cos(), 0.0);
    // An equilateral triangle of side 0.046 m, centred on its centroid, a corner towards +y.
    let tri = regular(3, 0.046 / 3f64.sqrt(), PI / 2.0);
    // A five-pointed star, points 0.0275 m out and notches 0.011 m, a point towards +y.
    let (outer, inner) = (0.0275, 0.011);
    let notch = |k: usize| {
        let a = PI / 2.0 + PI / 5.0 + TAU * k as f64 / 5.0;
        [inner * a.cos(), inner * a.sin()]
    };
    let mut star = vec![(0..5).map(notch).collect::<Convex>()];
    for k in 0..5 {
        let a = PI / 2.0 + TAU * k as f64 / 5.0;
        star.push(hull(&[notch((k + 4) % 5), [outer * a.cos(), outer * a.sin()], notch(k)]));
    }
    vec![
        ShapeKind {
            name: "cube",
            pieces: vec![regular(4, cube * 2f64.sqrt(), PI / 4.0)],
            cylinder: None,
            height: 0.042,
            symmetry: Some(4),
            grasp_yaws: vec![0.0],
            hole_xy: [-0.049, 0.049],
            hole_yaw: 0.0,
            rgba: [0.85, 0.2, 0.2, 1.0],
        },
        ShapeKind {
            name: "cylinder",
            pieces: vec![cyl_outline],
            cylinder: Some(cyl_r),
            height: 0.042,
            symmetry: None,
            grasp_yaws: vec![0.0],
            hole_xy: [-0.050, -0.048],
            hole_yaw: 0.0,
            rgba: [0.2, 0.45, 0.85, 1.0],
        },
        ShapeKind {
            name: "triangular prism",
            pieces: vec![tri],
            cylinder: None,
            height: 0.039,
            symmetry: Some(3),
            // Across from a flat side to the opposite edge: closing on two slanted sides would
            // squeeze the prism out sideways.
            grasp_yaws: vec![PI / 2.0],
            hole_xy: [0.050, 0.055],
            // A corner towards the sorter's middle: pointing out, it would reach the wall.
            hole_yaw: PI,
            rgba: [0.2, 0.7, 0.3, 1.0],
        },
        ShapeKind {
            name: "star",
            pieces: star,
            cylinder: None,
            height: 0.035,
            symmetry: Some(5),
            // Through a point and the notch opposite: the star is symmetric about that line,
            // so the pads turn it no way as they centre it.
            grasp_yaws: vec![PI / 2.0],
            hole_xy: [0.0, 0.001],
            hole_yaw: 0.0,
            rgba: [0.9, 0.75, 0.15, 1.0],
        },
        ShapeKind {
            name: "moon",
            pieces: moon(),
            cylinder: None,
            height: 0.035,
            symmetry: Some(1),
            // Across the crescent's widest part, 20 mm from outer to inner edge, or from horn
            // to horn: about both, the moon is mirror-symmetric, and having two lets the pads
            // keep off a neighbour (no turn maps the moon onto itself to give another).
            grasp_yaws: vec![0.0, PI / 2.0],
            hole_xy: [0.059, -0.052],
            hole_yaw: 0.0,
            rgba: [0.6, 0.3, 0.75, 1.0],
        },
    ]
}

/// The crescent: the disc of radius 0.028 m about (0, 0) less the disc of radius 0.0261 m about
/// (0.0187, 0), 0.040 x 0.056 m, its horns towards +x (RLBench's is about 0.04 x 0.06 m; a
/// little smaller here so that its hole clears the sorter's wall). Its frame's origin is the
/// middle of its bounding box. Eight quadrilaterals between the two arcs; each chord of the
/// inner arc covers 0.4 mm of the bite at most.
fn moon() -> Vec<Convex> {
    const PIECES: usize = 8;
    let (r_out, c_in, r_in) = MOON_CIRCLES;
    // The horns, where the circles meet.
    let hx = (r_out * r_out - r_in * r_in + c_in * c_in) / (2.0 * c_in);
    let hy = (r_out * r_out - hx * hx).sqrt();
    let outer_start = hy.atan2(hx);
    let inner_start = hy.atan2(hx - c_in);
    let shift = moon_box_centre();
    let outer = |i: usize| {
        let a = outer_start + (TAU - 2.0 * outer_start) * i as f64 / PIECES as f64;
        [r_out * a.cos() - shift, r_out * a.sin()]
    };
    let inner = |i: usize| {
        let a = inner_start + (TAU - 2.0 * inner_start) * i as f64 / PIECES as f64;
        [c_in + r_in * a.cos() - shift, r_in * a.sin()]
    };
    (0..PIECES).map(|i| hull(&[outer(i), outer(i + 1), inner(i + 1), inner(i)])).collect()
}

/// The moon's outer radius, the inner circle's centre (on x) and radius.
const MOON_CIRCLES: (f64, f64, f64) = (0.028, 0.0187, 0.0261);

/// The x of the middle of the moon's bounding box, in its circles' frame: between the outer
/// circle's far side and the horns.
fn moon_box_centre() -> f64 {
    let (r_out, c_in, r_in) = MOON_CIRCLES;
    let horn_x = (r_out * r_out - r_in * r_in + c_in * c_in) / (2.0 * c_in);
    (horn_x - r_out) / 2.0
}

impl ShapeKind {
    fn parts(&self) -> Vec<(Geometry, DPose3)> {
        let half = self.height / 2.0;
        match self.cylinder {
            Some(radius) => vec![(Geometry::Cylinder { radius, half_length: half }, DPose3::IDENTITY)],
            None => self.pieces.iter().map(|p| (Geometry::prism(p, half), DPose3::IDENTITY)).collect(),
        }
    }

    fn mass(&self) -> f64 {
        self.parts().iter().map(|(g, _)| g.volume()).sum::<f64>() * DENSITY
    }

    /// Every way to grasp the shape, as (middle between the pads, closing-axis yaw) in its
    /// frame: each grasp axis turned by each turn that maps the shape onto itself, and for the
    /// cylinder, twelve directions.
    fn grasp_options(&self) -> Vec<(Point, f64)> {
        let turns = self.symmetry.unwrap_or(12);
        self.grasp_yaws
            .iter()
            .flat_map(|&base| (0..turns).map(move |m| base + TAU * m as f64 / turns as f64))
            .map(|axis| (self.grip_middle(axis), axis))
            .collect()
    }

    /// Where the middle between the pads comes to be (in the shape's frame) when they close
    /// along `axis`: the fingers move together and push the shape until both pads touch it,
    /// so the middle is halfway between the shape's farthest points along the axis within the
    /// pads' width.
    fn grip_middle(&self, axis: f64) -> Point {
        // Turned so that the closing axis is y and the pads' width spans x.
        let (lo, hi) = self
            .pieces
            .iter()
            .filter_map(|p| y_range_in_strip(&placed(p, PI / 2.0 - axis, [0.0, 0.0]), -PAD_HALF_WIDTH, PAD_HALF_WIDTH))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), (a, b)| (l.min(a), h.max(b)));
        let mid = (lo + hi) / 2.0;
        [mid * axis.cos(), mid * axis.sin()]
    }

    /// The farthest any part of the shape reaches from its origin.
    fn radius(&self) -> f64 {
        self.pieces.iter().flatten().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max)
    }

    /// The yaw the shape must have over its hole (in T, whose axes the sorter's are) nearest
    /// to `yaw`: the hole's own, or a turn that maps the shape onto itself from there.
    fn drop_yaw(&self, yaw: f64) -> f64 {
        match self.symmetry {
            None => yaw,
            Some(k) => {
                let step = TAU / k as f64;
                self.hole_yaw + ((yaw - self.hole_yaw) / step).round() * step
            }
        }
    }
}

/// An angle wrapped into [-pi, pi).
fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// The closing-axis yaws (in T) at the grasp and over the hole for a shape lying at `yaw` and
/// grasped along `grasp_yaw` (its frame): the axis has no sign, so of its two directions the
/// one that keeps both yaws nearest zero.
fn grasp_and_drop_yaws(shape: &ShapeKind, yaw: f64, grasp_yaw: f64) -> (f64, f64) {
    let drop_shape = shape.drop_yaw(yaw);
    [0.0, PI]
        .into_iter()
        .map(|flip| (wrap(yaw + grasp_yaw + flip), wrap(drop_shape + grasp_yaw + flip)))
        .min_by(|a, b| (a.0.abs() + a.1.abs()).total_cmp(&(b.0.abs() + b.1.abs())))
        .expect("two choices")
}

/// How far the open pads' middles are from the middle between them, and a disc around each
/// that covers the pad (22 mm wide).
const OPEN_PAD_REACH: f64 = 0.048;
const PAD_DISC: f64 = 0.015;

/// The room the open pads leave around the other shapes (centre and reach, in T) when they
/// come down at `grasp` with the closing axis at `closing`: negative where a pad lands on one.
fn pad_clearance(grasp: Point, closing: f64, others: &[(Point, f64)]) -> f64 {
    let discs: Vec<(Point, f64)> = others.iter().map(|&(p, r)| (p, r + PAD_DISC)).collect();
    open_pad_clearance(grasp, closing, OPEN_PAD_REACH, &discs)
}

/// The sorter: four walls and a lid with every shape's hole.
fn sorter_parts(shapes: &[ShapeKind]) -> Vec<(Geometry, DPose3)> {
    let wall_h = LID_Z.0 / 2.0;
    let inner = SORTER_HALF - WALL / 2.0;
    let mut parts = Vec::new();
    for (x, y, hx, hy) in [
        (inner, 0.0, WALL / 2.0, SORTER_HALF),
        (-inner, 0.0, WALL / 2.0, SORTER_HALF),
        (0.0, inner, SORTER_HALF - WALL, WALL / 2.0),
        (0.0, -inner, SORTER_HALF - WALL, WALL / 2.0),
    ] {
        parts.push((
            Geometry::Box { half_extents: DVec3::new(hx, hy, wall_h) },
            DPose3::from_translation(DVec3::new(x, y, wall_h)),
        ));
    }
    let holes: Vec<Convex> = shapes
        .iter()
        .flat_map(|s| s.pieces.iter().map(|p| placed(&grown(p, CLEARANCE), s.hole_yaw, s.hole_xy)))
        .collect();
    let lid_half = (LID_Z.1 - LID_Z.0) / 2.0;
    for b in plate_with_holes(SORTER_HALF, SORTER_HALF, &holes, LID_STRIP) {
        parts.push((
            Geometry::Box { half_extents: DVec3::new(b.half[0], b.half[1], lid_half) },
            DPose3::from_translation(DVec3::new(b.centre[0], b.centre[1], LID_Z.0 + lid_half)),
        ));
    }
    parts
}

impl Task for PlaceShapeInShapeSorter {
    fn name(&self) -> &'static str {
        "place_shape_in_shape_sorter"
    }

    fn description(&self) -> &'static str {
        "drop the named shape through its hole in the shape sorter"
    }

    /// The sorter and the shapes' boundary, with a shape's reach beyond it.
    fn footprint(&self) -> ([f64; 2], [f64; 2]) {
        ([-0.241, -0.239], [0.241, 0.305])
    }

    fn variation_count(&self) -> usize {
        5
    }

    fn build(
        &self,
        world: &mut SceneBuilder,
        t: &DPose3,
        variation: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Scene, TaskError> {
        let kinds = shapes();
        let sorter = *t * DPose3::from_translation(DVec3::new(SORTER_XY[0], SORTER_XY[1], 0.0));
        world.add_object(ObjectSpec {
            name: "shape_sorter".into(),
            parts: sorter_parts(&kinds),
            pose: sorter,
            kind: BodyKind::Fixed,
            mass: 0.0,
            friction: 0.5,
            rgba: [0.55, 0.4, 0.28, 1.0],
            graspable: false,
        });
        let mut spawner = Spawner::new(&[SHAPE_BOUNDARY]);
        let mut places = Vec::new();
        let mut ids = Vec::new();
        for kind in &kinds {
            let p = spawner
                .sample(rng, Footprint::Disc(kind.radius()), FULL_TURN, SHAPE_SPACING)
                .map_err(|e| e.infeasible(self.name(), kind.name))?;
            ids.push(world.add_object(ObjectSpec {
                name: kind.name.replace(' ', "_"),
                parts: kind.parts(),
                pose: p.pose(t, kind.height / 2.0),
                kind: BodyKind::Dynamic,
                mass: kind.mass(),
                friction: 0.5,
                rgba: kind.rgba,
                graspable: true,
            }));
            places.push(p);
        }
        let kind = &kinds[variation];
        let place = &places[variation];
        let inside = Region::world_box(
            sorter * DPose3::from_translation(DVec3::new(0.0, 0.0, SUCCESS_HALF[2])),
            DVec3::from_array(SUCCESS_HALF),
        );

        // Of the ways to grasp the shape, the one whose open pads come down farthest from the
        // other shapes (5 cm away at least, as RLBench spaces them: a pad can land on one).
        let others: Vec<(Point, f64)> = kinds
            .iter()
            .zip(&places)
            .enumerate()
            .filter(|(i, _)| *i != variation)
            .map(|(_, (k, p))| (p.xy, k.radius()))
            .collect();
        let in_plane = |xy: Point, yaw: f64| placed(&[xy], yaw, [0.0, 0.0])[0];
        let (grasp_xy, grasp_axis) = kind
            .grasp_options()
            .into_iter()
            .map(|(xy, axis)| {
                let at = in_plane(xy, place.yaw);
                let room = pad_clearance([place.xy[0] + at[0], place.xy[1] + at[1]], place.yaw + axis, &others);
                (room, (xy, axis))
            })
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, option)| option)
            .expect("every shape has a grasp");
        let (grasp_yaw, drop_yaw) = grasp_and_drop_yaws(kind, place.yaw, grasp_axis);
        let shape_drop_yaw = kind.drop_yaw(place.yaw);
        let offset = |yaw: f64| {
            let p = in_plane(grasp_xy, yaw);
            DVec3::new(p[0], p[1], 0.0)
        };
        let at = |xy: [f64; 2], z: f64| DVec3::new(xy[0], xy[1], z);
        // The tool centre level with the shape's top, the pads over its upper 2 cm: they stay
        // above the lid when the shape is let into its hole.
        let grasp_z = kind.height;
        debug_assert!(LID_Z.1 - DROP_DEPTH + grasp_z - PAD_BELOW_TCP > LID_Z.1);
        let grasp_point = at(place.xy, grasp_z) + offset(place.yaw);
        let hole = [SORTER_XY[0] + kind.hole_xy[0], SORTER_XY[1] + kind.hole_xy[1]];
        let drop_point = at(hole, LID_Z.1 - DROP_DEPTH + grasp_z) + offset(shape_drop_yaw);
        let above = DVec3::new(0.0, 0.0, ABOVE_DROP);
        let carry_z = drop_point.z + ABOVE_DROP;
        let in_t = |p: DVec3, yaw: f64| grip(t, p.to_array(), top_down(yaw));
        let name = kind.name;
        Ok(Scene {
            descriptions: vec![
                format!("put the {name} in the shape sorter"),
                format!("pick up the {name} and put it in the sorter"),
                format!("place the {name} into its slot in the shape sorter"),
                format!("slot the {name} into the shape sorter"),
            ],
            checks: vec![Check::new(
                format!("the {name} inside the sorter"),
                Condition::detected(ids[variation], inside),
            )],
            demo: vec![
                DemoStep::new(
                    &format!("above the {name}"),
                    Keyframe::planned(in_t(grasp_point + DVec3::Z * 0.075, grasp_yaw), 1.0, false),
                ),
                DemoStep::new(&format!("grasp the {name}"), Keyframe::linear(in_t(grasp_point, grasp_yaw), 0.0, true)),
                DemoStep::new(
                    "lift",
                    Keyframe::linear(in_t(DVec3::new(grasp_point.x, grasp_point.y, carry_z), grasp_yaw), 0.0, true),
                ),
                DemoStep::new(
                    &format!("above the {name}'s hole"),
                    Keyframe::planned(in_t(drop_point + above, drop_yaw), 0.0, false),
                ),
                DemoStep::new("into the hole and release", Keyframe::linear(in_t(drop_point, drop_yaw), 1.0, true)),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outline::contains;

    #[test]
    fn the_star_and_the_moon_are_concave_compounds() {
        let kinds = shapes();
        let star = &kinds[3];
        // Between two points, just inside the hull of the star, lies no piece.
        let between = [0.9 * 0.0275 * (PI / 2.0 + PI / 5.0).cos(), 0.9 * 0.0275 * (PI / 2.0 + PI / 5.0).sin()];
        assert!(!star.pieces.iter().any(|p| contains(p, between)), "the star's notch is filled");
        assert!(star.pieces.iter().any(|p| contains(p, [0.0, 0.027])), "the star's top point is missing");
        let moon = &kinds[4];
        // In the circles' frame: the bite at (0, 0), which the moon's hull would cover, is
        // empty; the band at (-0.023, 0) and a point below a horn, (0, 0.026), are solid.
        let c = moon_box_centre();
        assert!(!moon.pieces.iter().any(|p| contains(p, [-c, 0.0])), "the moon's bite is filled");
        assert!(moon.pieces.iter().any(|p| contains(p, [-0.023 - c, 0.0])));
        assert!(moon.pieces.iter().any(|p| contains(p, [-c, 0.026])));
        // Its bounding box is centred on its origin.
        let xs: Vec<f64> = moon.pieces.iter().flatten().map(|p| p[0]).collect();
        let (lo, hi) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        assert!((lo + hi).abs() < 1e-4, "moon spans {lo} to {hi}");
    }

    #[test]
    fn every_shape_fits_its_hole_turned_to_the_drop_yaw_and_not_a_few_degrees_off() {
        let kinds = shapes();
        let parts = sorter_parts(&kinds);
        let lid: Vec<_> = parts[4..]
            .iter()
            .map(|(g, pose)| {
                let Geometry::Box { half_extents: h } = g else { panic!("the lid is boxes") };
                (pose.translation, *h)
            })
            .collect();
        let blocked = |p: Point| lid.iter().any(|(c, h)| (p[0] - c.x).abs() < h.x && (p[1] - c.y).abs() < h.y);
        for kind in &kinds {
            let outline_points = |yaw: f64| -> Vec<Point> {
                kind.pieces
                    .iter()
                    .flat_map(|p| {
                        let n = p.len();
                        (0..n).flat_map(move |i| {
                            let (a, b) = (p[i], p[(i + 1) % n]);
                            (0..10).map(move |s| {
                                let f = s as f64 / 10.0;
                                [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
                            })
                        })
                    })
                    .map(|q| placed(&[q], yaw, kind.hole_xy)[0])
                    .collect()
            };
            let drop = kind.drop_yaw(0.3);
            assert!(
                outline_points(drop).iter().all(|&p| !blocked(p)),
                "the {} hits the lid at its drop yaw",
                kind.name
            );
            // Through the hole, it falls clear of the walls.
            let inside = SORTER_HALF - WALL - CLEARANCE;
            assert!(
                outline_points(drop).iter().all(|p| p[0].abs() < inside && p[1].abs() < inside),
                "the {} falls onto a wall",
                kind.name
            );
            if kind.symmetry.is_some() {
                let off = drop + 12f64.to_radians();
                assert!(outline_points(off).iter().any(|&p| blocked(p)), "the {} passes turned 12 degrees", kind.name);
            }
        }
    }

    #[test]
    fn the_pads_close_halfway_between_the_farthest_points_within_their_width() {
        let kinds = shapes();
        let close = |a: Point, b: Point| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
        // The cube and the cylinder: their centres, along any axis.
        assert!(close(kinds[0].grip_middle(0.0), [0.0, 0.0]) && close(kinds[0].grip_middle(PI / 2.0), [0.0, 0.0]));
        assert!(close(kinds[1].grip_middle(1.0), [0.0, 0.0]));
        // The prism along y: from its flat side (y = -r/2) to its corner (y = r).
        let r = 0.046 / 3f64.sqrt();
        assert!(close(kinds[2].grip_middle(PI / 2.0), [0.0, r / 4.0]), "{:?}", kinds[2].grip_middle(PI / 2.0));
        // The star along y: its top point, and the two lower edges where the pads' sides
        // (11 mm out) cross them, not the points 16 mm out, which the pads miss.
        let [x, y] = kinds[3].grip_middle(PI / 2.0);
        assert!(x.abs() < 1e-9 && y > 0.003 && y < 0.006, "star grip middle at {y}");
    }

    #[test]
    fn the_grasp_and_drop_yaws_turn_the_shape_onto_its_hole() {
        let kinds = shapes();
        for kind in &kinds {
            for &yaw in &[0.0, 0.5, -0.5, 1.4, 2.9, -2.9, 3.1] {
                let (g, d) = grasp_and_drop_yaws(kind, yaw, kind.grasp_yaws[0]);
                // The shape turns with the wrist: by the same angle, modulo a full turn.
                let turn = wrap(d - g);
                let shape_turn = wrap(kind.drop_yaw(yaw) - yaw);
                assert!((wrap(turn - shape_turn)).abs() < 1e-9, "{} at {yaw}: {g} -> {d}", kind.name);
                if let Some(k) = kind.symmetry {
                    assert!(shape_turn.abs() <= PI / k as f64 + 1e-9, "{} turns {shape_turn}", kind.name);
                }
            }
        }
    }
}
