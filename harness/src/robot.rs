//! The robot the world drives: an arm URDF with a gripper URDF on its flange, where it stands,
//! its IK, its collision model and its home configuration.

use crate::collision::RobotCollisionModel;
use crate::error::LoadError;
use crate::kinematics::Chain;
use crate::math::{DPose3, DQuat, DVec3};
use crate::model::RobotModel;
use crate::ur5_ik::ArmIk;
use crate::urdf::{load_urdf, LoadOptions};
use std::path::{Path, PathBuf};

mod embedded {
    include!(concat!(env!("OUT_DIR"), "/embedded_scenes.rs"));
}

/// The `scenes/` folder: `KT_SCENES` if set; else a `scenes/` folder beside the executable (or
/// in `../share/kt/` from it), as an install lays it out; else the copy embedded in this
/// library at build time, written once to a folder under the system's temporary directory
/// named after its contents.
pub fn scenes_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("KT_SCENES") {
        return PathBuf::from(p);
    }
    if let Some(dir) = std::env::current_exe().ok().and_then(|e| e.parent().map(Path::to_path_buf)) {
        for candidate in [dir.join("scenes"), dir.join("..").join("share").join("kt").join("scenes")] {
            if candidate.join(UR5_URDF).is_file() {
                return candidate;
            }
        }
    }
    embedded_scenes_dir().clone()
}

fn embedded_scenes_dir() -> &'static PathBuf {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        // FNV-1a over names and contents: a new build with other scenes gets another folder.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for (name, bytes) in embedded::FILES {
            for b in name.as_bytes().iter().chain(bytes.iter()) {
                h = (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
        let dir = std::env::temp_dir().join(format!("kt-scenes-{h:016x}"));
        if !dir.join(UR5_URDF).is_file() {
            // Written under a temporary name and renamed, so a concurrent process never sees
            // half a folder; a loser of the race finds the folder there and keeps it.
            let tmp = std::env::temp_dir().join(format!("kt-scenes-{h:016x}.{}", std::process::id()));
            let write = || -> std::io::Result<()> {
                for (name, bytes) in embedded::FILES {
                    let path = tmp.join(name);
                    if let Some(parent) = path.parent() {
                        std::fs::create_dir_all(parent)?;
                    }
                    std::fs::write(path, bytes)?;
                }
                Ok(())
            };
            if write().is_ok() && std::fs::rename(&tmp, &dir).is_err() {
                let _ = std::fs::remove_dir_all(&tmp);
            }
        }
        dir
    })
}

pub const UR5_URDF: &str = "ur5/ur5.urdf";
pub const GRIPPER_URDF: &str = "robotiq_2f85/robotiq_2f85.urdf";

/// Where RLBench stands its robot: the Panda's base position at the table edge, facing +x,
/// base on the table top (rlbench18.md 1.1, 1.2).
pub fn default_base_pose() -> DPose3 {
    DPose3::from_translation(DVec3::new(-0.28, 0.0, crate::world::TABLE_TOP))
}

/// A gripper orientation pointing straight down, with the closing axis at `yaw` about world z.
pub fn top_down(yaw: f64) -> DQuat {
    DQuat::from_rotation_z(yaw) * DQuat::from_rotation_y(std::f64::consts::PI)
}

#[derive(Clone)]
pub struct Robot {
    /// Arm and gripper as one tree rooted at the arm's base link.
    pub model: RobotModel,
    /// Pose of the root link in the world.
    pub base_pose: DPose3,
    /// IK of the chain from the root to the flange (`tool0`).
    pub arm: ArmIk,
    pub flange_link: usize,
    pub tcp_link: usize,
    /// Pose of the tool centre in the flange frame.
    pub flange_to_tcp: DPose3,
    /// The gripper's driving joint; its value runs from `open_value` to `closed_value`.
    pub gripper_joint: usize,
    pub open_value: f64,
    pub closed_value: f64,
    /// Links of the gripper (they may touch what it holds).
    pub gripper_links: Vec<usize>,
    /// The finger links, whose pads decide contact when closing.
    pub finger_links: Vec<usize>,
    pub collision: RobotCollisionModel,
    /// The start configuration of the arm.
    pub home: Vec<f64>,
}

impl Robot {
    /// The built-in UR5 with a Robotiq 2F-85, from `scenes/`.
    /// The built-in UR5 with its gripper. The URDF files are parsed once per process (per
    /// scenes folder); later calls clone the parsed robot.
    pub fn ur5_robotiq() -> Result<Self, LoadError> {
        type Cache = std::sync::Mutex<Vec<(PathBuf, Robot)>>;
        static CACHE: std::sync::OnceLock<Cache> = std::sync::OnceLock::new();
        let dir = scenes_dir();
        let cache = CACHE.get_or_init(Default::default);
        if let Some((_, r)) = cache.lock().unwrap_or_else(|p| p.into_inner()).iter().find(|(d, _)| *d == dir) {
            return Ok(r.clone());
        }
        let robot = Self::load_ur5_robotiq(&dir)?;
        cache.lock().unwrap_or_else(|p| p.into_inner()).push((dir, robot.clone()));
        Ok(robot)
    }

    fn load_ur5_robotiq(dir: &Path) -> Result<Self, LoadError> {
        let options = LoadOptions::default();
        let arm = load_urdf(&dir.join(UR5_URDF), &options)?;
        let gripper = load_urdf(&dir.join(GRIPPER_URDF), &options)?;
        Self::assemble(arm, &gripper, "tool0", "tcp", default_base_pose())
    }

    /// Mounts `gripper` (its root at the flange), finds its driving joint and tool centre, and
    /// prepares IK and collision checking.
    pub fn assemble(
        mut arm: RobotModel,
        gripper: &RobotModel,
        flange: &str,
        tcp: &str,
        base_pose: DPose3,
    ) -> Result<Self, LoadError> {
        let source = arm.source.clone();
        let err = |what: String| LoadError::new(&source, "robot", what);
        let flange_link = arm.link_index(flange).ok_or_else(|| err(format!("no flange link \"{flange}\"")))?;
        let first_gripper_link = arm.links.len();
        arm.attach(flange_link, gripper, DPose3::IDENTITY, "gripper_mount_joint").map_err(err)?;
        let model = arm;
        let gripper_links: Vec<usize> = (first_gripper_link..model.links.len()).collect();
        let tcp_link = model
            .link_index(tcp)
            .ok_or_else(|| LoadError::new(&gripper.source, "robot", format!("no tool-centre link \"{tcp}\"")))?;
        let gripper_joint = model
            .actuated_joints()
            .into_iter()
            .find(|&j| gripper_links.contains(&model.joints[j].child))
            .ok_or_else(|| LoadError::new(&gripper.source, "robot", "the gripper has no movable joint"))?;
        let finger_links: Vec<usize> = model
            .joints
            .iter()
            .enumerate()
            .filter(|(j, joint)| *j == gripper_joint || joint.mimic.is_some_and(|m| m.joint == gripper_joint))
            .map(|(_, joint)| joint.child)
            .collect();
        let (open_value, closed_value) = (model.joints[gripper_joint].lower, model.joints[gripper_joint].upper);
        let chain = Chain::new(&model, model.root, flange_link).map_err(err)?;
        let flange_to_tcp = model
            .path_joints(flange_link, tcp_link)
            .map(|path| path.iter().fold(DPose3::IDENTITY, |p, &j| p * model.joints[j].transform(0.0)));
        let flange_to_tcp = flange_to_tcp.ok_or_else(|| err(format!("\"{tcp}\" is not below the flange")))?;
        let arm_ik = ArmIk::new(&model, chain);

        let mut robot = Self {
            model,
            base_pose,
            arm: arm_ik,
            flange_link,
            tcp_link,
            flange_to_tcp,
            gripper_joint,
            open_value,
            closed_value,
            gripper_links,
            finger_links,
            collision: RobotCollisionModel {
                shapes: Vec::new(),
                self_pairs: Vec::new(),
                tolerance: 0.0,
                relaxed: Vec::new(),
                exempt: Vec::new(),
            },
            home: Vec::new(),
        };
        let nominal = [
            0.0,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            0.0,
        ];
        let nominal: Vec<f64> =
            nominal.iter().copied().chain(std::iter::repeat(0.0)).take(robot.arm.chain.dof()).collect();
        let home_tcp = DPose3::from_parts(DVec3::new(0.1, 0.0, 1.3), top_down(0.0));
        robot.home = robot.ik(&home_tcp, &nominal).into_iter().next().unwrap_or(nominal);
        let mut refs = Vec::new();
        for arm_q in [vec![0.0; robot.arm.chain.dof()], robot.home.clone()] {
            for g in [open_value, closed_value] {
                refs.push(robot.joint_values(&arm_q, g));
            }
        }
        robot.collision = RobotCollisionModel::new(&robot.model, &refs);
        Ok(robot)
    }

    pub fn dof(&self) -> usize {
        self.arm.chain.dof()
    }

    /// One value per model joint for an arm configuration and gripper joint value.
    pub fn joint_values(&self, arm_q: &[f64], gripper: f64) -> Vec<f64> {
        let mut v = vec![0.0; self.model.joints.len()];
        for (k, &j) in self.arm.chain.active.iter().enumerate() {
            v[j] = arm_q[k];
        }
        v[self.gripper_joint] = gripper;
        self.model.apply_mimics(&mut v);
        v
    }

    /// World pose of every link.
    pub fn link_poses(&self, arm_q: &[f64], gripper: f64) -> Vec<DPose3> {
        let mut poses = self.model.link_poses(&self.joint_values(arm_q, gripper));
        for p in &mut poses {
            *p = self.base_pose * *p;
        }
        poses
    }

    pub fn tcp_pose(&self, arm_q: &[f64]) -> DPose3 {
        self.base_pose * self.arm.chain.fk(&self.model, arm_q) * self.flange_to_tcp
    }

    /// Every arm configuration putting the tool centre at `tcp` (world frame), closest to
    /// `reference` first.
    pub fn ik(&self, tcp: &DPose3, reference: &[f64]) -> Vec<Vec<f64>> {
        let flange = self.base_pose.inverse() * *tcp * self.flange_to_tcp.inverse();
        self.arm.solve(&self.model, &flange, reference)
    }

    /// Whether `a` and `b` are on the same IK branch, judged by the signs of the elbow angle and
    /// of the sine of the second wrist joint (the elbow-up/down and wrist-flip choices of a
    /// UR-style arm). Other arms have a single notion of branch here.
    pub fn same_branch(&self, a: &[f64], b: &[f64]) -> bool {
        if a.len() != 6 || b.len() != 6 {
            return true;
        }
        let sign = |v: f64| v >= 0.0;
        sign(crate::math::wrap_angle(a[2])) == sign(crate::math::wrap_angle(b[2]))
            && sign(a[4].sin()) == sign(b[4].sin())
    }

    pub fn arm_velocity_limits(&self) -> Vec<f64> {
        self.arm.chain.active.iter().map(|&j| self.model.joints[j].velocity).collect()
    }

    /// Open fraction (1 open, 0 closed) of a gripper joint value.
    pub fn open_fraction(&self, value: f64) -> f64 {
        ((self.closed_value - value) / (self.closed_value - self.open_value)).clamp(0.0, 1.0)
    }

    pub fn gripper_value(&self, open_fraction: f64) -> f64 {
        self.closed_value + (self.open_value - self.closed_value) * open_fraction.clamp(0.0, 1.0)
    }
}
