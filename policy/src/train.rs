//! Training and inference: the loss, Adam steps, checkpoints, and synthetic problems.

use crate::config::{KeyframeTransporterConfig, TrainingConfig};
use crate::model::{Choice, Geometry, KeyframeTransporter, Label, Output};
use crate::sampling::inhand_crop;
use crate::so3_grid::Quat;
use burn::config::Config;
use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor, TensorData};
use harness::demo::DemoAugmentation;
use harness::math::{DPose3, DQuat, DVec3};
use harness::voxel::{VoxelGrid, CH_OCCUPANCY, CH_RGB};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// One training example: the scene grid, the in-hand crop, the label, and (optionally) the
/// self-supervised mask labels over the crop (1 moves with the gripper, 0 static, -1 unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSample {
    /// The scene grid's `in_channels` channels.
    pub scene: Vec<f32>,
    /// The in-hand crop's `in_channels` channels.
    pub crop: Vec<f32>,
    /// Gripper open state and time ([`crate::data::proprio`]); read with the config's `proprio`.
    pub proprio: [f32; 2],
    pub label: Label,
    /// The target tool pose in the scene grid's frame (world for demos), which `label`
    /// discretizes; augmentation moves it.
    pub action: DPose3,
    pub mask_labels: Option<Vec<i8>>,
    /// Whether the observation is the one its keyframe starts from (not a dense frame of
    /// PerAct's demo augmentation); `keyframe_share` draws these more often.
    pub keyframe: bool,
}

/// What inference chose: the cell and rotation at every level, then open and ignore-collisions.
pub type Prediction = (Vec<Choice>, bool, bool);

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepStats {
    pub step: usize,
    pub loss: f64,
    /// Teacher-forced accuracy per level, then of the open and collide heads.
    pub level_accuracy: Vec<f64>,
    pub open_accuracy: f64,
    pub collide_accuracy: f64,
}

/// Statistics on held-out samples (`Transporter::evaluate`): mean loss, and accuracies per
/// level (exact, and within one cell and one rotation spacing) and of the two heads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HeldOut {
    pub samples: usize,
    pub loss: f64,
    pub level_exact: Vec<f64>,
    pub level_near: Vec<f64>,
    pub open_accuracy: f64,
    pub collide_accuracy: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointError(pub String);

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckpointError {}

/// The model with everything needed to train it and run it.
pub struct Transporter {
    pub config: TrainingConfig,
    pub geometry: Geometry,
    pub model: KeyframeTransporter,
    pub optimizer: ModuleOptimizer,
    /// Adam steps taken so far.
    pub step: usize,
    /// The seed of the weights and of every step's batch, kept so a resumed run goes on with
    /// the same streams.
    pub seed: u64,
    /// The task whose demos trained it; evaluation on another task is refused.
    pub task: Option<String>,
    /// Which dense demo frames the run trained on besides the keyframes, so that a resumed
    /// run that would train on other samples is refused. `None`: not recorded (a fresh model,
    /// or a checkpoint written before it was).
    pub demo_augmentation: Option<DemoAugmentation>,
    pub device: Device,
}

/// The device models run on: CUDA or wgpu when built with the `cuda` or `wgpu` feature, else
/// burn's Flex CPU backend.
pub fn compute_device() -> Device {
    #[cfg(feature = "cuda")]
    {
        Device::cuda(0)
    }
    #[cfg(all(feature = "wgpu", not(feature = "cuda")))]
    {
        Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)
    }
    #[cfg(not(any(feature = "cuda", feature = "wgpu")))]
    {
        Device::flex()
    }
}

/// Which backend [`compute_device`] runs on, for reports.
pub fn backend_name() -> &'static str {
    if cfg!(feature = "cuda") {
        "CUDA backend"
    } else if cfg!(feature = "wgpu") {
        "wgpu backend"
    } else {
        "Flex CPU backend"
    }
}

/// A model whose weights are drawn from `seed`.
///
/// The backend's generator is one per process, so seeding it and drawing from it happen under
/// one lock: two threads building models at once (parallel tests, a worker pool) would
/// otherwise interleave their draws and get weights that depend on timing. burn draws a
/// parameter's initial value lazily, on its first use, so every parameter is touched before
/// the lock is released.
fn seeded_model(config: &KeyframeTransporterConfig, device: &Device, seed: u64) -> KeyframeTransporter {
    struct Materialize;
    impl ModuleVisitor for Materialize {
        fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
            let _ = p.val();
        }
    }
    static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = INIT.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    device.seed(seed);
    let model = KeyframeTransporter::new(config, device);
    model.visit(&mut Materialize);
    model
}

impl Transporter {
    /// A fresh model on [`compute_device`] with autodiff, weights drawn from `seed`.
    pub fn new(config: TrainingConfig, seed: u64) -> Result<Self, String> {
        config.validate()?;
        let device = compute_device().autodiff();
        let model = seeded_model(&config.model, &device, seed);
        let geometry = Geometry::new(&config.model);
        Ok(Self {
            optimizer: AdamConfig::new().init(),
            config,
            geometry,
            model,
            step: 0,
            seed,
            task: None,
            demo_augmentation: None,
            device,
        })
    }

    /// Each sample's loss (teacher-forced) under `model` on `device` (the trainer's own with
    /// autodiff, or its weights without), each level's teacher-forced choice, and whether the
    /// open and collide heads chose their labels; the U-Nets run once for the whole batch.
    fn batch_losses(
        &self,
        model: &KeyframeTransporter,
        device: &Device,
        batch: &[TrainSample],
    ) -> Vec<(Tensor<1>, Vec<Choice>, bool, bool)> {
        let (scenes, crops) =
            batch_inputs(&self.config.model, batch.iter().map(|s| (&s.scene[..], &s.crop[..])), device);
        let proprio: Vec<[f32; 2]> = batch.iter().map(|s| s.proprio).collect();
        let labels: Vec<Label> = batch.iter().map(|s| s.label.clone()).collect();
        let outputs = model.forward_batch(&self.geometry, scenes, crops, &proprio, Some(&labels));
        batch.iter().zip(outputs).map(|(s, out)| self.sample_loss(s, out, device)).collect()
    }

    /// The loss of one sample from its forward pass `out` (on `device`), each level's
    /// teacher-forced choice, and whether the open and collide heads chose their labels.
    fn sample_loss(&self, s: &TrainSample, out: Output, device: &Device) -> (Tensor<1>, Vec<Choice>, bool, bool) {
        let mut loss: Option<Tensor<1>> = None;
        let mut add = |t: Tensor<1>| {
            loss = Some(match loss.take() {
                None => t,
                Some(l) => l + t,
            })
        };
        let mut chosen = Vec::new();
        for (l, scores) in out.levels.iter().enumerate() {
            let target =
                scores.index_of(&s.label.levels[l]).expect("the label is among the candidates of its own parent");
            add(-scores.log_probs.clone().slice([target..target + 1]));
            chosen.push(scores.argmax());
        }
        let (o, c) = (s.label.open as usize, s.label.ignore_collisions as usize);
        add(-out.open.clone().slice([o..o + 1]));
        add(-out.collide.clone().slice([c..c + 1]));
        let open_ok = out.open.clone().argmax(0).into_scalar::<i64>() as usize == o;
        let collide_ok = out.collide.clone().argmax(0).into_scalar::<i64>() as usize == c;
        if let (Some(m), Some(labels)) = (&out.mask_logits, &s.mask_labels) {
            let n = labels.len();
            let target: Vec<f32> = labels.iter().map(|&v| v.max(0) as f32).collect();
            let weight: Vec<f32> = labels.iter().map(|&v| if v >= 0 { 1.0 } else { 0.0 }).collect();
            let target = Tensor::<1>::from_data(TensorData::new(target, [n]), device);
            let weight = Tensor::<1>::from_data(TensorData::new(weight, [n]), device);
            let err = (burn::tensor::activation::sigmoid(m.clone()) - target).powf_scalar(2.0) * weight;
            // The paper's sum over the labelled voxels, not a mean: a crop with more labelled
            // voxels weighs more.
            add(err.sum() * self.config.mask_weight as f32);
        }
        (loss.expect("at least one term"), chosen, open_ok, collide_ok)
    }

    /// Loss and accuracies on held-out samples, without a gradient step: per level, the
    /// teacher-forced choice equal to the label, and within one cell of it on every axis with
    /// a rotation within one grid spacing of the label's.
    pub fn evaluate(&self, samples: &[TrainSample]) -> HeldOut {
        let levels = self.config.model.levels;
        let mut e = HeldOut {
            samples: samples.len(),
            level_exact: vec![0.0; levels],
            level_near: vec![0.0; levels],
            ..HeldOut::default()
        };
        // The weights without the autodiff wrapper: no backward follows, and on the autodiff
        // device every chunk's forward would record a graph of its activations.
        let (model, device) = (self.model.valid(), self.device.clone().without_autodiff());
        let per_pass = self.config.batch_size.max(1);
        let losses = samples.chunks(per_pass).flat_map(|chunk| self.batch_losses(&model, &device, chunk));
        for (s, (loss, chosen, o, c)) in samples.iter().zip(losses) {
            let value: f32 = loss.into_scalar();
            e.loss += value as f64;
            for (l, choice) in chosen.iter().enumerate() {
                let label = &s.label.levels[l];
                e.level_exact[l] += (choice == label) as u8 as f64;
                let grid = &self.geometry.grids[l];
                let near_cell = choice.cell.iter().zip(label.cell).all(|(&a, b)| a.abs_diff(b) <= 1);
                let angle =
                    crate::so3_grid::angle_between(grid.rotations[choice.rotation], grid.rotations[label.rotation]);
                e.level_near[l] += (near_cell && angle <= grid.spacing() * (1.0 + 1e-9)) as u8 as f64;
            }
            e.open_accuracy += o as u8 as f64;
            e.collide_accuracy += c as u8 as f64;
        }
        let n = samples.len().max(1) as f64;
        e.loss /= n;
        e.open_accuracy /= n;
        e.collide_accuracy /= n;
        for v in e.level_exact.iter_mut().chain(e.level_near.iter_mut()) {
            *v /= n;
        }
        e
    }

    /// A bi-equivariant augmentation of `s`: the scene and the action moved by g1, the crop
    /// and the action's inverse side by g2 (a -> g1 a g2^-1), resampled until the new action is
    /// inside the workspace; `s` itself if no draw lands inside in 100 tries.
    pub fn augment(&self, s: &TrainSample, origin: [f64; 3], rng: &mut impl Rng) -> TrainSample {
        let cfg = &self.config.model;
        let c = cfg.in_channels;
        for _ in 0..100 {
            let g1 = crate::augment::sample_g1(rng, s.action.translation);
            let g2 = crate::augment::sample_g2(rng);
            let action = g1 * s.action * g2.inverse();
            let Some(label) = self.label_for(&action, origin, s.label.open, s.label.ignore_collisions) else {
                continue;
            };
            let mut scene = crate::augment::resample_grid(
                &s.scene,
                c,
                cfg.scene_res,
                origin,
                cfg.cell(cfg.levels - 1),
                &g1.inverse(),
            );
            crate::augment::rotate_offsets(&mut scene, c, cfg.scene_res.pow(3), g1.rotation);
            let q = cfg.crop_res;
            let cell = cfg.cell(cfg.levels - 1);
            let local = [-(q as f64) * cell / 2.0; 3];
            let mut crop = crate::augment::resample_grid(&s.crop, c, q, local, cell, &g2.inverse());
            // Resampling moves the cells; their offset vectors turn with them.
            crate::augment::rotate_offsets(&mut crop, c, q * q * q, g2.rotation);
            let mask_labels = s.mask_labels.as_ref().map(|labels| {
                let n = labels.len();
                let mut two: Vec<f32> = labels.iter().map(|&v| (v >= 0) as u8 as f32).collect();
                two.extend(labels.iter().map(|&v| (v == 1) as u8 as f32));
                let moved = crate::augment::resample_grid(&two, 2, q, local, cell, &g2.inverse());
                (0..n).map(|i| if moved[i] > 0.99 { (moved[n + i] > 0.5) as i8 } else { -1 }).collect()
            });
            return TrainSample { scene, crop, proprio: s.proprio, label, action, mask_labels, keyframe: s.keyframe };
        }
        s.clone()
    }

    /// One Adam step on `batch` at the config's learning rate.
    pub fn train_step(&mut self, batch: &[TrainSample]) -> StepStats {
        self.train_step_at(batch, self.config.learning_rate)
    }

    /// One Adam step on `batch` at `learning_rate` (a schedule's value for this step).
    pub fn train_step_at(&mut self, batch: &[TrainSample], learning_rate: f64) -> StepStats {
        let mut total: Option<Tensor<1>> = None;
        let mut level_hits = vec![0usize; self.config.model.levels];
        let (mut open_hits, mut collide_hits) = (0, 0);
        for (s, (loss, chosen, o, c)) in batch.iter().zip(self.batch_losses(&self.model, &self.device, batch)) {
            total = Some(match total {
                None => loss,
                Some(t) => t + loss,
            });
            for ((h, choice), label) in level_hits.iter_mut().zip(&chosen).zip(&s.label.levels) {
                *h += (choice == label) as usize;
            }
            open_hits += o as usize;
            collide_hits += c as usize;
        }
        let n = batch.len().max(1) as f64;
        let loss = total.expect("a non-empty batch") / n as f32;
        let value: f32 = loss.clone().into_scalar();
        let grads = GradientsParams::from_grads(loss.backward(), &self.model);
        self.model = self.optimizer.step(learning_rate, self.model.clone(), grads);
        self.step += 1;
        StepStats {
            step: self.step,
            loss: value as f64,
            level_accuracy: level_hits.iter().map(|&h| h as f64 / n).collect(),
            open_accuracy: open_hits as f64 / n,
            collide_accuracy: collide_hits as f64 / n,
        }
    }

    /// Coarse-to-fine inference: the chosen cell and rotation at every level, and the open and
    /// ignore-collision decisions.
    pub fn predict(&self, scene: &[f32], crop: &[f32], proprio: [f32; 2]) -> Prediction {
        self.predict_batch(&[(scene, crop, proprio)]).pop().expect("a batch of one")
    }

    /// [`Self::predict`] for several observations at once: one U-Net pass for the batch, then
    /// each sample's coarse-to-fine search from its own argmax. Each result is the one
    /// [`Self::predict`] gives for that observation alone.
    pub fn predict_batch(&self, inputs: &[(&[f32], &[f32], [f32; 2])]) -> Vec<Prediction> {
        predict_batch_with(&self.geometry, &self.model.valid(), &self.device.clone().without_autodiff(), inputs)
    }

    /// The world pose of a finest-level choice: the cell centre and the grid rotation.
    pub fn choice_pose(&self, choice: &Choice, workspace_min: [f64; 3]) -> DPose3 {
        choice_pose(&self.geometry, choice, workspace_min)
    }

    /// The label of a world pose: its cell at every level; the nearest grid rotation at level
    /// 0 and, at each finer level, the nearest among the candidates of the level above (so the
    /// label is always among the candidates its parent opens; the globally nearest fine
    /// rotation can lie outside them for poses far from every grid rotation).
    pub fn label_for(
        &self,
        pose: &DPose3,
        workspace_min: [f64; 3],
        open: bool,
        ignore_collisions: bool,
    ) -> Option<Label> {
        let q = pose.rotation.normalize();
        let quat: Quat = [q.x, q.y, q.z, q.w];
        let dot = |r: &Quat| (r[0] * quat[0] + r[1] * quat[1] + r[2] * quat[2] + r[3] * quat[3]).abs();
        let mut levels: Vec<Choice> = Vec::new();
        for l in 0..self.config.model.levels {
            let t = self.config.model.translation_res(l);
            let cell = self.config.model.cell(l);
            let mut c = [0usize; 3];
            for a in 0..3 {
                let f = (pose.translation[a] - workspace_min[a]) / cell;
                if !(f >= 0.0 && f < t as f64) {
                    return None;
                }
                c[a] = f as usize;
            }
            let grid = &self.geometry.grids[l];
            let rotation = match levels.last() {
                None => grid.nearest(quat),
                Some(parent) => {
                    let list = &self.geometry.children[l - 1][parent.rotation];
                    *list.iter().max_by(|a, b| {
                        dot(&grid.rotations[**a as usize]).total_cmp(&dot(&grid.rotations[**b as usize]))
                    })? as usize
                }
            };
            levels.push(Choice { cell: c, rotation });
        }
        Some(Label { levels, open, ignore_collisions })
    }

    /// Saves `config.json`, `model.bpk`, `optimizer.bpk`, `state.json` and `checksums.json`
    /// (SHA-256 of the other four) into `dir`, replacing any earlier checkpoint there only
    /// once all are written. Weights that are not finite are refused, so a diverged run never
    /// replaces its last good checkpoint.
    pub fn save(&self, dir: &Path) -> Result<(), CheckpointError> {
        let err = |what: &str, e: &dyn std::fmt::Display| {
            CheckpointError(format!("{}: cannot write {what}: {e}", dir.display()))
        };
        if let Some(name) = first_non_finite_param(&self.model) {
            return Err(CheckpointError(format!(
                "{}: not saved: parameter {name} is not finite after step {} (the training diverged; lower learning_rate)",
                dir.display(),
                self.step
            )));
        }
        let tmp = dir.with_extension("partial");
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| err("the folder", &e))?;
        self.config.save(tmp.join("config.json")).map_err(|e| err("config.json", &e))?;
        self.model.clone().save_file(tmp.join("model.bpk")).map_err(|e| err("model.bpk", &e))?;
        self.optimizer.save(tmp.join("optimizer.bpk")).map_err(|e| err("optimizer.bpk", &e))?;
        let mut state = serde_json::json!({ "step": self.step, "seed": self.seed, "task": self.task });
        if let Some(a) = self.demo_augmentation {
            state["demo_augmentation"] = serde_json::json!({ "every": a.every, "min_distance": a.min_distance });
        }
        std::fs::write(tmp.join("state.json"), state.to_string()).map_err(|e| err("state.json", &e))?;
        let mut sums = serde_json::Map::new();
        for file in CHECKSUMMED {
            let bytes = std::fs::read(tmp.join(file)).map_err(|e| err(file, &e))?;
            sums.insert(file.to_string(), serde_json::Value::String(sha256_hex(&bytes)));
        }
        std::fs::write(tmp.join("checksums.json"), serde_json::Value::Object(sums).to_string())
            .map_err(|e| err("checksums.json", &e))?;
        let _ = std::fs::remove_dir_all(dir);
        std::fs::rename(&tmp, dir).map_err(|e| err("the folder", &e))
    }

    /// Loads a checkpoint, checking every file against `checksums.json` first. With
    /// `expected`, a checkpoint of another config is refused with an error naming the first
    /// parameter whose shapes differ.
    pub fn load(dir: &Path, expected: Option<&KeyframeTransporterConfig>) -> Result<Self, CheckpointError> {
        let device = compute_device().autodiff();
        let (config, model, state) = read_checkpoint(dir, expected, &device)?;
        let optimizer = AdamConfig::new()
            .init()
            .load(dir.join("optimizer.bpk"))
            .map_err(|e| CheckpointError(format!("{}: optimizer.bpk: {e}", dir.display())))?;
        let geometry = Geometry::new(&config.model);
        Ok(Self {
            config,
            geometry,
            model,
            optimizer,
            step: state.step,
            seed: state.seed,
            task: state.task,
            demo_augmentation: state.demo_augmentation,
            device,
        })
    }

    pub fn checkpoint_paths(dir: &Path) -> [PathBuf; 5] {
        ["config.json", "model.bpk", "optimizer.bpk", "state.json", "checksums.json"].map(|f| dir.join(f))
    }
}

/// The batch's scene grids [B, C, S, S, S] and crops [B, C, Q, Q, Q] on `device`.
fn batch_inputs<'a>(
    config: &KeyframeTransporterConfig,
    samples: impl Iterator<Item = (&'a [f32], &'a [f32])>,
    device: &Device,
) -> (Tensor<5>, Tensor<5>) {
    let (c, s, q) = (config.in_channels, config.scene_res, config.crop_res);
    let (mut scenes, mut crops, mut b) = (Vec::new(), Vec::new(), 0);
    for (scene, crop) in samples {
        assert_eq!(scene.len(), c * s * s * s, "scene grid of {c} x {s}^3 values");
        assert_eq!(crop.len(), c * q * q * q, "in-hand crop of {c} x {q}^3 values");
        scenes.extend_from_slice(scene);
        crops.extend_from_slice(crop);
        b += 1;
    }
    (
        Tensor::from_data(TensorData::new(scenes, [b, c, s, s, s]), device),
        Tensor::from_data(TensorData::new(crops, [b, c, q, q, q]), device),
    )
}

/// Coarse-to-fine inference of `model` (on `device`, without autodiff) for a batch: one U-Net
/// pass, then each sample's search from its own argmax.
pub(crate) fn predict_batch_with(
    geometry: &Geometry,
    model: &KeyframeTransporter,
    device: &Device,
    inputs: &[(&[f32], &[f32], [f32; 2])],
) -> Vec<Prediction> {
    if inputs.is_empty() {
        return Vec::new();
    }
    let (scenes, crops) = batch_inputs(&geometry.config, inputs.iter().map(|(s, c, _)| (*s, *c)), device);
    let proprio: Vec<[f32; 2]> = inputs.iter().map(|i| i.2).collect();
    model
        .forward_batch(geometry, scenes, crops, &proprio, None)
        .into_iter()
        .map(|out| {
            // Each level's argmax was taken with the previous level's argmax as parent.
            let choices = out.levels.iter().map(|l| l.argmax()).collect::<Vec<_>>();
            let open = out.open.argmax(0).into_scalar::<i64>() == 1;
            let collide = out.collide.argmax(0).into_scalar::<i64>() == 1;
            (choices, open, collide)
        })
        .collect()
}

/// The world pose of a finest-level choice: the cell centre and the grid rotation.
pub fn choice_pose(geometry: &Geometry, choice: &Choice, workspace_min: [f64; 3]) -> DPose3 {
    let l = geometry.config.levels - 1;
    let cell = geometry.config.cell(l);
    let p = DVec3::new(
        workspace_min[0] + (choice.cell[0] as f64 + 0.5) * cell,
        workspace_min[1] + (choice.cell[1] as f64 + 0.5) * cell,
        workspace_min[2] + (choice.cell[2] as f64 + 0.5) * cell,
    );
    let q = geometry.grids[l].rotations[choice.rotation];
    DPose3::from_parts(p, DQuat::from_xyzw(q[0], q[1], q[2], q[3]))
}

/// What `state.json` records of a training run.
pub(crate) struct RunState {
    pub step: usize,
    pub seed: u64,
    pub task: Option<String>,
    pub demo_augmentation: Option<DemoAugmentation>,
}

/// A checkpoint's config, its weights on `device` and its run state, after checking every
/// file against `checksums.json`; with `expected`, a checkpoint of another config is refused
/// with an error naming the first parameter whose shapes differ. The optimiser state is left
/// on disk for the caller that trains.
pub(crate) fn read_checkpoint(
    dir: &Path,
    expected: Option<&KeyframeTransporterConfig>,
    device: &Device,
) -> Result<(TrainingConfig, KeyframeTransporter, RunState), CheckpointError> {
    let bad = |what: String| CheckpointError(format!("{}: {what}", dir.display()));
    if !dir.join("config.json").is_file() {
        return Err(bad("no config.json: not a checkpoint folder".into()));
    }
    verify_checksums(dir).map_err(bad)?;
    // A checkpoint written before the rotation grid could be aligned was trained on the
    // unaligned grid; the default would silently give its rotation indices other meanings.
    let raw: serde_json::Value = std::fs::read_to_string(dir.join("config.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default();
    // The model's keys sit under "model" since the config split, at the top before it.
    let raw = raw.get("model").filter(|m| m.is_object()).cloned().unwrap_or(raw);
    if raw.is_object() && raw.get("align_top_down").is_none() {
        return Err(bad("config.json has no \"align_top_down\": the checkpoint predates the aligned rotation grid (and the label fixes of the same release); train it again".into()));
    }
    // Likewise for the inputs: before "proprio" the networks had no gripper state or time,
    // read the offset channels unturned, and the key grid's coarse cells sat half a fine
    // cell off.
    if raw.is_object() && raw.get("proprio").is_none() {
        return Err(bad("config.json has no \"proprio\": the checkpoint predates the current inputs (gripper state and time, offsets in the gripper frame, cell-centred key grid); train it again".into()));
    }
    let config = TrainingConfig::from_json_file(&dir.join("config.json")).map_err(bad)?;
    let model = seeded_model(&config.model, device, 0);
    if let Some(want) = expected {
        let wanted = param_shapes(&seeded_model(want, device, 0));
        let found = param_shapes(&model);
        if let Some(((pa, sa), (_, sb))) = wanted.iter().zip(&found).find(|(a, b)| a != b) {
            return Err(bad(format!("the checkpoint is for another model: parameter {pa} has shape {sb:?} in the checkpoint but {sa:?} in the requested config")));
        }
        if wanted.len() != found.len() {
            return Err(bad(format!("the checkpoint is for another model: {} parameter tensors in the checkpoint, {} in the requested config", found.len(), wanted.len())));
        }
    }
    let model = model.try_load_file(dir.join("model.bpk")).map_err(|e| bad(format!("model.bpk: {e}")))?;
    let state: serde_json::Value = std::fs::read_to_string(dir.join("state.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .ok_or_else(|| bad("state.json is missing or malformed".into()))?;
    let number = |key: &str| {
        state[key].as_u64().ok_or_else(|| bad(format!("state.json: \"{key}\" is missing or not a whole number")))
    };
    let demo_augmentation = match &state["demo_augmentation"] {
        serde_json::Value::Null => None,
        a => {
            let every = a["every"].as_u64();
            let min_distance = a["min_distance"].as_f64().filter(|d| d.is_finite() && *d >= 0.0);
            match (every, min_distance) {
                (Some(every), Some(min_distance)) => Some(DemoAugmentation { every: every as usize, min_distance }),
                _ => return Err(bad(format!("state.json: \"demo_augmentation\" is {a}; it must be {{\"every\": a whole number, \"min_distance\": metres, at least 0}}"))),
            }
        }
    };
    let run = RunState {
        step: number("step")? as usize,
        seed: number("seed")?,
        task: state["task"].as_str().map(str::to_string),
        demo_augmentation,
    };
    Ok((config, model, run))
}

/// The checkpoint files `checksums.json` covers.
const CHECKSUMMED: [&str; 4] = ["config.json", "model.bpk", "optimizer.bpk", "state.json"];

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Every checkpoint file against its SHA-256 in `checksums.json`.
fn verify_checksums(dir: &Path) -> Result<(), String> {
    let text = std::fs::read_to_string(dir.join("checksums.json"))
        .map_err(|e| format!("checksums.json: {e} (not a complete checkpoint written by kt train)"))?;
    let sums: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("checksums.json: not valid JSON: {e}"))?;
    for file in CHECKSUMMED {
        let want = sums[file].as_str().ok_or_else(|| format!("checksums.json has no entry for {file}"))?;
        let bytes = std::fs::read(dir.join(file)).map_err(|e| format!("{file}: {e}"))?;
        let found = sha256_hex(&bytes);
        if found != want {
            return Err(format!(
                "{file} does not match its checksum (the file is corrupt or was changed): SHA-256 {found}, expected {want}"
            ));
        }
    }
    Ok(())
}

/// Visits every float parameter with its dotted path.
struct ByPath<F: FnMut(&str, &dyn ParamView)> {
    path: Vec<String>,
    visit: F,
}

/// What a visitor reads of one parameter, whatever its rank.
trait ParamView {
    fn shape(&self) -> Vec<usize>;
    fn all_finite(&self) -> bool;
}

impl<const D: usize> ParamView for Param<Tensor<D>> {
    fn shape(&self) -> Vec<usize> {
        self.lazy_shape().to_vec()
    }
    fn all_finite(&self) -> bool {
        let values: Vec<f32> = self.val().into_data().convert::<f32>().try_into_vec::<f32>().unwrap_or_default();
        values.iter().all(|v| v.is_finite())
    }
}

impl<F: FnMut(&str, &dyn ParamView)> ModuleVisitor for ByPath<F> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, p: &Param<Tensor<D>>) {
        (self.visit)(&self.path.join("."), p);
    }
}

fn visit_params(model: &KeyframeTransporter, visit: impl FnMut(&str, &dyn ParamView)) {
    model.visit(&mut ByPath { path: Vec::new(), visit });
}

/// The first parameter tensor holding a NaN or an infinity, by path.
pub fn first_non_finite_param(model: &KeyframeTransporter) -> Option<String> {
    let mut bad = None;
    visit_params(model, |path, p| {
        if bad.is_none() && !p.all_finite() {
            bad = Some(path.to_string());
        }
    });
    bad
}

/// Every parameter tensor's path and shape.
pub fn param_shapes(model: &KeyframeTransporter) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    visit_params(model, |path, p| out.push((path.to_string(), p.shape())));
    out
}

/// A synthetic problem whose answer is known: a scene of random coloured boxes, and an in-hand
/// crop cut out of that scene at a pose on the finest grid, so the crop fits the scene exactly
/// at the labelled pose.
pub fn synthetic_sample(t: &Transporter, seed: u64) -> TrainSample {
    let cfg = &t.config.model;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let res = cfg.scene_res;
    let w = cfg.workspace as f32;
    let mut grid = VoxelGrid::empty(res, [0.0; 3], [w; 3]);
    let n = res * res * res;
    for _ in 0..12 {
        let lo: [usize; 3] = [0, 1, 2].map(|_| rng.random_range(0..res - 3));
        let size: [usize; 3] = [0, 1, 2].map(|_| rng.random_range(1..4));
        let color: [f32; 3] = [0, 1, 2].map(|_| rng.random_range(-1.0..1.0));
        for x in lo[0]..lo[0] + size[0] {
            for y in lo[1]..lo[1] + size[1] {
                for z in lo[2]..lo[2] + size[2] {
                    let i = (x * res + y) * res + z;
                    grid.data[CH_OCCUPANCY * n + i] = 1.0;
                    for (k, c) in color.iter().enumerate() {
                        grid.data[(CH_RGB + k) * n + i] = *c;
                    }
                }
            }
        }
    }
    let l = cfg.levels - 1;
    let t_res = cfg.translation_res(l);
    let margin = t_res / 4;
    let cell = [0, 1, 2].map(|_| rng.random_range(margin..t_res - margin));
    let rotation = rng.random_range(0..t.geometry.grids[l].len());
    let pose = t.choice_pose(&Choice { cell, rotation }, [0.0; 3]);
    let crop = crate::data::input_channels(cfg, inhand_crop(&grid, &pose, cfg.crop_res, cfg.cell(l)), cfg.crop_res);
    let label = t.label_for(&pose, [0.0; 3], rng.random_bool(0.5), rng.random_bool(0.5)).expect("inside the workspace");
    let q = cfg.crop_res;
    let mask_labels =
        Some((0..q * q * q).map(|i| if crop[CH_OCCUPANCY * q * q * q + i] > 0.5 { 1 } else { -1 }).collect());
    debug_assert_eq!(crop.len(), cfg.in_channels * q * q * q);
    let scene = crate::data::input_channels(cfg, grid.data, res);
    let proprio = [if label.open { 1.0 } else { -1.0 }, rng.random_range(-1.0..=1.0)];
    TrainSample { scene, crop, proprio, label, action: pose, mask_labels, keyframe: true }
}
