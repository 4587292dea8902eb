//! The simulated world: a rapier world with the table, the robot and free objects.
//!
//! The arm is kinematic: every physics step each link body is moved to the forward-kinematics
//! pose of the commanded joint configuration, so the executed motion is exactly the planned,
//! collision-checked one. Objects are dynamic and move only through contacts (and, while held,
//! with the gripper).

use crate::collision::{Obstacle, ObstacleClass, RobotCollisionModel};
use crate::geometry::Geometry;
use crate::math::{from_pose, to_pose, DPose3, DVec3};
use crate::planner::PlannerConfig;
use crate::robot::Robot;
use rapier3d::math::{Pose, Vec3};
use rapier3d::prelude::*;

/// Friction coefficient of the finger pads (rubber); rapier averages it with the other body's.
pub const PAD_FRICTION: f32 = 1.5;

/// Height of the table top (m), rlbench18.md 1.1.
pub const TABLE_TOP: f64 = 0.752;

/// Half the side of the floor's collider (m), centred on the world's origin: as far as an object
/// may go before the run-away check ([`WorldConfig::max_body_speed`] and 100 m from the
/// origin) calls it lost.
pub const FLOOR_HALF_EXTENT: f32 = 100.0;

/// The box a target tool pose must lie in (RLBench's action sanity box, rlbench18.md 1.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    pub min: DVec3,
    pub max: DVec3,
}

impl Default for Workspace {
    fn default() -> Self {
        Self { min: DVec3::new(-0.25, -0.70, TABLE_TOP), max: DVec3::new(0.75, 0.70, TABLE_TOP + 1.0) }
    }
}

impl Workspace {
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Physics time step (s).
    pub dt: f64,
    /// Fraction of each joint's velocity limit used by planned motions.
    pub speed_scale: f64,
    /// Acceleration of the path parameter (1/s^2): time to full speed is 1/accel.
    pub accel: f64,
    /// Speed of each finger when the gripper opens or closes (m/s).
    pub finger_speed: f64,
    pub planner: PlannerConfig,
    pub workspace: Workspace,
    /// A free body faster than this (m/s) means the simulation blew up.
    pub max_body_speed: f32,
    /// With ignore_collisions, skip the table and floor too, as RLBench does (it checks nothing
    /// then). Off by default: the kinematic arm would be driven through the table top.
    pub ignore_collisions_skips_table: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            dt: 1.0 / 240.0,
            speed_scale: 0.35,
            accel: 4.0,
            finger_speed: 0.1,
            planner: PlannerConfig::default(),
            workspace: Workspace::default(),
            max_body_speed: 25.0,
            ignore_collisions_skips_table: false,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyKind {
    Dynamic,
    Fixed,
}

/// A free or fixed object made of primitive parts.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    pub name: String,
    /// Shapes and their poses in the object frame.
    pub parts: Vec<(Geometry, DPose3)>,
    pub pose: DPose3,
    pub kind: BodyKind,
    /// Total mass (kg) of a dynamic object, spread over the parts by volume.
    pub mass: f64,
    pub friction: f64,
    pub rgba: [f32; 4],
    /// Whether closing the gripper around it attaches it (RLBench's graspable list).
    pub graspable: bool,
}

impl ObjectSpec {
    /// A dynamic, graspable box resting with its centre at `pose`.
    pub fn cuboid(name: &str, half_extents: DVec3, pose: DPose3, mass: f64, rgba: [f32; 4]) -> Self {
        Self {
            name: name.to_string(),
            parts: vec![(Geometry::Box { half_extents }, DPose3::IDENTITY)],
            pose,
            kind: BodyKind::Dynamic,
            mass,
            friction: 0.8,
            rgba,
            graspable: true,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SceneObject {
    pub name: String,
    pub body: RigidBodyHandle,
    pub colliders: Vec<ColliderHandle>,
    pub graspable: bool,
    pub rgba: [f32; 4],
    pub parts: Vec<(Geometry, DPose3)>,
}

pub type ObjectId = usize;

/// An object attached to the gripper: kinematic, following the tool centre at a fixed offset.
#[derive(Debug, Clone, Copy)]
pub struct Held {
    pub object: ObjectId,
    pub tcp_to_object: DPose3,
}

/// What a body in the rapier world is, stored in its `user_data`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyTag {
    RobotLink(usize),
    Object(ObjectId),
    Table,
}

impl BodyTag {
    fn encode(self) -> u128 {
        match self {
            BodyTag::RobotLink(l) => (1 << 64) | l as u128,
            BodyTag::Object(o) => (2 << 64) | o as u128,
            BodyTag::Table => 3 << 64,
        }
    }
    pub fn decode(v: u128) -> Option<Self> {
        let low = (v & u64::MAX as u128) as usize;
        match v >> 64 {
            1 => Some(BodyTag::RobotLink(low)),
            2 => Some(BodyTag::Object(low)),
            3 => Some(BodyTag::Table),
            _ => None,
        }
    }
}

/// Scenery drawn by the renderer that is not an object: the table top and the floor.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticVisual {
    pub geometry: Geometry,
    /// World pose of the geometry.
    pub pose: DPose3,
    pub rgba: [f32; 4],
}

static NEXT_WORLD_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// A runaway or NaN body.
#[derive(Debug, Clone, PartialEq)]
pub struct Instability(pub String);

impl std::fmt::Display for Instability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "physics instability: {}", self.0)
    }
}

impl std::error::Error for Instability {}

/// The one owner of simulation state. Once a [`SceneBuilder`](crate::scene::SceneBuilder) has
/// built it, only physics steps and the robot's commanded motion change it: nothing outside
/// this crate can set a pose or a velocity.
pub struct World {
    pub(crate) physics: PhysicsWorld,
    pub robot: Robot,
    pub config: WorldConfig,
    pub(crate) objects: Vec<SceneObject>,
    pub(crate) held: Vec<Held>,
    arm_q: Vec<f64>,
    arm_qdot: Vec<f64>,
    gripper_value: f64,
    link_bodies: Vec<Option<RigidBodyHandle>>,
    table_colliders: Vec<ColliderHandle>,
    statics: Vec<StaticVisual>,
    id: u64,
    time: f64,
    steps: u64,
    seed: u64,
    pub(crate) keyframes_run: u64,
}

impl World {
    /// The table, the floor, and the robot at its home configuration with the gripper open.
    /// `seed` seeds every random choice the world makes later (planning).
    pub fn new(robot: Robot, config: WorldConfig, seed: u64) -> Self {
        let mut physics = PhysicsWorld::default();
        physics.gravity = Vec3::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = config.dt as f32;
        // rapier reuses a pair's contacts until the pair has moved 5 cm relative to each other,
        // a drift made for metre-scale games: here a released block would go on following
        // the finger that last touched it. Every pair is recomputed every step instead.
        physics.integration_parameters.contact_recycling = false;

        let table_half = Vec3::new(0.8, 0.9, 0.02);
        let table = physics.insert_body(
            RigidBodyBuilder::fixed()
                .translation(Vec3::new(0.2, 0.0, TABLE_TOP as f32 - table_half.z))
                .user_data(BodyTag::Table.encode()),
        );
        let top = physics.insert_collider(
            ColliderBuilder::cuboid(table_half.x, table_half.y, table_half.z).friction(0.8),
            Some(table),
        );
        // The floor's top at z = 0. Its collider reaches FLOOR_HALF_EXTENT from the middle: an
        // object knocked off the table goes on lying (or rolling: rapier has no rolling
        // resistance) on the floor for the rest of the episode, as in RLBench, instead of
        // rolling off a floor the size of the drawn one and falling until the run-away check
        // ends the episode as a physics instability. Drawn, it is 10 m square: beyond every
        // camera's far plane either way.
        let floor_pose = Vec3::new(-0.2, 0.0, -0.05 - (TABLE_TOP as f32 - table_half.z));
        let floor = physics.insert_collider(
            ColliderBuilder::cuboid(FLOOR_HALF_EXTENT, FLOOR_HALF_EXTENT, 0.05).translation(floor_pose),
            Some(table),
        );
        let drawn_floor_half = DVec3::new(5.0, 5.0, 0.05);
        let statics = [(top, None, [0.62, 0.5, 0.38, 1.0]), (floor, Some(drawn_floor_half), [0.45, 0.45, 0.48, 1.0])]
            .into_iter()
            .map(|(c, drawn_half, rgba)| {
                let col = &physics.colliders[c];
                let h = col.shape().as_cuboid().expect("table parts are boxes").half_extents;
                StaticVisual {
                    geometry: Geometry::Box {
                        half_extents: drawn_half.unwrap_or(DVec3::new(h.x as f64, h.y as f64, h.z as f64)),
                    },
                    pose: from_pose(col.position()),
                    rgba,
                }
            })
            .collect();

        let mut link_bodies = vec![None; robot.model.links.len()];
        let home = robot.home.clone();
        let open = robot.open_value;
        let poses = robot.link_poses(&home, open);
        for (l, link) in robot.model.links.iter().enumerate() {
            if link.collisions.is_empty() {
                continue;
            }
            let body = physics.insert_body(
                RigidBodyBuilder::kinematic_position_based()
                    .pose(to_pose(&poses[l]))
                    .user_data(BodyTag::RobotLink(l).encode()),
            );
            // Rubber finger pads grip harder than the arm's painted links.
            let friction = if robot.finger_links.contains(&l) { PAD_FRICTION } else { 0.6 };
            for c in &link.collisions {
                if let Some((shape, offset)) = c.geometry.to_shape() {
                    physics.insert_collider(
                        ColliderBuilder::new(shape).position(to_pose(&c.origin) * offset).friction(friction),
                        Some(body),
                    );
                }
            }
            link_bodies[l] = Some(body);
        }
        let dof = robot.dof();
        Self {
            physics,
            robot,
            config,
            objects: Vec::new(),
            held: Vec::new(),
            arm_q: home,
            arm_qdot: vec![0.0; dof],
            gripper_value: open,
            link_bodies,
            table_colliders: vec![top, floor],
            statics,
            id: NEXT_WORLD_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            time: 0.0,
            steps: 0,
            seed,
            keyframes_run: 0,
        }
    }

    /// The built-in UR5 + Robotiq 2F-85 on the default table.
    pub fn with_default_robot(seed: u64) -> Result<Self, crate::error::LoadError> {
        Ok(Self::new(Robot::ur5_robotiq()?, WorldConfig::default(), seed))
    }

    pub(crate) fn add_object(&mut self, spec: ObjectSpec) -> ObjectId {
        let id = self.objects.len();
        let builder = match spec.kind {
            // Kinematic links do not wake sleeping bodies they touch, so objects never sleep.
            BodyKind::Dynamic => RigidBodyBuilder::dynamic().can_sleep(false),
            BodyKind::Fixed => RigidBodyBuilder::fixed(),
        };
        let body = self.physics.insert_body(builder.pose(to_pose(&spec.pose)).user_data(BodyTag::Object(id).encode()));
        let total_volume: f64 = spec.parts.iter().map(|(g, _)| g.volume()).sum::<f64>().max(1e-12);
        let mut colliders = Vec::new();
        for (g, local) in &spec.parts {
            let Some((shape, offset)) = g.to_shape() else { continue };
            let mut c = ColliderBuilder::new(shape).position(to_pose(local) * offset).friction(spec.friction as f32);
            if spec.kind == BodyKind::Dynamic {
                c = c.density((spec.mass / total_volume) as f32);
            }
            colliders.push(self.physics.insert_collider(c, Some(body)));
        }
        self.objects.push(SceneObject {
            name: spec.name,
            body,
            colliders,
            graspable: spec.graspable,
            rgba: spec.rgba,
            parts: spec.parts,
        });
        id
    }

    /// The scene's objects, in the order they were added (an [`ObjectId`] indexes this).
    pub fn objects(&self) -> &[SceneObject] {
        &self.objects
    }

    /// The rapier world, read-only.
    pub fn physics(&self) -> &PhysicsWorld {
        &self.physics
    }

    pub fn object_id(&self, name: &str) -> Option<ObjectId> {
        self.objects.iter().position(|o| o.name == name)
    }

    pub fn object_pose(&self, id: ObjectId) -> DPose3 {
        from_pose(self.physics.bodies[self.objects[id].body].position())
    }

    pub fn arm_q(&self) -> &[f64] {
        &self.arm_q
    }

    pub fn arm_qdot(&self) -> &[f64] {
        &self.arm_qdot
    }

    pub fn gripper_value(&self) -> f64 {
        self.gripper_value
    }

    pub fn gripper_open_fraction(&self) -> f64 {
        self.robot.open_fraction(self.gripper_value)
    }

    pub fn tcp_pose(&self) -> DPose3 {
        self.robot.tcp_pose(&self.arm_q)
    }

    pub fn link_poses(&self) -> Vec<DPose3> {
        self.robot.link_poses(&self.arm_q, self.gripper_value)
    }

    /// Simulated time (s) and physics steps since the world was built.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Objects attached to the gripper.
    pub fn held_objects(&self) -> Vec<ObjectId> {
        self.held.iter().map(|h| h.object).collect()
    }

    /// A number unique to this world in this process (the renderer keys uploads on it).
    pub fn id(&self) -> u64 {
        self.id
    }

    pub fn statics(&self) -> &[StaticVisual] {
        &self.statics
    }

    pub(crate) fn enable_ccd(&mut self, object: ObjectId) {
        let body = self.objects[object].body;
        self.physics.bodies[body].enable_ccd(true);
    }

    /// A visual-only marker (RLBench's non-collidable target squares): drawn, never touched.
    pub(crate) fn add_marker(&mut self, geometry: Geometry, pose: DPose3, rgba: [f32; 4]) {
        self.statics.push(StaticVisual { geometry, pose, rgba });
    }

    pub fn is_table_collider(&self, c: ColliderHandle) -> bool {
        self.table_colliders.contains(&c)
    }

    /// Puts the arm at `q` at once. For building scenes only (through
    /// [`SceneBuilder`](crate::scene::SceneBuilder)); motions go through
    /// [`World::execute_keyframe`](crate::execute).
    pub(crate) fn set_arm_configuration(&mut self, q: &[f64]) {
        self.arm_q = q.to_vec();
        self.arm_qdot = vec![0.0; q.len()];
        let poses = self.link_poses();
        for (l, b) in self.link_bodies.iter().enumerate() {
            if let Some(b) = b {
                self.physics.bodies[*b].set_position(to_pose(&poses[l]), true);
            }
        }
        // Colliders follow their bodies only at the next step; queries before it (planning,
        // ray casts) must see the new configuration.
        self.physics.bodies.propagate_modified_body_positions_to_colliders(&mut self.physics.colliders);
    }

    /// Commands the joint configuration reached at the end of the next step.
    pub(crate) fn command(&mut self, arm_q: &[f64], arm_qdot: &[f64], gripper_value: f64) {
        self.arm_q.copy_from_slice(arm_q);
        self.arm_qdot.copy_from_slice(arm_qdot);
        self.gripper_value = gripper_value;
    }

    /// One physics step: kinematic links and held objects move to their commanded poses,
    /// then contacts are solved.
    pub fn step(&mut self) -> Result<(), Instability> {
        let poses = self.link_poses();
        for (l, b) in self.link_bodies.iter().enumerate() {
            if let Some(b) = b {
                self.physics.bodies[*b].set_next_kinematic_position(to_pose(&poses[l]));
            }
        }
        let tcp = poses[self.robot.tcp_link];
        for h in &self.held {
            let body = self.objects[h.object].body;
            self.physics.bodies[body].set_next_kinematic_position(to_pose(&(tcp * h.tcp_to_object)));
        }
        self.physics.step();
        self.time += self.config.dt;
        self.steps += 1;
        self.check_stability()
    }

    /// Runs `n` steps with the arm still.
    pub fn settle(&mut self, n: usize) -> Result<(), Instability> {
        self.arm_qdot.iter_mut().for_each(|v| *v = 0.0);
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    fn check_stability(&self) -> Result<(), Instability> {
        for o in &self.objects {
            let b = &self.physics.bodies[o.body];
            let p = b.translation();
            let v = b.linvel();
            if !p.is_finite() || !v.is_finite() || !b.angvel().is_finite() {
                return Err(Instability(format!("object \"{}\" has a non-finite state", o.name)));
            }
            if v.length() > self.config.max_body_speed || p.length() > 100.0 {
                return Err(Instability(format!("object \"{}\" runs away ({:.1} m/s at {:?})", o.name, v.length(), p)));
            }
        }
        Ok(())
    }

    /// The obstacles the planner checks against: every collider that is neither the robot's
    /// nor held, placed where it is now.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let held: Vec<RigidBodyHandle> = self.held.iter().map(|h| self.objects[h.object].body).collect();
        let mut out = Vec::new();
        for (handle, c) in self.physics.colliders.iter() {
            let Some(parent) = c.parent() else { continue };
            if held.contains(&parent) {
                continue;
            }
            let tag = BodyTag::decode(self.physics.bodies[parent].user_data);
            let (class, name) = match tag {
                Some(BodyTag::RobotLink(_)) => continue,
                Some(BodyTag::Table) => (ObstacleClass::Table, "the table".to_string()),
                Some(BodyTag::Object(o)) => (ObstacleClass::TaskObject, self.objects[o].name.clone()),
                None => (ObstacleClass::TaskObject, format!("collider {:?}", handle)),
            };
            out.push(Obstacle::new(c.shared_shape().clone(), *c.position(), class, name));
        }
        out
    }

    /// The robot's collision model with the held objects added to the tool link.
    pub fn robot_collision_model(&self) -> RobotCollisionModel {
        let mut model = self.robot.collision.clone();
        for h in &self.held {
            let o = &self.objects[h.object];
            for &c in &o.colliders {
                let col = &self.physics.colliders[c];
                let local: Pose = to_pose(&h.tcp_to_object) * *col.position_wrt_parent().unwrap_or(&Pose::IDENTITY);
                model = model.with_held(
                    self.robot.tcp_link,
                    local,
                    col.shared_shape().clone(),
                    &self.robot.gripper_links,
                    &o.name,
                );
            }
        }
        model
    }

    pub(crate) fn link_body(&self, link: usize) -> Option<RigidBodyHandle> {
        self.link_bodies[link]
    }
}
