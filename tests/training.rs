//! The policy trained on recorded demos of a real task: rendered, fused and voxelized scenes,
//! in-hand crops of the real gripper and labels from the scripted keyframes, not the synthetic
//! samples of the policy crate's own tests.

mod common;
use common::Scratch;
use harness::demo::{record_demos, DemoAugmentation, DemoBatch, DemoConfig, Split};
use harness::eval::Variations;
use harness::voxel::SCENE_MIN;
use policy::data::load_demo_samples;
use policy::{KeyframeTransporterConfig, TrainingConfig, Transporter};

#[test]
fn training_on_recorded_open_drawer_demos_without_augmentation_reaches_full_accuracy_at_every_level() {
    let demos = Scratch::new("kt-train-real");
    let task = tasks::by_name("open_drawer").expect("open_drawer is a task");
    let batch = DemoBatch {
        episodes: 5,
        base_seed: 0,
        split: Split::Train,
        variations: Variations::One(0),
        config: DemoConfig::default(),
        git_commit: "test".into(),
    };
    let report = record_demos(task, &batch, &demos, &|| {}).expect("the demos record");
    assert_eq!((report.written.len(), report.failed.len()), (5, 0), "{:?}", report.failed);

    // Two levels (8^3 -> 16^3 cells, 72 -> 576 rotations), no bi-equivariant augmentation and
    // no demo augmentation: the keyframes themselves, to be learned exactly.
    let model = KeyframeTransporterConfig::new(2, 16, 5, 0, 8, vec![8, 16]).with_head_hidden(32);
    let mut t = Transporter::new(TrainingConfig::new(model).with_learning_rate(3e-3).with_augment(false), 11)
        .expect("a valid config");
    let data =
        load_demo_samples(&t, &demos, "open_drawer", Split::Train, false, DemoAugmentation::default(), &mut |e| {
            panic!("no file is skipped: {e}")
        })
        .expect("samples from the demos");
    // Three keyframes a demo (in front of the handle, on it, pulled out), all inside the scene.
    assert_eq!((data.samples.len(), data.outside), (15, 0));
    let labels: std::collections::HashSet<_> = data.samples.iter().map(|s| format!("{:?}", s.label.levels)).collect();
    assert!(labels.len() >= 10, "the keyframes should not share labels: {labels:?}");

    // Each label is its demo keyframe's: the finest cell holds the reached tool position, and
    // the gripper is open only in front of the handle (one keyframe of three).
    let cell = t.config.model.cell(t.config.model.levels - 1);
    for (i, s) in data.samples.iter().enumerate() {
        let finest = s.label.levels.last().expect("a level").cell;
        let p = s.action.translation;
        for (k, x) in [p.x, p.y, p.z].into_iter().enumerate() {
            let low = SCENE_MIN[k] as f64 + finest[k] as f64 * cell;
            assert!((low - 1e-9..=low + cell + 1e-9).contains(&x), "sample {i}: {x} on axis {k}, its cell from {low}");
        }
    }
    assert_eq!(data.samples.iter().filter(|s| s.label.open).count(), 5);

    // Trained until free coarse-to-fine inference (not the teacher-forced scores of the step,
    // which are the model's before that step's update) finds every label and both flags.
    let all_found = |t: &Transporter| {
        data.samples.iter().all(|s| {
            let (choices, open, collide) = t.predict(&s.scene, &s.crop, s.proprio);
            choices == s.label.levels && (open, collide) == (s.label.open, s.label.ignore_collisions)
        })
    };
    let mut steps = 0;
    while steps < 400 {
        let stats = t.train_step(&data.samples);
        steps += 1;
        let scored = stats.level_accuracy.iter().all(|&a| a == 1.0)
            && (stats.open_accuracy, stats.collide_accuracy) == (1.0, 1.0);
        if scored && all_found(&t) {
            break;
        }
    }
    eprintln!("{} samples learned in {steps} steps", data.samples.len());
    for (i, s) in data.samples.iter().enumerate() {
        let (choices, open, collide) = t.predict(&s.scene, &s.crop, s.proprio);
        assert_eq!(choices, s.label.levels, "sample {i} after {steps} steps");
        assert_eq!((open, collide), (s.label.open, s.label.ignore_collisions), "sample {i}'s flags");
    }
}
