//! Opening and closing the gripper, and RLBench-style attachment of what it closes on.
//!
//! Both fingers move together (the 2F-85 is one motor through a linkage) as kinematic bodies,
//! so they push an off-centre object towards the middle until both pads press into it by
//! [`GRIP_DEPTH`] (the rubber pads' give, which is what makes the contacts carry a normal
//! force, so friction can drag what the pads pinch), or stop when one pad presses into
//! something that does not give (a stall, as the real gripper's force limit would). Then every graspable object between the pads is attached rigidly to
//! the gripper until the next open: RLBench does exactly this (rlbench18.md 1.2), and it makes
//! grasps independent of friction tuning.

use crate::math::{from_pose, to_pose};
use crate::world::{BodyTag, Held, Instability, ObjectId, World};
use parry3d::bounding_volume::Aabb;
use parry3d::query;
use parry3d::shape::Cuboid;
use rapier3d::math::Vec3;
use rapier3d::prelude::*;

/// How far (m) both pads press into what they close on before the fingers stop.
pub const GRIP_DEPTH: f32 = 0.001;
/// A pad pressed this far (m) into something has stalled.
const STALL: f32 = 0.004;
/// Contacts are looked for this far (m) outside the pads.
const TOUCH: f32 = 0.001;
/// Steps run after opening so released objects can drop (RLBench runs 10).
const RELEASE_STEPS: usize = 10;

/// Why a closing motion ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CloseStop {
    BothTouch,
    Stalled,
    Limit,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GripperReport {
    pub steps: usize,
    pub closed: Option<CloseStop>,
    pub attached: Vec<ObjectId>,
    pub released: Vec<ObjectId>,
}

impl World {
    /// Opens fully if `fraction` > 0.95 and the gripper is not open; closes towards `fraction`
    /// if it is lower and the gripper is open; otherwise does nothing. `on_step` sees every step.
    pub fn actuate_gripper(
        &mut self,
        fraction: f64,
        on_step: &mut dyn FnMut(&World),
    ) -> Result<GripperReport, Instability> {
        let open_now = self.gripper_open_fraction() >= 0.95;
        if fraction > 0.95 && !open_now {
            self.open_gripper(on_step)
        } else if fraction <= 0.95 && open_now {
            self.close_gripper(fraction, on_step)
        } else {
            Ok(GripperReport { steps: 0, closed: None, attached: Vec::new(), released: Vec::new() })
        }
    }

    /// One physics step with the fingers moved towards `target` at the finger speed, the arm
    /// still; false (and no step) once they are there.
    fn move_fingers_towards(&mut self, target: f64, on_step: &mut dyn FnMut(&World)) -> Result<bool, Instability> {
        let gap = target - self.gripper_value();
        if gap.abs() <= 1e-9 {
            return Ok(false);
        }
        let v = self.gripper_value() + gap.signum() * (self.config.finger_speed * self.config.dt).min(gap.abs());
        let q = self.arm_q().to_vec();
        self.command(&q, &vec![0.0; q.len()], v);
        self.step()?;
        on_step(self);
        Ok(true)
    }

    pub fn open_gripper(&mut self, on_step: &mut dyn FnMut(&World)) -> Result<GripperReport, Instability> {
        let released = self.release_all();
        let target = self.robot.open_value;
        let mut steps = 0;
        while self.move_fingers_towards(target, on_step)? {
            steps += 1;
        }
        for _ in 0..RELEASE_STEPS {
            self.step()?;
            on_step(self);
            steps += 1;
        }
        Ok(GripperReport { steps, closed: None, attached: Vec::new(), released })
    }

    pub fn close_gripper(
        &mut self,
        fraction: f64,
        on_step: &mut dyn FnMut(&World),
    ) -> Result<GripperReport, Instability> {
        let target = self.robot.gripper_value(fraction);
        let mut steps = 0;
        let stop = loop {
            if !self.move_fingers_towards(target, on_step)? {
                break CloseStop::Limit;
            }
            steps += 1;
            let contacts: Vec<(f32, f32)> = self.robot.finger_links.iter().map(|&l| self.finger_contact(l)).collect();
            if contacts.iter().any(|&(_, depth)| depth > STALL) {
                break CloseStop::Stalled;
            }
            if contacts.iter().all(|&(_, depth)| depth >= GRIP_DEPTH) {
                break CloseStop::BothTouch;
            }
        };
        let attached = self.attach_between_pads();
        Ok(GripperReport { steps, closed: Some(stop), attached, released: Vec::new() })
    }

    /// Smallest distance from a finger to any non-robot collider, and its deepest penetration.
    fn finger_contact(&self, link: usize) -> (f32, f32) {
        let Some(body) = self.link_body(link) else { return (f32::INFINITY, 0.0) };
        let held: Vec<RigidBodyHandle> = self.held.iter().map(|h| self.objects[h.object].body).collect();
        let mut nearest = f32::INFINITY;
        let mut deepest = 0.0f32;
        for &fc in self.physics.bodies[body].colliders() {
            let finger = &self.physics.colliders[fc];
            let aabb = finger.compute_aabb().loosened(TOUCH * 2.0);
            for (_, other) in self.physics.colliders.iter() {
                let Some(parent) = other.parent() else { continue };
                if held.contains(&parent)
                    || matches!(BodyTag::decode(self.physics.bodies[parent].user_data), Some(BodyTag::RobotLink(_)))
                {
                    continue;
                }
                if !aabb.intersects(&other.compute_aabb()) {
                    continue;
                }
                if let Ok(Some(c)) =
                    query::contact(finger.position(), finger.shape(), other.position(), other.shape(), TOUCH * 2.0)
                {
                    nearest = nearest.min(c.dist);
                    deepest = deepest.max(-c.dist);
                }
            }
        }
        (nearest, deepest)
    }

    /// The box between the pads, in the tool-centre frame: across the gap between the finger
    /// pads (the finger colliders nearest the tool centre), as wide and tall as both pads
    /// overlap.
    pub fn grasp_region(&self) -> Aabb {
        let poses = self.link_poses();
        let tcp = poses[self.robot.tcp_link];
        let mut pads: Vec<Aabb> = Vec::new();
        for &l in &self.robot.finger_links {
            let link = &self.robot.model.links[l];
            let best = link
                .collisions
                .iter()
                .filter_map(|c| {
                    c.geometry.to_shape().map(|(s, off)| (s, to_pose(&(tcp.inverse() * poses[l] * c.origin)) * off))
                })
                .min_by(|a, b| a.1.translation.length().total_cmp(&b.1.translation.length()));
            if let Some((shape, pose)) = best {
                pads.push(shape.compute_aabb(&pose));
            }
        }
        if pads.len() < 2 {
            return Aabb::new(Vec3::splat(-0.01), Vec3::splat(0.01));
        }
        let (a, b) = if pads[0].center().y < pads[1].center().y { (pads[0], pads[1]) } else { (pads[1], pads[0]) };
        let mut min = a.mins.max(b.mins);
        let mut max = a.maxs.min(b.maxs);
        min.y = a.maxs.y.min(b.mins.y);
        max.y = a.maxs.y.max(b.mins.y);
        Aabb::new(min, max).loosened(0.002)
    }

    fn attach_between_pads(&mut self) -> Vec<ObjectId> {
        let region = self.grasp_region();
        let tcp = self.tcp_pose();
        let region_pose = to_pose(&tcp) * rapier3d::math::Pose::from_translation(region.center());
        let region_shape = Cuboid::new(region.half_extents());
        let mut attached = Vec::new();
        for (id, o) in self.objects.iter().enumerate() {
            if !o.graspable || self.held.iter().any(|h| h.object == id) || !self.physics.bodies[o.body].is_dynamic() {
                continue;
            }
            let inside = o.colliders.iter().any(|&c| {
                let col = &self.physics.colliders[c];
                query::intersection_test(&region_pose, &region_shape, col.position(), col.shape())
                    .is_ok_and(|r| r.intersecting)
            });
            if inside {
                attached.push(id);
            }
        }
        for &id in &attached {
            let body = self.objects[id].body;
            let pose = from_pose(self.physics.bodies[body].position());
            let b = &mut self.physics.bodies[body];
            b.set_body_type(RigidBodyType::KinematicPositionBased, true);
            b.set_linvel(Vec3::ZERO, true);
            b.set_angvel(Vec3::ZERO, true);
            self.held.push(Held { object: id, tcp_to_object: tcp.inverse() * pose });
        }
        attached
    }

    /// Detaches everything held; the objects become dynamic again, at rest.
    pub fn release_all(&mut self) -> Vec<ObjectId> {
        let held = std::mem::take(&mut self.held);
        for h in &held {
            let b = &mut self.physics.bodies[self.objects[h.object].body];
            b.set_body_type(RigidBodyType::Dynamic, true);
            b.set_linvel(Vec3::ZERO, true);
            b.set_angvel(Vec3::ZERO, true);
        }
        held.iter().map(|h| h.object).collect()
    }
}
