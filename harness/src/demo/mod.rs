//! Scripted demonstrations recorded as MCAP files that Foxglove opens, keyframe discovery, and
//! the reader that turns recordings into training samples.
//!
//! One file per episode. Topics (all stamped with simulation time):
//! - `/camera/<name>/image` (`foxglove.RawImage`, rgb8), `/camera/<name>/depth`
//!   (`foxglove.RawImage`, 32FC1, metres along the optical axis), `/camera/<name>/calibration`
//!   (`foxglove.CameraCalibration`), for front, left_shoulder, right_shoulder and wrist;
//! - `/tf` (`foxglove.FrameTransforms`): every robot link, object and camera from `world`;
//! - `/robot/state` (JSON): joint positions and velocities, gripper open fraction, tool pose,
//!   and the ignore-collisions flag of the keyframe being executed;
//! - `/keyframe/action` (JSON): each scripted keyframe as commanded and how it ended.
//! Episode metadata (`episode`): task, seed, split, variation, success, config, git commit, the
//! renderer's adapter.

pub mod batch;
pub mod keyframes;
pub mod reader;
pub mod record;

pub use batch::{demo_file_name, record_demos, DemoBatch, DemoBatchReport, FailedDemo};
pub use reader::{
    parse_episode, read_episode, DemoAugmentation, DemoError, Episode, Expected, Frame, Sample, SampleStream,
};
pub use record::{play_script, record_episode, write_mcap, DemoConfig, FrameRecord, RecordedEpisode};

pub const TOPIC_TF: &str = "/tf";
pub const TOPIC_STATE: &str = "/robot/state";
pub const TOPIC_ACTION: &str = "/keyframe/action";

pub fn image_topic(camera: &str) -> String {
    format!("/camera/{camera}/image")
}
pub fn depth_topic(camera: &str) -> String {
    format!("/camera/{camera}/depth")
}
pub fn calibration_topic(camera: &str) -> String {
    format!("/camera/{camera}/calibration")
}
pub fn camera_frame(camera: &str) -> String {
    format!("camera_{camera}")
}

/// Which demos a seed belongs to. Training and test seeds never coincide: training seeds are
/// even, test seeds odd.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Test,
}

impl Split {
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Test => "test",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "train" => Some(Split::Train),
            "test" => Some(Split::Test),
            _ => None,
        }
    }

    /// The seed of episode `i` of this split under base seed `base`.
    pub fn episode_seed(self, base: u64, i: u64) -> u64 {
        let mut z = base.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ i.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 31)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 29;
        // Keep seeds readable and inside what JSON numbers hold exactly.
        let z = (z >> 12) & ((1 << 40) - 1);
        match self {
            Split::Train => z << 1,
            Split::Test => (z << 1) | 1,
        }
    }
}
