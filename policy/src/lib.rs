//! The Coarse-to-Fine 3D Keyframe Transporter (policy.md): key and query 3D U-Nets, an
//! in-hand crop in the gripper frame with a self-supervised mask, lifted cross-correlation over
//! translations x HEALPix rotations refined coarse to fine, and an open / ignore-collision head.

pub mod act;
pub mod augment;
pub mod bench;
pub mod config;
pub mod curves;
pub mod data;
pub mod direct_conv;
pub mod fast_conv;
pub mod fit;
pub mod infer;
pub mod manifest;
pub mod model;
pub mod nets;
pub mod norm_act;
pub mod offline;
pub mod phases;
pub mod rotate;
pub mod sampling;
pub mod serve;
pub mod so3_grid;
pub mod strided;
pub mod train;

pub use act::TransporterPolicy;
pub use config::{KeyframeTransporterConfig, TrainingConfig};
pub use infer::InferenceModel;
pub use model::{Choice, Geometry, KeyframeTransporter, Label};
pub use serve::{InferenceServer, ServedPolicy};
pub use train::{synthetic_sample, HeldOut, StepStats, TrainSample, Transporter};
