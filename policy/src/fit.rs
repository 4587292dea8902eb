//! The training loop: batches drawn per step, checkpoints, and a stop on divergence.

use crate::train::{StepStats, TrainSample, Transporter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Where the scene grids start, for augmentation (PerAct's scene bounds).
fn scene_origin() -> [f64; 3] {
    harness::voxel::SCENE_MIN.map(|v| v as f64)
}

/// The batch of step `step`: samples and augmentations drawn from a random stream of that
/// step's own (the run's seed, stream `step`), so a run resumed from a checkpoint at any step
/// draws exactly the batches of a run that never stopped.
pub fn batch_for_step(t: &Transporter, samples: &[TrainSample], step: usize) -> Vec<TrainSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed);
    rng.set_stream(step as u64);
    (0..t.config.batch_size)
        .map(|_| {
            let s = &samples[rng.random_range(0..samples.len())];
            if t.config.augment {
                t.augment(s, scene_origin(), &mut rng)
            } else {
                s.clone()
            }
        })
        .collect()
}

/// Trains until `t.step` reaches `total_steps`, saving a checkpoint into `out` every
/// `checkpoint_every` steps and at the end. A step whose loss is not finite stops the run with
/// an error and saves nothing, so `out` keeps the last good checkpoint. Returns the last
/// step's statistics (`None` if the checkpoint was already at `total_steps`).
pub fn fit(
    t: &mut Transporter,
    samples: &[TrainSample],
    total_steps: usize,
    checkpoint_every: usize,
    out: &Path,
    mut on_step: impl FnMut(&StepStats),
) -> Result<Option<StepStats>, String> {
    if samples.is_empty() {
        return Err("no training samples".into());
    }
    let mut last = None;
    while t.step < total_steps {
        let batch = batch_for_step(t, samples, t.step);
        let stats = t.train_step(&batch);
        if !stats.loss.is_finite() {
            return Err(format!(
                "step {}: the loss is {} (learning_rate {} diverged); {} keeps its last checkpoint",
                stats.step,
                stats.loss,
                t.config.learning_rate,
                out.display()
            ));
        }
        on_step(&stats);
        if checkpoint_every > 0 && t.step % checkpoint_every == 0 && t.step < total_steps {
            t.save(out).map_err(|e| e.to_string())?;
        }
        last = Some(stats);
    }
    if last.is_some() {
        t.save(out).map_err(|e| e.to_string())?;
    }
    Ok(last)
}
