//! A robot (or articulated prop) as a tree of links and joints, independent of any file format.

use crate::geometry::Geometry;
use crate::math::{DPose3, DQuat, DVec3};
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
}

impl JointKind {
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// `value = multiplier * value(joint) + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    pub joint: usize,
    pub multiplier: f64,
    pub offset: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    /// Pose of the child frame in the parent frame at joint value 0.
    pub origin: DPose3,
    /// Unit axis in the child frame (equal to the joint frame).
    pub axis: DVec3,
    pub lower: f64,
    pub upper: f64,
    /// Velocity limit (rad/s or m/s); infinite when the file gives none.
    pub velocity: f64,
    pub effort: f64,
    pub damping: f64,
    pub friction: f64,
    pub mimic: Option<Mimic>,
}

impl Joint {
    /// Transform from the parent link frame to the child link frame at `value`.
    pub fn transform(&self, value: f64) -> DPose3 {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * DPose3::from_rotation(DQuat::from_axis_angle(self.axis, value))
            }
            JointKind::Prismatic => self.origin * DPose3::from_translation(self.axis * value),
        }
    }

    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    pub origin: DPose3,
    pub geometry: Geometry,
    pub rgba: [f32; 4],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    pub origin: DPose3,
    pub geometry: Geometry,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// The joint whose child this link is; `None` for the root.
    pub parent_joint: Option<usize>,
    pub visuals: Vec<Visual>,
    pub collisions: Vec<Collision>,
    pub mass: f64,
}

/// Links and joints of one tree. Joints are stored parent-first, so one pass in order computes
/// every link pose.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub name: String,
    pub source: PathBuf,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    pub root: usize,
}

impl RobotModel {
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Joints with a value of their own: movable and not mimicking another, in tree order.
    pub fn actuated_joints(&self) -> Vec<usize> {
        (0..self.joints.len()).filter(|&i| self.joints[i].kind.is_movable() && self.joints[i].mimic.is_none()).collect()
    }

    /// One value per joint from values of the actuated joints (in `actuated_joints` order);
    /// mimic joints follow their leader, fixed joints are 0. Missing trailing values are 0.
    pub fn expand(&self, actuated: &[f64]) -> Vec<f64> {
        let mut values = vec![0.0; self.joints.len()];
        for (k, &j) in self.actuated_joints().iter().enumerate() {
            values[j] = actuated.get(k).copied().unwrap_or(0.0);
        }
        self.apply_mimics(&mut values);
        values
    }

    /// Sets every mimic joint from its leader.
    pub fn apply_mimics(&self, values: &mut [f64]) {
        for (j, joint) in self.joints.iter().enumerate() {
            if let Some(m) = joint.mimic {
                values[j] = m.multiplier * values[m.joint] + m.offset;
            }
        }
    }

    /// Pose of every link in the root frame, for one value per joint.
    pub fn link_poses(&self, joint_values: &[f64]) -> Vec<DPose3> {
        let mut poses = vec![DPose3::IDENTITY; self.links.len()];
        for (j, joint) in self.joints.iter().enumerate() {
            poses[joint.child] = poses[joint.parent] * joint.transform(joint_values[j]);
        }
        poses
    }

    /// The links from `link` up to the root, `link` first.
    pub fn ancestors(&self, link: usize) -> Vec<usize> {
        let mut out = vec![link];
        let mut l = link;
        while let Some(j) = self.links[l].parent_joint {
            l = self.joints[j].parent;
            out.push(l);
        }
        out
    }

    /// Joints on the path from `base` down to `tip`, in order; `None` if `base` is not an
    /// ancestor of `tip`.
    pub fn path_joints(&self, base: usize, tip: usize) -> Option<Vec<usize>> {
        let mut joints = Vec::new();
        let mut l = tip;
        while l != base {
            let j = self.links[l].parent_joint?;
            joints.push(j);
            l = self.joints[j].parent;
        }
        joints.reverse();
        Some(joints)
    }

    /// The tool frame: `tcp`, else `tool0`, else the deepest link.
    pub fn default_tool_link(&self) -> usize {
        for name in ["tcp", "tool0"] {
            if let Some(i) = self.link_index(name) {
                return i;
            }
        }
        // Depths in one pass over the parent-first joints, so a long chain costs linear time.
        let mut depth = vec![0usize; self.links.len()];
        for joint in &self.joints {
            depth[joint.child] = depth[joint.parent] + 1;
        }
        (0..self.links.len()).max_by_key(|&l| (depth[l], usize::MAX - l)).unwrap_or(self.root)
    }

    /// Grafts `other` onto `parent_link` through a fixed joint at `origin`.
    /// Names must stay unique across both trees.
    pub fn attach(
        &mut self,
        parent_link: usize,
        other: &RobotModel,
        origin: DPose3,
        joint_name: &str,
    ) -> Result<(), String> {
        for l in &other.links {
            if self.link_index(&l.name).is_some() {
                return Err(format!("link \"{}\" exists in both models", l.name));
            }
        }
        let link_offset = self.links.len();
        let joint_offset = self.joints.len() + 1;
        let graft = Joint {
            name: joint_name.to_string(),
            kind: JointKind::Fixed,
            parent: parent_link,
            child: other.root + link_offset,
            origin,
            axis: DVec3::Z,
            lower: 0.0,
            upper: 0.0,
            velocity: f64::INFINITY,
            effort: 0.0,
            damping: 0.0,
            friction: 0.0,
            mimic: None,
        };
        self.joints.push(graft);
        for l in &other.links {
            let mut l = l.clone();
            l.parent_joint = Some(l.parent_joint.map_or(joint_offset - 1, |j| j + joint_offset));
            self.links.push(l);
        }
        for j in &other.joints {
            let mut j = j.clone();
            j.parent += link_offset;
            j.child += link_offset;
            if let Some(m) = &mut j.mimic {
                m.joint += joint_offset;
            }
            self.joints.push(j);
        }
        Ok(())
    }
}
