//! The trained model as a `harness::policy::Policy`: observation in, keyframe out.

use crate::data::{crop_at, proprio, scene_grid, scene_input};
use crate::infer::InferenceModel;
use harness::execute::{Keyframe, Motion};
use harness::observation::Observation;
use harness::voxel::SCENE_MIN;
use rayon::prelude::*;

pub struct TransporterPolicy {
    pub model: InferenceModel,
    pub name: String,
}

impl TransporterPolicy {
    pub fn new(model: InferenceModel, name: impl Into<String>) -> Self {
        Self { model, name: name.into() }
    }

    /// The next keyframe: the scene voxelized over PerAct's bounds, the in-hand crop at the
    /// current tool pose, the gripper state and time, coarse-to-fine argmax, and the open /
    /// ignore-collision decisions.
    pub fn act(&self, obs: &Observation) -> Keyframe {
        self.act_batch(std::slice::from_ref(obs)).pop().expect("a batch of one")
    }

    /// [`Self::act`] for several observations (of different episodes) in one forward pass of
    /// the U-Nets; keyframe i is the one `act` gives for observation i alone.
    pub fn act_batch(&self, observations: &[Observation]) -> Vec<Keyframe> {
        let cfg = &self.model.config.model;
        // Each observation's grid and crop on its own rayon task: a server answering several
        // workers would otherwise voxelize their observations one after another.
        let inputs: Vec<(Vec<f32>, Vec<f32>, [f32; 2])> = observations
            .par_iter()
            .map(|obs| {
                let grid = scene_grid(obs, cfg.scene_res);
                let crop = crop_at(cfg, &grid, &obs.tcp);
                (scene_input(cfg, grid), crop, proprio(obs))
            })
            .collect();
        let borrowed: Vec<(&[f32], &[f32], [f32; 2])> = inputs.iter().map(|(s, c, p)| (&s[..], &c[..], *p)).collect();
        let origin = SCENE_MIN.map(|v| v as f64);
        self.model
            .predict_batch(&borrowed)
            .into_iter()
            .map(|(choices, open, ignore)| Keyframe {
                pose: self.model.choice_pose(choices.last().expect("at least one level"), origin),
                gripper_open: if open { 1.0 } else { 0.0 },
                ignore_collisions: ignore,
                motion: Motion::LinearOrPlanned,
            })
            .collect()
    }
}

impl harness::policy::Policy for TransporterPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String> {
        Ok(TransporterPolicy::act(self, observation))
    }
}
