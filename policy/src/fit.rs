//! The training loop: batches drawn per step, checkpoints, and a stop on divergence.

use crate::curves::{Curves, Row};
use crate::train::{HeldOut, StepStats, TrainSample, Transporter};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Where the scene grids start, for augmentation (PerAct's scene bounds).
fn scene_origin() -> [f64; 3] {
    harness::voxel::SCENE_MIN.map(|v| v as f64)
}

/// The batch of step `step`: samples and augmentations drawn from a random stream of that
/// step's own (the run's seed, stream `step`), so a run resumed from a checkpoint at any step
/// draws exactly the batches of a run that never stopped. Each sample is drawn from the
/// keyframes' own samples with probability `keyframe_share` (where there are any), else from
/// all samples alike.
pub fn batch_for_step(t: &Transporter, samples: &[TrainSample], step: usize) -> Vec<TrainSample> {
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed);
    rng.set_stream(step as u64);
    let share = t.config.keyframe_share;
    let keyframes: Vec<usize> =
        if share > 0.0 { (0..samples.len()).filter(|&i| samples[i].keyframe).collect() } else { Vec::new() };
    (0..t.config.batch_size)
        .map(|_| {
            // With no share, one draw per sample, as before the option existed: the batches of
            // earlier runs are drawn again.
            let from_keyframes = !keyframes.is_empty() && rng.random::<f64>() < share;
            let s = if from_keyframes {
                &samples[keyframes[rng.random_range(0..keyframes.len())]]
            } else {
                &samples[rng.random_range(0..samples.len())]
            };
            if t.config.augment {
                t.augment(s, scene_origin(), &mut rng)
            } else {
                s.clone()
            }
        })
        .collect()
}

/// Held-out samples (keyframes of test-split demos) and how often to evaluate them.
pub struct Validation<'a> {
    pub samples: &'a [TrainSample],
    /// Evaluate every this many steps, and at the last step.
    pub every: usize,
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
    fit_validated(t, samples, None, total_steps, checkpoint_every, out, |s, _| on_step(s))
}

/// [`fit`], also keeping the curves (`out/curves.csv` and `.png`, written with each
/// checkpoint): every step's batch statistics, and the held-out set's on the steps
/// `validation` asks for, which `on_step` is given too.
pub fn fit_validated(
    t: &mut Transporter,
    samples: &[TrainSample],
    validation: Option<Validation<'_>>,
    total_steps: usize,
    checkpoint_every: usize,
    out: &Path,
    mut on_step: impl FnMut(&StepStats, Option<&HeldOut>),
) -> Result<Option<StepStats>, String> {
    if samples.is_empty() {
        return Err("no training samples".into());
    }
    let mut curves = Curves::open(out, t.config.model.levels, t.step)?;
    let mut last = None;
    while t.step < total_steps {
        let batch = batch_for_step(t, samples, t.step);
        let learning_rate = t.config.learning_rate_at(t.step, total_steps);
        let stats = t.train_step_at(&batch, learning_rate);
        if !stats.loss.is_finite() {
            return Err(format!(
                "step {}: the loss is {} (at learning rate {learning_rate}, of learning_rate {}); {} keeps its last checkpoint",
                stats.step,
                stats.loss,
                t.config.learning_rate,
                out.display()
            ));
        }
        let held_out = validation
            .as_ref()
            .filter(|v| !v.samples.is_empty() && (t.step.is_multiple_of(v.every.max(1)) || t.step == total_steps))
            .map(|v| t.evaluate(v.samples));
        on_step(&stats, held_out.as_ref());
        curves.push(Row { step: t.step, learning_rate, train: stats.clone(), held_out });
        if checkpoint_every > 0 && t.step % checkpoint_every == 0 && t.step < total_steps {
            t.save(out).map_err(|e| e.to_string())?;
            curves.write()?;
        }
        last = Some(stats);
    }
    if last.is_some() {
        t.save(out).map_err(|e| e.to_string())?;
        curves.write()?;
    }
    Ok(last)
}
