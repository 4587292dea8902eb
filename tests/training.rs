//! The policy trained on recorded demos of a real task: rendered, fused and voxelized scenes,
//! in-hand crops of the real gripper and labels from the scripted keyframes, not the synthetic
//! samples of the policy crate's own tests.

mod common;
use common::Scratch;
use harness::demo::{record_demos, DemoAugmentation, DemoBatch, DemoConfig, Split};
use harness::eval::Variations;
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

    let mut last = None;
    for _ in 0..400 {
        let stats = t.train_step(&data.samples);
        let done = stats.level_accuracy.iter().all(|&a| a == 1.0)
            && stats.open_accuracy == 1.0
            && stats.collide_accuracy == 1.0;
        last = Some(stats);
        if done {
            break;
        }
    }
    let stats = last.expect("at least one step");
    assert!(
        stats.level_accuracy.iter().all(|&a| a == 1.0) && (stats.open_accuracy, stats.collide_accuracy) == (1.0, 1.0),
        "after {} steps: {stats:?}",
        stats.step
    );
    eprintln!("{} samples learned in {} steps", data.samples.len(), stats.step);
    // Free coarse-to-fine inference, not the teacher-forced scores, finds every label.
    for (i, s) in data.samples.iter().enumerate() {
        let (choices, open, collide) = t.predict(&s.scene, &s.crop, s.proprio);
        assert_eq!(choices, s.label.levels, "sample {i} (keyframe {})", s.keyframe);
        assert_eq!(
            (open, collide),
            (s.label.open, s.label.ignore_collisions),
            "sample {i}'s gripper and collision flags"
        );
    }
}
