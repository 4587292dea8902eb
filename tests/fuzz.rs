//! Bounded fuzzing of the readers that take outside input: the URDF loader, the mesh loader,
//! the MCAP episode reader and the policy config parser. Each target mutates valid seed inputs
//! (byte flips, cuts, splices, tokens from a dictionary of what breaks parsers) and checks that
//! the reader never panics, and that whatever it accepts is sound.
//!
//! The test suite runs 3,000 to 20,000 cases per target (about ten seconds in all), from a fixed
//! seed. A longer run: `FUZZ_CASES=20000
//! FUZZ_SEED=7 cargo test --release --test fuzz`; a failing case is printed by proptest, minimised, and belongs in a test. With
//! `FUZZ_LAST=FILE` the episode target writes each input to FILE first, so an abort, which no
//! test harness can catch, leaves the input that caused it.

mod common;
use common::Scratch;

use harness::demo::{parse_episode, record_episode, write_mcap, DemoConfig, Split};
use harness::geometry::Geometry;
use harness::urdf::{load_urdf, load_urdf_str, LoadOptions};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn cases(default: u32) -> u32 {
    std::env::var("FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// A runner with a fixed seed, so CI runs the same cases every time; FUZZ_SEED picks others.
fn runner(default_cases: u32) -> TestRunner {
    let config = Config { cases: cases(default_cases), failure_persistence: None, ..Config::default() };
    let seed: u64 = std::env::var("FUZZ_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &key))
}

/// Tokens that break parsers: numbers out of range, markup, and quotes.
const DICTIONARY: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "1e309",
    "-0",
    "0",
    "-1",
    "1e-320",
    "\"",
    "'",
    "<",
    ">",
    "/>",
    "</link>",
    "</joint>",
    "<link name=\"x\"/>",
    "<joint name=\"j\" type=\"revolute\">",
    "<limit lower=\"1\" upper=\"0\"/>",
    "<geometry/>",
    "<mesh filename=\"nowhere.stl\"/>",
    "<origin xyz=\"1 2\"/>",
    "&amp;",
    "&#0;",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "\u{0}",
    "\u{feff}",
    "type=\"continuous\"",
    "<mimic joint=\"j\"/>",
    "<axis xyz=\"0 0 0\"/>",
];

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Cut(usize, usize),
    Insert(usize, usize),
    Duplicate(usize, usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::Flip(a, b)),
        (any::<usize>(), 1usize..64).prop_map(|(a, n)| Edit::Cut(a, n)),
        (any::<usize>(), 0..DICTIONARY.len()).prop_map(|(a, t)| Edit::Insert(a, t)),
        (any::<usize>(), 1usize..256).prop_map(|(a, n)| Edit::Duplicate(a, n)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let at = |a: usize, b: &Vec<u8>| if b.is_empty() { 0 } else { a % b.len() };
        match *e {
            Edit::Flip(a, x) if !b.is_empty() => {
                let i = at(a, &b);
                b[i] ^= x.max(1);
            }
            Edit::Cut(a, n) => {
                let i = at(a, &b);
                let j = (i + n).min(b.len());
                b.drain(i..j);
            }
            Edit::Insert(a, t) => {
                let i = at(a, &b);
                b.splice(i..i, DICTIONARY[t].bytes());
            }
            Edit::Duplicate(a, n) => {
                let i = at(a, &b);
                let j = (i + n).min(b.len());
                let copy = b[i..j].to_vec();
                b.splice(j..j, copy);
            }
            Edit::Truncate(a) => {
                let i = at(a, &b);
                b.truncate(i);
            }
            _ => {}
        }
    }
    b
}

fn scene_file(rel: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(rel)).unwrap()
}

fn assert_sound(m: &harness::model::RobotModel) {
    for j in &m.joints {
        assert!(j.origin.translation.is_finite() && j.origin.rotation.is_finite(), "{}", j.name);
        assert!(j.axis.is_finite() && (j.axis.length() - 1.0).abs() < 1e-9, "{}", j.name);
        assert!(!j.lower.is_nan() && !j.upper.is_nan() && j.lower <= j.upper, "{}", j.name);
        assert!(j.velocity > 0.0 && !j.velocity.is_nan(), "{}", j.name);
    }
    for l in &m.links {
        assert!(l.mass.is_finite() && l.mass >= 0.0, "{}", l.name);
    }
}

#[test]
fn fuzz_the_urdf_loader() {
    let seeds = [
        scene_file("ur5/ur5.urdf"),
        scene_file("props/chest_of_drawers.urdf"),
        scene_file("robotiq_2f85/robotiq_2f85.urdf"),
    ];
    let mut r = runner(20_000);
    r.run(&(0..seeds.len(), prop::collection::vec(edit(), 1..6)), |(s, edits)| {
        let bytes = apply(&seeds[s], &edits);
        let text = String::from_utf8_lossy(&bytes);
        match load_urdf_str(&text, Path::new("fuzz.urdf"), &LoadOptions::default()) {
            Ok(m) => assert_sound(&m),
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.urdf: "), "{e}"),
        }
        Ok(())
    })
    .unwrap();
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-fuzz-{name}"))
}

fn binary_stl(n: u32) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend(n.to_le_bytes());
    for t in 0..n {
        b.extend([0u8; 12]);
        for v in [[0.0f32, 0.0, t as f32], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
            b.extend(v.iter().flat_map(|c| c.to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    b
}

#[test]
fn fuzz_the_mesh_loader() {
    let dir = scratch("mesh");
    let seeds: [(&str, Vec<u8>); 3] = [
        ("stl", binary_stl(4)),
        ("stl", b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n".to_vec()),
        ("obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 2 3 4\n".to_vec()),
    ];
    let mut r = runner(5_000);
    let n = std::cell::Cell::new(0u64);
    r.run(&(0..seeds.len(), prop::collection::vec(edit(), 1..5)), |(s, edits)| {
        let (ext, seed) = &seeds[s];
        n.set(n.get() + 1);
        let mesh = dir.join(format!("m{}.{ext}", n.get()));
        std::fs::write(&mesh, apply(seed, &edits)).unwrap();
        let urdf = dir.join("r.urdf");
        let name = mesh.file_name().unwrap().to_str().unwrap();
        std::fs::write(&urdf, format!("<robot name=\"r\"><link name=\"l\"><collision><geometry><mesh filename=\"{name}\"/></geometry></collision></link></robot>")).unwrap();
        match load_urdf(&urdf, &LoadOptions::default()) {
            Ok(m) => {
                let Geometry::Mesh { vertices, triangles } = &m.links[0].collisions[0].geometry else { panic!() };
                prop_assert!(vertices.iter().all(|v| v.iter().all(|c| c.is_finite())));
                prop_assert!(triangles.iter().all(|t| t.iter().all(|&i| (i as usize) < vertices.len())));
                prop_assert!(!triangles.is_empty());
            }
            Err(e) => prop_assert!(e.to_string().contains(name), "{e}"),
        }
        let _ = std::fs::remove_file(&mesh);
        Ok(())
    })
    .unwrap();
}

fn recorded() -> &'static (PathBuf, Vec<u8>) {
    static FILE: OnceLock<(PathBuf, Vec<u8>)> = OnceLock::new();
    FILE.get_or_init(|| {
        let mut r = harness::render::Renderer::new(32, 32, 4).expect("a wgpu adapter (mesa-vulkan-drivers)");
        let task = tasks::by_name("push_buttons").unwrap();
        let ep =
            record_episode(task, 5, 0, Split::Train, &DemoConfig { image_size: 32, dense_every: 8 }, &mut r).unwrap();
        let path = scratch("mcap").keep().join("seed.mcap");
        write_mcap(&ep, "test", &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        (path, bytes)
    })
}

#[test]
fn fuzz_the_episode_reader() {
    let (path, bytes) = recorded();
    let original = parse_episode(path, bytes).unwrap();
    let mut r = runner(3_000);
    r.run(&prop::collection::vec(edit(), 1..4), |edits| {
        let damaged = apply(bytes, &edits);
        // An abort (a failed allocation) cannot be caught; FUZZ_LAST keeps the input it died on.
        if let Ok(last) = std::env::var("FUZZ_LAST") {
            std::fs::write(last, &damaged).unwrap();
        }
        if let Ok(ep) = parse_episode(path, &damaged) {
            // Accepted only if nothing the reader uses changed.
            prop_assert!(
                ep.metadata == original.metadata && ep.frames == original.frames && ep.actions == original.actions
            );
        }
        Ok(())
    })
    .unwrap();
}

#[test]
fn fuzz_the_config_parser() {
    let dir = scratch("config");
    let seed = serde_json::to_vec_pretty(&policy::TrainingConfig::cpu_small()).unwrap();
    let mut r = runner(10_000);
    r.run(&prop::collection::vec(edit(), 1..5), |edits| {
        let file = dir.join("c.json");
        std::fs::write(&file, apply(&seed, &edits)).unwrap();
        match policy::TrainingConfig::from_json_file(&file) {
            Ok(c) => prop_assert!(c.validate().is_ok()),
            Err(e) => prop_assert!(e.contains("c.json"), "{e}"),
        }
        Ok(())
    })
    .unwrap();
}
