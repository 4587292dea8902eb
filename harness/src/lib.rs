//! The world every task and policy plugs into: robot models from URDF, kinematics and IK,
//! collision checking and planning, rapier physics with grasping, and keyframe execution.

pub mod bench;
pub mod camera;
pub mod collision;
pub mod conditions;
pub mod demo;
pub mod env;
pub mod error;
pub mod eval;
pub mod execute;
pub mod files;
pub mod geometry;
pub mod gripper;
pub mod image_io;
pub mod kinematics;
pub mod math;
pub mod model;
pub mod observation;
pub mod planner;
pub mod pointcloud;
pub mod policy;
pub mod props;
pub mod render;
pub mod robot;
pub mod scenarios;
pub mod scene;
pub mod task;
pub mod trajectory;
pub mod ur5_ik;
pub mod urdf;
pub mod urdf_check;
pub mod voxel;
pub mod world;

pub use error::LoadError;
pub use execute::{Keyframe, KeyframeReport, Motion, Outcome, StepControl};
pub use robot::Robot;
pub use world::{World, WorldConfig};
