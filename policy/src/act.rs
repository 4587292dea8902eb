//! The trained model as a `harness::policy::Policy`: observation in, keyframe out.

use crate::data::{crop_at, proprio, scene_grid, scene_input};
use crate::train::Transporter;
use harness::execute::{Keyframe, Motion};
use harness::observation::Observation;
use harness::voxel::SCENE_MIN;

pub struct TransporterPolicy {
    pub transporter: Transporter,
    pub name: String,
}

impl TransporterPolicy {
    pub fn new(transporter: Transporter, name: impl Into<String>) -> Self {
        Self { transporter, name: name.into() }
    }

    /// The next keyframe: the scene voxelized over PerAct's bounds, the in-hand crop at the
    /// current tool pose, the gripper state and time, coarse-to-fine argmax, and the open /
    /// ignore-collision decisions.
    pub fn act(&self, obs: &Observation) -> Keyframe {
        let cfg = &self.transporter.config;
        let grid = scene_grid(obs, cfg.scene_res);
        let crop = crop_at(cfg, &grid, &obs.tcp);
        let (choices, open, ignore) = self.transporter.predict(&scene_input(cfg, grid), &crop, proprio(obs));
        let pose =
            self.transporter.choice_pose(choices.last().expect("at least one level"), SCENE_MIN.map(|v| v as f64));
        Keyframe {
            pose,
            gripper_open: if open { 1.0 } else { 0.0 },
            ignore_collisions: ignore,
            motion: Motion::LinearOrPlanned,
        }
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
