//! Bad URDF and mesh input: every number checked for finiteness and range, sizes bounded
//! before anything is allocated, and every refusal naming the file, the element and the line.

mod common;
use common::Scratch;

use harness::geometry::Geometry;
use harness::urdf::{load_urdf, load_urdf_str, LoadOptions};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-bad-urdf-{name}"))
}

fn error_of(text: &str) -> String {
    match load_urdf_str(text, Path::new("bad.urdf"), &LoadOptions::default()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// A two-link arm using every numeric attribute once, each on its own line, so a test can
/// replace one value and know the line the error must name.
const ARM: [&str; 17] = [
    r#"<robot name="arm">"#,
    r#"<material name="red"><color rgba="1 0 0 1"/></material>"#,
    r#"<link name="base">"#,
    r#"<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/>"#,
    r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#,
    r#"<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>"#,
    r#"<collision><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>"#,
    r#"</link>"#,
    r#"<link name="tip"><collision><geometry><sphere radius="0.03"/></geometry></collision></link>"#,
    r#"<joint name="elbow" type="revolute"><parent link="base"/><child link="tip"/>"#,
    r#"<origin xyz="0 0 0.3" rpy="0 0 0"/>"#,
    r#"<axis xyz="0 1 0"/>"#,
    r#"<limit lower="-1" upper="1" effort="10" velocity="2"/>"#,
    r#"<dynamics damping="0.1" friction="0.2"/>"#,
    r#"<safety_controller soft_lower_limit="-0.9" soft_upper_limit="0.9" k_position="1" k_velocity="1"/>"#,
    r#"</joint>"#,
    r#"</robot>"#,
];

fn arm_with(line: usize, from: &str, to: &str) -> String {
    let mut lines: Vec<String> = ARM.iter().map(|s| s.to_string()).collect();
    assert!(lines[line].contains(from), "line {line} has no {from}");
    lines[line] = lines[line].replacen(from, to, 1);
    lines.join("\n")
}

#[test]
fn the_template_arm_loads() {
    let m = load_urdf_str(&ARM.join("\n"), Path::new("arm.urdf"), &LoadOptions::default()).unwrap();
    assert_eq!(m.joints.len(), 1);
    assert_eq!(m.links[0].mass, 2.0);
}

#[test]
fn non_finite_and_malformed_numbers_name_the_element_and_the_line() {
    // (line index, attribute text to replace, owner the error must name)
    let sites = [
        (1, r#"rgba="1 0 0 1""#, ""),
        (3, r#"xyz="0 0 0.1""#, "link \"base\""),
        (3, r#"rpy="0 0 0""#, "link \"base\""),
        (3, r#"value="2""#, "link \"base\""),
        (4, r#"ixx="0.1""#, "link \"base\""),
        (4, r#"iyz="0""#, "link \"base\""),
        (5, r#"size="0.1 0.1 0.1""#, "link \"base\""),
        (6, r#"radius="0.05""#, "link \"base\""),
        (6, r#"length="0.2""#, "link \"base\""),
        (8, r#"radius="0.03""#, "link \"tip\""),
        (10, r#"xyz="0 0 0.3""#, "joint \"elbow\""),
        (10, r#"rpy="0 0 0""#, "joint \"elbow\""),
        (11, r#"xyz="0 1 0""#, "joint \"elbow\""),
        (12, r#"lower="-1""#, "joint \"elbow\""),
        (12, r#"upper="1""#, "joint \"elbow\""),
        (12, r#"effort="10""#, "joint \"elbow\""),
        (12, r#"velocity="2""#, "joint \"elbow\""),
        (13, r#"damping="0.1""#, "joint \"elbow\""),
        (13, r#"friction="0.2""#, "joint \"elbow\""),
        (14, r#"soft_lower_limit="-0.9""#, "joint \"elbow\""),
    ];
    let mut tried = 0;
    for (line, attr, owner) in sites {
        let (name, value) = attr.split_once('=').unwrap();
        let count = value.trim_matches('"').split_whitespace().count();
        for bad in ["NaN", "nan", "inf", "-inf", "1e309", "abc", "0x10"] {
            // Every number of the attribute bad, and only the last one bad.
            let all = vec![bad; count].join(" ");
            let mut last: Vec<&str> = value.trim_matches('"').split_whitespace().collect();
            *last.last_mut().unwrap() = bad;
            for replacement in [all, last.join(" ")] {
                let e = error_of(&arm_with(line, attr, &format!("{name}=\"{replacement}\"")));
                assert!(e.starts_with("bad.urdf: "), "{e}");
                assert!(e.contains(&format!("at line {}", line + 1)), "no line {} in: {e}", line + 1);
                assert!(e.contains(owner), "no {owner} in: {e}");
                assert!(e.contains(name), "no attribute {name} in: {e}");
                tried += 1;
            }
        }
        // The wrong count of numbers.
        let e = error_of(&arm_with(line, attr, &format!("{name}=\"{}\"", vec!["1"; count + 1].join(" "))));
        assert!(e.contains("expected") && e.contains(&format!("at line {}", line + 1)), "{e}");
        let e = error_of(&arm_with(line, attr, &format!("{name}=\"\"")));
        assert!(e.contains("found 0"), "{e}");
    }
    assert_eq!(tried, 20 * 7 * 2);
}

#[test]
fn numbers_out_of_range_are_refused() {
    let cases = [
        (3, r#"value="2""#, r#"value="-1""#, "mass"),
        (12, r#"velocity="2""#, r#"velocity="-2""#, "velocity"),
        (12, r#"effort="10""#, r#"effort="-10""#, "effort"),
        (13, r#"damping="0.1""#, r#"damping="-0.1""#, "damping"),
        (4, r#"ixx="0.1""#, r#"ixx="-0.1""#, "ixx"),
        (5, r#"size="0.1 0.1 0.1""#, r#"size="0.1 0 0.1""#, "size"),
        (6, r#"radius="0.05""#, r#"radius="-0.05""#, "radius"),
        (1, r#"rgba="1 0 0 1""#, r#"rgba="1 0 0 2""#, "rgba"),
    ];
    for (line, from, to, what) in cases {
        let e = error_of(&arm_with(line, from, to));
        assert!(e.contains(what) && e.contains(&format!("at line {}", line + 1)), "{to}: {e}");
    }
    // A zero mass is a real value (world and frame links), not an error.
    load_urdf_str(&arm_with(3, r#"value="2""#, r#"value="0""#), Path::new("a.urdf"), &LoadOptions::default()).unwrap();
}

#[test]
fn structural_mistakes_get_a_plain_sentence() {
    let e = error_of(r#"<robot name="r"/>"#);
    assert!(e.contains("has no <link>"), "{e}");
    let e = error_of(r#"<robot><link name="a"/></robot>"#);
    assert!(e.contains("<robot> at line 1") && e.contains("has no name"), "{e}");
    let e = error_of(r#"<robot name="r"><link name="a"><visual><geometry/></visual></link></robot>"#);
    assert!(e.contains("link \"a\" <geometry> at line 1") && e.contains("holds no shape"), "{e}");
    assert!(!e.contains("Some(") && !e.contains("{"), "debug text in: {e}");
    let e = error_of(
        r#"<robot name="r"><link name="a"><visual><geometry><box size="1 1 1"/><sphere radius="1"/></geometry></visual></link></robot>"#,
    );
    assert!(e.contains("<sphere>") && e.contains("exactly one shape"), "{e}");
    let e = error_of(r#"<robot name="r"><link name="a"><visual><geometry><mesh/></geometry></visual></link></robot>"#);
    assert!(e.contains("<mesh>") && e.contains("filename"), "{e}");
    let e = error_of(
        r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/><mimic multiplier="2"/></joint></robot>"#,
    );
    assert!(e.contains("<mimic>") && e.contains("joint=\"...\""), "{e}");
    // One link and nothing else is a valid robot.
    load_urdf_str(r#"<robot name="r"><link name="a"/></robot>"#, Path::new("r.urdf"), &LoadOptions::default()).unwrap();
}

#[test]
fn deep_nesting_is_refused_without_recursing() {
    let depth = 20_000;
    let text =
        format!("<robot name=\"r\"><link name=\"a\">{}{}</link></robot>", "<x>".repeat(depth), "</x>".repeat(depth));
    let e = error_of(&text);
    assert!(e.contains("nested more than"), "{e}");
    // Comments, self-closing tags and a `>` inside a quoted value do not count as nesting.
    let flat = format!(
        "<robot name=\"r\"><!-- <a><b><c> -->{}<link name=\"a&gt;b\"><visual><geometry><box size=\"1 1 1\"/></geometry></visual></link></robot>",
        "<gazebo reference=\"a>b\"/>".repeat(100)
    );
    load_urdf_str(&flat, Path::new("flat.urdf"), &LoadOptions::default()).unwrap();
}

#[test]
fn files_that_never_end_are_refused() {
    let e = load_urdf(Path::new("/dev/zero"), &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("/dev/zero:") && e.contains("larger than the 64 MiB limit"), "{e}");
    let dir = scratch("binary");
    let file = dir.join("latin1.urdf");
    std::fs::write(&file, b"<robot name=\"\xe9\"><link name=\"a\"/></robot>").unwrap();
    let e = load_urdf(&file, &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("latin1.urdf") && e.contains("not UTF-8"), "{e}");
}

/// A chain of `n` revolute joints, each 1 cm along z.
fn chain(n: usize) -> String {
    let mut s = String::from("<robot name=\"chain\"><link name=\"l0\"/>");
    for i in 1..=n {
        s.push_str(&format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.01\"/><axis xyz=\"1 0 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>",
            i - 1
        ));
    }
    s + "</robot>"
}

#[test]
fn a_long_chain_loads_in_linear_time() {
    let n = 20_000;
    let start = std::time::Instant::now();
    let m = load_urdf_str(&chain(n), Path::new("chain.urdf"), &LoadOptions::default()).unwrap();
    let tip = m.default_tool_link();
    let elapsed = start.elapsed().as_secs_f64();
    assert_eq!(m.links[tip].name, format!("l{n}"));
    let poses = m.link_poses(&vec![0.0; m.joints.len()]);
    assert!((poses[tip].translation.z - n as f64 * 0.01).abs() < 1e-6);
    // Quadratic loading took 26 s here; linear takes well under a second. The bound only
    // catches a return to quadratic cost, it is not a benchmark.
    assert!(elapsed < 10.0, "loading a {n}-joint chain took {elapsed:.1} s");
}

fn mesh_robot(dir: &Path, mesh: &str, scale: &str) -> PathBuf {
    let file = dir.join("robot.urdf");
    std::fs::write(
        &file,
        format!(
            "<robot name=\"m\">\n<link name=\"body\">\n<collision><geometry><mesh filename=\"{mesh}\" scale=\"{scale}\"/></geometry></collision>\n</link>\n</robot>\n"
        ),
    )
    .unwrap();
    file
}

fn binary_stl(triangles: &[[[f32; 3]; 3]], claimed: u32) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend(claimed.to_le_bytes());
    for t in triangles {
        b.extend([0f32; 3].iter().flat_map(|v| v.to_le_bytes()));
        for v in t {
            b.extend(v.iter().flat_map(|c| c.to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    b
}

#[test]
fn broken_meshes_are_refused_with_the_mesh_file_named() {
    let dir = scratch("meshes");
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let tri2 = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]];
    std::fs::write(dir.join("good.stl"), binary_stl(&[tri, tri2], 2)).unwrap();
    let m = load_urdf(&mesh_robot(&dir, "good.stl", "1 1 1"), &LoadOptions::default()).unwrap();
    assert!(matches!(&m.links[0].collisions[0].geometry, Geometry::Mesh { triangles, .. } if triangles.len() == 2));

    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("huge_claim.stl", binary_stl(&[tri], 1_000_000_000), "claims 1000000000 triangles"),
        ("truncated.stl", binary_stl(&[tri, tri2], 2)[..150].to_vec(), "truncated or corrupt"),
        ("nan.stl", binary_stl(&[[[f32::NAN, 0.0, 0.0], tri[1], tri[2]]], 1), "non-finite"),
        ("inf.stl", binary_stl(&[[tri[0], [f32::INFINITY, 0.0, 0.0], tri[2]]], 1), "non-finite"),
        ("empty.stl", binary_stl(&[], 0), "no triangles"),
        ("short.stl", b"abc".to_vec(), "too short"),
        ("text.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nope\n".to_vec(), "cannot load"),
        ("range.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), "mesh"),
    ];
    for (name, bytes, expected) in cases {
        std::fs::write(dir.join(name), bytes).unwrap();
        let e = load_urdf(&mesh_robot(&dir, name, "1 1 1"), &LoadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("robot.urdf") && e.contains("link \"body\"") && e.contains(name), "{name}: {e}");
        assert!(e.contains(expected), "{name}: expected \"{expected}\" in: {e}");
    }
    for scale in ["0 1 1", "NaN 1 1", "1 inf 1", "1 1"] {
        let e = load_urdf(&mesh_robot(&dir, "good.stl", scale), &LoadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("scale") && e.contains("at line 3"), "{scale}: {e}");
    }
}

#[test]
fn a_capsule_written_as_cylinder_and_spheres_is_one_capsule() {
    // The UR5's arm links are written in standard URDF; they load as the capsules they describe.
    let robot = harness::Robot::ur5_robotiq().unwrap();
    let m = &robot.model;
    for (link, radius, half) in [("upper_arm_link", 0.054, 0.2125), ("forearm_link", 0.043, 0.196125)] {
        let l = &m.links[m.link_index(link).unwrap()];
        let capsules: Vec<_> = l.collisions.iter().filter(|c| matches!(c.geometry, Geometry::Capsule { .. })).collect();
        assert_eq!(capsules.len(), 1, "{link}: {:?}", l.collisions);
        assert_eq!(capsules[0].geometry, Geometry::Capsule { radius, half_length: half });
        assert!((capsules[0].origin.translation.z - half).abs() < 1e-12);
        assert!(!l.collisions.iter().any(|c| matches!(c.geometry, Geometry::Sphere { .. })), "{link}");
        assert_eq!(l.visuals.iter().filter(|v| matches!(v.geometry, Geometry::Capsule { .. })).count(), 1);
    }
    // Spheres of another radius, or not at the ends, stay what they are.
    let parts = |r2: f64, z2: f64| {
        format!(
            r#"<robot name="r"><link name="a">
            <collision><origin xyz="0 0 1"/><geometry><cylinder radius="0.1" length="0.4"/></geometry></collision>
            <collision><origin xyz="0 0 1.2"/><geometry><sphere radius="0.1"/></geometry></collision>
            <collision><origin xyz="0 0 {z2}"/><geometry><sphere radius="{r2}"/></geometry></collision>
            </link></robot>"#
        )
    };
    let load = |t: String| load_urdf_str(&t, Path::new("p.urdf"), &LoadOptions::default()).unwrap();
    let merged = load(parts(0.1, 0.8));
    assert_eq!(merged.links[0].collisions.len(), 1);
    assert_eq!(merged.links[0].collisions[0].geometry, Geometry::Capsule { radius: 0.1, half_length: 0.2 });
    assert_eq!(load(parts(0.09, 0.8)).links[0].collisions.len(), 3);
    assert_eq!(load(parts(0.1, 0.7)).links[0].collisions.len(), 3);
}

#[test]
fn every_scene_urdf_passes_a_standard_parser() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut files = Vec::new();
    for dir in std::fs::read_dir(&scenes).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "urdf") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 6, "{files:?}");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_urdf.py");
    let out = std::process::Command::new("python3").arg(&script).args(&files).output().expect("python3 runs");
    assert!(
        out.status.success(),
        "yourdfpy refused a scene file (./setup.sh installs it):\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
