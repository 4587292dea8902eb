//! Running a scripted demo while recording dense frames, and writing it as MCAP.

use super::*;
use crate::camera::{rlbench_cameras, CameraSpec};
use crate::env::{rollout, Env, EnvConfig, Failure, Rollout, RolloutHooks, StepHooks, StepResult};
use crate::eval::ScriptedPolicy;
use crate::execute::Outcome;
use crate::math::DPose3;
use crate::observation::{capture, object_poses, Observation};
use crate::render::Renderer;
use crate::task::{DemoStep, Task};
use crate::world::World;
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::Arc;

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DemoConfig {
    /// Camera images are `image_size` x `image_size`.
    pub image_size: u32,
    /// A dense frame every this many physics steps while the arm moves (24 = 10 Hz at 240 Hz).
    pub dense_every: usize,
}

impl Default for DemoConfig {
    fn default() -> Self {
        Self { image_size: 128, dense_every: 24 }
    }
}

/// Everything recorded at one instant: the observation and the privileged extras.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    pub observation: Observation,
    pub joint_names: Vec<String>,
    /// The ignore-collisions flag of the keyframe being travelled to (PerAct's label source).
    pub ignore_collisions: bool,
    /// World poses of robot links (by link name) and objects (`obj/<name>`).
    pub transforms: Vec<(String, DPose3)>,
}

/// A keyframe as commanded, with the index of the frame recorded when it ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActionRecord {
    pub index: usize,
    pub name: String,
    pub position: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
    pub gripper_open: f64,
    pub ignore_collisions: bool,
    pub motion: String,
    pub outcome: String,
    pub frame: usize,
}

pub struct RecordedEpisode {
    pub task: String,
    pub seed: u64,
    pub variation: usize,
    pub descriptions: Vec<String>,
    pub split: Split,
    pub success: bool,
    pub failure: Option<String>,
    pub frames: Vec<FrameRecord>,
    pub actions: Vec<ActionRecord>,
    pub config: DemoConfig,
    /// The adapter that drew the images (`Renderer::adapter_name`): different rasterisers
    /// (lavapipe, llvmpipe through GL, a GPU) give slightly different pixels, so a demo names
    /// its own.
    pub renderer: String,
}

fn frame_record(
    world: &World,
    renderer: &mut Renderer,
    cameras: &[CameraSpec],
    step: usize,
    ignore: bool,
) -> Result<FrameRecord, crate::render::RenderError> {
    let observation = capture(world, Some(renderer), cameras, step)?;
    let robot = &world.robot;
    let mut transforms: Vec<(String, DPose3)> =
        robot.model.links.iter().zip(world.link_poses()).map(|(l, p)| (l.name.clone(), p)).collect();
    transforms.extend(object_poses(world).into_iter().map(|(n, p)| (format!("obj/{n}"), p)));
    Ok(FrameRecord {
        observation,
        joint_names: robot.arm.chain.active.iter().map(|&j| robot.model.joints[j].name.clone()).collect(),
        ignore_collisions: ignore,
        transforms,
    })
}

/// The recorder's view of an episode run by [`rollout`]: dense frames while the arm moves, one
/// frame after each keyframe.
struct Recorder<'a> {
    renderer: &'a mut Renderer,
    cameras: Vec<CameraSpec>,
    script: Vec<DemoStep>,
    dense_every: usize,
    arm_steps: usize,
    step: usize,
    frames: Vec<FrameRecord>,
    actions: Vec<ActionRecord>,
    error: Option<crate::render::RenderError>,
}

impl Recorder<'_> {
    fn ignore_of(&self, k: usize) -> bool {
        self.script.get(k).is_some_and(|s| s.keyframe.ignore_collisions)
    }

    fn record(&mut self, world: &World, ignore: bool) {
        if self.error.is_some() {
            return;
        }
        match frame_record(world, self.renderer, &self.cameras, self.step, ignore) {
            Ok(f) => self.frames.push(f),
            Err(e) => self.error = Some(e),
        }
    }
}

impl StepHooks for Recorder<'_> {
    fn arm_step(&mut self, world: &World) {
        self.arm_steps += 1;
        // Dense frames only while the arm moves faster than PerAct's stop threshold: a frame
        // a few steps before the end, already "stopped", would be found as a keyframe too.
        let moving = world.arm_qdot().iter().any(|v| v.abs() > super::keyframes::STOPPED_VELOCITY);
        if self.arm_steps % self.dense_every == 0 && moving {
            let ignore = self.ignore_of(self.step);
            self.record(world, ignore);
        }
    }
}

impl RolloutHooks for Recorder<'_> {
    fn reset(&mut self, env: &Env, _: &Observation) {
        if let Some(e) = env.episode() {
            self.script = e.demo.clone();
        }
        if let Some(w) = env.world() {
            let ignore = self.ignore_of(0);
            self.record(w, ignore);
        }
    }

    fn step(&mut self, env: &Env, keyframe: &crate::execute::Keyframe, result: &StepResult) {
        let i = self.step;
        self.step += 1;
        if let Some(w) = env.world() {
            // An arm stopped at success right after a dense frame, with no gripper action, is
            // still at that frame's instant: the keyframe's frame replaces it (frames are keyed
            // by time in the file).
            if self.frames.last().is_some_and(|f| f.observation.time == w.time()) {
                self.frames.pop();
            }
            let ignore = self.ignore_of(self.step);
            self.record(w, ignore);
        }
        let q = keyframe.pose.rotation.normalize();
        let outcome = result.info.report.as_ref().map_or(Outcome::Reached, |r| r.outcome);
        self.actions.push(ActionRecord {
            index: i,
            name: self.script.get(i).map_or_else(|| format!("keyframe {i}"), |s| s.name.clone()),
            position: keyframe.pose.translation.to_array(),
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            gripper_open: keyframe.gripper_open,
            ignore_collisions: keyframe.ignore_collisions,
            motion: serde_json::to_value(keyframe.motion)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            outcome: outcome.name().to_string(),
            frame: self.frames.len().saturating_sub(1),
        });
    }
}

/// Plays the task's scripted demonstration to its end, as RLBench's demo generation does
/// (`Scene.get_demo`): every waypoint's path is run whole, success only sets the reward, and the
/// demo succeeds if the task's checks hold after the last keyframe. The environment must have
/// `stop_at_success` off. A scene that cannot be built is reported as `infeasible_scene`.
pub fn play_script(env: &mut Env, seed: u64, variation: usize, hooks: &mut dyn RolloutHooks) -> Rollout {
    debug_assert!(!env.config().stop_at_success, "a demo plays its whole script");
    let mut script = ScriptedPolicy::default();
    let mut run = rollout(env, &mut script, seed, variation, hooks);
    if run.info.failure == Some(Failure::PolicyError) && script.finished() {
        // Running out of script is how a demo ends, not a failure.
        run.info.failure = None;
        run.info.detail.clear();
        run.success = run.steps.last().is_some_and(|s| s.success);
        if !run.success {
            run.info.failure = Some(Failure::StepLimit);
            run.info.detail = format!("the task's checks do not hold after the script's {} keyframes", run.steps.len());
        }
    }
    run
}

/// Plays the scripted demo of `task` (variation `variation`) for `seed` in an [`Env`] to its
/// end, as RLBench's demo generation does ([`play_script`]), and records it: one frame before
/// the first motion, a frame every `dense_every` physics steps while the arm moves (faster than
/// the keyframe heuristic's stop threshold), and one frame after each keyframe (after its
/// gripper action; gripper motion itself is not recorded, as in RLBench).
pub fn record_episode(
    task: Arc<dyn Task>,
    seed: u64,
    variation: usize,
    split: Split,
    config: &DemoConfig,
    renderer: &mut Renderer,
) -> Result<RecordedEpisode, DemoError> {
    let name = task.name().to_string();
    let adapter = renderer.adapter_name();
    let mut env = Env::new(
        task,
        EnvConfig { render: false, image_size: config.image_size, stop_at_success: false, ..Default::default() },
    );
    let mut recorder = Recorder {
        renderer,
        cameras: rlbench_cameras(config.image_size, config.image_size),
        script: Vec::new(),
        dense_every: config.dense_every.max(1),
        arm_steps: 0,
        step: 0,
        frames: Vec::new(),
        actions: Vec::new(),
        error: None,
    };
    let run = play_script(&mut env, seed, variation, &mut recorder);
    if let Some(e) = recorder.error {
        return Err(DemoError::new(None, e.to_string()));
    }
    let info = &run.info;
    if info.failure == Some(Failure::InfeasibleScene) {
        return Err(DemoError::new(None, info.detail.clone()));
    }
    let failure = (!run.success).then(|| match info.failure {
        Some(f) if f != Failure::StepLimit && f != Failure::PolicyError => format!(
            "keyframe {} ({}): {f} {}",
            recorder.actions.len(),
            recorder.actions.last().map_or("", |a| a.name.as_str()),
            info.detail
        ),
        _ => format!("the task's checks do not hold at the end of the script:\n{}", info.evaluation),
    });
    Ok(RecordedEpisode {
        task: name,
        seed,
        variation,
        descriptions: info.descriptions.clone(),
        split,
        success: run.success,
        failure,
        frames: recorder.frames,
        actions: recorder.actions,
        config: config.clone(),
        renderer: adapter,
    })
}

/// Writes an episode as MCAP (zstd chunks) to `path`, under a temporary name renamed when
/// complete, so an interrupted write leaves nothing behind.
pub fn write_mcap(ep: &RecordedEpisode, git_commit: &str, path: &Path) -> std::io::Result<u64> {
    let tmp = path.with_extension("mcap.partial");
    let result = (|| {
        let file = BufWriter::new(std::fs::File::create(&tmp)?);
        let size = write_to(ep, git_commit, file).map_err(std::io::Error::other)?;
        Ok::<u64, std::io::Error>(size)
    })();
    match result {
        Ok(size) => {
            std::fs::rename(&tmp, path)?;
            Ok(size)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

fn stamp(t: f64) -> foxglove::messages::Timestamp {
    let ns = (t * 1e9).round() as u64;
    foxglove::messages::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn encode<M: foxglove::Encode>(m: &M) -> Vec<u8> {
    let mut buf = Vec::with_capacity(m.encoded_len().unwrap_or(1024));
    m.encode(&mut buf).expect("a Vec grows as needed");
    buf
}

const STATE_SCHEMA: &str = r#"{"type":"object","properties":{"joint_names":{"type":"array","items":{"type":"string"}},"position":{"type":"array","items":{"type":"number"}},"velocity":{"type":"array","items":{"type":"number"}},"gripper_open_fraction":{"type":"number"},"gripper_open":{"type":"boolean"},"tcp":{"type":"object"},"ignore_collisions":{"type":"boolean"},"frame":{"type":"integer"},"step":{"type":"integer"}}}"#;
const ACTION_SCHEMA: &str = r#"{"type":"object","properties":{"index":{"type":"integer"},"name":{"type":"string"},"position":{"type":"array","items":{"type":"number"}},"quaternion_xyzw":{"type":"array","items":{"type":"number"}},"gripper_open":{"type":"number"},"ignore_collisions":{"type":"boolean"},"motion":{"type":"string"},"outcome":{"type":"string"},"frame":{"type":"integer"}}}"#;

fn write_to<W: Write + Seek>(ep: &RecordedEpisode, git_commit: &str, w: W) -> Result<u64, mcap::McapError> {
    let mut out = mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).profile("").create(w)?;
    let schema_id = |out: &mut mcap::Writer<W>, s: Option<foxglove::Schema>| -> Result<u16, mcap::McapError> {
        let s = s.expect("foxglove schemas are known");
        out.add_schema(&s.name, &s.encoding, &s.data)
    };
    let raw = schema_id(&mut out, <foxglove::messages::RawImage as foxglove::Encode>::get_schema())?;
    let calib = schema_id(&mut out, <foxglove::messages::CameraCalibration as foxglove::Encode>::get_schema())?;
    let tf = schema_id(&mut out, <foxglove::messages::FrameTransforms as foxglove::Encode>::get_schema())?;
    let state_schema = out.add_schema("kt.RobotState", "jsonschema", STATE_SCHEMA.as_bytes())?;
    let action_schema = out.add_schema("kt.KeyframeAction", "jsonschema", ACTION_SCHEMA.as_bytes())?;
    let none = BTreeMap::new();
    let cameras: Vec<(String, f64, f64)> = ep
        .frames
        .first()
        .map(|f| f.observation.images.iter().map(|i| (i.name.clone(), i.near, i.far)).collect())
        .unwrap_or_default();
    let mut cam_channels = Vec::new();
    for (c, near, far) in &cameras {
        // Clip planes travel with the depth channel: a depth of `far` means nothing was hit.
        let clip: BTreeMap<String, String> =
            [("near".to_string(), near.to_string()), ("far".to_string(), far.to_string())].into();
        cam_channels.push((
            out.add_channel(raw, &image_topic(c), "protobuf", &none)?,
            out.add_channel(raw, &depth_topic(c), "protobuf", &clip)?,
            out.add_channel(calib, &calibration_topic(c), "protobuf", &none)?,
        ));
    }
    let tf_ch = out.add_channel(tf, TOPIC_TF, "protobuf", &none)?;
    let state_ch = out.add_channel(state_schema, TOPIC_STATE, "json", &none)?;
    let action_ch = out.add_channel(action_schema, TOPIC_ACTION, "json", &none)?;
    let mut seq = 0u32;
    let mut put = |out: &mut mcap::Writer<W>, channel: u16, t: f64, data: &[u8]| -> Result<(), mcap::McapError> {
        seq += 1;
        let ns = (t * 1e9).round() as u64;
        out.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id: channel, sequence: seq, log_time: ns, publish_time: ns },
            data,
        )
    };
    for (fi, frame) in ep.frames.iter().enumerate() {
        let f = &frame.observation;
        let ts = Some(stamp(f.time));
        for (img, (img_ch, depth_ch, cal_ch)) in f.images.iter().zip(&cam_channels) {
            let frame_id = camera_frame(&img.name);
            let rgb = foxglove::messages::RawImage {
                timestamp: ts,
                frame_id: frame_id.clone(),
                width: img.width,
                height: img.height,
                encoding: "rgb8".into(),
                step: img.width * 3,
                data: img.rgb.clone().into(),
            };
            put(&mut out, *img_ch, f.time, &encode(&rgb))?;
            let depth_bytes: Vec<u8> = img.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
            let depth = foxglove::messages::RawImage {
                timestamp: ts,
                frame_id: frame_id.clone(),
                width: img.width,
                height: img.height,
                encoding: "32FC1".into(),
                step: img.width * 4,
                data: depth_bytes.into(),
            };
            put(&mut out, *depth_ch, f.time, &encode(&depth))?;
            let k = img.intrinsics;
            let cal = foxglove::messages::CameraCalibration {
                timestamp: ts,
                frame_id,
                width: img.width,
                height: img.height,
                distortion_model: "plumb_bob".into(),
                d: vec![0.0; 5],
                k: vec![k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
                r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                p: vec![k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            };
            put(&mut out, *cal_ch, f.time, &encode(&cal))?;
        }
        let transform = |child: String, p: &DPose3| foxglove::messages::FrameTransform {
            timestamp: ts,
            parent_frame_id: "world".into(),
            child_frame_id: child,
            translation: Some(foxglove::messages::Vector3 {
                x: p.translation.x,
                y: p.translation.y,
                z: p.translation.z,
            }),
            rotation: Some(foxglove::messages::Quaternion {
                x: p.rotation.x,
                y: p.rotation.y,
                z: p.rotation.z,
                w: p.rotation.w,
            }),
        };
        let mut transforms: Vec<_> = frame.transforms.iter().map(|(n, p)| transform(n.clone(), p)).collect();
        for img in &f.images {
            transforms.push(transform(camera_frame(&img.name), &img.pose));
        }
        put(&mut out, tf_ch, f.time, &encode(&foxglove::messages::FrameTransforms { transforms }))?;
        let state = serde_json::json!({
            "frame": fi,
            "step": f.step,
            "joint_names": frame.joint_names,
            "position": f.joint_positions,
            "velocity": f.joint_velocities,
            "gripper_open_fraction": f.gripper_open_fraction,
            "gripper_open": f.gripper_open,
            "tcp": crate::math::pose_json(&f.tcp),
            "ignore_collisions": frame.ignore_collisions,
        });
        put(&mut out, state_ch, f.time, state.to_string().as_bytes())?;
    }
    for a in &ep.actions {
        let t = ep.frames.get(a.frame).map_or(0.0, |f| f.observation.time);
        put(&mut out, action_ch, t, serde_json::to_string(a).expect("serializable").as_bytes())?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("task".to_string(), ep.task.clone());
    meta.insert("seed".to_string(), ep.seed.to_string());
    meta.insert("split".to_string(), ep.split.name().to_string());
    meta.insert("variation".to_string(), ep.variation.to_string());
    meta.insert("descriptions".to_string(), serde_json::to_string(&ep.descriptions).expect("serializable"));
    meta.insert("success".to_string(), ep.success.to_string());
    meta.insert("config".to_string(), serde_json::to_string(&ep.config).expect("serializable"));
    meta.insert("git_commit".to_string(), git_commit.to_string());
    meta.insert("renderer".to_string(), ep.renderer.clone());
    meta.insert("frames".to_string(), ep.frames.len().to_string());
    meta.insert("keyframes".to_string(), ep.actions.len().to_string());
    out.write_metadata(&mcap::records::Metadata { name: "episode".into(), metadata: meta })?;
    out.finish()?;
    let mut inner = out.into_inner();
    inner.flush().map_err(mcap::McapError::Io)?;
    Ok(inner.stream_position().map_err(mcap::McapError::Io)?)
}
