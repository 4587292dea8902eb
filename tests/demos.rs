//! Demo recording: MCAP round trip, damaged files, the reference Python reader, determinism,
//! keyframe discovery, and resetting test episodes from their recorded seed.

use harness::demo::{read_episode, record_episode, write_mcap, DemoConfig, RecordedEpisode, SampleStream, Split};
use harness::render::Renderer;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

static RENDERER: Mutex<Option<Renderer>> = Mutex::new(None);

fn record(task: &str, seed: u64, split: Split) -> RecordedEpisode {
    let mut guard = RENDERER.lock().unwrap_or_else(|e| e.into_inner());
    let r = guard.get_or_insert_with(|| Renderer::new(128, 128, 4).expect("a wgpu adapter (mesa-vulkan-drivers)"));
    let t = tasks::by_name(task).unwrap();
    record_episode(t, seed, 0, split, &DemoConfig::default(), r).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kt-demos-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
    // One sample per keyframe, each from the frame the previous keyframe ended on.
    let samples = back.samples();
    assert_eq!(samples.len(), ep.actions.len());
    assert_eq!(samples[0].observation.time, back.frames[0].observation.time);
    for w in samples.windows(2) {
        assert_eq!(w[1].observation, w[0].next_observation);
    }
    let streamed: Vec<_> = SampleStream::open(&dir).unwrap().collect::<Result<_, _>>().unwrap();
    assert_eq!(streamed.len(), samples.len());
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

#[test]
fn keyframe_discovery_recovers_the_scripted_keyframes() {
    let dir = scratch("keyframes");
    for task in [
        "open_drawer",
        "slide_block_to_color_target",
        "close_jar",
        "reach_and_drag",
        "stack_blocks",
        "place_wine_at_rack_location",
        "push_buttons",
    ] {
        for seed in [0, 2] {
            let (_, path) = written(task, seed, Split::Train, &dir);
            let ep = read_episode(&path).unwrap();
            let scripted: Vec<usize> = ep.actions.iter().map(|a| a.frame).collect();
            assert_eq!(ep.discovered_keyframes(), scripted, "{task} seed {seed}");
        }
    }
}

#[test]
fn a_test_episode_resets_to_the_recorded_scene_bit_for_bit() {
    let dir = scratch("reset");
    let seed = Split::Test.episode_seed(7, 3);
    assert_eq!(seed % 2, 1, "test seeds are odd");
    assert_ne!(Split::Train.episode_seed(7, 3), seed);
    let (_, path) = written("place_wine_at_rack_location", seed, Split::Test, &dir);
    let ep = read_episode(&path).unwrap();
    let t = tasks::by_name(ep.task().unwrap()).unwrap();
    let inst = harness::task::instantiate(t.as_ref(), ep.seed().unwrap(), ep.variation().unwrap()).unwrap();
    let first = &ep.frames[0];
    for (i, o) in inst.world.objects().iter().enumerate() {
        let recorded = first.transforms[&format!("obj/{}", o.name)];
        let now = inst.world.object_pose(i);
        assert_eq!(recorded.translation, now.translation, "{}", o.name);
        assert_eq!(recorded.rotation, now.rotation, "{}", o.name);
    }
    assert_eq!(first.observation.joint_positions, inst.world.arm_q().to_vec());
}

#[test]
fn train_and_test_seeds_never_overlap() {
    use std::collections::HashSet;
    let train: HashSet<u64> = (0..2000).map(|i| Split::Train.episode_seed(0, i)).collect();
    let test: HashSet<u64> = (0..2000).map(|i| Split::Test.episode_seed(0, i)).collect();
    assert_eq!(train.len(), 2000);
    assert!(train.is_disjoint(&test));
}
