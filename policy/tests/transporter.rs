//! The Keyframe Transporter on whichever backend the crate is built for (Flex by default):
//! equivariance of the correlation, coarse-to-fine against dense scoring, training on synthetic
//! problems, and checkpoints.

// The scratch folders of the workspace's own tests.
#[path = "../../tests/common/mod.rs"]
mod common;
use common::Scratch;

use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use policy::model::{correlate_dense, correlate_window, rotate_kernels, WINDOW};
use policy::sampling::rotation_table;
use policy::so3_grid::{angle_between, quat_conj, quat_mul, So3Grid};
use policy::train::{compute_device, StepStats, TrainSample};
use policy::{synthetic_sample, KeyframeTransporterConfig, TrainingConfig, Transporter};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

/// Small enough to train in seconds: 2 levels, 8^3 -> 16^3 cells, 72 -> 576 rotations,
/// a 5^3 crop, 8 features.
fn tiny_model() -> KeyframeTransporterConfig {
    KeyframeTransporterConfig::new(2, 16, 5, 0, 8, vec![8, 16]).with_head_hidden(32)
}

/// `model` trained at the tests' learning rate.
fn training(model: KeyframeTransporterConfig) -> TrainingConfig {
    TrainingConfig::new(model).with_learning_rate(3e-3)
}

fn tiny() -> TrainingConfig {
    training(tiny_model())
}

fn t4(data: &[f32], c: usize, n: usize, device: &Device) -> Tensor<4> {
    Tensor::from_data(TensorData::new(data.to_vec(), [c, n, n, n]), device)
}

fn shapes_of(t: &Transporter) -> Vec<(String, Vec<usize>)> {
    policy::train::param_shapes(&t.model)
}

fn argmax(v: &[f32]) -> usize {
    v.iter().enumerate().fold((0, f32::NEG_INFINITY), |b, (i, &x)| if x > b.1 { (i, x) } else { b }).0
}

/// A trained model, its training samples and its last step's statistics.
type Trained = (Transporter, Vec<TrainSample>, StepStats);

/// The tiny model trained on 8 synthetic samples until every level and head is right, shared
/// by the tests that need a model with a clear preference (an untrained one has near-ties that
/// float rounding on another backend can flip). On lavapipe the training takes far too long, so
/// CI runs these tests on Flex only (`.ci/run` names them).
fn trained() -> MutexGuard<'static, Trained> {
    static TRAINED: OnceLock<Mutex<Trained>> = OnceLock::new();
    TRAINED
        .get_or_init(|| {
            let mut t = Transporter::new(tiny(), 4).unwrap();
            let samples: Vec<_> = (0..8).map(|i| synthetic_sample(&t, 100 + i)).collect();
            let mut last = None;
            for _ in 0..300 {
                let stats = t.train_step(&samples);
                let done = stats.level_accuracy.iter().all(|&a| a == 1.0)
                    && stats.open_accuracy == 1.0
                    && stats.collide_accuracy == 1.0;
                last = Some(stats);
                if done {
                    break;
                }
            }
            Mutex::new((t, samples, last.unwrap()))
        })
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

/// `scene` moved by `shift` cells along x, zeros coming in.
fn shift_x(scene: &[f32], channels: usize, n: usize, shift: i64) -> Vec<f32> {
    let mut moved = vec![0.0f32; scene.len()];
    for c in 0..channels {
        for x in 0..n {
            let from = x as i64 - shift;
            if from < 0 || from >= n as i64 {
                continue;
            }
            let (to, from) = (((c * n + x) * n) * n, ((c * n + from as usize) * n) * n);
            moved[to..to + n * n].copy_from_slice(&scene[from..from + n * n]);
        }
    }
    moved
}

#[test]
fn shifting_the_scene_by_whole_coarse_cells_shifts_the_level_0_argmax() {
    let guard = trained();
    let (t, samples, _) = &*guard;
    let cfg = &t.config.model;
    let n = cfg.scene_res;
    // 2 coarse cells = 4 scene cells: a multiple of the U-Net's total stride.
    let shift = 4usize;
    let coarse = shift * cfg.translation_res(0) / n;
    for (i, s) in samples.iter().enumerate() {
        let (choices, _, _) = t.predict(&s.scene, &s.crop, s.proprio);
        let before = choices[0];
        assert_eq!(before, s.label.levels[0], "sample {i} is learned");
        // Towards the middle, so the shifted choice stays away from the borders.
        let dir = if before.cell[0] < cfg.translation_res(0) / 2 { 1i64 } else { -1 };
        let moved = shift_x(&s.scene, cfg.in_channels, n, dir * shift as i64);
        let (after, _, _) = t.predict(&moved, &s.crop, s.proprio);
        let expected = (before.cell[0] as i64 + dir * coarse as i64) as usize;
        assert_eq!(after[0].rotation, before.rotation, "sample {i}");
        assert_eq!(after[0].cell, [expected, before.cell[1], before.cell[2]], "sample {i}: before {before:?}");
    }
}

#[test]
fn rotating_the_in_hand_features_moves_the_chosen_rotation_to_compensate() {
    let device = compute_device();
    let grid = So3Grid::new(1);
    let (c, k, t) = (4usize, 9usize, 9usize);
    // A structured query: smooth, asymmetric blobs.
    let mut q = vec![0.0f32; c * k * k * k];
    let centres = [[2.0, 4.0, 4.0], [4.0, 6.5, 3.0], [5.0, 3.0, 6.0], [6.5, 4.5, 5.0]];
    for ch in 0..c {
        for x in 0..k {
            for y in 0..k {
                for z in 0..k {
                    let p = [x as f32, y as f32, z as f32];
                    let d: f32 = (0..3).map(|a| (p[a] - centres[ch][a]).powi(2)).sum();
                    q[((ch * k + x) * k + y) * k + z] = (-d / 2.0).exp();
                }
            }
        }
    }
    let query = t4(&q, c, k, &device);
    // The scene holds the query rotated by a grid rotation, at the centre.
    let truth = 200usize;
    let placed = rotate_kernels(query.clone(), &Arc::new(rotation_table(&[grid.rotations[truth]], k)), &device)
        .reshape([c, k, k, k]);
    let all = Arc::new(rotation_table(&grid.rotations, k));
    let best = |q: Tensor<4>| {
        let scores: Vec<f32> =
            correlate_dense(placed.clone(), rotate_kernels(q, &all, &device)).into_data().try_into_vec().unwrap();
        argmax(&scores) / (t * t * t)
    };
    assert_eq!(best(query.clone()), truth);
    for g2 in [5usize, 77, 300, 450] {
        let g = grid.rotations[g2];
        let rotated = rotate_kernels(query.clone(), &Arc::new(rotation_table(&[g], k)), &device).reshape([c, k, k, k]);
        let chosen = best(rotated);
        let expected = quat_mul(grid.rotations[truth], quat_conj(g));
        let err = angle_between(grid.rotations[chosen], expected).to_degrees();
        assert!(err <= grid.spacing().to_degrees(), "g2 {g2}: chosen rotation is {err:.1} deg from a g2^-1");
    }
}

/// Values of a 1-D tensor.
fn values(t: &Tensor<1>) -> Vec<f32> {
    t.clone().into_data().convert::<f32>().try_into_vec().unwrap()
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn a_batched_pass_gives_each_sample_what_it_gets_alone() {
    let t = Transporter::new(tiny(), 6).unwrap();
    let cfg = t.config.model.clone();
    let (c, s, q) = (cfg.in_channels, cfg.scene_res, cfg.crop_res);
    let mut samples: Vec<TrainSample> = (0..3).map(|i| synthetic_sample(&t, 300 + i)).collect();
    // Different gripper states and times, so the proprio gains differ within the batch too.
    samples[1].proprio = [-1.0, 0.5];
    let device = t.device.clone();
    let stack = |pick: &dyn Fn(&TrainSample) -> &Vec<f32>, n: usize| -> Tensor<5> {
        let v: Vec<f32> = samples.iter().flat_map(|x| pick(x).iter().copied()).collect();
        Tensor::from_data(TensorData::new(v, [samples.len(), c, n, n, n]), &device)
    };
    let proprio: Vec<[f32; 2]> = samples.iter().map(|x| x.proprio).collect();
    let labels: Vec<_> = samples.iter().map(|x| x.label.clone()).collect();
    let batched =
        t.model.forward_batch(&t.geometry, stack(&|x| &x.scene, s), stack(&|x| &x.crop, q), &proprio, Some(&labels));
    assert_eq!(batched.len(), 3);
    for (i, (x, b)) in samples.iter().zip(&batched).enumerate() {
        let alone = t.model.forward(
            &t.geometry,
            t4(&x.scene, c, s, &device),
            t4(&x.crop, c, q, &device),
            x.proprio,
            Some(&x.label),
        );
        for l in 0..cfg.levels {
            assert_eq!(b.levels[l].layout, alone.levels[l].layout, "sample {i} level {l}");
            let d = max_diff(&values(&b.levels[l].log_probs), &values(&alone.levels[l].log_probs));
            assert!(d < 1e-4, "sample {i} level {l}: log-probabilities differ by {d}");
        }
        assert!(max_diff(&values(&b.open), &values(&alone.open)) < 1e-5, "sample {i} open");
        assert!(max_diff(&values(&b.collide), &values(&alone.collide)) < 1e-5, "sample {i} collide");
        let (mb, ma) = (b.mask_logits.as_ref().unwrap(), alone.mask_logits.as_ref().unwrap());
        assert!(max_diff(&values(mb), &values(ma)) < 1e-5, "sample {i} mask");
    }
}

#[test]
fn batched_inference_chooses_for_each_observation_what_it_chooses_alone() {
    // On the trained model: an untrained one has near-ties that rounding could flip. An empty
    // batch is an empty answer.
    let guard = trained();
    let (t, samples, _) = &*guard;
    let inputs: Vec<(&[f32], &[f32], [f32; 2])> =
        samples.iter().map(|x| (&x.scene[..], &x.crop[..], x.proprio)).collect();
    let together = t.predict_batch(&inputs);
    assert_eq!(together.len(), samples.len());
    for (x, p) in samples.iter().zip(&together) {
        assert_eq!(*p, t.predict(&x.scene, &x.crop, x.proprio));
        assert_eq!(p.0, x.label.levels);
    }
    assert!(t.predict_batch(&[]).is_empty());
}

#[test]
fn window_scores_equal_dense_scores_at_every_border_of_the_grid() {
    use rand::{Rng, SeedableRng};
    let device = Device::flex();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let (c, t, k, r) = (3, 10, 5, 2);
    let mut values = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
    let key: Tensor<4> = Tensor::from_data(TensorData::new(values(c * t * t * t), [c, t, t, t]), &device);
    let kernels: Tensor<5> = Tensor::from_data(TensorData::new(values(r * c * k * k * k), [r, c, k, k, k]), &device);
    let dense: Vec<f32> = correlate_dense(key.clone(), kernels.clone()).into_data().try_into_vec().unwrap();
    // Windows past the low border, inside, past the high border, and mixed per axis.
    let w = WINDOW as i64;
    for start in [[-2, -2, -2], [2, 3, 1], [t as i64 - 4, t as i64 - 4, t as i64 - 4], [-3, 4, t as i64 - 2]] {
        let window: Vec<f32> =
            correlate_window(key.clone(), kernels.clone(), start).into_data().try_into_vec().unwrap();
        assert_eq!(window.len(), r * WINDOW.pow(3));
        for ri in 0..r {
            for (i, d) in (0..w * w * w).map(|i| (i as usize, [i / (w * w), (i / w) % w, i % w])) {
                let cell = [0, 1, 2].map(|a| start[a] + d[a]);
                if cell.iter().any(|&v| v < 0 || v >= t as i64) {
                    continue;
                }
                let [x, y, z] = cell.map(|v| v as usize);
                let want = dense[ri * t * t * t + (x * t + y) * t + z];
                let got = window[ri * WINDOW.pow(3) + i];
                assert!(
                    (got - want).abs() < 1e-4,
                    "window at {start:?}, rotation {ri}, cell {cell:?}: {got} against {want}"
                );
            }
        }
    }
    // A window whose whole region lies outside the grid scores zero.
    let outside: Vec<f32> = correlate_window(key, kernels, [t as i64 + 3; 3]).into_data().try_into_vec().unwrap();
    assert!(outside.len() == r * WINDOW.pow(3) && outside.iter().all(|&v| v == 0.0));
}

#[test]
fn coarse_to_fine_matches_dense_scoring_over_the_final_candidates() {
    let t = Transporter::new(tiny(), 2).unwrap();
    let cfg = t.config.model.clone();
    let model = t.model.valid();
    let device = t.device.clone().without_autodiff();
    for seed in 0..4 {
        let s = synthetic_sample(&t, 10 + seed);
        let scene = t4(&s.scene, cfg.in_channels, cfg.scene_res, &device);
        let crop = t4(&s.crop, cfg.in_channels, cfg.crop_res, &device);
        let out = model.forward(&t.geometry, scene.clone(), crop.clone(), s.proprio, None);
        let c2f = out.levels[1].argmax();
        let parent = out.levels[0].argmax();
        // Dense: the final-level kernels for the same candidate rotations over the whole grid.
        let (keys, queries, _) = model.features(&t.geometry, scene, crop, s.proprio);
        let rotations = &t.geometry.children[0][parent.rotation];
        let quats: Vec<_> = rotations.iter().map(|&r| t.geometry.grids[1].rotations[r as usize]).collect();
        let kernels = rotate_kernels(queries[1].clone(), &Arc::new(rotation_table(&quats, cfg.kernel_res(1))), &device);
        let dense: Vec<f32> = correlate_dense(keys[1].clone(), kernels).into_data().try_into_vec().unwrap();
        let tr = cfg.translation_res(1);
        let start = parent.cell.map(|c| 2 * c as i64 - 2);
        let mut best = (f32::NEG_INFINITY, 0usize, [0usize; 3]);
        for (ri, &r) in rotations.iter().enumerate() {
            for dx in 0..WINDOW as i64 {
                for dy in 0..WINDOW as i64 {
                    for dz in 0..WINDOW as i64 {
                        let cell = [start[0] + dx, start[1] + dy, start[2] + dz];
                        if cell.iter().any(|&v| v < 0 || v >= tr as i64) {
                            continue;
                        }
                        let cell = cell.map(|v| v as usize);
                        let v = dense[ri * tr * tr * tr + (cell[0] * tr + cell[1]) * tr + cell[2]];
                        if v > best.0 {
                            best = (v, r as usize, cell);
                        }
                    }
                }
            }
        }
        assert_eq!((c2f.rotation, c2f.cell), (best.1, best.2), "seed {seed}");
    }
}

#[test]
fn training_on_8_synthetic_samples_reaches_full_accuracy() {
    let guard = trained();
    let (t, samples, stats) = &*guard;
    assert!(stats.level_accuracy.iter().all(|&a| a == 1.0), "after {} steps: {stats:?}", stats.step);
    assert_eq!((stats.open_accuracy, stats.collide_accuracy), (1.0, 1.0), "{stats:?}");
    // Inference agrees: coarse to fine from the argmax, not from the labels.
    for s in samples {
        let (choices, open, collide) = t.predict(&s.scene, &s.crop, s.proprio);
        assert_eq!(choices, s.label.levels);
        assert_eq!((open, collide), (s.label.open, s.label.ignore_collisions));
    }
}

#[test]
fn checkpoints_round_trip_and_refuse_other_configs() {
    let dir = Scratch::absent("kt-ckpt");
    let mut t = Transporter::new(tiny(), 5).unwrap();
    let samples: Vec<_> = (0..2).map(|i| synthetic_sample(&t, 200 + i)).collect();
    t.train_step(&samples);
    t.save(&dir).unwrap();
    let back = Transporter::load(&dir, Some(&tiny_model())).unwrap();
    assert_eq!(back.step, 1);
    let device = t.device.clone().without_autodiff();
    let cfg = t.config.model.clone();
    let logits = |tr: &Transporter| -> Vec<f32> {
        let out = tr.model.valid().forward(
            &tr.geometry,
            t4(&samples[0].scene, cfg.in_channels, cfg.scene_res, &device),
            t4(&samples[0].crop, cfg.in_channels, cfg.crop_res, &device),
            samples[0].proprio,
            None,
        );
        out.levels[0].log_probs.clone().into_data().try_into_vec().unwrap()
    };
    assert_eq!(logits(&t), logits(&back));
    let other = KeyframeTransporterConfig { features: 12, ..tiny_model() };
    let err = Transporter::load(&dir, Some(&other)).err().unwrap().to_string();
    assert!(err.contains(&dir.display().to_string()) && err.contains("12") && err.contains("8"), "{err}");
    assert!(err.contains("in the checkpoint") && err.contains("in the requested config"), "{err}");
    let missing = Transporter::load(&dir.join("nope"), None).err().unwrap().to_string();
    assert!(missing.contains("config.json"), "{missing}");
}

#[test]
fn an_inference_model_loads_only_the_weights_and_chooses_what_its_trainer_chooses() {
    let dir = Scratch::absent("kt-infer");
    let mut t = Transporter::new(tiny(), 6).unwrap();
    let samples: Vec<_> = (0..3).map(|i| synthetic_sample(&t, 300 + i)).collect();
    t.train_step(&samples);
    t.task = Some("open_drawer".into());
    t.save(&dir).unwrap();
    let lean = policy::InferenceModel::load(&dir, Some(&tiny_model())).unwrap();
    assert_eq!((lean.step, lean.task.as_deref()), (1, Some("open_drawer")));
    assert_eq!(policy::train::param_shapes(&lean.model), shapes_of(&t));
    let inputs: Vec<(&[f32], &[f32], [f32; 2])> =
        samples.iter().map(|s| (&s.scene[..], &s.crop[..], s.proprio)).collect();
    // The same weights through the same forward pass: the very same choices, near-ties of the
    // barely trained model included.
    assert_eq!(lean.predict_batch(&inputs), t.predict_batch(&inputs));
    assert_eq!(lean.predict(inputs[1].0, inputs[1].1, inputs[1].2), t.predict(inputs[1].0, inputs[1].1, inputs[1].2));
    assert_eq!(policy::InferenceModel::of(&t).predict_batch(&inputs), t.predict_batch(&inputs));
    // A checkpoint of another config, and a damaged optimiser state (which inference does not
    // read, but a damaged checkpoint is refused whichever way it is read).
    let other = KeyframeTransporterConfig { features: 12, ..tiny_model() };
    let err = policy::InferenceModel::load(&dir, Some(&other)).err().unwrap().to_string();
    assert!(err.contains("in the checkpoint") && err.contains("12"), "{err}");
    let opt = dir.join("optimizer.bpk");
    let mut bytes = std::fs::read(&opt).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x40;
    std::fs::write(&opt, bytes).unwrap();
    let err = policy::InferenceModel::load(&dir, None).err().unwrap().to_string();
    assert!(err.contains("optimizer.bpk") && err.contains("checksum"), "{err}");
}

#[test]
fn labels_of_any_pose_are_among_their_parents_candidates() {
    use rand::{Rng, SeedableRng};
    let t = Transporter::new(tiny(), 0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for _ in 0..500 {
        let axis = harness::math::DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize();
        let pose = harness::math::DPose3::from_parts(
            harness::math::DVec3::new(
                rng.random_range(0.1..0.9),
                rng.random_range(0.1..0.9),
                rng.random_range(0.1..0.9),
            ),
            harness::math::DQuat::from_axis_angle(axis, rng.random_range(0.0..std::f64::consts::PI)),
        );
        let label = t.label_for(&pose, [0.0; 3], true, false).unwrap();
        let child = label.levels[1];
        assert!(t.geometry.children[0][label.levels[0].rotation].contains(&(child.rotation as u32)));
        assert_eq!(child.cell.map(|c| c / 2), label.levels[0].cell);
    }
}

/// Labels in the grid's first and last cells, at every level, with the first and last
/// rotations: the finer level's window reaches past the grid there, and its masked candidates
/// point at the same border cells as the label.
fn border_labels(t: &Transporter) -> Vec<policy::model::Label> {
    use policy::model::{Choice, Label};
    let (t0, t1) = (t.config.model.translation_res(0), t.config.model.translation_res(1));
    let last_rotation = t.geometry.grids[0].len() - 1;
    let mut labels = Vec::new();
    for (c0, c1) in [([0, 0, 0], [0, 0, 0]), ([t0 - 1; 3], [t1 - 1; 3]), ([0, t0 - 1, 0], [1, t1 - 2, 0])] {
        for r0 in [0, last_rotation] {
            let r1 = *t.geometry.children[0][r0].last().unwrap() as usize;
            labels.push(Label {
                levels: vec![Choice { cell: c0, rotation: r0 }, Choice { cell: c1, rotation: r1 }],
                open: true,
                ignore_collisions: false,
            });
        }
    }
    labels
}

#[test]
fn labels_in_border_cells_have_a_finite_loss() {
    let mut t = Transporter::new(tiny(), 3).unwrap();
    let base = synthetic_sample(&t, 21);
    for label in border_labels(&t) {
        let sample = TrainSample { label: label.clone(), ..base.clone() };
        let stats = t.train_step(&[sample]);
        // An untrained model's loss is about ln(36,864) + ln(2,592) + 2 ln 2 + the mask term,
        // near 20; a masked candidate taken for the label costs about 1e9.
        assert!(stats.loss.is_finite() && stats.loss < 100.0, "{label:?}: loss {}", stats.loss);
    }
}

#[test]
fn every_unmasked_candidate_is_found_at_its_own_index() {
    let t = Transporter::new(tiny(), 3).unwrap();
    let base = synthetic_sample(&t, 22);
    let device = compute_device();
    let c = t.config.model.in_channels;
    for label in border_labels(&t) {
        let scene = t4(&base.scene, c, t.config.model.scene_res, &device);
        let crop = t4(&base.crop, c, t.config.model.crop_res, &device);
        let out = t.model.valid().forward(&t.geometry, scene, crop, base.proprio, Some(&label));
        for (l, scores) in out.levels.iter().enumerate() {
            let log_probs: Vec<f32> = scores.log_probs.clone().into_data().convert::<f32>().try_to_vec().unwrap();
            let mut unmasked = 0;
            for (i, cand) in scores.candidates.iter().enumerate() {
                if log_probs[i] > -1e8 {
                    unmasked += 1;
                    assert_eq!(scores.index_of(cand), Some(i), "level {l}: candidate {i} {cand:?}");
                }
            }
            assert!(unmasked > 0);
            let target = scores.index_of(&label.levels[l]).expect("the label is a candidate");
            assert!(log_probs[target] > -1e8, "level {l}: the label {:?} maps to a masked candidate", label.levels[l]);
        }
    }
}

#[test]
fn the_key_network_downsamples_cell_centred_and_the_query_network_tool_centred() {
    let t = Transporter::new(tiny(), 1).unwrap();
    let shapes = policy::train::param_shapes(&t.model);
    let kernel = |net: &str| -> Vec<usize> {
        let (_, shape) = shapes
            .iter()
            .find(|(path, shape)| path.starts_with(net) && path.contains("down") && shape.len() == 5)
            .unwrap_or_else(|| panic!("no downsampling weight in {net}: {shapes:?}"));
        shape[2..].to_vec()
    };
    assert_eq!(kernel("key"), [4, 4, 4]);
    assert_eq!(kernel("query"), [3, 3, 3]);
    let unaligned = Transporter::new(training(tiny_model().with_align_key_cells(false)), 1).unwrap();
    let shapes = policy::train::param_shapes(&unaligned.model);
    assert!(shapes.iter().any(|(p, s)| p.starts_with("key") && p.contains("down") && s[2..] == [3, 3, 3]));
    // Both networks read RGB, occupancy and offsets.
    let first = |net: &str| shapes_of(&t).into_iter().find(|(p, s)| p.starts_with(net) && s.len() == 5).unwrap().1;
    assert_eq!((first("key")[1], first("query")[1]), (7, 7));
}

/// At initialisation the inputs reach the open / collide head only (the gains start at 1, see
/// the next test); without `proprio` they reach nothing.
#[test]
fn the_gripper_state_and_time_reach_the_scores_only_with_proprio() {
    for proprio in [true, false] {
        let t = Transporter::new(training(tiny_model().with_proprio(proprio)), 6).unwrap();
        let s = synthetic_sample(&t, 31);
        let device = t.device.clone().without_autodiff();
        let logits = |p: [f32; 2]| -> Vec<f32> {
            let out = t.model.valid().forward(
                &t.geometry,
                t4(&s.scene, t.config.model.in_channels, t.config.model.scene_res, &device),
                t4(&s.crop, t.config.model.in_channels, t.config.model.crop_res, &device),
                p,
                None,
            );
            let mut v: Vec<f32> = out.levels[0].log_probs.clone().into_data().try_into_vec().unwrap();
            v.extend(out.open.into_data().try_into_vec::<f32>().unwrap());
            v
        };
        let base = logits([1.0, 1.0]);
        for other in [[-1.0, 1.0], [1.0, -1.0]] {
            let moved = logits(other);
            let change = base.iter().zip(&moved).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
            if proprio {
                assert!(change > 1e-4, "{other:?} changes the scores by only {change}");
            } else {
                assert_eq!(change, 0.0, "without proprio, {other:?} changed the scores");
            }
        }
    }
}

#[test]
fn the_proprio_gains_start_at_one_and_learn_to_depend_on_the_gripper_state() {
    let mut t = Transporter::new(tiny(), 8).unwrap();
    let s = synthetic_sample(&t, 33);
    let device = t.device.clone().without_autodiff();
    let level0 = |t: &Transporter, p: [f32; 2]| -> Vec<f32> {
        let out = t.model.valid().forward(
            &t.geometry,
            t4(&s.scene, t.config.model.in_channels, t.config.model.scene_res, &device),
            t4(&s.crop, t.config.model.in_channels, t.config.model.crop_res, &device),
            p,
            None,
        );
        out.levels[0].log_probs.clone().into_data().try_into_vec().unwrap()
    };
    let change = |t: &Transporter| {
        let (a, b) = (level0(t, [1.0, 1.0]), level0(t, [-1.0, -0.5]));
        a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0f32, f32::max)
    };
    // Gains of exactly 1: the translation and rotation scores ignore the gripper state at first.
    assert_eq!(change(&t), 0.0, "the untrained gains already depend on the gripper state");
    let batch: Vec<TrainSample> =
        (0..2).map(|i| TrainSample { proprio: [1.0 - 2.0 * i as f32, 0.5], ..synthetic_sample(&t, 33 + i) }).collect();
    for _ in 0..3 {
        t.train_step(&batch);
    }
    assert!(change(&t) > 1e-5, "after training the gains still ignore the gripper state: {}", change(&t));
}

#[test]
fn the_mask_loss_is_summed_over_the_labelled_voxels() {
    let t = Transporter::new(tiny(), 7).unwrap();
    let base = synthetic_sample(&t, 41);
    let n = t.config.model.crop_res.pow(3);
    let with = |label: i8| TrainSample { mask_labels: Some(vec![label; n]), ..base.clone() };
    let loss = |s: TrainSample| t.evaluate(&[s]).loss;
    let unlabelled = loss(with(-1));
    // Every voxel labelled 0, then every voxel labelled 1: per voxel the two errors are
    // s^2 and (1 - s)^2, at least 1/2 together, so the two mask terms add to at least n / 2
    // under a sum (a mean would give at least 1/2).
    let both = (loss(with(0)) - unlabelled) + (loss(with(1)) - unlabelled);
    assert!(both >= 0.5 * n as f64 - 1e-3, "mask terms {both} over {n} voxels");
    assert!(both <= n as f64 + 1e-3, "mask terms {both} over {n} voxels");
}

#[test]
fn held_out_statistics_without_autodiff_equal_the_training_steps_own() {
    let mut t = Transporter::new(tiny(), 11).unwrap();
    let n = t.config.model.crop_res.pow(3);
    // Mask labels of all three kinds, so the mask term (built on the evaluation's device) counts.
    let batch: Vec<TrainSample> = (0..t.config.batch_size.max(2))
        .map(|i| {
            let s = synthetic_sample(&t, 50 + i as u64);
            TrainSample { mask_labels: Some((0..n).map(|v| (v % 3) as i8 - 1).collect()), ..s }
        })
        .collect();
    let held_out = t.evaluate(&batch);
    // The step reports its batch's loss and accuracies before its own update.
    let step = t.train_step(&batch);
    let rel = (held_out.loss - step.loss).abs() / step.loss.abs().max(1e-12);
    assert!(rel < 1e-5, "held-out loss {} against the step's {}", held_out.loss, step.loss);
    assert_eq!(held_out.level_exact, step.level_accuracy, "teacher-forced choices differ");
    assert_eq!(held_out.open_accuracy, step.open_accuracy);
    assert_eq!(held_out.collide_accuracy, step.collide_accuracy);
    // After the update, evaluation reads the new weights, not a copy taken earlier.
    assert_ne!(t.evaluate(&batch).loss, held_out.loss, "evaluation did not see the step's update");
}
