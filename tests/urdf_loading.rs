//! URDF loading: user files with meshes and package:// URIs, and clear errors on bad input.

mod common;
use common::Scratch;

use harness::geometry::Geometry;
use harness::model::JointKind;
use harness::urdf::{load_urdf, load_urdf_str, LoadOptions};
use std::path::Path;

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("kt-urdf-{name}"))
}

const CUBE_STL: &str = "solid cube
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 1 1 0
vertex 1 0 0
endloop
endfacet
facet normal 0 0 -1
outer loop
vertex 0 0 0
vertex 0 1 0
vertex 1 1 0
endloop
endfacet
facet normal 0 0 1
outer loop
vertex 0 0 1
vertex 1 0 1
vertex 1 1 1
endloop
endfacet
endsolid cube
";

const TETRA_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

const TRIANGLE_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tri" name="tri">
      <mesh>
        <source id="tri-pos">
          <float_array id="tri-pos-array" count="12">0 0 0 1 0 0 0 1 0 0 0 1</float_array>
          <technique_common>
            <accessor source="#tri-pos-array" count="4" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
        <triangles count="4">
          <input semantic="VERTEX" source="#tri-vtx" offset="0"/>
          <p>0 2 1 0 1 3 0 3 2 1 2 3</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="n" name="n"><instance_geometry url="#tri"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##;

fn user_robot(mesh_uri_stl: &str, mesh_uri_obj: &str, mesh_uri_dae: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="user_arm">
  <material name="green"><color rgba="0 0.8 0 1"/></material>
  <link name="base_link">
    <visual><geometry><mesh filename="{mesh_uri_stl}" scale="0.1 0.1 0.1"/></geometry><material name="green"/></visual>
    <collision><geometry><mesh filename="{mesh_uri_stl}" scale="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="link1">
    <visual><geometry><mesh filename="{mesh_uri_obj}"/></geometry><material name="red"><color rgba="1 0 0 1"/></material></visual>
    <collision><geometry><cylinder radius="0.05" length="0.3"/></geometry></collision>
  </link>
  <link name="link2">
    <visual><geometry><mesh filename="{mesh_uri_dae}"/></geometry></visual>
    <collision><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <link name="slider"/>
  <link name="follower"/>
  <link name="tool"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="2"/>
  </joint>
  <joint name="j2" type="continuous">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="link2"/><child link="slider"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.2" effort="1" velocity="0.1"/>
  </joint>
  <joint name="j4" type="prismatic">
    <parent link="link2"/><child link="follower"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.4" effort="1" velocity="0.1"/>
    <mimic joint="j3" multiplier="2" offset="0.01"/>
  </joint>
  <joint name="j5" type="fixed">
    <parent link="slider"/><child link="tool"/><origin xyz="0 0 0.05"/>
  </joint>
</robot>
"#
    )
}

fn write_meshes(dir: &Path) {
    std::fs::write(dir.join("cube.stl"), CUBE_STL).unwrap();
    std::fs::write(dir.join("tetra.obj"), TETRA_OBJ).unwrap();
    std::fs::write(dir.join("tri.dae"), TRIANGLE_DAE).unwrap();
}

#[test]
fn a_user_urdf_with_meshes_loads() {
    let dir = scratch("relative");
    write_meshes(&dir);
    let file = dir.join("arm.urdf");
    std::fs::write(&file, user_robot("cube.stl", "tetra.obj", "tri.dae")).unwrap();
    let m = load_urdf(&file, &LoadOptions::default()).unwrap();
    assert_eq!(m.links.len(), 6);
    assert_eq!(m.links[m.root].name, "base_link");
    match &m.links[0].visuals[0].geometry {
        Geometry::Mesh { vertices, triangles } => {
            assert_eq!(triangles.len(), 3);
            assert!(vertices.iter().all(|v| v.iter().all(|c| *c <= 0.1 + 1e-6)), "scale not applied");
        }
        g => panic!("expected a mesh, got {g:?}"),
    }
    assert_eq!(m.links[0].visuals[0].rgba, [0.0, 0.8, 0.0, 1.0]);
    assert_eq!(m.links[1].visuals[0].rgba, [1.0, 0.0, 0.0, 1.0]);
    assert!(matches!(&m.links[2].visuals[0].geometry, Geometry::Mesh { triangles, .. } if triangles.len() == 4));
    let j = |n: &str| &m.joints[m.joint_index(n).unwrap()];
    assert_eq!(j("j1").kind, JointKind::Revolute);
    assert_eq!((j("j1").lower, j("j1").upper, j("j1").velocity), (-1.0, 1.0, 2.0));
    assert_eq!(j("j2").kind, JointKind::Continuous);
    assert!(j("j2").upper.is_infinite());
    assert_eq!(j("j3").kind, JointKind::Prismatic);
    let mimic = j("j4").mimic.unwrap();
    assert_eq!((m.joints[mimic.joint].name.as_str(), mimic.multiplier, mimic.offset), ("j3", 2.0, 0.01));
    // Mimic joints are not part of the actuated chain, and follow their leader.
    assert_eq!(m.actuated_joints().len(), 3);
    let values = m.expand(&[0.0, 0.0, 0.1]);
    let poses = m.link_poses(&values);
    let follower = m.link_index("follower").unwrap();
    assert!((poses[follower].translation.y - 0.21).abs() < 1e-12);
    let tool = m.link_index("tool").unwrap();
    assert!((poses[tool].translation - harness::math::DVec3::new(0.1, 0.0, 0.45)).length() < 1e-12);
}

#[test]
fn package_uris_are_found_on_the_search_path() {
    let root = scratch("package");
    let pkg = root.join("share").join("my_robot_description");
    std::fs::create_dir_all(pkg.join("meshes")).unwrap();
    write_meshes(&pkg.join("meshes"));
    let elsewhere = scratch("package-urdf");
    let file = elsewhere.join("arm.urdf");
    let text = user_robot(
        "package://my_robot_description/meshes/cube.stl",
        "package://my_robot_description/meshes/tetra.obj",
        "package://my_robot_description/meshes/tri.dae",
    );
    std::fs::write(&file, &text).unwrap();
    let err = load_urdf(&file, &LoadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("my_robot_description") && err.contains("missing mesh"), "{err}");
    let ok = load_urdf(&file, &LoadOptions { package_paths: vec![root.join("share")] }).unwrap();
    assert_eq!(ok.links.len(), 6);
}

fn error_of(text: &str) -> String {
    load_urdf_str(text, Path::new("bad.urdf"), &LoadOptions::default()).unwrap_err().to_string()
}

#[test]
fn malformed_xml_is_reported_with_its_position() {
    let e = error_of("<robot name=\"r\"><link name=\"a\"></robot>");
    assert!(e.starts_with("bad.urdf:") && e.contains("malformed XML"), "{e}");
    assert!(e.contains("1:"), "no position in: {e}");
}

#[test]
fn a_missing_mesh_names_the_link_and_the_file() {
    let dir = scratch("missing");
    let file = dir.join("arm.urdf");
    std::fs::write(&file, user_robot("nowhere.stl", "tetra.obj", "tri.dae")).unwrap();
    let e = load_urdf(&file, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("arm.urdf") && e.contains("link \"base_link\"") && e.contains("missing mesh \"nowhere.stl\""),
        "{e}"
    );
}

#[test]
fn an_unknown_joint_type_is_named() {
    let e = error_of(
        r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="screwy" type="screw"><parent link="a"/><child link="b"/></joint></robot>"#,
    );
    assert!(e.contains("joint \"screwy\"") && e.contains("unknown joint type \"screw\""), "{e}");
    let e = error_of(
        r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#,
    );
    assert!(e.contains("joint type \"floating\" is not supported"), "{e}");
}

#[test]
fn a_joint_naming_a_missing_link_is_named() {
    let e = error_of(
        r#"<robot name="r"><link name="a"/>
        <joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint></robot>"#,
    );
    assert!(e.contains("joint \"j\"") && e.contains("child link \"ghost\" is not defined"), "{e}");
}

#[test]
fn other_bad_input_is_reported_not_panicked() {
    let cases = [
        (r#"<robot name="r"><link name="a"/><link name="a"/></robot>"#, "defined twice"),
        (r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#, "more than one root link"),
        (
            r#"<robot name="r"><link name="a"><visual><geometry><cone radius="1"/></geometry></visual></link></robot>"#,
            "unsupported geometry <cone>",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#,
            "needs a <limit>",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="prismatic"><parent link="a"/><child link="b"/><limit lower="1" upper="0" effort="1" velocity="1"/></joint></robot>"#,
            "lower limit 1 is above upper limit 0",
        ),
        (
            r#"<robot name="r"><link name="a"><visual><geometry><box size="1 -1 1"/></geometry></visual></link></robot>"#,
            "-1 is not a finite number > 0",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/><mimic joint="nope"/></joint></robot>"#,
            "mimics joint \"nope\"",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint><joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
            "root",
        ),
        ("<notarobot/>", "expected <robot>"),
    ];
    for (text, expected) in cases {
        let e = error_of(text);
        assert!(e.contains(expected), "expected \"{expected}\" in: {e}");
    }
    let e = load_urdf(Path::new("/nonexistent/robot.urdf"), &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/robot.urdf") && e.contains("cannot read"), "{e}");
}
