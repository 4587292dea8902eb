//! Collision checking of robot configurations for the planner, with parry.
//!
//! The robot's collision shapes are placed by forward kinematics; obstacles are a snapshot of
//! the physics world's colliders when planning starts. Self pairs exclude links joined by a
//! joint (after merging links welded by fixed joints) and pairs that touch at the reference
//! configurations, as a MoveIt setup assistant would.

use crate::math::{to_pose, DPose3};
use crate::model::RobotModel;
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query;
use rapier3d::math::Pose;
use rapier3d::prelude::SharedShape;

/// Penetration (m) tolerated between the robot or a held object and an obstacle, so that a
/// block resting on the table, or a pad touching what it just pushed, does not make the
/// current configuration invalid.
pub const CONTACT_TOLERANCE: f32 = 0.003;

/// What an obstacle is, which decides whether `ignore_collisions` may skip it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleClass {
    /// The table top and the floor: never ignored.
    Table,
    /// Anything placed by a task, fixed or free: ignored under `ignore_collisions`.
    TaskObject,
}

#[derive(Clone)]
pub struct Obstacle {
    pub shape: SharedShape,
    pub pose: Pose,
    pub aabb: Aabb,
    pub class: ObstacleClass,
    /// Name for messages.
    pub name: String,
}

impl Obstacle {
    pub fn new(shape: SharedShape, pose: Pose, class: ObstacleClass, name: impl Into<String>) -> Self {
        let aabb = shape.compute_aabb(&pose);
        Self { shape, pose, aabb, class, name: name.into() }
    }
}

/// One collision shape of the robot, or of an object it holds.
#[derive(Clone)]
pub struct RobotShape {
    pub link: usize,
    /// Pose of the shape in its link's frame.
    pub local: Pose,
    pub shape: SharedShape,
    /// The root link never moves: it is not tested against obstacles.
    pub is_root: bool,
    pub label: String,
}

#[derive(Clone)]
pub struct RobotCollisionModel {
    pub shapes: Vec<RobotShape>,
    /// Index pairs into `shapes` checked for self-collision.
    pub self_pairs: Vec<(usize, usize)>,
    /// Penetration (m) tolerated between a shape and an obstacle.
    pub tolerance: f32,
    /// (shape, obstacle index) pairs in contact when a plan started: checked with
    /// [`CONTACT_TOLERANCE`] whatever `tolerance` is.
    pub relaxed: Vec<(usize, usize)>,
    /// (shape, obstacle index) pairs not checked: already penetrating when a plan started.
    pub exempt: Vec<(usize, usize)>,
}

impl RobotCollisionModel {
    /// `reference_configs` are per-joint value vectors at which touching pairs are taken to be
    /// in permanent contact (the zero pose, the gripper open and closed, ...).
    pub fn new(model: &RobotModel, reference_configs: &[Vec<f64>]) -> Self {
        let mut shapes = Vec::new();
        for (l, link) in model.links.iter().enumerate() {
            for (k, c) in link.collisions.iter().enumerate() {
                if let Some((shape, offset)) = c.geometry.to_shape() {
                    shapes.push(RobotShape {
                        link: l,
                        local: to_pose(&c.origin) * offset,
                        shape,
                        is_root: l == model.root,
                        label: format!("{}[{k}]", link.name),
                    });
                }
            }
        }
        // Links welded together by fixed joints form one rigid group.
        let mut group: Vec<usize> = (0..model.links.len()).collect();
        for joint in &model.joints {
            if !joint.kind.is_movable() {
                group[joint.child] = group[joint.parent];
            }
        }
        let mut adjacent = std::collections::HashSet::new();
        for joint in &model.joints {
            let (a, b) = (group[joint.parent], group[joint.child]);
            adjacent.insert((a.min(b), a.max(b)));
        }
        let mut pairs = Vec::new();
        for i in 0..shapes.len() {
            for k in i + 1..shapes.len() {
                let (ga, gb) = (group[shapes[i].link], group[shapes[k].link]);
                if ga == gb || adjacent.contains(&(ga.min(gb), ga.max(gb))) {
                    continue;
                }
                pairs.push((i, k));
            }
        }
        let mut this =
            Self { shapes, self_pairs: pairs, tolerance: CONTACT_TOLERANCE, relaxed: Vec::new(), exempt: Vec::new() };
        for config in reference_configs {
            let poses = model.link_poses(config);
            let placed = this.place(&poses);
            let keep: Vec<(usize, usize)> =
                this.self_pairs.iter().copied().filter(|&(i, k)| !shapes_intersect(&placed[i], &placed[k])).collect();
            drop(placed);
            this.self_pairs = keep;
        }
        this
    }

    /// World poses of every shape for the given link poses.
    pub fn place(&self, link_poses: &[DPose3]) -> Vec<(Pose, &RobotShape)> {
        self.shapes.iter().map(|s| (to_pose(&link_poses[s.link]) * s.local, s)).collect()
    }

    /// Adds a held object's shape to `link`; it is checked against obstacles and against every
    /// robot shape except those of `exempt_links` (the gripper holding it).
    pub fn with_held(&self, link: usize, local: Pose, shape: SharedShape, exempt_links: &[usize], label: &str) -> Self {
        let mut out = self.clone();
        let idx = out.shapes.len();
        out.shapes.push(RobotShape { link, local, shape, is_root: false, label: label.to_string() });
        for (i, s) in self.shapes.iter().enumerate() {
            if !exempt_links.contains(&s.link) && !s.is_root {
                out.self_pairs.push((i, idx));
            }
        }
        out
    }

    /// The first collision found at these link poses, or `None`. Obstacles of class
    /// `TaskObject` are skipped when `ignore_objects` is set.
    pub fn first_collision(
        &self,
        link_poses: &[DPose3],
        obstacles: &[Obstacle],
        ignore_objects: bool,
    ) -> Option<String> {
        let placed = self.place(link_poses);
        let aabbs: Vec<Aabb> = placed.iter().map(|(p, s)| s.shape.compute_aabb(p)).collect();
        for (i, (pose, s)) in placed.iter().enumerate() {
            if s.is_root {
                continue;
            }
            for (oi, o) in obstacles.iter().enumerate() {
                if ignore_objects && o.class == ObstacleClass::TaskObject {
                    continue;
                }
                if !aabbs[i].intersects(&o.aabb) || self.exempt.contains(&(i, oi)) {
                    continue;
                }
                let tol = if self.relaxed.contains(&(i, oi)) { CONTACT_TOLERANCE } else { self.tolerance };
                if penetrates(pose, &*s.shape, &o.pose, &*o.shape, tol) {
                    return Some(format!("{} hits {}", s.label, o.name));
                }
            }
        }
        for &(i, k) in &self.self_pairs {
            if aabbs[i].intersects(&aabbs[k]) && shapes_intersect(&placed[i], &placed[k]) {
                return Some(format!("{} hits {}", placed[i].1.label, placed[k].1.label));
            }
        }
        None
    }
}

impl RobotCollisionModel {
    /// The model a planner searches with: no penetration at all, except that contacts present
    /// at `start` (a grasped block on the table, a pad against what it pushed) keep the usual
    /// tolerance, and pairs already deeper than that at `start`, and self pairs colliding
    /// there, are not checked. Searching stricter than [`CONTACT_TOLERANCE`] leaves a margin
    /// for what happens between two checked configurations of an edge.
    pub fn for_planning(&self, start_link_poses: &[DPose3], obstacles: &[Obstacle], ignore_objects: bool) -> Self {
        let mut out = self.clone();
        out.tolerance = 0.0;
        let placed = self.place(start_link_poses);
        for (i, (pose, s)) in placed.iter().enumerate() {
            if s.is_root {
                continue;
            }
            for (oi, o) in obstacles.iter().enumerate() {
                if ignore_objects && o.class == ObstacleClass::TaskObject {
                    continue;
                }
                if penetrates(pose, &*s.shape, &o.pose, &*o.shape, CONTACT_TOLERANCE) {
                    out.exempt.push((i, oi));
                } else if penetrates(pose, &*s.shape, &o.pose, &*o.shape, 0.0) {
                    out.relaxed.push((i, oi));
                }
            }
        }
        out.self_pairs.retain(|&(i, k)| !shapes_intersect(&placed[i], &placed[k]));
        out
    }
}

fn shapes_intersect(a: &(Pose, &RobotShape), b: &(Pose, &RobotShape)) -> bool {
    query::intersection_test(&a.0, &*a.1.shape, &b.0, &*b.1.shape).map(|r| r.intersecting).unwrap_or(false)
}

/// Whether two shapes overlap by more than `tolerance`.
fn penetrates(
    p1: &Pose,
    s1: &dyn parry3d::shape::Shape,
    p2: &Pose,
    s2: &dyn parry3d::shape::Shape,
    tolerance: f32,
) -> bool {
    match query::intersection_test(p1, s1, p2, s2) {
        Ok(r) if r.intersecting && tolerance <= 0.0 => true,
        Ok(r) if r.intersecting => match query::contact(p1, s1, p2, s2, 0.0) {
            Ok(Some(c)) => c.dist < -tolerance,
            Ok(None) => false,
            // No penetration depth for this pair (e.g. deep inside a mesh): count it.
            Err(_) => true,
        },
        Ok(_) => false,
        Err(_) => false,
    }
}
