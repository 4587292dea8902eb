//! The reference policies: the scripted oracle and uniformly random keyframes.

use crate::demo::Observation;
use crate::execute::{Keyframe, Motion};
use crate::math::{DPose3, DQuat, DVec3};
use crate::policy::Policy;
use crate::task::TaskInstance;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Replays the task's scripted keyframes (an upper bound: what the harness can execute).
#[derive(Default)]
pub struct ScriptedPolicy {
    keyframes: Vec<Keyframe>,
    next: usize,
}

impl Policy for ScriptedPolicy {
    fn name(&self) -> String {
        "scripted".into()
    }
    fn reset(&mut self, episode: &TaskInstance) {
        self.keyframes = episode.demo.iter().map(|s| s.keyframe.clone()).collect();
        self.next = 0;
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, _: &Observation) -> Result<Keyframe, String> {
        let k = self.keyframes.get(self.next).cloned().ok_or("the script has no more keyframes")?;
        self.next += 1;
        Ok(k)
    }
}

/// Keyframes drawn uniformly: position in the workspace box, rotation uniform on SO(3),
/// gripper and ignore-collisions flags at random; seeded by the episode's seed.
#[derive(Default)]
pub struct RandomPolicy {
    rng: Option<ChaCha8Rng>,
    workspace: (DVec3, DVec3),
}

impl Policy for RandomPolicy {
    fn name(&self) -> String {
        "random".into()
    }
    fn reset(&mut self, episode: &TaskInstance) {
        self.rng = Some(ChaCha8Rng::seed_from_u64(episode.seed ^ 0x72616e64));
        let w = episode.world.config.workspace;
        self.workspace = (w.min, w.max);
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, _: &Observation) -> Result<Keyframe, String> {
        let rng = self.rng.as_mut().ok_or("reset was not called")?;
        let (lo, hi) = self.workspace;
        let p = DVec3::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y), rng.random_range(lo.z..hi.z));
        // Uniform rotation: a normalized 4D Gaussian.
        let q = loop {
            let v: [f64; 4] = [0, 1, 2, 3].map(|_| {
                let (u1, u2): (f64, f64) = (rng.random_range(1e-12..1.0), rng.random_range(0.0..1.0));
                (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            });
            let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 1e-6 {
                break DQuat::from_xyzw(v[0] / n, v[1] / n, v[2] / n, v[3] / n);
            }
        };
        Ok(Keyframe {
            pose: DPose3::from_parts(p, q),
            gripper_open: if rng.random_bool(0.5) { 1.0 } else { 0.0 },
            ignore_collisions: rng.random_bool(0.5),
            motion: Motion::Planned,
        })
    }
}
