//! Articulated and static props (chest of drawers, buttons, jars, racks) from URDF files.
//!
//! Every link becomes a rigid body registered as a scene object named `prop/link`, so props
//! are drawn, collide, and can be sensed like any other object. Joints become rapier impulse
//! joints with the URDF limits. `<dynamics damping=...>` becomes a velocity motor (viscous
//! damping, N*s/m or N*m*s/rad) whose force is capped by `friction` when given (Coulomb-like
//! stiction); a `<spring stiffness=".." rest=".."/>` child of a joint (an extension of this
//! project, ignored by other URDF tools) becomes a force-based position motor instead.

use crate::error::LoadError;
use crate::geometry::Geometry;
use crate::math::{to_pose, DPose3, DQuat, DVec3};
use crate::model::{JointKind, RobotModel};
use crate::world::{BodyKind, ObjectId, ObjectSpec, World};
use rapier3d::math::Vec3;
use rapier3d::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// A spring on a prop joint: force = -stiffness * (value - rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spring {
    pub stiffness: f64,
    pub rest: f64,
}

/// A prop model: the URDF tree plus the springs read from its joints.
#[derive(Debug, Clone)]
pub struct PropModel {
    pub model: RobotModel,
    pub springs: HashMap<String, Spring>,
}

impl PropModel {
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        // Read once: the model and the springs (a prop extension) come from the same text.
        let text = crate::urdf_check::read_urdf_text(path)?;
        let model = crate::urdf::load_urdf_str(&text, path, &Default::default())?;
        let doc =
            roxmltree::Document::parse(&text).map_err(|e| LoadError::new(path, "", format!("malformed XML: {e}")))?;
        let mut springs = HashMap::new();
        for joint in doc.root_element().children().filter(|n| n.has_tag_name("joint")) {
            let name = joint.attribute("name").unwrap_or_default();
            if let Some(s) = joint.children().find(|n| n.has_tag_name("spring")) {
                let num = |attr: &str| -> Result<f64, LoadError> {
                    s.attribute(attr).and_then(|v| v.trim().parse().ok()).ok_or_else(|| {
                        LoadError::new(
                            path,
                            format!("joint \"{name}\" <spring>"),
                            format!("needs a numeric {attr}=\"...\""),
                        )
                    })
                };
                springs.insert(name.to_string(), Spring { stiffness: num("stiffness")?, rest: num("rest")? });
            }
        }
        Ok(Self { model, springs })
    }

    /// A prop file under `scenes/props/`.
    pub fn builtin(file: &str) -> Result<Self, LoadError> {
        Self::load(&crate::robot::scenes_dir().join("props").join(file))
    }
}

#[derive(Debug, Clone)]
pub struct PropJoint {
    pub name: String,
    pub kind: JointKind,
    pub handle: ImpulseJointHandle,
    pub parent: ObjectId,
    pub child: ObjectId,
    /// Child frame in the parent link frame at value 0.
    pub origin: DPose3,
    pub axis: DVec3,
}

/// A prop placed in a world: one object per link, and its joints.
#[derive(Debug, Clone)]
pub struct Prop {
    pub name: String,
    pub links: Vec<ObjectId>,
    pub link_names: Vec<String>,
    pub joints: Vec<PropJoint>,
}

impl Prop {
    pub fn link(&self, name: &str) -> Option<ObjectId> {
        self.link_names.iter().position(|n| n == name).map(|i| self.links[i])
    }

    pub fn joint(&self, name: &str) -> Option<&PropJoint> {
        self.joints.iter().find(|j| j.name == name)
    }
}

/// Density used for links whose URDF gives no mass (kg/m^3, about wood).
const DEFAULT_DENSITY: f64 = 600.0;

impl World {
    /// Places `prop` with its root link at `pose`. With `fixed_base` the root does not move.
    /// Links named in `graspable` may be attached by the gripper. `colors` overrides the colour
    /// of named links.
    pub(crate) fn add_prop(
        &mut self,
        name: &str,
        prop: &PropModel,
        pose: DPose3,
        fixed_base: bool,
        graspable: &[&str],
        colors: &[(&str, [f32; 4])],
    ) -> Prop {
        let model = &prop.model;
        let rest: Vec<f64> = model
            .joints
            .iter()
            .map(|j| prop.springs.get(&j.name).map_or(0.0, |s| s.rest).clamp(j.lower.min(0.0), j.upper.max(0.0)))
            .collect();
        let poses = model.link_poses(&rest);
        let mut links = Vec::new();
        for (l, link) in model.links.iter().enumerate() {
            let parts: Vec<(Geometry, DPose3)> =
                link.collisions.iter().map(|c| (c.geometry.clone(), c.origin)).collect();
            let rgba = colors
                .iter()
                .find(|(n, _)| *n == link.name)
                .map(|c| c.1)
                .or_else(|| link.visuals.first().map(|v| v.rgba))
                .unwrap_or([0.7, 0.7, 0.7, 1.0]);
            let volume: f64 = parts.iter().map(|(g, _)| g.volume()).sum();
            let mass = if link.mass > 0.0 { link.mass } else { (volume * DEFAULT_DENSITY).max(0.01) };
            let id = self.add_object(ObjectSpec {
                name: format!("{name}/{}", link.name),
                parts,
                pose: pose * poses[l],
                kind: if l == model.root && fixed_base { BodyKind::Fixed } else { BodyKind::Dynamic },
                mass,
                friction: 0.8,
                rgba,
                graspable: graspable.contains(&link.name.as_str()),
            });
            if self.objects[id].colliders.is_empty() {
                let b = self.objects[id].body;
                let props = MassProperties::new(Vec3::ZERO, mass as f32, Vec3::splat(1e-4));
                self.physics.bodies[b].set_additional_mass_properties(props, true);
            }
            links.push(id);
        }
        let mut joints = Vec::new();
        for joint in &model.joints {
            let (parent, child) = (links[joint.parent], links[joint.child]);
            // Joint frames with x along the axis: rapier's free axis is LinX or AngX.
            let align = DQuat::from_rotation_arc(DVec3::X, joint.axis);
            let frame1 = joint.origin * DPose3::from_rotation(align);
            // The joint reads the child's offset from frame1 along x; the child's own frame
            // (placed at its rest value) is the zero of that offset.
            let frame2 = DPose3::from_rotation(align);
            let (locked, free) = match joint.kind {
                JointKind::Fixed => (JointAxesMask::LOCKED_FIXED_AXES, None),
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, Some(JointAxis::LinX)),
                JointKind::Revolute | JointKind::Continuous => {
                    (JointAxesMask::LOCKED_REVOLUTE_AXES, Some(JointAxis::AngX))
                }
            };
            let mut builder = GenericJointBuilder::new(locked)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2))
                .contacts_enabled(false);
            if let Some(axis) = free {
                if joint.lower.is_finite() && joint.upper.is_finite() {
                    builder = builder.limits(axis, [joint.lower as f32, joint.upper as f32]);
                }
                builder = builder.motor_model(axis, MotorModel::ForceBased);
                if let Some(s) = prop.springs.get(&joint.name) {
                    builder = builder.motor_position(axis, s.rest as f32, s.stiffness as f32, joint.damping as f32);
                } else if joint.damping > 0.0 || joint.friction > 0.0 {
                    let factor = if joint.damping > 0.0 { joint.damping } else { 1e3 };
                    builder = builder.motor_velocity(axis, 0.0, factor as f32);
                    if joint.friction > 0.0 {
                        builder = builder.motor_max_force(axis, joint.friction as f32);
                    }
                }
            }
            let pb = self.objects[parent].body;
            let cb = self.objects[child].body;
            let handle = self.physics.insert_impulse_joint(pb, cb, builder.build());
            joints.push(PropJoint {
                name: joint.name.clone(),
                kind: joint.kind,
                handle,
                parent,
                child,
                origin: joint.origin,
                axis: joint.axis,
            });
        }
        Prop { name: name.to_string(), links, link_names: model.links.iter().map(|l| l.name.clone()).collect(), joints }
    }

    /// Current value of a prop joint (m or rad), from the poses of its two bodies.
    pub fn prop_joint_value(&self, joint: &PropJoint) -> f64 {
        let parent = self.object_pose(joint.parent);
        let child = self.object_pose(joint.child);
        let rel = (parent * joint.origin).inverse() * child;
        match joint.kind {
            JointKind::Fixed => 0.0,
            JointKind::Prismatic => rel.translation.dot(joint.axis),
            JointKind::Revolute | JointKind::Continuous => {
                let (axis, angle) = rel.rotation.normalize().to_axis_angle();
                if axis.dot(joint.axis) >= 0.0 {
                    angle
                } else {
                    -angle
                }
            }
        }
    }
}
