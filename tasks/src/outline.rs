//! Flat outlines for fixtures with shaped holes: convex polygons, their growth by a clearance,
//! and a plate with holes cut out, built from boxes.
//!
//! Colliders are convex, so a lid with a star-shaped hole cannot be one shape, and a convex
//! hull of its mesh would close every hole. The plate is cut instead into strips across x; each
//! strip is split into boxes where no hole crosses it. A hole is a union of convex polygons,
//! the same ones the object that must pass through it is built from, grown by the clearance.
//! A strip leaves out every y that the hole covers anywhere within the strip's width, so the
//! staircase edge only ever widens a hole: the clearance is never less than asked for.

use std::f64::consts::TAU;

pub type Point = [f64; 2];

/// A convex polygon, counter-clockwise.
pub type Convex = Vec<Point>;

/// The convex hull of `points`, counter-clockwise (Andrew's monotone chain).
pub fn hull(points: &[Point]) -> Convex {
    let mut p: Vec<Point> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: Point, a: Point, b: Point| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut lower: Vec<Point> = Vec::new();
    for &q in &p {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 {
            lower.pop();
        }
        lower.push(q);
    }
    let mut upper: Vec<Point> = Vec::new();
    for &q in p.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 {
            upper.pop();
        }
        upper.push(q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// `polygon` grown outward by at least `by` everywhere: the hull of a 16-gon circumscribing a
/// circle of radius `by` around every corner.
pub fn grown(polygon: &[Point], by: f64) -> Convex {
    const SIDES: usize = 16;
    let r = by / (std::f64::consts::PI / SIDES as f64).cos();
    let mut points = Vec::with_capacity(polygon.len() * SIDES);
    for p in polygon {
        for k in 0..SIDES {
            let a = TAU * (k as f64 + 0.5) / SIDES as f64;
            points.push([p[0] + r * a.cos(), p[1] + r * a.sin()]);
        }
    }
    hull(&points)
}

/// The polygon turned by `yaw` and moved by `offset`.
pub fn placed(polygon: &[Point], yaw: f64, offset: Point) -> Convex {
    let (s, c) = yaw.sin_cos();
    polygon.iter().map(|p| [offset[0] + c * p[0] - s * p[1], offset[1] + s * p[0] + c * p[1]]).collect()
}

/// The range of y that the convex polygon covers for any x in [x0, x1], or None when it lies
/// wholly outside the strip.
pub fn y_range_in_strip(polygon: &[Point], x0: f64, x1: f64) -> Option<(f64, f64)> {
    // A polygon that only touches the strip's side does not cut it.
    let (x0, x1) = (x0 + 1e-9, x1 - 1e-9);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        if (x0..=x1).contains(&a[0]) {
            lo = lo.min(a[1]);
            hi = hi.max(a[1]);
        }
        // Where the edge crosses the strip's two sides.
        for x in [x0, x1] {
            if (a[0] - x) * (b[0] - x) < 0.0 {
                let y = a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]);
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// An axis-aligned box of the plate: centre and half extents in x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateBox {
    pub centre: Point,
    pub half: Point,
}

/// The rectangle [-half_x, half_x] x [-half_y, half_y] with every polygon of `holes` cut out,
/// as boxes from strips `strip` wide across x (the last one narrower where it does not
/// divide); neighbouring strips with the same cuts are merged into one box.
pub fn plate_with_holes(half_x: f64, half_y: f64, holes: &[Convex], strip: f64) -> Vec<PlateBox> {
    assert!(strip > 0.0 && half_x > 0.0 && half_y > 0.0, "a plate needs a size and a strip width");
    let strips = ((2.0 * half_x) / strip - 1e-9).ceil() as usize;
    // The solid y intervals of each strip.
    let mut rows: Vec<(f64, f64, Vec<(f64, f64)>)> = Vec::with_capacity(strips);
    for k in 0..strips {
        let x0 = -half_x + k as f64 * strip;
        let x1 = (x0 + strip).min(half_x);
        let mut cuts: Vec<(f64, f64)> = holes.iter().filter_map(|h| y_range_in_strip(h, x0, x1)).collect();
        cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut solid = Vec::new();
        let mut y = -half_y;
        for (lo, hi) in cuts {
            if lo > y {
                solid.push((y, lo.min(half_y)));
            }
            y = y.max(hi);
            if y >= half_y {
                break;
            }
        }
        if y < half_y {
            solid.push((y, half_y));
        }
        solid.retain(|(a, b)| b - a > 1e-9);
        match rows.last_mut() {
            Some((_, end, last)) if *last == solid => *end = x1,
            _ => rows.push((x0, x1, solid)),
        }
    }
    rows.into_iter()
        .flat_map(|(x0, x1, solid)| {
            solid.into_iter().map(move |(y0, y1)| PlateBox {
                centre: [(x0 + x1) / 2.0, (y0 + y1) / 2.0],
                half: [(x1 - x0) / 2.0, (y1 - y0) / 2.0],
            })
        })
        .collect()
}

/// Whether `p` lies inside the convex polygon (its border included).
#[cfg(test)]
pub fn contains(polygon: &[Point], p: Point) -> bool {
    let n = polygon.len();
    (0..n).all(|i| {
        let (a, b) = (polygon[i], polygon[(i + 1) % n]);
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-12
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn covered(boxes: &[PlateBox], p: Point) -> bool {
        boxes.iter().any(|b| (p[0] - b.centre[0]).abs() <= b.half[0] && (p[1] - b.centre[1]).abs() <= b.half[1])
    }

    fn area(boxes: &[PlateBox]) -> f64 {
        boxes.iter().map(|b| 4.0 * b.half[0] * b.half[1]).sum()
    }

    fn square(half: f64, at: Point) -> Convex {
        vec![
            [at[0] - half, at[1] - half],
            [at[0] + half, at[1] - half],
            [at[0] + half, at[1] + half],
            [at[0] - half, at[1] + half],
        ]
    }

    #[test]
    fn a_plate_without_holes_is_one_box() {
        let boxes = plate_with_holes(0.09, 0.05, &[], 0.001);
        assert_eq!(boxes.len(), 1);
        assert!((area(&boxes) - 0.18 * 0.10).abs() < 1e-12);
    }

    #[test]
    fn a_square_hole_on_the_strip_grid_is_cut_exactly() {
        // A 2 cm hole whose sides fall on strip borders: four boxes' worth of plate remain.
        let boxes = plate_with_holes(0.05, 0.05, &[square(0.01, [0.0, 0.0])], 0.005);
        assert!((area(&boxes) - (0.01 - 0.0004)).abs() < 1e-12, "area {}", area(&boxes));
        assert!(!covered(&boxes, [0.0, 0.0]) && !covered(&boxes, [0.0099, -0.0099]));
        assert!(covered(&boxes, [0.0101, 0.0]) && covered(&boxes, [0.0, -0.0101]) && covered(&boxes, [0.049, 0.049]));
        assert_eq!(boxes.len(), 4, "{boxes:?}");
    }

    #[test]
    fn a_hole_off_the_grid_is_only_ever_widened_and_by_less_than_a_strip() {
        // A triangle turned 0.3 rad: no point of it is covered, and every point more than a
        // strip's width away from it is.
        let tri = placed(&[[-0.02, -0.01], [0.02, -0.01], [0.0, 0.025]], 0.3, [0.003, -0.004]);
        let strip = 0.001;
        let boxes = plate_with_holes(0.05, 0.05, &[tri.clone()], strip);
        let far = grown(&tri, strip * 1.01);
        let mut checked = 0;
        for i in 0..200 {
            for j in 0..200 {
                let p = [-0.05 + 0.1 * (i as f64 + 0.5) / 200.0, -0.05 + 0.1 * (j as f64 + 0.5) / 200.0];
                if contains(&tri, p) {
                    assert!(!covered(&boxes, p), "{p:?} in the hole is covered");
                    checked += 1;
                } else if !contains(&far, p) {
                    assert!(covered(&boxes, p), "{p:?} away from the hole is open");
                }
            }
        }
        assert!(checked > 1000);
    }

    #[test]
    fn holes_at_the_border_and_overlapping_holes_are_cut() {
        // One hole runs off the plate's edge, two others overlap: nothing is covered in any.
        let holes = vec![square(0.01, [0.045, 0.0]), square(0.01, [-0.02, 0.02]), square(0.01, [-0.01, 0.025])];
        let boxes = plate_with_holes(0.05, 0.05, &holes, 0.001);
        for p in [[0.049, 0.0], [0.05, 0.005], [-0.02, 0.02], [-0.015, 0.028], [-0.005, 0.034]] {
            assert!(!covered(&boxes, p), "{p:?} is covered");
        }
        assert!(boxes
            .iter()
            .all(|b| b.centre[0] + b.half[0] <= 0.05 + 1e-12 && b.centre[1] + b.half[1] <= 0.05 + 1e-12));
        assert!(covered(&boxes, [0.0, -0.03]));
    }

    #[test]
    fn growing_keeps_every_point_at_least_the_clearance_inside() {
        let tri = vec![[0.0, 0.0], [0.03, 0.0], [0.0, 0.01]];
        let g = grown(&tri, 0.002);
        // The sharp corner's neighbourhood and the edges' offsets are inside.
        for p in [[0.0319, 0.0], [-0.0013, -0.0013], [0.015, -0.0019], [0.0, 0.0119]] {
            assert!(contains(&g, p), "{p:?} is outside the grown triangle");
        }
        assert!(!contains(&g, [0.0, -0.0025]), "grown by more than asked");
    }
}
