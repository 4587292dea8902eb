//! Placing objects on flat spawn boundaries of the task frame, by RLBench's `SpawnBoundary`
//! rules (rlbench18.md 1.1).
//!
//! One [`Spawner`] holds the boundaries a task spawns into and the objects placed so far. Each
//! [`Spawner::sample`] repeats one attempt until it succeeds or either failure count reaches
//! [`MAX_SAMPLES`]:
//!
//! 1. pick a boundary with probability proportional to its area;
//! 2. draw a yaw uniformly from the object's rotation range;
//! 3. if the footprint rotated by that yaw does not fit strictly inside the boundary, that is a
//!    boundary failure;
//! 4. otherwise draw the centre uniformly over the inset: the places where the whole rotated
//!    footprint lies inside the boundary;
//! 5. a footprint overlapping an object already placed is a collision failure; a centre closer
//!    than `min_distance` to an object already placed in the same boundary is a boundary
//!    failure (RLBench measures distances only within one boundary).
//!
//! Overlap is tested against everything this spawner has placed, whichever boundary holds it:
//! RLBench's collision test, also per boundary, could leave two blocks of adjacent boundaries
//! interpenetrating, which a physics engine resolves by throwing them apart.

use harness::math::{DPose3, DQuat, DVec3};
use harness::task::TaskError;
use rand::Rng;
use std::f64::consts::PI;
use std::fmt;

/// Failures of either kind before [`Spawner::sample`] gives up (`SpawnBoundary.MAX_SAMPLES`).
pub const MAX_SAMPLES: usize = 100;

/// RLBench's default rotation range about z: a full turn.
pub const FULL_TURN: (f64, f64) = (-PI, PI);

/// A flat rectangle of the task frame that objects are spawned on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Boundary {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Boundary {
    pub const fn new(min: [f64; 2], max: [f64; 2]) -> Self {
        Self { min, max }
    }

    pub fn area(&self) -> f64 {
        (self.max[0] - self.min[0]) * (self.max[1] - self.min[1])
    }

    fn half_size(&self, axis: usize) -> f64 {
        (self.max[axis] - self.min[axis]) / 2.0
    }
}

/// An object's outline seen from above, centred on its origin, in its own frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Footprint {
    /// A rectangle with these half extents along the object's x and y.
    Rect([f64; 2]),
    /// A disc (a standing cylinder).
    Disc(f64),
}

impl Footprint {
    /// Half extents of the axis-aligned box around the footprint turned by `yaw`.
    pub fn rotated_half_extents(&self, yaw: f64) -> [f64; 2] {
        match *self {
            Footprint::Rect([hx, hy]) => {
                let (s, c) = yaw.sin_cos();
                let (s, c) = (s.abs(), c.abs());
                [c * hx + s * hy, s * hx + c * hy]
            }
            Footprint::Disc(r) => [r, r],
        }
    }
}

/// An object placed by a [`Spawner`]: centre and yaw in the task frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    pub xy: [f64; 2],
    pub yaw: f64,
    pub footprint: Footprint,
    /// Index of the boundary it was placed in.
    pub boundary: usize,
}

impl Placed {
    /// The world pose of the placed object with its origin `z` above the table, in task frame `t`.
    pub fn pose(&self, t: &DPose3, z: f64) -> DPose3 {
        *t * DPose3::from_parts(DVec3::new(self.xy[0], self.xy[1], z), DQuat::from_rotation_z(self.yaw))
    }

    /// Whether the two outlines overlap (touching counts as overlapping).
    pub fn overlaps(&self, other: &Placed) -> bool {
        match (self.footprint, other.footprint) {
            (Footprint::Disc(a), Footprint::Disc(b)) => dist(self.xy, other.xy) <= a + b,
            (Footprint::Disc(r), Footprint::Rect(h)) => disc_rect(self.xy, r, other.xy, other.yaw, h),
            (Footprint::Rect(h), Footprint::Disc(r)) => disc_rect(other.xy, r, self.xy, self.yaw, h),
            (Footprint::Rect(a), Footprint::Rect(b)) => rect_rect(self.xy, self.yaw, a, other.xy, other.yaw, b),
        }
    }
}

/// Why a spawn gave up.
#[derive(Debug, Clone, PartialEq)]
pub struct SpawnError {
    pub boundary_fails: usize,
    pub collision_fails: usize,
}

impl fmt::Display for SpawnError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.boundary_fails >= MAX_SAMPLES {
            write!(
                f,
                "could not place within the boundary after {} tries (too big for it, or too close to \
                 the others?)",
                self.boundary_fails + self.collision_fails
            )
        } else {
            write!(
                f,
                "could not place clear of the objects already in the boundary after {} tries",
                self.boundary_fails + self.collision_fails
            )
        }
    }
}

impl std::error::Error for SpawnError {}

impl SpawnError {
    /// The scene-level error: the task resamples the whole scene, as RLBench retries
    /// `init_episode` after a `BoundaryError`.
    pub fn infeasible(&self, task: &str, what: &str) -> TaskError {
        resample(task, format!("{what}: {self}"))
    }
}

/// The error that has a task's scene sampled again (`task::instantiate` resamples on
/// `TaskError::Infeasible`, as RLBench retries `init_episode`), with why this one was not kept.
pub fn resample(task: &str, why: String) -> TaskError {
    TaskError::Infeasible { task: task.into(), seed: 0, attempts: 1, last: why }
}

/// Boundaries and what has been placed on them.
#[derive(Debug, Clone)]
pub struct Spawner {
    boundaries: Vec<Boundary>,
    placed: Vec<Placed>,
}

enum Attempt {
    Placed(Placed),
    BoundaryFail,
    CollisionFail,
}

impl Spawner {
    pub fn new(boundaries: &[Boundary]) -> Self {
        assert!(!boundaries.is_empty(), "a spawner needs a boundary");
        Self { boundaries: boundaries.to_vec(), placed: Vec::new() }
    }

    /// Keeps objects off a rectangle (centre and yaw in the spawner's frame) that is no object of
    /// the spawner's: a fixture standing in the boundary. It counts for the overlap test only,
    /// not for `min_distance`.
    pub fn keep_clear(&mut self, xy: [f64; 2], yaw: f64, half_extents: [f64; 2]) {
        self.placed.push(Placed { xy, yaw, footprint: Footprint::Rect(half_extents), boundary: usize::MAX });
    }

    /// Everything placed so far, in order.
    #[cfg(test)]
    pub fn placed(&self) -> &[Placed] {
        &self.placed
    }

    /// Places one object with `footprint`, its yaw uniform in `rotation` (min, max), at least
    /// `min_distance` from the others in its boundary. See the module comment for the rules.
    pub fn sample(
        &mut self,
        rng: &mut impl Rng,
        footprint: Footprint,
        rotation: (f64, f64),
        min_distance: f64,
    ) -> Result<Placed, SpawnError> {
        let (mut boundary_fails, mut collision_fails) = (0, 0);
        while boundary_fails < MAX_SAMPLES && collision_fails < MAX_SAMPLES {
            match self.attempt(rng, footprint, rotation, min_distance) {
                Attempt::Placed(p) => {
                    self.placed.push(p);
                    return Ok(p);
                }
                Attempt::BoundaryFail => boundary_fails += 1,
                Attempt::CollisionFail => collision_fails += 1,
            }
        }
        Err(SpawnError { boundary_fails, collision_fails })
    }

    fn choose_boundary(&self, rng: &mut impl Rng) -> usize {
        let total: f64 = self.boundaries.iter().map(Boundary::area).sum();
        let mut pick = rng.random_range(0.0..total);
        for (i, b) in self.boundaries.iter().enumerate() {
            pick -= b.area();
            if pick < 0.0 {
                return i;
            }
        }
        self.boundaries.len() - 1
    }

    fn attempt(&self, rng: &mut impl Rng, footprint: Footprint, rotation: (f64, f64), min_distance: f64) -> Attempt {
        let index = self.choose_boundary(rng);
        let b = self.boundaries[index];
        let yaw = if rotation.1 > rotation.0 { rng.random_range(rotation.0..rotation.1) } else { rotation.0 };
        let e = footprint.rotated_half_extents(yaw);
        if (0..2).any(|a| e[a] >= b.half_size(a)) {
            return Attempt::BoundaryFail;
        }
        let xy =
            [rng.random_range(b.min[0] + e[0]..b.max[0] - e[0]), rng.random_range(b.min[1] + e[1]..b.max[1] - e[1])];
        let candidate = Placed { xy, yaw, footprint, boundary: index };
        if self.placed.iter().any(|p| p.overlaps(&candidate)) {
            return Attempt::CollisionFail;
        }
        if self.placed.iter().any(|p| p.boundary == index && dist(p.xy, xy) < min_distance) {
            return Attempt::BoundaryFail;
        }
        Attempt::Placed(candidate)
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// `p` expressed in the frame of a rectangle at `centre` turned by `yaw`.
fn to_local(p: [f64; 2], centre: [f64; 2], yaw: f64) -> [f64; 2] {
    let (s, c) = yaw.sin_cos();
    let d = [p[0] - centre[0], p[1] - centre[1]];
    [c * d[0] + s * d[1], -s * d[0] + c * d[1]]
}

fn disc_rect(disc: [f64; 2], r: f64, centre: [f64; 2], yaw: f64, half: [f64; 2]) -> bool {
    let l = to_local(disc, centre, yaw);
    let nearest = [l[0].clamp(-half[0], half[0]), l[1].clamp(-half[1], half[1])];
    dist(l, nearest) <= r
}

/// Separating-axis test of two rotated rectangles.
fn rect_rect(ca: [f64; 2], ya: f64, ha: [f64; 2], cb: [f64; 2], yb: f64, hb: [f64; 2]) -> bool {
    let axes = |yaw: f64| {
        let (s, c) = yaw.sin_cos();
        [[c, s], [-s, c]]
    };
    let (aa, ab) = (axes(ya), axes(yb));
    let d = [cb[0] - ca[0], cb[1] - ca[1]];
    let dot = |u: [f64; 2], v: [f64; 2]| u[0] * v[0] + u[1] * v[1];
    let radius = |ax: [[f64; 2]; 2], h: [f64; 2], n: [f64; 2]| h[0] * dot(ax[0], n).abs() + h[1] * dot(ax[1], n).abs();
    aa.iter().chain(ab.iter()).all(|&n| dot(d, n).abs() <= radius(aa, ha, n) + radius(ab, hb, n))
}

/// The rotated rectangle's corners in the task frame (a disc's bounding square's).
#[cfg(test)]
fn corners(p: &Placed) -> Vec<[f64; 2]> {
    let h = match p.footprint {
        Footprint::Rect(h) => h,
        Footprint::Disc(r) => [r, r],
    };
    let (s, c) = p.yaw.sin_cos();
    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]
        .iter()
        .map(|k| {
            let (x, y) = (k[0] * h[0], k[1] * h[1]);
            [p.xy[0] + c * x - s * y, p.xy[1] + s * x + c * y]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    const BLOCK: Footprint = Footprint::Rect([0.025, 0.025]);
    const STICK: Footprint = Footprint::Rect([0.09, 0.01]);
    /// stack_blocks' four boundaries.
    const STACK: [Boundary; 4] = [
        Boundary::new([-0.3, 0.045], [0.3, 0.405]),
        Boundary::new([-0.3, -0.405], [0.3, -0.045]),
        Boundary::new([0.05, -0.05], [0.3, 0.05]),
        Boundary::new([-0.3, -0.05], [-0.05, 0.05]),
    ];

    fn strictly_inside(b: &Boundary, q: [f64; 2]) -> bool {
        q[0] > b.min[0] && q[0] < b.max[0] && q[1] > b.min[1] && q[1] < b.max[1]
    }

    /// Whether segment pq crosses segment rs (proper or touching).
    fn segments_cross(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
        let orient =
            |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        let (d1, d2) = (orient(r, s, p), orient(r, s, q));
        let (d3, d4) = (orient(p, q, r), orient(p, q, s));
        d1 * d2 <= 0.0 && d3 * d4 <= 0.0
    }

    /// Whether `q` lies inside the convex polygon `poly` (counter-clockwise corners).
    fn in_polygon(poly: &[[f64; 2]], q: [f64; 2]) -> bool {
        (0..poly.len()).all(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0.0
        })
    }

    /// Polygon overlap by corner containment and edge crossings: independent of the SAT test.
    fn polygons_overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
        a.iter().any(|&q| in_polygon(b, q))
            || b.iter().any(|&q| in_polygon(a, q))
            || (0..4).any(|i| (0..4).any(|j| segments_cross(a[i], a[(i + 1) % 4], b[j], b[(j + 1) % 4])))
    }

    #[test]
    fn rotated_corners_lie_strictly_inside_the_boundary() {
        let b = Boundary::new([-0.1, -0.05], [0.1, 0.05]);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut placed = 0;
        for _ in 0..3000 {
            let mut s = Spawner::new(&[b]);
            if let Ok(p) = s.sample(&mut rng, STICK, FULL_TURN, 0.01) {
                placed += 1;
                for c in corners(&p) {
                    assert!(strictly_inside(&b, c), "corner {c:?} of {p:?} outside {b:?}");
                }
            }
        }
        assert!(placed > 2900, "a stick fits this boundary at some yaws, placed only {placed}");
    }

    #[test]
    fn a_tight_boundary_admits_only_the_yaws_that_fit() {
        // 0.18 x 0.02 stick in a 0.20 x 0.06 boundary: it fits only within ~13 deg of 0 or pi.
        let b = Boundary::new([-0.1, -0.03], [0.1, 0.03]);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut widest: f64 = 0.0;
        for _ in 0..500 {
            let mut s = Spawner::new(&[b]);
            let p = s.sample(&mut rng, STICK, FULL_TURN, 0.01).expect("fits at some yaws");
            // e_y = 0.09 |sin| + 0.01 |cos| < 0.03 needs |sin| < 0.2251.
            let off_axis = p.yaw.sin().abs();
            assert!(off_axis < 0.2252, "yaw {} should not fit", p.yaw);
            widest = widest.max(off_axis);
            for c in corners(&p) {
                assert!(strictly_inside(&b, c));
            }
        }
        assert!(widest > 0.2, "yaws that fit were not all used (widest |sin| {widest})");
    }

    #[test]
    fn positions_cover_the_whole_inset() {
        let b = Boundary::new([0.0, 0.0], [0.4, 0.2]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for _ in 0..4000 {
            let mut s = Spawner::new(&[b]);
            let p = s.sample(&mut rng, BLOCK, (0.0, 0.0), 0.01).unwrap();
            for a in 0..2 {
                lo[a] = lo[a].min(p.xy[a]);
                hi[a] = hi[a].max(p.xy[a]);
            }
        }
        // Unrotated, the inset is [0.025, 0.375] x [0.025, 0.175].
        for (a, (l, h)) in [(0.025, 0.375), (0.025, 0.175)].into_iter().enumerate() {
            assert!(lo[a] >= l && lo[a] < l + 0.005, "axis {a}: lowest {} vs inset {l}", lo[a]);
            assert!(hi[a] <= h && hi[a] > h - 0.005, "axis {a}: highest {} vs inset {h}", hi[a]);
        }
    }

    #[test]
    fn no_two_objects_overlap() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut checked = 0;
        for _ in 0..200 {
            let mut s = Spawner::new(&STACK);
            // No minimum distance, so only the overlap test keeps them apart.
            for i in 0..12 {
                let fp = if i % 3 == 0 { STICK } else { BLOCK };
                let _ = s.sample(&mut rng, fp, FULL_TURN, 0.0);
            }
            let p = s.placed();
            for i in 0..p.len() {
                for j in 0..i {
                    checked += 1;
                    assert!(!polygons_overlap(&corners(&p[i]), &corners(&p[j])), "{:?} overlaps {:?}", p[i], p[j]);
                }
            }
        }
        assert!(checked > 5000);
    }

    #[test]
    fn overlap_test_agrees_with_polygon_geometry() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut yes, mut no) = (0, 0);
        for _ in 0..20000 {
            let mk = |rng: &mut ChaCha8Rng| Placed {
                xy: [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)],
                yaw: rng.random_range(-PI..PI),
                footprint: Footprint::Rect([rng.random_range(0.005..0.08), rng.random_range(0.005..0.08)]),
                boundary: 0,
            };
            let (a, b) = (mk(&mut rng), mk(&mut rng));
            let expected = polygons_overlap(&corners(&a), &corners(&b));
            assert_eq!(a.overlaps(&b), expected, "{a:?} {b:?}");
            if expected {
                yes += 1
            } else {
                no += 1
            }
        }
        assert!(yes > 1000 && no > 1000);
        // Discs: against a rectangle's corner region, where a box test would be wrong.
        let rect = Placed { xy: [0.0, 0.0], yaw: 0.0, footprint: Footprint::Rect([0.05, 0.05]), boundary: 0 };
        let disc = |x: f64, y: f64| Placed { xy: [x, y], yaw: 0.0, footprint: Footprint::Disc(0.02), boundary: 0 };
        assert!(!disc(0.066, 0.066).overlaps(&rect), "diagonal gap 0.0233 > 0.02");
        assert!(disc(0.06, 0.06).overlaps(&rect));
        assert!(rect.overlaps(&disc(0.069, 0.0)));
        assert!(!disc(0.0, 0.071).overlaps(&rect));
        assert!(disc(0.0, 0.0).overlaps(&disc(0.039, 0.0)));
        assert!(!disc(0.0, 0.0).overlaps(&disc(0.041, 0.0)));
    }

    #[test]
    fn nothing_overlaps_a_kept_clear_rectangle_and_it_sets_no_spacing() {
        let b = Boundary::new([-0.25, -0.25], [0.25, 0.25]);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut near, mut total) = (0, 0);
        for _ in 0..200 {
            let mut s = Spawner::new(&[b]);
            s.keep_clear([0.05, -0.02], 0.7, [0.12, 0.04]);
            for _ in 0..6 {
                s.sample(&mut rng, BLOCK, FULL_TURN, 0.0).unwrap();
            }
            let p = s.placed();
            for q in &p[1..] {
                total += 1;
                assert!(!polygons_overlap(&corners(q), &corners(&p[0])), "{q:?} on the kept-clear rectangle");
                // Closer than a spacing of 0.1 would allow: the rectangle sets none.
                near += usize::from(dist(q.xy, p[0].xy) < 0.1);
            }
        }
        assert_eq!(total, 1200);
        assert!(near > 20, "only {near} blocks within 0.1 of the rectangle's centre");
    }

    #[test]
    fn min_distance_holds_within_a_boundary() {
        let b = Boundary::new([-0.25, -0.25], [0.25, 0.25]);
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..200 {
            let mut s = Spawner::new(&[b]);
            for _ in 0..6 {
                s.sample(&mut rng, Footprint::Disc(0.02), FULL_TURN, 0.15).unwrap();
            }
            let p = s.placed();
            for i in 0..p.len() {
                for j in 0..i {
                    assert!(dist(p[i].xy, p[j].xy) >= 0.15, "{:?} {:?}", p[i], p[j]);
                }
            }
        }
    }

    #[test]
    fn rotation_stays_in_its_range() {
        let b = Boundary::new([-0.3, -0.3], [0.3, 0.3]);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for _ in 0..2000 {
            let mut s = Spawner::new(&[b]);
            let p = s.sample(&mut rng, BLOCK, (0.2, 0.5), 0.01).unwrap();
            assert!((0.2..0.5).contains(&p.yaw), "yaw {}", p.yaw);
            lo = lo.min(p.yaw);
            hi = hi.max(p.yaw);
        }
        assert!(lo < 0.21 && hi > 0.49, "range [{lo}, {hi}] not covered");
        let mut s = Spawner::new(&[b]);
        assert_eq!(s.sample(&mut rng, BLOCK, (0.3, 0.3), 0.01).unwrap().yaw, 0.3);
    }

    #[test]
    fn the_full_turn_is_covered() {
        let b = Boundary::new([-0.3, -0.3], [0.3, 0.3]);
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut bins = [0usize; 16];
        let n = 8000;
        for _ in 0..n {
            let mut s = Spawner::new(&[b]);
            let p = s.sample(&mut rng, BLOCK, FULL_TURN, 0.01).unwrap();
            assert!((-PI..PI).contains(&p.yaw));
            bins[(((p.yaw + PI) / (2.0 * PI)) * 16.0).floor().min(15.0) as usize] += 1;
        }
        for (i, &c) in bins.iter().enumerate() {
            let expected = n / 16;
            assert!(c > expected * 3 / 4 && c < expected * 5 / 4, "bin {i}: {c} of {n} (bins {bins:?})");
        }
    }

    #[test]
    fn a_too_large_object_is_an_error() {
        let b = Boundary::new([-0.05, -0.05], [0.05, 0.05]);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut s = Spawner::new(&[b]);
        // A square exactly as wide as the boundary: not strictly inside at any yaw.
        let e = s.sample(&mut rng, Footprint::Rect([0.05, 0.05]), FULL_TURN, 0.01).unwrap_err();
        assert_eq!(e.boundary_fails, MAX_SAMPLES);
        assert!(s.placed().is_empty());
        let e = s.sample(&mut rng, Footprint::Disc(0.06), FULL_TURN, 0.01).unwrap_err();
        assert_eq!((e.boundary_fails, e.collision_fails), (MAX_SAMPLES, 0));
    }

    #[test]
    fn a_full_boundary_gives_up_on_collisions() {
        let b = Boundary::new([-0.05, -0.05], [0.05, 0.05]);
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let mut s = Spawner::new(&[b]);
        s.sample(&mut rng, Footprint::Disc(0.04), FULL_TURN, 0.0).unwrap();
        let e = s.sample(&mut rng, Footprint::Disc(0.04), FULL_TURN, 0.0).unwrap_err();
        assert_eq!((e.boundary_fails, e.collision_fails), (0, MAX_SAMPLES));
        assert_eq!(s.placed().len(), 1);
    }

    #[test]
    fn boundaries_are_chosen_by_area() {
        let small = Boundary::new([0.0, 0.0], [0.1, 0.1]);
        let large = Boundary::new([1.0, 0.0], [1.3, 0.1]);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 8000;
        let mut in_large = 0;
        for _ in 0..n {
            let mut s = Spawner::new(&[small, large]);
            let p = s.sample(&mut rng, Footprint::Disc(0.01), FULL_TURN, 0.01).unwrap();
            if p.boundary == 1 {
                assert!(p.xy[0] > 1.0);
                in_large += 1;
            } else {
                assert!(p.xy[0] < 0.1);
            }
        }
        let share = in_large as f64 / n as f64;
        assert!((share - 0.75).abs() < 0.03, "large boundary chosen {share}, expected 0.75");
    }

    #[test]
    fn stack_blocks_fit_their_boundaries() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mut failures = 0;
        for _ in 0..200 {
            let mut s = Spawner::new(&STACK);
            if (0..8).any(|_| s.sample(&mut rng, BLOCK, FULL_TURN, 0.1).is_err()) {
                failures += 1;
                continue;
            }
            for p in s.placed() {
                let b = STACK[p.boundary];
                assert!(corners(p).iter().all(|&c| strictly_inside(&b, c)));
            }
        }
        assert!(failures < 10, "{failures} of 200 scenes did not fit");
    }
}
