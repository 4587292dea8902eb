//! The reference policies: the scripted oracle, the keyframe-replay oracle, and uniformly
//! random keyframes.

use crate::demo::{read_episode, Episode, SampleStream};
use crate::env::Action;
use crate::execute::Keyframe;
use crate::math::{DQuat, DVec3};
use crate::observation::Observation;
use crate::policy::Policy;
use crate::task::TaskInstance;
use crate::world::Workspace;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// Replays the task's scripted keyframes (an upper bound: what the harness can execute).
#[derive(Default)]
pub struct ScriptedPolicy {
    keyframes: Vec<Keyframe>,
    next: usize,
}

impl ScriptedPolicy {
    /// Whether every scripted keyframe has been handed out.
    pub fn finished(&self) -> bool {
        self.next >= self.keyframes.len()
    }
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

impl RandomPolicy {
    /// Starts the episode of `seed` in `workspace`: what [`Policy::reset`] does with the
    /// episode, for drivers that know only the seed and the workspace box (Python).
    pub fn start_episode(&mut self, seed: u64, workspace: Workspace) {
        self.rng = Some(ChaCha8Rng::seed_from_u64(seed ^ 0x72616e64));
        self.workspace = (workspace.min, workspace.max);
    }

    /// The episode's next draw (the observation plays no part in it).
    pub fn next_action(&mut self) -> Result<Action, String> {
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
        Ok(Action {
            position: p.to_array(),
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
            gripper_open: if rng.random_bool(0.5) { 1.0 } else { 0.0 },
            ignore_collisions: rng.random_bool(0.5),
        })
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> String {
        "random".into()
    }
    fn reset(&mut self, episode: &TaskInstance) {
        self.start_episode(episode.seed, episode.world.config.workspace);
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, _: &Observation) -> Result<Keyframe, String> {
        self.next_action().map(|a| a.keyframe())
    }
}

/// Replays the keyframes PerAct's heuristic finds in a recorded demo of the same task, seed
/// and variation, each as the 9-number action a keyframe policy would give (RLBench's
/// motion). Its success rate bounds what any keyframe policy trained on such demos can reach.
pub struct ReplayPolicy {
    dir: PathBuf,
    /// The demo files under `dir`, listed at the first reset.
    files: Option<Vec<PathBuf>>,
    actions: Result<Vec<Action>, String>,
    next: usize,
}

impl ReplayPolicy {
    /// Demos under `dir` (recorded with `kt demos --split test` for evaluation seeds).
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into(), files: None, actions: Err("reset was not called".into()), next: 0 }
    }

    fn load(&mut self, task: &str, seed: u64, variation: usize) -> Result<Vec<Action>, String> {
        if self.files.is_none() {
            self.files = Some(SampleStream::files(&self.dir).map_err(|e| e.to_string())?);
        }
        let suffix = format!("_seed_{seed}.mcap");
        let mut unreadable = Vec::new();
        for f in self.files.iter().flatten() {
            if !f.file_name().is_some_and(|n| n.to_string_lossy().ends_with(&suffix)) {
                continue;
            }
            match read_episode(f) {
                Ok(e)
                    if e.task() == Some(task) && e.seed() == Some(seed) && e.variation().unwrap_or(0) == variation =>
                {
                    return Ok(keyframe_actions(&e));
                }
                Ok(_) => {}
                Err(e) => unreadable.push(e.to_string()),
            }
        }
        let mut why = format!("no demo of {task}, seed {seed}, variation {variation} under {}", self.dir.display());
        if !unreadable.is_empty() {
            why += &format!(" ({})", unreadable.join("; "));
        }
        Err(why)
    }
}

/// The actions of a demo's discovered keyframes: the tool pose and gripper state at each
/// keyframe, and the ignore-collisions flag of the frame before it (PerAct's labels).
pub fn keyframe_actions(episode: &Episode) -> Vec<Action> {
    episode
        .discovered_keyframes()
        .into_iter()
        .map(|k| {
            let f = &episode.frames[k];
            let q = f.observation.tcp.rotation.normalize();
            Action {
                position: f.observation.tcp.translation.to_array(),
                quaternion_xyzw: [q.x, q.y, q.z, q.w],
                gripper_open: if f.observation.gripper_open { 1.0 } else { 0.0 },
                ignore_collisions: episode.frames[k.saturating_sub(1)].ignore_collisions,
            }
        })
        .collect()
}

impl Policy for ReplayPolicy {
    fn name(&self) -> String {
        format!("replay:{}", self.dir.display())
    }
    fn reset(&mut self, episode: &TaskInstance) {
        self.actions = self.load(&episode.task, episode.seed, episode.variation);
        self.next = 0;
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, _: &Observation) -> Result<Keyframe, String> {
        let actions = self.actions.as_ref().map_err(|e| e.clone())?;
        let a = actions.get(self.next).ok_or("the demo has no more keyframes")?;
        self.next += 1;
        Ok(a.keyframe())
    }
}
