//! Scene building: the one phase in which objects are added and poses are set by hand.
//!
//! A task builds its scene through a [`SceneBuilder`]; [`SceneBuilder::finish`] consumes it and
//! returns the [`World`], whose only ways to change afterwards are physics steps and the robot's
//! commanded motion. So "after build only physics and the robot move things" holds by
//! construction, not by convention.

use crate::geometry::Geometry;
use crate::math::DPose3;
use crate::props::{Prop, PropModel};
use crate::world::{ObjectId, ObjectSpec, World};

pub struct SceneBuilder {
    world: World,
}

impl SceneBuilder {
    /// Starts from a world holding the table and the robot at home.
    pub fn new(world: World) -> Self {
        Self { world }
    }

    pub fn add_object(&mut self, spec: ObjectSpec) -> ObjectId {
        self.world.add_object(spec)
    }

    /// Places `prop` with its root link at `pose` (see [`World::add_prop`]).
    pub fn add_prop(
        &mut self,
        name: &str,
        prop: &PropModel,
        pose: DPose3,
        fixed_base: bool,
        graspable: &[&str],
        colors: &[(&str, [f32; 4])],
    ) -> Prop {
        self.world.add_prop(name, prop, pose, fixed_base, graspable, colors)
    }

    /// A visual-only marker (RLBench's non-collidable target squares): drawn, never touched.
    pub fn add_marker(&mut self, geometry: Geometry, pose: DPose3, rgba: [f32; 4]) {
        self.world.add_marker(geometry, pose, rgba)
    }

    /// Turns on continuous collision detection for a small or thin dynamic object, so that a
    /// fast contact cannot pass through it within a step.
    pub fn enable_ccd(&mut self, object: ObjectId) {
        self.world.enable_ccd(object)
    }

    /// Puts the arm at `q` at once.
    pub fn set_arm_configuration(&mut self, q: &[f64]) {
        self.world.set_arm_configuration(q)
    }

    /// The built world.
    pub fn finish(self) -> World {
        self.world
    }
}

/// Read access to the world being built (poses, joints, the robot) for placing things
/// relative to each other.
impl std::ops::Deref for SceneBuilder {
    type Target = World;
    fn deref(&self) -> &World {
        &self.world
    }
}
