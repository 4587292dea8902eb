//! Running a scripted demo while recording dense frames, and writing it as MCAP.

use super::*;
use crate::camera::{rlbench_cameras, CameraSpec};
use crate::math::DPose3;
use crate::render::{CameraImage, Renderer};
use crate::task::{instantiate, Task, MAX_KEYFRAMES};
use crate::world::World;
use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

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

/// Everything observed at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    pub time: f64,
    pub images: Vec<CameraImage>,
    pub joint_names: Vec<String>,
    pub q: Vec<f64>,
    pub qdot: Vec<f64>,
    pub gripper_open_fraction: f64,
    pub tcp: DPose3,
    /// The ignore-collisions flag of the keyframe being travelled to (PerAct's label source).
    pub ignore_collisions: bool,
    /// World poses of robot links (by link name) and objects (`obj/<name>`).
    pub transforms: Vec<(String, DPose3)>,
}

/// A scripted keyframe as commanded, with the index of the frame recorded when it ended.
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
    pub split: Split,
    pub success: bool,
    pub failure: Option<String>,
    pub frames: Vec<FrameRecord>,
    pub actions: Vec<ActionRecord>,
    pub config: DemoConfig,
}

fn capture(
    world: &World,
    renderer: Option<&mut Renderer>,
    cameras: &[CameraSpec],
    ignore: bool,
) -> Result<FrameRecord, crate::render::RenderError> {
    let images = match renderer {
        Some(r) => r.render(world, cameras)?,
        None => Vec::new(),
    };
    let robot = &world.robot;
    let links = world.link_poses();
    let mut transforms: Vec<(String, DPose3)> =
        robot.model.links.iter().zip(&links).map(|(l, p)| (l.name.clone(), *p)).collect();
    for (i, o) in world.objects.iter().enumerate() {
        transforms.push((format!("obj/{}", o.name), world.object_pose(i)));
    }
    Ok(FrameRecord {
        time: world.time(),
        images,
        joint_names: robot.arm.chain.active.iter().map(|&j| robot.model.joints[j].name.clone()).collect(),
        q: world.arm_q().to_vec(),
        qdot: world.arm_qdot().to_vec(),
        gripper_open_fraction: world.gripper_open_fraction(),
        tcp: world.tcp_pose(),
        ignore_collisions: ignore,
        transforms,
    })
}

/// What a policy observes now: the four cameras rendered, the robot's state.
/// Without a renderer the observation carries no images (for policies that read only the
/// robot's state, like the scripted oracle).
pub fn observe(
    world: &World,
    renderer: Option<&mut Renderer>,
    cameras: &[CameraSpec],
) -> Result<Observation, DemoError> {
    let f = capture(world, renderer, cameras, false).map_err(|e| DemoError::new(None, e.to_string()))?;
    let mut transforms: std::collections::BTreeMap<String, DPose3> = f.transforms.into_iter().collect();
    for img in &f.images {
        transforms.insert(camera_frame(&img.name), img.pose);
    }
    Ok(Observation {
        time: f.time,
        images: f.images,
        tcp: f.tcp,
        gripper_open: f.gripper_open_fraction > 0.95,
        gripper_open_fraction: f.gripper_open_fraction,
        joint_positions: f.q,
        joint_velocities: f.qdot,
        ignore_collisions: false,
        transforms,
    })
}

/// Runs the scripted demo of `task` for `seed` to its end and records it: one frame before the
/// first motion, a frame every `dense_every` steps while the arm moves (faster than the
/// keyframe heuristic's stop threshold), and one frame after each
/// keyframe (after its gripper action; gripper motion itself is not recorded, as in RLBench).
/// Success means the task's checks held at some physics step.
pub fn record_episode(
    task: &dyn Task,
    seed: u64,
    split: Split,
    config: &DemoConfig,
    renderer: &mut Renderer,
) -> Result<RecordedEpisode, DemoError> {
    let mut inst = instantiate(task, seed).map_err(|e| DemoError::new(None, e.to_string()))?;
    let cameras = rlbench_cameras(config.image_size, config.image_size);
    let steps: Vec<(String, crate::execute::Keyframe)> =
        inst.demo.iter().map(|s| (s.name.clone(), s.keyframe.clone())).collect();
    let ignore_of = |k: usize| steps.get(k).is_some_and(|(_, kf)| kf.ignore_collisions);
    let dense_every = config.dense_every.max(1);
    let render_err = |e: crate::render::RenderError| DemoError::new(None, e.to_string());
    let mut frames = vec![capture(&inst.world, Some(&mut *renderer), &cameras, ignore_of(0)).map_err(render_err)?];
    let mut render_failure = None;
    let mut actions = Vec::new();
    let mut reached = inst.evaluate().success;
    let mut failure = None;
    for (i, (name, kf)) in steps.iter().enumerate().take(MAX_KEYFRAMES) {
        let crate::task::TaskInstance { world, checks, .. } = &mut inst;
        let mut step = 0usize;
        let report = world.execute_keyframe(kf, &mut |w| {
            step += 1;
            // Dense frames only while the arm moves faster than PerAct's stop threshold: a frame
            // a few steps before the end, already "stopped", would be found as a keyframe too.
            let moving = w.arm_qdot().iter().any(|v| v.abs() > super::keyframes::STOPPED_VELOCITY);
            if step % dense_every == 0 && moving && render_failure.is_none() {
                match capture(w, Some(&mut *renderer), &cameras, ignore_of(i)) {
                    Ok(f) => frames.push(f),
                    Err(e) => render_failure = Some(e),
                }
            }
            reached |= crate::conditions::evaluate(checks, w).success;
            crate::execute::StepControl::Continue
        });
        if let Some(e) = render_failure.take() {
            return Err(render_err(e));
        }
        frames.push(capture(world, Some(&mut *renderer), &cameras, ignore_of(i + 1)).map_err(render_err)?);
        reached |= crate::conditions::evaluate(checks, world).success;
        let q = kf.pose.rotation.normalize();
        actions.push(ActionRecord {
            index: i,
            name: name.clone(),
            position: kf.pose.translation.to_array(),
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            gripper_open: kf.gripper_open,
            ignore_collisions: kf.ignore_collisions,
            motion: format!("{:?}", kf.motion).to_lowercase(),
            outcome: format!("{:?}", report.outcome),
            frame: frames.len() - 1,
        });
        if report.outcome.is_failure() {
            failure = Some(format!("keyframe {} ({name}): {:?} {}", i + 1, report.outcome, report.detail));
            break;
        }
    }
    if !reached && failure.is_none() {
        failure = Some(format!("the task's checks never held:\n{}", inst.evaluate()));
    }
    Ok(RecordedEpisode {
        task: task.name().to_string(),
        seed,
        split,
        success: reached,
        failure,
        frames,
        actions,
        config: config.clone(),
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

const STATE_SCHEMA: &str = r#"{"type":"object","properties":{"joint_names":{"type":"array","items":{"type":"string"}},"position":{"type":"array","items":{"type":"number"}},"velocity":{"type":"array","items":{"type":"number"}},"gripper_open_fraction":{"type":"number"},"gripper_open":{"type":"boolean"},"tcp":{"type":"object"},"ignore_collisions":{"type":"boolean"},"frame":{"type":"integer"}}}"#;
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
        .map(|f| f.images.iter().map(|i| (i.name.clone(), i.near, i.far)).collect())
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
    for (fi, f) in ep.frames.iter().enumerate() {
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
        let mut transforms: Vec<_> = f.transforms.iter().map(|(n, p)| transform(n.clone(), p)).collect();
        for img in &f.images {
            transforms.push(transform(camera_frame(&img.name), &img.pose));
        }
        put(&mut out, tf_ch, f.time, &encode(&foxglove::messages::FrameTransforms { transforms }))?;
        let state = serde_json::json!({
            "frame": fi,
            "joint_names": f.joint_names,
            "position": f.q,
            "velocity": f.qdot,
            "gripper_open_fraction": f.gripper_open_fraction,
            "gripper_open": f.gripper_open_fraction > 0.95,
            "tcp": crate::math::pose_json(&f.tcp),
            "ignore_collisions": f.ignore_collisions,
        });
        put(&mut out, state_ch, f.time, state.to_string().as_bytes())?;
    }
    for a in &ep.actions {
        let t = ep.frames.get(a.frame).map_or(0.0, |f| f.time);
        put(&mut out, action_ch, t, serde_json::to_string(a).expect("serializable").as_bytes())?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("task".to_string(), ep.task.clone());
    meta.insert("seed".to_string(), ep.seed.to_string());
    meta.insert("split".to_string(), ep.split.name().to_string());
    meta.insert("variation".to_string(), "0".to_string());
    meta.insert("success".to_string(), ep.success.to_string());
    meta.insert("config".to_string(), serde_json::to_string(&ep.config).expect("serializable"));
    meta.insert("git_commit".to_string(), git_commit.to_string());
    meta.insert("frames".to_string(), ep.frames.len().to_string());
    meta.insert("keyframes".to_string(), ep.actions.len().to_string());
    out.write_metadata(&mcap::records::Metadata { name: "episode".into(), metadata: meta })?;
    out.finish()?;
    let mut inner = out.into_inner();
    inner.flush().map_err(mcap::McapError::Io)?;
    Ok(inner.stream_position().map_err(mcap::McapError::Io)?)
}
