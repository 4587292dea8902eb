//! Demo recording: MCAP round trip, damaged files, the reference Python reader, determinism,
//! keyframe discovery, and resetting test episodes from their recorded seed.

mod common;
use common::Scratch;

use harness::demo::keyframes::{discover, STOPPED_VELOCITY};
use harness::demo::{
    play_script, read_episode, record_episode, write_mcap, DemoConfig, RecordedEpisode, SampleStream, Split,
};
use harness::env::{Env, EnvConfig, RolloutHooks, StepHooks, StepResult};
use harness::observation::{capture, Observation};
use harness::render::Renderer;
use harness::World;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

static RENDERER: Mutex<Option<Renderer>> = Mutex::new(None);

fn record(task: &str, seed: u64, split: Split) -> RecordedEpisode {
    let mut guard = RENDERER.lock().unwrap_or_else(|e| e.into_inner());
    let r = guard.get_or_insert_with(|| Renderer::new(128, 128, 4).expect("a wgpu adapter (mesa-vulkan-drivers)"));
    let t = tasks::by_name(task).unwrap();
    record_episode(t, seed, 0, split, &DemoConfig::default(), r).unwrap()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-demos-{name}"))
}

fn written(task: &str, seed: u64, split: Split, dir: &Path) -> (RecordedEpisode, PathBuf) {
    let ep = record(task, seed, split);
    assert!(ep.success, "{task} seed {seed}: {:?}", ep.failure);
    let path = dir.join(format!("{task}_{seed}.mcap"));
    write_mcap(&ep, "test", &path).unwrap();
    (ep, path)
}

#[test]
fn round_trip_keeps_images_and_actions_exactly() {
    let dir = scratch("round-trip");
    let (ep, path) = written("close_jar", 1, Split::Train, &dir);
    let back = read_episode(&path).unwrap();
    assert_eq!(back.frames.len(), ep.frames.len());
    assert_eq!(back.actions, ep.actions);
    for (fa, fb) in ep.frames.iter().zip(&back.frames) {
        let (a, b) = (&fa.observation, &fb.observation);
        assert_eq!(a.images.len(), 4);
        for (ia, ib) in a.images.iter().zip(&b.images) {
            assert_eq!(ia.name, ib.name);
            assert_eq!(ia.rgb, ib.rgb);
            assert_eq!(ia.depth, ib.depth);
            assert_eq!(ia.intrinsics, ib.intrinsics);
            assert_eq!(ia.far, ib.far);
            let (pa, pb) = (ia.pose, ib.pose);
            assert_eq!((pa.translation, pa.rotation), (pb.translation, pb.rotation));
        }
        assert_eq!(a.joint_positions, b.joint_positions);
        assert_eq!(a.joint_velocities, b.joint_velocities);
        assert_eq!(a.tcp.translation, b.tcp.translation);
        assert_eq!(a.gripper_open_fraction, b.gripper_open_fraction);
        assert_eq!(a.gripper_open, b.gripper_open);
        assert_eq!(a.step, b.step);
        assert_eq!(fa.ignore_collisions, fb.ignore_collisions);
    }
    assert_eq!(back.task(), Some("close_jar"));
    assert_eq!(back.seed(), Some(1));
    for key in ["split", "variation", "success", "config", "git_commit"] {
        assert!(back.metadata.contains_key(key), "metadata lacks {key}");
    }
    // The adapter that drew the images, as the renderer names it (a software one here, or a GPU).
    assert_eq!(back.metadata.get("renderer"), Some(&ep.renderer));
    assert!(!ep.renderer.is_empty(), "the renderer's adapter is named");
    // One sample per keyframe, each from the frame the previous keyframe ended on.
    let samples = back.samples();
    assert_eq!(samples.len(), ep.actions.len());
    assert_eq!(samples[0].observation.time, back.frames[0].observation.time);
    for w in samples.windows(2) {
        assert_eq!(w[1].observation, w[0].next_observation);
    }
    let streamed: Vec<_> = SampleStream::open(&dir).unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(streamed.len(), samples.len());
    demo_augmentation_adds_frames_towards_each_keyframe(&back);
    near_frames_are_left_out(&back);
    let augmented: Vec<_> =
        SampleStream::open(&dir).unwrap().with_demo_augmentation(3).collect::<Result<_, _>>().unwrap();
    assert_eq!(augmented, back.samples_every(3));
    let away = harness::demo::DemoAugmentation { every: 2, min_distance: 0.03 };
    let streamed_away: Vec<_> =
        SampleStream::open(&dir).unwrap().with_augmentation(away).collect::<Result<_, _>>().unwrap();
    assert_eq!(streamed_away, back.samples_with(away));
}

/// PerAct's demo augmentation: every k-th dense frame of a keyframe's motion is a sample
/// towards that keyframe; k = 1 takes every frame, and a larger k a subset starting at the
/// keyframe's own start frame.
fn demo_augmentation_adds_frames_towards_each_keyframe(ep: &harness::demo::Episode) {
    let keyframes = ep.samples();
    assert_eq!(ep.samples_every(0), keyframes);
    let all = ep.samples_every(1);
    let mut from = 0;
    let mut expected = 0;
    for a in &ep.actions {
        expected += (a.frame - from).max(1);
        from = a.frame;
    }
    assert_eq!(all.len(), expected);
    assert!(all.len() > 2 * keyframes.len(), "{} dense samples for {} keyframes", all.len(), keyframes.len());
    for s in &all {
        let k = keyframes.iter().find(|k| k.index == s.index).unwrap();
        assert_eq!((&s.action, &s.next_observation, s.reached_pose), (&k.action, &k.next_observation, k.reached_pose));
        // Taken on the way: at or after the keyframe's start, before its end.
        let still = k.observation.time == k.next_observation.time;
        assert!(s.observation.time >= k.observation.time && (s.observation.time < k.next_observation.time || still));
    }
    let every3 = ep.samples_every(3);
    assert!(every3.len() < all.len() && every3.len() >= keyframes.len());
    for k in &keyframes {
        let first = every3.iter().find(|s| s.index == k.index).unwrap();
        assert_eq!(first, k, "each keyframe's own sample comes first");
    }
    // Only the keyframes' own samples are marked as their start: one per keyframe.
    assert!(keyframes.iter().all(|k| k.keyframe_start));
    let starts: Vec<_> = all.iter().filter(|s| s.keyframe_start).cloned().collect();
    assert_eq!(starts, keyframes, "the dense frames are not keyframe starts");
}

/// Leaving out the dense frames near their keyframe: exactly those closer than the distance go,
/// each keyframe's own sample stays however near it starts, and no distance or 0 is PerAct's.
fn near_frames_are_left_out(ep: &harness::demo::Episode) {
    use harness::demo::DemoAugmentation;
    let all = ep.samples_every(1);
    let keyframes = ep.samples();
    assert_eq!(ep.samples_with(DemoAugmentation { every: 1, min_distance: 0.0 }), all);
    // Farther than any motion: only the keyframes' own samples are left.
    assert_eq!(ep.samples_with(DemoAugmentation { every: 1, min_distance: 100.0 }), keyframes);
    let d = 0.03;
    let kept = ep.samples_with(DemoAugmentation { every: 1, min_distance: d });
    let near = |s: &harness::demo::Sample| s.observation.tcp.translation.distance(s.reached_pose.translation) < d;
    let is_start = |s: &harness::demo::Sample| keyframes.iter().any(|k| k == s);
    let expected: Vec<_> = all.iter().filter(|s| is_start(s) || !near(s)).cloned().collect();
    assert!(expected.len() < all.len(), "the demo has dense frames within {d} m of their keyframe");
    assert!(expected.len() > keyframes.len(), "and dense frames farther than {d} m");
    assert_eq!(kept, expected);
}

#[test]
fn damaged_files_give_errors_naming_the_file() {
    let dir = scratch("damaged");
    let (_, path) = written("push_buttons", 2, Split::Train, &dir);
    let bytes = std::fs::read(&path).unwrap();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("truncated", bytes[..bytes.len() / 2].to_vec()),
        ("corrupted", {
            let mut b = bytes.clone();
            let mid = b.len() / 2;
            for x in &mut b[mid..mid + 4096] {
                *x ^= 0x5a;
            }
            b
        }),
        ("empty", Vec::new()),
        ("not mcap", b"this is not an mcap file".to_vec()),
    ];
    for (what, data) in cases {
        let p = dir.join(format!("{what}.mcap"));
        std::fs::write(&p, data).unwrap();
        let e = read_episode(&p).err().unwrap_or_else(|| panic!("{what} file was read without error"));
        assert!(e.to_string().contains(&p.display().to_string()), "{what}: {e}");
    }
    let e = read_episode(&dir.join("missing.mcap")).unwrap_err().to_string();
    assert!(e.contains("missing.mcap"), "{e}");
    // The stream reports the damaged files instead of stopping at them or panicking.
    let results: Vec<_> = SampleStream::open(&dir).unwrap().collect();
    assert!(results.iter().any(|r| r.is_ok()));
    assert_eq!(results.iter().filter(|r| r.is_err()).count(), 4);
}

#[test]
fn the_python_mcap_reader_reads_the_files() {
    let dir = scratch("python");
    let (ep, path) = written("reach_and_drag", 0, Split::Train, &dir);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_mcap.py");
    let out = std::process::Command::new("python3").arg(&script).arg(&path).output().expect("python3 runs");
    assert!(
        out.status.success(),
        "the Python mcap reader failed (pip install mcap): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames = ep.frames.len() as u64;
    let topics = v["topics"].as_object().unwrap();
    for cam in ["front", "left_shoulder", "right_shoulder", "wrist"] {
        for (suffix, schema) in [
            ("image", "foxglove.RawImage"),
            ("depth", "foxglove.RawImage"),
            ("calibration", "foxglove.CameraCalibration"),
        ] {
            let t = &topics[&format!("/camera/{cam}/{suffix}")];
            assert_eq!(t["schema"], schema);
            assert_eq!(t["message_encoding"], "protobuf");
            assert_eq!(t["count"].as_u64(), Some(frames));
        }
    }
    assert_eq!(topics["/tf"]["schema"], "foxglove.FrameTransforms");
    assert_eq!(topics["/tf"]["count"].as_u64(), Some(frames));
    assert_eq!(topics["/robot/state"]["message_encoding"], "json");
    assert_eq!(topics["/robot/state"]["count"].as_u64(), Some(frames));
    assert_eq!(topics["/keyframe/action"]["count"].as_u64(), Some(ep.actions.len() as u64));
    assert_eq!(topics.len(), 12 + 3);
    assert_eq!(v["message_count"].as_u64(), Some(frames * 14 + ep.actions.len() as u64));
    assert_eq!(v["metadata"]["episode"]["task"], "reach_and_drag");
    assert_eq!(v["metadata"]["episode"]["seed"], "0");
}

#[test]
fn the_same_seed_gives_the_same_file() {
    let dir = scratch("same");
    let (_, a) = written("stack_blocks", 4, Split::Train, &dir);
    let b_dir = scratch("same-b");
    let (_, b) = written("stack_blocks", 4, Split::Train, &b_dir);
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}

const TASKS: [&str; 7] = [
    "open_drawer",
    "slide_block_to_color_target",
    "close_jar",
    "reach_and_drag",
    "stack_blocks",
    "place_wine_at_rack_location",
    "push_buttons",
];

/// One unrendered frame: simulated time, binary gripper state, arm joint velocities.
#[derive(Debug, Clone, PartialEq)]
struct State {
    time: f64,
    gripper_open: bool,
    joint_velocities: Vec<f64>,
}

fn slow(s: &State) -> bool {
    s.joint_velocities.iter().all(|v| v.abs() <= STOPPED_VELOCITY)
}

/// Every frame a recorder could take, unrendered and unfiltered: the reset frame, every
/// physics step of the arm, and the frame after each keyframe (which, as in the recorder,
/// replaces the last arm step's frame when no gripper motion separates the two).
#[derive(Default)]
struct EveryStep {
    frames: Vec<State>,
    /// Index in `frames` of the frame each keyframe ended on.
    keyframes: Vec<usize>,
}

impl EveryStep {
    fn take(&mut self, w: &World) {
        let o = capture(w, None, &[], 0).unwrap();
        if self.frames.last().is_some_and(|f| f.time == o.time) {
            self.frames.pop();
        }
        self.frames.push(State { time: o.time, gripper_open: o.gripper_open, joint_velocities: o.joint_velocities });
    }
}

impl StepHooks for EveryStep {
    fn arm_step(&mut self, w: &World) {
        self.take(w);
    }
}

impl RolloutHooks for EveryStep {
    fn reset(&mut self, env: &Env, _: &Observation) {
        self.take(env.world().unwrap());
    }
    fn step(&mut self, env: &Env, _: &harness::Keyframe, _: &StepResult) {
        self.take(env.world().unwrap());
        self.keyframes.push(self.frames.len() - 1);
    }
}

/// The scripted demo of `task` for `seed`, every physics step kept (no rendering: cheap).
fn every_step(task: &str, seed: u64) -> EveryStep {
    let mut env = Env::new(
        tasks::by_name(task).unwrap(),
        EnvConfig { render: false, stop_at_success: false, ..Default::default() },
    );
    let mut hooks = EveryStep::default();
    assert!(play_script(&mut env, seed, 0, &mut hooks).success, "{task} seed {seed}");
    hooks
}

/// PerAct's keyframe heuristic (a stop below STOPPED_VELOCITY, a gripper change, the last
/// frame) on dense frames finds exactly the frames the scripted keyframes ended on.
///
/// On *every* physics frame (240 Hz) it cannot: each motion starts and ends on a trapezoidal
/// speed profile, so for about 5 steps after a start and before an end the arm is already
/// below the stop threshold, and the heuristic fires there (frame 2 of every episode, a few
/// frames before each keyframe, a few after it; and its 4-frame refractory buffer can then
/// hide the true end). The recorder therefore keeps dense frames only while the arm moves
/// faster than the threshold (record.rs, `arm_step`), and cannot be told to keep every frame.
/// So this test checks, in turn:
/// 1. on unfiltered frames, the precise relation: every discovered keyframe is a scripted
///    keyframe or a frame below the stop threshold, and every scripted keyframe is found at
///    most the slow tail of its motion early (a discovered keyframe at or before it with every
///    frame between below the threshold);
/// 2. at the recorder's densest setting (`dense_every` 1), that it drops exactly the slow
///    arm steps and nothing else, and that discovery on its file gives the scripted keyframes;
/// 3. the same on files at the default frame rate, on every task.
#[test]
fn keyframe_discovery_recovers_the_scripted_keyframes() {
    for task in TASKS {
        for seed in [0, 2] {
            let all = every_step(task, seed);
            let (frames, scripted) = (&all.frames, &all.keyframes);
            let open: Vec<bool> = frames.iter().map(|f| f.gripper_open).collect();
            let vel: Vec<Vec<f64>> = frames.iter().map(|f| f.joint_velocities.clone()).collect();
            let found = discover(&open, &vel);
            for &d in &found {
                assert!(scripted.contains(&d) || slow(&frames[d]), "{task} seed {seed}: keyframe {d} while moving");
            }
            for &k in scripted {
                let early = found.iter().filter(|&&d| d <= k).max();
                let early = early.unwrap_or_else(|| panic!("{task} seed {seed}: keyframe {k} not found"));
                assert!(
                    frames[*early..=k].iter().all(slow),
                    "{task} seed {seed}: keyframe {k} found only at {early}, before the arm slowed"
                );
            }
        }
    }

    let dir = scratch("keyframes");
    // Images play no part in discovery: small ones keep a frame per physics step affordable.
    let size = 8;
    let mut renderer = Renderer::new(size, size, 4).expect("a wgpu adapter (mesa-vulkan-drivers)");
    let densest = DemoConfig { image_size: size, dense_every: 1 };
    let default = DemoConfig { image_size: size, ..DemoConfig::default() };
    // Two episodes at the densest setting: one with a gripper change (open_drawer), one without.
    let densest_cases = [("slide_block_to_color_target", 2, &densest), ("open_drawer", 0, &densest)];
    for (task, seed, config) in
        densest_cases.into_iter().chain(TASKS.iter().flat_map(|&t| [(t, 0, &default), (t, 2, &default)]))
    {
        let what = format!("{task} seed {seed} every {}", config.dense_every);
        let ep = record_episode(tasks::by_name(task).unwrap(), seed, 0, Split::Train, config, &mut renderer).unwrap();
        assert!(ep.success, "{what}: {:?}", ep.failure);
        if config.dense_every == 1 {
            // The recorder kept the reset frame, each keyframe's frame, and every arm step
            // above the stop threshold: nothing else, nothing less.
            let all = every_step(task, seed);
            let kept: Vec<&State> = all
                .frames
                .iter()
                .enumerate()
                .filter(|(i, f)| *i == 0 || all.keyframes.contains(i) || !slow(f))
                .map(|(_, f)| f)
                .collect();
            let recorded: Vec<State> = ep
                .frames
                .iter()
                .map(|f| State {
                    time: f.observation.time,
                    gripper_open: f.observation.gripper_open,
                    joint_velocities: f.observation.joint_velocities.clone(),
                })
                .collect();
            assert_eq!(recorded.len(), kept.len(), "{what}: frame count");
            assert!(recorded.iter().zip(&kept).all(|(a, b)| a == *b), "{what}: recorded frames differ");
            assert!(recorded.len() > 20 * ep.actions.len(), "{what}: {} frames is not dense", recorded.len());
        }
        let path = dir.join(format!("{task}_{seed}_{}.mcap", config.dense_every));
        write_mcap(&ep, "test", &path).unwrap();
        let back = read_episode(&path).unwrap();
        let scripted: Vec<usize> = back.actions.iter().map(|a| a.frame).collect();
        assert_eq!(scripted.len(), back.actions.len());
        assert_eq!(back.discovered_keyframes(), scripted, "{what}");
    }
}

/// Episode seeds are distinct over indices, base seeds (small, around 2^32 and 2^63, and up to
/// u64::MAX, where the arithmetic wraps) and splits, and fit JSON numbers exactly. Indices are
/// episode counts a run can have: at index u64::MAX the mixing does alias (train episode 1 of
/// base 2^63 + 1 and train episode u64::MAX of base 2^63 - 1 share a seed).
#[test]
fn episode_seeds_never_collide_across_indices_base_seeds_and_splits() {
    let bases: Vec<u64> = (0..40)
        .chain((1u64 << 32) - 5..(1 << 32) + 5)
        .chain((1u64 << 63) - 5..(1 << 63) + 5)
        .chain(u64::MAX - 40..=u64::MAX)
        .collect();
    let mut seen = std::collections::HashMap::new();
    for split in [Split::Train, Split::Test] {
        for &base in &bases {
            for i in (0..150).chain([9_999, 99_999, 999_999]) {
                let s = split.episode_seed(base, i);
                assert_eq!(s, split.episode_seed(base, i));
                assert!(s < 1 << 53, "{split:?} base {base} episode {i}: seed {s} is not exact in JSON");
                assert_eq!(s % 2 == 1, split == Split::Test, "{split:?} seeds have the split's parity");
                if let Some(other) = seen.insert(s, (split, base, i)) {
                    panic!("seed {s} of {split:?} base {base} episode {i} is also {other:?}'s");
                }
            }
        }
    }
}

/// A test episode is not a training episode in disguise: the test seed of an index builds
/// another scene than the training seed of the same index (the two seeds differ only in
/// their lowest bit, which a task deriving its scene from `seed / 2` or `seed as f32` loses).
#[test]
fn test_seeds_build_other_scenes_than_train_seeds() {
    for task in TASKS {
        let t = tasks::by_name(task).unwrap();
        let mut scenes = HashSet::new();
        for i in 0..3 {
            for split in [Split::Train, Split::Test] {
                let seed = split.episode_seed(0, i);
                let inst = harness::task::instantiate(t.as_ref(), seed, 0).unwrap();
                let poses: Vec<String> = inst
                    .world
                    .objects()
                    .iter()
                    .enumerate()
                    .map(|(k, o)| format!("{} {:?}", o.name, inst.world.object_pose(k).translation))
                    .collect();
                assert!(scenes.insert(poses), "{task}: {split:?} episode {i} (seed {seed}) repeats another scene");
            }
        }
    }
}

/// `kt demos` names each file by its split, index, variation and seed; the file's metadata
/// says the same; the seed is the split's seed for that index under the base seed; and an
/// episode reset from the recorded seed and variation gives the recorded first observation,
/// images included, and places every object where the first frame has it, bit for bit.
#[test]
fn demo_files_are_named_by_their_seed_and_reset_to_their_first_frame() {
    let dir = scratch("kt-demos");
    let (task, base, size) = ("place_wine_at_rack_location", u64::MAX - 1, 16u32);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_kt"))
        .args(["demos", "--task", task, "--episodes", "2", "--split", "test", "--variation", "all"])
        .args(["--seed", &base.to_string(), "--size", &size.to_string(), "--out"])
        .arg(&dir)
        .output()
        .expect("kt runs");
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let t = tasks::by_name(task).unwrap();
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join(task)).unwrap().map(|e| e.unwrap().path()).collect();
    names.sort();
    assert_eq!(names.len(), 2, "{names:?}");
    let mut env = Env::new(t.clone(), EnvConfig { render: true, image_size: size, ..Default::default() });
    for (i, path) in names.iter().enumerate() {
        let v = i % t.variation_count();
        let seed = Split::Test.episode_seed(base, i as u64);
        let name = path.file_name().unwrap().to_str().unwrap();
        assert_eq!(name, format!("test_{i:04}_v{v}_seed_{seed}.mcap"));
        let ep = read_episode(path).unwrap();
        assert_eq!(ep.task(), Some(task));
        assert_eq!(ep.seed(), Some(seed), "{name}");
        assert_eq!(ep.variation(), Some(v), "{name}");
        assert_eq!(ep.metadata["split"], "test", "{name}");

        let (observation, _) = env.reset(seed, v).unwrap();
        let first = &ep.frames[0];
        let recorded = &first.observation;
        // File stamps are whole nanoseconds.
        assert!((observation.time - recorded.time).abs() < 1e-9, "{name}: {} vs {}", observation.time, recorded.time);
        assert_eq!(observation, Observation { time: observation.time, ..recorded.clone() }, "{name}");
        assert_eq!(observation.images.len(), 4);
        let world = env.world().unwrap();
        for (k, o) in world.objects().iter().enumerate() {
            let recorded = first.transforms[&format!("obj/{}", o.name)];
            let now = world.object_pose(k);
            assert_eq!(recorded.translation, now.translation, "{name}: {}", o.name);
            assert_eq!(recorded.rotation, now.rotation, "{name}: {}", o.name);
        }
    }
}
