//! Training samples from recorded demos: voxelized scenes, in-hand crops, labels and the
//! self-supervised in-hand mask labels (policy.md (h)).

use crate::config::KeyframeTransporterConfig;
use crate::sampling::inhand_crop;
use crate::train::{TrainSample, Transporter};
use harness::demo::{DemoAugmentation, Expected, Sample, SampleStream, Split};
use harness::math::DPose3;
use harness::observation::Observation;
use harness::pointcloud::PointCloud;
use harness::voxel::{VoxelGrid, CH_OCCUPANCY, SCENE_MAX, SCENE_MIN};
use std::path::{Path, PathBuf};

/// The scene grid of an observation: its four views fused and voxelized over PerAct's bounds.
pub fn scene_grid(obs: &Observation, res: usize) -> VoxelGrid {
    VoxelGrid::from_points(&PointCloud::fuse(&obs.images), res, SCENE_MIN, SCENE_MAX)
}

/// The channels of a grid the networks read (`in_channels`, the first ones: channels are the
/// outer axis of a grid's data).
pub fn input_channels(config: &KeyframeTransporterConfig, mut data: Vec<f32>, res: usize) -> Vec<f32> {
    data.truncate(config.in_channels * res * res * res);
    data
}

/// The scene grid's input channels, as the key network reads them.
pub fn scene_input(config: &KeyframeTransporterConfig, grid: VoxelGrid) -> Vec<f32> {
    input_channels(config, grid.data, config.scene_res)
}

/// The in-hand crop of a scene grid at the tool pose, in the networks' input channels.
pub fn crop_at(config: &KeyframeTransporterConfig, grid: &VoxelGrid, tool: &DPose3) -> Vec<f32> {
    let crop = inhand_crop(grid, tool, config.crop_res, config.cell(config.levels - 1));
    input_channels(config, crop, config.crop_res)
}

/// Episode length of RLBench's protocol, which the time input is scaled by.
pub const EPISODE_LENGTH: usize = 25;

/// The key network's proprio inputs of an observation: the gripper's open state (1 open, -1
/// closed) and the time, RLBench's baselines' 1 - i / (25 - 1) mapped to [-1, 1] for step i
/// (actions taken so far), held at -1 past the 25th step.
pub fn proprio(obs: &Observation) -> [f32; 2] {
    let open = if obs.gripper_open { 1.0 } else { -1.0 };
    let remaining = 1.0 - obs.step as f32 / (EPISODE_LENGTH - 1) as f32;
    [open, (2.0 * remaining - 1.0).max(-1.0)]
}

/// Mask labels over the crop: 1 where the crop is occupied at both t and t+1 (it moved with
/// the gripper), 0 where the world point under a crop cell is occupied at both times (static
/// scene), -1 where both hold (a flat table under a gripper moving along it is occupied in
/// either frame: ambiguous) or neither does (unknown).
pub fn mask_labels(
    config: &KeyframeTransporterConfig,
    now: (&VoxelGrid, &DPose3),
    next: (&VoxelGrid, &DPose3),
) -> Vec<i8> {
    let q = config.crop_res;
    let n = q * q * q;
    let crop_now = crop_at(config, now.0, now.1);
    let crop_next = crop_at(config, next.0, next.1);
    // The world under today's crop, seen tomorrow: tomorrow's grid sampled at today's pose.
    let world_next = crop_at(config, next.0, now.1);
    let occ = |v: &[f32], i: usize| v[CH_OCCUPANCY * n + i] > 0.5;
    (0..n)
        .map(|i| {
            let moved = occ(&crop_now, i) && occ(&crop_next, i);
            let stayed = occ(&crop_now, i) && occ(&world_next, i);
            match (moved, stayed) {
                (true, false) => 1,
                (false, true) => 0,
                _ => -1,
            }
        })
        .collect()
}

/// The folder of `task`'s demos under `demos` (`demos/TASK` where it exists, else `demos`
/// itself) and its samples as a stream that refuses files of another task or split.
pub fn task_demo_stream(demos: &Path, task: &str, split: Split) -> Result<(PathBuf, SampleStream), String> {
    let dir = if demos.join(task).is_dir() { demos.join(task) } else { demos.to_path_buf() };
    let expected = Expected { task: Some(task.to_string()), split: Some(split) };
    let stream = SampleStream::open_expecting(&dir, expected).map_err(|e| e.to_string())?;
    Ok((dir, stream))
}

/// One task's training samples, read from a folder of demo files.
pub struct DemoSamples {
    pub samples: Vec<TrainSample>,
    /// The folder read: `DEMOS/TASK` where it exists, else `DEMOS` itself.
    pub dir: PathBuf,
    /// Keyframes whose pose lies outside the scene bounds: no label, so no sample.
    pub outside: usize,
    /// How many files could not be read and were skipped (only when bad files are skipped).
    pub skipped: usize,
}

/// The samples of `task`'s demos of `split` under `demos` (or `demos/TASK`), with the dense
/// frames `augmentation` adds (PerAct's demo augmentation). A file that cannot be
/// read is the error, unless `skip_bad`: then `on_skip` hears why as soon as it is skipped (so
/// the reasons are known even when no file can be read). No sample at all is an error too.
pub fn load_demo_samples(
    t: &Transporter,
    demos: &Path,
    task: &str,
    split: Split,
    skip_bad: bool,
    augmentation: DemoAugmentation,
    on_skip: &mut dyn FnMut(&str),
) -> Result<DemoSamples, String> {
    let (dir, stream) = task_demo_stream(demos, task, split)?;
    let (mut samples, mut outside, mut skipped) = (Vec::new(), 0, 0);
    for s in stream.with_augmentation(augmentation) {
        match s {
            Ok(s) => match from_demo(t, &s) {
                Some(x) => samples.push(x),
                None => outside += 1,
            },
            Err(e) if skip_bad => {
                on_skip(&e.to_string());
                skipped += 1;
            }
            Err(e) => return Err(format!("{e}\n(pass --skip-bad to train on the other files)")),
        }
    }
    if samples.is_empty() {
        return Err(format!(
            "{}: no {} samples (record demos with kt demos --task {task} --split {} --out ...)",
            dir.display(),
            split.name(),
            split.name()
        ));
    }
    Ok(DemoSamples { samples, dir, outside, skipped })
}

/// A training sample from a recorded keyframe transition, or `None` if the keyframe pose
/// lies outside the scene bounds.
pub fn from_demo(t: &Transporter, s: &Sample) -> Option<TrainSample> {
    let cfg = &t.config.model;
    let scene = scene_grid(&s.observation, cfg.scene_res);
    let next = scene_grid(&s.next_observation, cfg.scene_res);
    let crop = crop_at(cfg, &scene, &s.observation.tcp);
    let min = SCENE_MIN.map(|v| v as f64);
    let label = t.label_for(&s.reached_pose, min, s.action.gripper_open > 0.5, s.action.ignore_collisions)?;
    let mask = cfg.use_mask.then(|| mask_labels(cfg, (&scene, &s.observation.tcp), (&next, &s.next_observation.tcp)));
    Some(TrainSample {
        scene: scene_input(cfg, scene),
        crop,
        proprio: proprio(&s.observation),
        label,
        action: s.reached_pose,
        mask_labels: mask,
        keyframe: s.keyframe_start,
    })
}
