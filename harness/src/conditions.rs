//! The success-condition vocabulary of RLBench (rlbench18.md 1.8), on simulator state.
//!
//! A task's success is a list of named checks that must all hold at the same time. The episode
//! loop ([`crate::env`]) evaluates them after every physics step of the arm's path and once after
//! each gripper action; latched sequences remember what was true at an earlier check, so a
//! momentary press counts.

use crate::math::{to_pose, DPose3, DVec3};
use crate::props::PropJoint;
use crate::world::{ObjectId, World};
use parry3d::query;
use parry3d::shape::{Cuboid, Cylinder, Shape};
use serde::Serialize;

/// A sensing volume, like RLBench's proximity sensors.
#[derive(Debug, Clone, PartialEq)]
pub enum Volume {
    /// A box with these half extents.
    Box(DVec3),
    /// A cylinder along the frame's z axis.
    Cylinder { radius: f64, half_length: f64 },
}

/// Where a volume is: fixed in the world, or carried by an object (a sensor inside a drawer).
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    World,
    Object(ObjectId),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub volume: Volume,
    pub frame: Frame,
    /// Pose of the volume's centre in `frame`.
    pub pose: DPose3,
}

impl Region {
    pub fn world_box(centre: DPose3, half_extents: DVec3) -> Self {
        Self { volume: Volume::Box(half_extents), frame: Frame::World, pose: centre }
    }

    pub fn world_cylinder(centre: DPose3, radius: f64, half_length: f64) -> Self {
        Self { volume: Volume::Cylinder { radius, half_length }, frame: Frame::World, pose: centre }
    }

    pub fn world_pose(&self, world: &World) -> DPose3 {
        match self.frame {
            Frame::World => self.pose,
            Frame::Object(o) => world.object_pose(o) * self.pose,
        }
    }

    /// Whether any collider of `object` overlaps the volume (partial overlap counts).
    pub fn detects(&self, world: &World, object: ObjectId) -> bool {
        let pose = to_pose(&self.world_pose(world));
        let cuboid;
        let cylinder;
        let (shape, pose): (&dyn Shape, _) = match self.volume {
            Volume::Box(h) => {
                cuboid = Cuboid::new(h.as_vec3());
                (&cuboid, pose)
            }
            Volume::Cylinder { radius, half_length } => {
                cylinder = Cylinder::new(half_length as f32, radius as f32);
                let y_to_z = rapier3d::math::Pose::from_rotation(rapier3d::math::Rot3::from_rotation_x(
                    std::f32::consts::FRAC_PI_2,
                ));
                (&cylinder, pose * y_to_z)
            }
        };
        world.objects[object].colliders.iter().any(|&c| {
            let col = &world.physics.colliders[c];
            query::intersection_test(&pose, shape, col.position(), col.shape()).is_ok_and(|r| r.intersecting)
        })
    }
}

#[derive(Debug, Clone)]
pub enum Condition {
    /// The object overlaps the region (or, negated, does not).
    Detected { object: ObjectId, region: Region, negated: bool },
    /// At least `n` of the objects overlap the region.
    DetectedSeveral { objects: Vec<ObjectId>, region: Region, n: usize },
    /// The joint has moved more than `threshold` from `start`, either way.
    JointMoved { joint: PropJoint, start: f64, threshold: f64 },
    /// The gripper holds nothing.
    NothingGrasped,
    /// The gripper holds this object.
    Grasped(ObjectId),
    /// All members hold now.
    All(Vec<Condition>),
    /// Any member holds now.
    Any(Vec<Condition>),
    /// Members must become true in order, each at some check; true once the last has been.
    /// `next` is the first member not yet seen true.
    Sequence { members: Vec<Condition>, next: usize },
    /// A test on the world that the vocabulary above does not express (a task's own
    /// `success()` override in RLBench).
    Custom { holds: fn(&World) -> bool },
}

impl Condition {
    /// A joint condition measured from the joint's value now, as RLBench creates them at
    /// episode start.
    pub fn joint_moved(world: &World, joint: &PropJoint, threshold: f64) -> Self {
        Condition::JointMoved { joint: joint.clone(), start: world.prop_joint_value(joint), threshold }
    }

    pub fn detected(object: ObjectId, region: Region) -> Self {
        Condition::Detected { object, region, negated: false }
    }

    pub fn sequence(members: Vec<Condition>) -> Self {
        Condition::Sequence { members, next: 0 }
    }

    /// Re-measures joint start values and clears latches: the state at episode start.
    pub fn rebase(&mut self, world: &World) {
        match self {
            Condition::JointMoved { joint, start, .. } => *start = world.prop_joint_value(joint),
            Condition::All(m) | Condition::Any(m) => m.iter_mut().for_each(|c| c.rebase(world)),
            Condition::Sequence { members, next } => {
                *next = 0;
                members.iter_mut().for_each(|c| c.rebase(world));
            }
            _ => {}
        }
    }

    /// Checks the condition now, advancing latched sequences.
    pub fn check(&mut self, world: &World) -> bool {
        match self {
            Condition::Detected { object, region, negated } => region.detects(world, *object) != *negated,
            Condition::DetectedSeveral { objects, region, n } => {
                objects.iter().filter(|&&o| region.detects(world, o)).count() >= *n
            }
            Condition::JointMoved { joint, start, threshold } => {
                (world.prop_joint_value(joint) - *start).abs() > *threshold
            }
            Condition::NothingGrasped => world.held_objects().is_empty(),
            Condition::Grasped(o) => world.held_objects().contains(o),
            Condition::All(members) => members.iter_mut().fold(true, |acc, m| m.check(world) && acc),
            Condition::Any(members) => members.iter_mut().fold(false, |acc, m| m.check(world) || acc),
            Condition::Sequence { members, next } => {
                while *next < members.len() && members[*next].check(world) {
                    *next += 1;
                }
                *next >= members.len()
            }
            Condition::Custom { holds } => holds(world),
        }
    }
}

/// A named part of a task's success.
#[derive(Debug, Clone)]
pub struct Check {
    pub name: String,
    pub condition: Condition,
}

impl Check {
    pub fn new(name: impl Into<String>, condition: Condition) -> Self {
        Self { name: name.into(), condition }
    }
}

/// The verdict and the named sub-conditions that decided it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub success: bool,
    pub conditions: Vec<(String, bool)>,
}

impl std::fmt::Display for Evaluation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (name, ok) in &self.conditions {
            writeln!(f, "  [{}] {name}", if *ok { "x" } else { " " })?;
        }
        write!(f, "  verdict: {}", if self.success { "success" } else { "failure" })
    }
}

/// Evaluates every check (all of them, so latched ones keep advancing).
pub fn evaluate(checks: &mut [Check], world: &World) -> Evaluation {
    let conditions: Vec<(String, bool)> =
        checks.iter_mut().map(|c| (c.name.clone(), c.condition.check(world))).collect();
    Evaluation { success: conditions.iter().all(|c| c.1), conditions }
}
