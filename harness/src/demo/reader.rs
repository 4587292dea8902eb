//! Reading recorded episodes back: whole episodes, and a stream of training samples over a
//! directory that holds one file in memory at a time.

use super::record::ActionRecord;
use super::*;
use crate::camera::Intrinsics;
use crate::math::{DPose3, DQuat, DVec3};
use crate::observation::Observation;
use crate::render::CameraImage;
use foxglove::Decode;
use std::collections::{BTreeMap, HashMap};
use std::fmt;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct DemoError {
    pub file: Option<PathBuf>,
    pub problem: String,
}

impl DemoError {
    pub fn new(file: Option<&Path>, problem: impl Into<String>) -> Self {
        Self { file: file.map(Path::to_path_buf), problem: problem.into() }
    }
}

impl fmt::Display for DemoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.file {
            Some(p) => write!(f, "{}: {}", p.display(), self.problem),
            None => write!(f, "{}", self.problem),
        }
    }
}

impl std::error::Error for DemoError {}

/// One recorded frame: what the policy saw, and what the recording adds.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub observation: Observation,
    /// The ignore-collisions flag of the keyframe being travelled to (PerAct's label source).
    pub ignore_collisions: bool,
    /// World poses by frame name (robot links, `obj/<name>`, `camera_<name>`): privileged.
    pub transforms: BTreeMap<String, DPose3>,
}

/// A training sample: the observation at a keyframe, the next keyframe's action, and the
/// observation once that action was executed.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub file: PathBuf,
    pub index: usize,
    pub observation: Observation,
    pub action: ActionRecord,
    /// The tool pose reached by the action (PerAct labels with the pose at the keyframe).
    pub reached_pose: DPose3,
    pub next_observation: Observation,
    /// Whether `observation` is the frame the keyframe starts from (the previous keyframe's
    /// end), not a dense frame on the way (demo augmentation).
    pub keyframe_start: bool,
}

/// Which dense frames of a demo become training samples besides the keyframes' own.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DemoAugmentation {
    /// PerAct's demo augmentation: every k-th dense frame on the way to a keyframe is a sample
    /// towards it (0: keyframes only).
    pub every: usize,
    /// Dense frames whose tool point lies closer than this (metres) to the keyframe's reached
    /// pose are left out (0: none, as PerAct). Such a frame asks the policy to stay where it
    /// is, which no test-time observation (always at a reached keyframe) asks; a correlation
    /// policy, whose in-hand crop matches the scene best at the current pose, learns from them
    /// to propose the pose it is at.
    pub min_distance: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    pub path: PathBuf,
    pub metadata: BTreeMap<String, String>,
    pub frames: Vec<Frame>,
    pub actions: Vec<ActionRecord>,
}

impl Episode {
    pub fn seed(&self) -> Option<u64> {
        self.metadata.get("seed").and_then(|s| s.parse().ok())
    }

    pub fn variation(&self) -> Option<usize> {
        self.metadata.get("variation").and_then(|s| s.parse().ok())
    }

    pub fn task(&self) -> Option<&str> {
        self.metadata.get("task").map(String::as_str)
    }

    /// One sample per keyframe: from the frame the previous keyframe ended on (the first frame
    /// for the first keyframe) to the frame this one ended on.
    pub fn samples(&self) -> Vec<Sample> {
        self.samples_every(0)
    }

    /// [`Episode::samples`], and with `every` k > 0 PerAct's demo augmentation: also every
    /// k-th dense frame after a keyframe's start frame and before its end, each a sample
    /// towards the same keyframe (its action, reached pose and next observation).
    pub fn samples_every(&self, every: usize) -> Vec<Sample> {
        self.samples_with(DemoAugmentation { every, min_distance: 0.0 })
    }

    /// The samples of `augmentation`: each keyframe's own sample (from the frame the previous
    /// one ended on), then every k-th dense frame on the way to it whose tool point is at
    /// least `min_distance` from the pose the keyframe reached.
    pub fn samples_with(&self, augmentation: DemoAugmentation) -> Vec<Sample> {
        let DemoAugmentation { every, min_distance } = augmentation;
        let mut out = Vec::new();
        let mut from = 0usize;
        for a in &self.actions {
            if a.frame >= self.frames.len() || from >= self.frames.len() {
                break;
            }
            let reached = self.frames[a.frame].observation.tcp;
            let starts: Vec<usize> =
                if every > 0 { (from..a.frame.max(from + 1)).step_by(every).collect() } else { vec![from] };
            for f in starts {
                let tool = self.frames[f].observation.tcp.translation;
                if f != from && tool.distance(reached.translation) < min_distance {
                    continue;
                }
                out.push(Sample {
                    file: self.path.clone(),
                    index: a.index,
                    observation: self.frames[f].observation.clone(),
                    action: a.clone(),
                    reached_pose: reached,
                    next_observation: self.frames[a.frame].observation.clone(),
                    keyframe_start: f == from,
                });
            }
            from = a.frame;
        }
        out
    }

    /// PerAct's keyframes found in this episode's dense frames.
    pub fn discovered_keyframes(&self) -> Vec<usize> {
        let open: Vec<bool> = self.frames.iter().map(|f| f.observation.gripper_open).collect();
        let vel: Vec<Vec<f64>> = self.frames.iter().map(|f| f.observation.joint_velocities.clone()).collect();
        keyframes::discover(&open, &vel)
    }
}

fn bad(path: &Path, what: impl fmt::Display) -> DemoError {
    DemoError::new(Some(path), format!("not a readable episode recording: {what}"))
}

fn pose_of(t: &foxglove::messages::FrameTransform) -> DPose3 {
    let p = t.translation.unwrap_or_default();
    let q = t.rotation.unwrap_or_default();
    DPose3::from_parts(DVec3::new(p.x, p.y, p.z), DQuat::from_xyzw(q.x, q.y, q.z, q.w))
}

fn json_pose(v: &serde_json::Value) -> Option<DPose3> {
    let p: Vec<f64> = v.get("position")?.as_array()?.iter().filter_map(|x| x.as_f64()).collect();
    let q: Vec<f64> = v.get("quaternion_xyzw")?.as_array()?.iter().filter_map(|x| x.as_f64()).collect();
    (p.len() == 3 && q.len() == 4)
        .then(|| DPose3::from_parts(DVec3::new(p[0], p[1], p[2]), DQuat::from_xyzw(q[0], q[1], q[2], q[3])))
}

#[derive(Default)]
struct PartialFrame {
    time: f64,
    rgb: HashMap<String, (u32, u32, Vec<u8>)>,
    depth: HashMap<String, Vec<f32>>,
    calibration: HashMap<String, foxglove::messages::CameraCalibration>,
    transforms: BTreeMap<String, DPose3>,
    state: Option<serde_json::Value>,
}

const CAMERA_ORDER: [&str; 4] = ["front", "left_shoulder", "right_shoulder", "wrist"];

/// Largest episode file read (1 GiB; a 25-keyframe demo with dense frames is about 10 MB).
pub const MAX_EPISODE_BYTES: u64 = 1 << 30;

/// Largest uncompressed chunk accepted (256 MiB; the writer's chunks are a few MiB).
pub const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Reads one episode file. Truncated or corrupted files give an error naming the file: the
/// file's CRCs are checked, so a flipped bit is found rather than trained on.
pub fn read_episode(path: &Path) -> Result<Episode, DemoError> {
    let bytes = crate::files::read_bounded(path, MAX_EPISODE_BYTES)
        .map_err(|e| DemoError::new(Some(path), format!("cannot read: {}", e.problem)))?;
    parse_episode(path, &bytes)
}

/// Parses the bytes of an episode file; `path` names it in errors.
pub fn parse_episode(path: &Path, bytes: &[u8]) -> Result<Episode, DemoError> {
    // The mcap crate reports malformed input as errors; a panic on some input it did not
    // foresee must still not take the caller down.
    match std::panic::catch_unwind(|| parse(path, bytes)) {
        Ok(r) => r,
        Err(_) => Err(bad(path, "the MCAP parser failed on this file")),
    }
}

fn parse(path: &Path, bytes: &[u8]) -> Result<Episode, DemoError> {
    if !bytes.ends_with(mcap::MAGIC) {
        return Err(bad(path, "the file does not end with the MCAP magic (truncated, or bytes appended)"));
    }
    let mut metadata = BTreeMap::new();
    let mut largest_record = bytes.len() as u64;
    for record in mcap::read::LinearReader::new(bytes).map_err(|e| bad(path, e))? {
        match record.map_err(|e| bad(path, e))? {
            mcap::records::Record::Metadata(m) if m.name == "episode" => metadata = m.metadata,
            // The decompressor allocates what the chunk header claims: a corrupted size would
            // abort the process, so it is bounded before any chunk is decompressed.
            mcap::records::Record::Chunk { header, .. } if header.uncompressed_size > MAX_CHUNK_BYTES => {
                return Err(bad(
                    path,
                    format!(
                        "a chunk claims {} bytes uncompressed, more than the {} MiB limit (corrupt header)",
                        header.uncompressed_size,
                        MAX_CHUNK_BYTES >> 20
                    ),
                ));
            }
            mcap::records::Record::Chunk { header, .. } => {
                largest_record = largest_record.max(header.uncompressed_size);
            }
            _ => {}
        }
    }
    if metadata.is_empty() {
        return Err(bad(path, "no episode metadata"));
    }
    let mut frames: BTreeMap<u64, PartialFrame> = BTreeMap::new();
    let mut clip: HashMap<String, (f64, f64)> = HashMap::new();
    let mut actions = Vec::new();
    for message in BoundedMessages::new(bytes, largest_record as usize) {
        let m = message.map_err(|e| bad(path, e))?;
        let topic = m.channel.topic.as_str();
        let frame = frames.entry(m.log_time).or_default();
        frame.time = m.log_time as f64 * 1e-9;
        let data: &[u8] = &m.data;
        if topic == TOPIC_TF {
            let tf =
                foxglove::messages::FrameTransforms::decode(data).map_err(|e| bad(path, format!("{topic}: {e}")))?;
            for t in &tf.transforms {
                frame.transforms.insert(t.child_frame_id.clone(), pose_of(t));
            }
        } else if topic == TOPIC_STATE {
            frame.state = Some(serde_json::from_slice(data).map_err(|e| bad(path, format!("{topic}: {e}")))?);
        } else if topic == TOPIC_ACTION {
            let a: ActionRecord = serde_json::from_slice(data).map_err(|e| bad(path, format!("{topic}: {e}")))?;
            actions.push(a);
        } else if let Some(rest) = topic.strip_prefix("/camera/") {
            let (camera, kind) = rest.split_once('/').ok_or_else(|| bad(path, format!("unexpected topic {topic}")))?;
            match kind {
                "image" | "depth" => {
                    let img =
                        foxglove::messages::RawImage::decode(data).map_err(|e| bad(path, format!("{topic}: {e}")))?;
                    let n = (img.width * img.height) as usize;
                    if kind == "image" {
                        if img.encoding != "rgb8" || img.data.len() != n * 3 {
                            return Err(bad(path, format!("{topic}: expected {n} rgb8 pixels")));
                        }
                        frame.rgb.insert(camera.to_string(), (img.width, img.height, img.data.to_vec()));
                    } else {
                        if img.encoding != "32FC1" || img.data.len() != n * 4 {
                            return Err(bad(path, format!("{topic}: expected {n} 32FC1 pixels")));
                        }
                        let d =
                            img.data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
                        let md = &m.channel.metadata;
                        let num = |k: &str| md.get(k).and_then(|v| v.parse::<f64>().ok());
                        if let (Some(n), Some(f)) = (num("near"), num("far")) {
                            clip.insert(camera.to_string(), (n, f));
                        }
                        frame.depth.insert(camera.to_string(), d);
                    }
                }
                "calibration" => {
                    let c = foxglove::messages::CameraCalibration::decode(data)
                        .map_err(|e| bad(path, format!("{topic}: {e}")))?;
                    frame.calibration.insert(camera.to_string(), c);
                }
                _ => return Err(bad(path, format!("unexpected topic {topic}"))),
            }
        }
    }
    let mut out = Vec::new();
    for (step, (_, f)) in frames.into_iter().enumerate() {
        let Some(state) = f.state else {
            // Action messages share their frame's time; a time with only those is not a frame.
            continue;
        };
        let mut images = Vec::new();
        for name in CAMERA_ORDER {
            let (Some((w, h, rgb)), Some(depth), Some(cal)) =
                (f.rgb.get(name), f.depth.get(name), f.calibration.get(name))
            else {
                continue;
            };
            if cal.k.len() != 9 {
                return Err(bad(path, format!("camera {name}: calibration K has {} entries", cal.k.len())));
            }
            let pose = *f
                .transforms
                .get(&camera_frame(name))
                .ok_or_else(|| bad(path, format!("no pose for camera {name}")))?;
            images.push(CameraImage {
                name: name.to_string(),
                width: *w,
                height: *h,
                rgb: rgb.clone(),
                depth: depth.clone(),
                intrinsics: Intrinsics { fx: cal.k[0], fy: cal.k[4], cx: cal.k[2], cy: cal.k[5] },
                pose,
                near: clip.get(name).map_or(0.01, |c| c.0),
                far: clip.get(name).map_or_else(|| depth.iter().copied().fold(0.0f32, f32::max) as f64, |c| c.1),
            });
        }
        let nums = |key: &str| -> Vec<f64> {
            state
                .get(key)
                .and_then(|v| v.as_array())
                .map(|a| a.iter().filter_map(|x| x.as_f64()).collect())
                .unwrap_or_default()
        };
        let observation = Observation {
            step: state.get("step").and_then(|v| v.as_u64()).map_or(step, |s| s as usize),
            time: f.time,
            images,
            tcp: state.get("tcp").and_then(json_pose).ok_or_else(|| bad(path, "robot state without a tool pose"))?,
            gripper_open: state.get("gripper_open").and_then(|v| v.as_bool()).unwrap_or(false),
            gripper_open_fraction: state.get("gripper_open_fraction").and_then(|v| v.as_f64()).unwrap_or(0.0),
            joint_positions: nums("position"),
            joint_velocities: nums("velocity"),
        };
        out.push(Frame {
            observation,
            ignore_collisions: state.get("ignore_collisions").and_then(|v| v.as_bool()).unwrap_or(false),
            transforms: f.transforms,
        });
    }
    actions.sort_by_key(|a: &ActionRecord| a.index);
    Ok(Episode { path: path.to_path_buf(), metadata, frames: out, actions })
}

/// The messages of an MCAP file in file order, with the CRCs of the chunks, of the data
/// section (which holds the episode metadata) and of the summary checked, and every record's
/// length bounded. mcap's `MessageStream` leaves the length of records inside chunks
/// unbounded, so one corrupted length in a compressed chunk makes it allocate whatever that
/// length claims and abort the process; here no record may be longer than the largest chunk.
struct BoundedMessages<'a> {
    reader: mcap::sans_io::MessageReader,
    rest: &'a [u8],
}

impl<'a> BoundedMessages<'a> {
    fn new(bytes: &'a [u8], record_limit: usize) -> Self {
        let options = mcap::sans_io::LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true)
            .with_record_length_limit(record_limit);
        Self { reader: mcap::sans_io::MessageReader::new_with_options(options), rest: bytes }
    }
}

impl Iterator for BoundedMessages<'_> {
    type Item = mcap::McapResult<mcap::Message<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(mcap::sans_io::MessageReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.rest.len());
                    self.reader.insert(n).copy_from_slice(&self.rest[..n]);
                    self.reader.notify_read(n);
                    self.rest = &self.rest[n..];
                }
                Ok(mcap::sans_io::MessageReadEvent::Message(m)) => return Some(Ok(m)),
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

/// What a caller expects of the demo files it reads: a file recorded for another task or
/// split is refused, not trained on.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expected {
    pub task: Option<String>,
    pub split: Option<Split>,
}

impl Expected {
    /// The episode's metadata against the expectation; an error names the file and both values.
    pub fn check(&self, episode: &Episode) -> Result<(), DemoError> {
        let path = episode.path.as_path();
        if let Some(task) = &self.task {
            match episode.task() {
                Some(t) if t == task => {}
                Some(t) => return Err(DemoError::new(Some(path), format!("recorded for task {t}, not {task}"))),
                None => return Err(DemoError::new(Some(path), "the episode metadata names no task")),
            }
        }
        if let Some(split) = self.split {
            match episode.metadata.get("split").map(String::as_str) {
                Some(s) if s == split.name() => {}
                Some(s) => {
                    return Err(DemoError::new(
                        Some(path),
                        format!("from the {s} split, not the {} split", split.name()),
                    ))
                }
                None => return Err(DemoError::new(Some(path), "the episode metadata names no split")),
            }
        }
        Ok(())
    }
}

/// Training samples from every `.mcap` file under a directory (recursively, in name order),
/// reading one file at a time. A file that cannot be read, or fails the expectation, yields
/// one error and the stream goes on with the next file, so a caller may skip it.
pub struct SampleStream {
    files: std::vec::IntoIter<PathBuf>,
    pending: std::vec::IntoIter<Sample>,
    expected: Expected,
    augmentation: DemoAugmentation,
}

impl SampleStream {
    pub fn open(dir: &Path) -> Result<Self, DemoError> {
        Self::open_expecting(dir, Expected::default())
    }

    pub fn open_expecting(dir: &Path, expected: Expected) -> Result<Self, DemoError> {
        let files = Self::files(dir)?;
        Ok(Self {
            files: files.into_iter(),
            pending: Vec::new().into_iter(),
            expected,
            augmentation: DemoAugmentation::default(),
        })
    }

    /// Samples every k-th dense frame too ([`Episode::samples_every`]); 0 keeps keyframes only.
    pub fn with_demo_augmentation(mut self, every: usize) -> Self {
        self.augmentation.every = every;
        self
    }

    /// The samples of `augmentation` ([`Episode::samples_with`]).
    pub fn with_augmentation(mut self, augmentation: DemoAugmentation) -> Self {
        self.augmentation = augmentation;
        self
    }

    pub fn files(dir: &Path) -> Result<Vec<PathBuf>, DemoError> {
        let mut files = Vec::new();
        collect(dir, &mut files).map_err(|e| DemoError::new(Some(dir), format!("cannot list: {e}")))?;
        files.sort();
        Ok(files)
    }
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            collect(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "mcap") {
            out.push(p);
        }
    }
    Ok(())
}

impl Iterator for SampleStream {
    type Item = Result<Sample, DemoError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(s) = self.pending.next() {
                return Some(Ok(s));
            }
            let file = self.files.next()?;
            match read_episode(&file).and_then(|ep| self.expected.check(&ep).map(|()| ep)) {
                Ok(ep) => self.pending = ep.samples_with(self.augmentation).into_iter(),
                Err(e) => return Some(Err(e)),
            }
        }
    }
}
