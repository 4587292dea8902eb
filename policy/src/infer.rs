//! The trained model for evaluation: weights on the plain backend (no autodiff graph), no
//! optimiser state, batched coarse-to-fine inference.

use crate::config::{KeyframeTransporterConfig, TrainingConfig};
use crate::model::{Choice, Geometry, KeyframeTransporter};
use crate::train::{choice_pose, compute_device, predict_batch_with, read_checkpoint, CheckpointError, Prediction};
use burn::module::Module;
use burn::tensor::Device;
use harness::math::DPose3;
use std::path::Path;

/// What an evaluation worker holds of a checkpoint. Against [`crate::Transporter`] it leaves out
/// Adam's two moment estimates per parameter and the autodiff wrapper around every tensor, so
/// each worker of a pool loads only the weights.
pub struct InferenceModel {
    /// The checkpoint's config: the model's (`config.model`) and how it was trained.
    pub config: TrainingConfig,
    pub geometry: Geometry,
    pub model: KeyframeTransporter,
    /// The task whose demos trained it, from the checkpoint's run state.
    pub task: Option<String>,
    /// The Adam steps that trained it.
    pub step: usize,
    device: Device,
}

impl InferenceModel {
    /// Loads a checkpoint's config and weights, checking every file against
    /// `checksums.json` as [`crate::Transporter::load`] does (the optimiser state included,
    /// so a damaged checkpoint is refused whichever way it is read); `optimizer.bpk` itself is
    /// not read.
    pub fn load(dir: &Path, expected: Option<&KeyframeTransporterConfig>) -> Result<Self, CheckpointError> {
        let device = compute_device();
        let (config, model, state) = read_checkpoint(dir, expected, &device)?;
        let geometry = Geometry::new(&config.model);
        Ok(Self { config, geometry, model, task: state.task, step: state.step, device })
    }

    /// The trainer's current weights, for inference beside it.
    pub fn of(t: &crate::Transporter) -> Self {
        Self {
            config: t.config.clone(),
            geometry: Geometry::new(&t.config.model),
            model: t.model.valid(),
            task: t.task.clone(),
            step: t.step,
            device: t.device.clone().without_autodiff(),
        }
    }

    /// Coarse-to-fine inference for one observation's scene grid, in-hand crop and proprio.
    pub fn predict(&self, scene: &[f32], crop: &[f32], proprio: [f32; 2]) -> Prediction {
        self.predict_batch(&[(scene, crop, proprio)]).pop().expect("a batch of one")
    }

    /// [`Self::predict`] for several observations in one U-Net pass; result i is what
    /// `predict` gives for observation i alone.
    pub fn predict_batch(&self, inputs: &[(&[f32], &[f32], [f32; 2])]) -> Vec<Prediction> {
        predict_batch_with(&self.geometry, &self.model, &self.device, inputs)
    }

    /// The world pose of a finest-level choice.
    pub fn choice_pose(&self, choice: &Choice, workspace_min: [f64; 3]) -> DPose3 {
        choice_pose(&self.geometry, choice, workspace_min)
    }
}
