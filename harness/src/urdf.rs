//! URDF files into [`RobotModel`]s: geometry, meshes found the way ROS finds them, joints,
//! limits, mimics and colours.
//!
//! The file is read twice: first as plain XML (roxmltree), which gives malformed files, unknown
//! joint types and dangling link names an error with the element and line; then by urdf-rs
//! into typed structures.

use crate::error::LoadError;
use crate::geometry::Geometry;
use crate::math::{pose_from_xyz_rpy, DPose3, DVec3};
use crate::model::{Collision, Joint, JointKind, Link, Mimic, RobotModel, Visual};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where `package://NAME/...` URIs are looked up, besides the directories of `ROS_PACKAGE_PATH`.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    pub package_paths: Vec<PathBuf>,
}

impl LoadOptions {
    /// The given directories, then those of `ROS_PACKAGE_PATH`.
    fn search_dirs(&self) -> Vec<PathBuf> {
        let mut dirs = self.package_paths.clone();
        if let Some(env) = std::env::var_os("ROS_PACKAGE_PATH") {
            dirs.extend(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()));
        }
        dirs
    }
}

const DEFAULT_RGBA: [f32; 4] = [0.7, 0.7, 0.7, 1.0];

pub fn load_urdf(path: &Path, options: &LoadOptions) -> Result<RobotModel, LoadError> {
    let text = crate::urdf_check::read_urdf_text(path)?;
    load_urdf_str(&text, path, options)
}

/// Parses URDF text; `path` names the file in errors and anchors relative mesh paths.
pub fn load_urdf_str(text: &str, path: &Path, options: &LoadOptions) -> Result<RobotModel, LoadError> {
    crate::urdf_check::check_document(text, path)?;
    let robot =
        urdf_rs::read_from_string(text).map_err(|e| LoadError::new(path, "robot", format!("invalid URDF: {e}")))?;
    build_model(&robot, path, options)
}

fn pose_of(p: &urdf_rs::Pose) -> DPose3 {
    pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

fn build_model(robot: &urdf_rs::Robot, path: &Path, options: &LoadOptions) -> Result<RobotModel, LoadError> {
    let index: HashMap<&str, usize> = robot.links.iter().enumerate().map(|(i, l)| (l.name.as_str(), i)).collect();
    let materials: HashMap<&str, [f32; 4]> =
        robot.materials.iter().filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgba(&c.rgba.0)))).collect();

    let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        let child = index[joint.child.link.as_str()];
        if let Some(other) = parent_of[child] {
            return Err(LoadError::new(
                path,
                format!("joint \"{}\"", joint.name),
                format!("link \"{}\" is already the child of joint \"{}\"", joint.child.link, robot.joints[other].name),
            ));
        }
        parent_of[child] = Some(j);
    }
    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_of[l].is_none()).collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => return Err(LoadError::new(path, "robot", "no root link: the joints form a cycle")),
        many => {
            let names: Vec<&str> = many.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(LoadError::new(
                path,
                "robot",
                format!("more than one root link ({}): every link but one must be a joint's child", names.join(", ")),
            ));
        }
    };

    // Parent-first order, by walking down from the root (each link's child joints listed once,
    // so a long chain costs linear time).
    let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        child_joints[index[joint.parent.link.as_str()]].push(j);
    }
    let mut order = Vec::with_capacity(robot.joints.len());
    let mut frontier = vec![root];
    while let Some(l) = frontier.pop() {
        for &j in &child_joints[l] {
            order.push(j);
            frontier.push(index[robot.joints[j].child.link.as_str()]);
        }
    }
    if order.len() != robot.joints.len() {
        return Err(LoadError::new(path, "robot", "some links are not connected to the root (a cycle)"));
    }
    let new_index: HashMap<usize, usize> = order.iter().enumerate().map(|(new, &old)| (old, new)).collect();
    let joint_by_name: HashMap<&str, usize> =
        robot.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), new_index[&i])).collect();

    let base_dir = path.parent().unwrap_or(Path::new("."));
    let mut links = Vec::with_capacity(robot.links.len());
    for (l, link) in robot.links.iter().enumerate() {
        let element = format!("link \"{}\"", link.name);
        let mut visuals = Vec::new();
        for v in &link.visual {
            let geometry = convert_geometry(&v.geometry, path, base_dir, options, &element)?;
            let color = v.material.as_ref().and_then(|m| {
                m.color.as_ref().map(|c| rgba(&c.rgba.0)).or_else(|| materials.get(m.name.as_str()).copied())
            });
            visuals.push(Visual { origin: pose_of(&v.origin), geometry, rgba: color.unwrap_or(DEFAULT_RGBA) });
        }
        let visuals = merge_capsules(
            visuals,
            |v| (v.origin, &v.geometry, v.rgba),
            |v, origin, geometry| Visual { origin, geometry, rgba: v.rgba },
        );
        let mut collisions = Vec::new();
        for c in &link.collision {
            let geometry = convert_geometry(&c.geometry, path, base_dir, options, &element)?;
            collisions.push(Collision { origin: pose_of(&c.origin), geometry });
        }
        let collisions = merge_capsules(
            collisions,
            |c| (c.origin, &c.geometry, [0.0; 4]),
            |_, origin, geometry| Collision { origin, geometry },
        );
        links.push(Link {
            name: link.name.clone(),
            parent_joint: parent_of[l].map(|j| new_index[&j]),
            visuals,
            collisions,
            mass: link.inertial.mass.value,
        });
    }

    let mut joints = Vec::with_capacity(order.len());
    for &old in &order {
        let joint = &robot.joints[old];
        let element = format!("joint \"{}\"", joint.name);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => return Err(LoadError::new(path, element, format!("joint type {other:?} is not supported"))),
        };
        let axis = DVec3::from_array(joint.axis.xyz.0);
        if kind.is_movable() && !(axis.length() > 1e-9) {
            return Err(LoadError::new(path, element, "the axis has zero length"));
        }
        let (mut lower, mut upper) = (joint.limit.lower, joint.limit.upper);
        if kind == JointKind::Continuous || (!lower.is_finite() && !upper.is_finite()) {
            lower = f64::NEG_INFINITY;
            upper = f64::INFINITY;
        }
        if kind.is_movable() && lower > upper {
            return Err(LoadError::new(path, element, format!("lower limit {lower} is above upper limit {upper}")));
        }
        let velocity = if joint.limit.velocity > 0.0 && joint.limit.velocity.is_finite() {
            joint.limit.velocity
        } else {
            f64::INFINITY
        };
        let mimic = match &joint.mimic {
            None => None,
            Some(m) => {
                let leader = *joint_by_name.get(m.joint.as_str()).ok_or_else(|| {
                    LoadError::new(path, element.clone(), format!("mimics joint \"{}\", which is not defined", m.joint))
                })?;
                Some(Mimic { joint: leader, multiplier: m.multiplier.unwrap_or(1.0), offset: m.offset.unwrap_or(0.0) })
            }
        };
        joints.push(Joint {
            name: joint.name.clone(),
            kind,
            parent: index[joint.parent.link.as_str()],
            child: index[joint.child.link.as_str()],
            origin: pose_of(&joint.origin),
            axis: if kind.is_movable() { axis.normalize() } else { DVec3::Z },
            lower: if kind.is_movable() { lower } else { 0.0 },
            upper: if kind.is_movable() { upper } else { 0.0 },
            velocity,
            effort: joint.limit.effort,
            damping: joint.dynamics.as_ref().map_or(0.0, |d| d.damping),
            friction: joint.dynamics.as_ref().map_or(0.0, |d| d.friction),
            mimic,
        });
    }
    for (j, joint) in joints.iter().enumerate() {
        if let Some(m) = joint.mimic {
            if joints[m.joint].mimic.is_some() || m.joint == j {
                return Err(LoadError::new(
                    path,
                    format!("joint \"{}\"", joint.name),
                    format!("mimics \"{}\", which is itself a mimic", joints[m.joint].name),
                ));
            }
        }
    }
    Ok(RobotModel { name: robot.name.clone(), source: path.to_path_buf(), links, joints, root })
}

/// Standard URDF has no capsule, so a capsule is written as a cylinder with a sphere of the
/// same radius on each end. Such a triple (same link, same colour) is the capsule, and
/// becomes one again: the collision checker then tests one shape instead of three, and the
/// geometry is exactly what the file describes.
fn merge_capsules<T>(
    parts: Vec<T>,
    view: impl Fn(&T) -> (DPose3, &Geometry, [f32; 4]),
    make: impl Fn(&T, DPose3, Geometry) -> T,
) -> Vec<T> {
    let mut used = vec![false; parts.len()];
    let mut replaced: HashMap<usize, T> = HashMap::new();
    for (i, part) in parts.iter().enumerate() {
        let (origin, geometry, color) = view(part);
        let Geometry::Cylinder { radius, half_length } = *geometry else { continue };
        if used[i] {
            continue;
        }
        let mut ends: Vec<usize> = Vec::new();
        for sign in [1.0, -1.0] {
            let end = origin.transform_point(DVec3::new(0.0, 0.0, sign * half_length));
            let found = (0..parts.len()).find(|&k| {
                let (o, g, c) = view(&parts[k]);
                !used[k]
                    && k != i
                    && !ends.contains(&k)
                    && c == color
                    && matches!(*g, Geometry::Sphere { radius: r } if (r - radius).abs() <= 1e-9)
                    && o.translation.distance(end) <= 1e-6
            });
            ends.extend(found);
        }
        if ends.len() == 2 {
            for k in ends.iter().copied().chain([i]) {
                used[k] = true;
            }
            replaced.insert(i, make(part, origin, Geometry::Capsule { radius, half_length }));
        }
    }
    let mut out = Vec::with_capacity(parts.len());
    for (i, part) in parts.into_iter().enumerate() {
        if let Some(capsule) = replaced.remove(&i) {
            out.push(capsule);
        } else if !used[i] {
            out.push(part);
        }
    }
    out
}

fn rgba(c: &[f64; 4]) -> [f32; 4] {
    [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32]
}

fn convert_geometry(
    g: &urdf_rs::Geometry,
    path: &Path,
    base_dir: &Path,
    options: &LoadOptions,
    element: &str,
) -> Result<Geometry, LoadError> {
    let positive = |what: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(v)
        } else {
            Err(LoadError::new(path, element, format!("{what} must be positive, got {v}")))
        }
    };
    Ok(match g {
        urdf_rs::Geometry::Box { size } => {
            let s = size.0;
            for v in s {
                positive("box size", v)?;
            }
            Geometry::Box { half_extents: DVec3::from_array(s) * 0.5 }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
            radius: positive("cylinder radius", *radius)?,
            half_length: positive("cylinder length", *length)? * 0.5,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
            radius: positive("capsule radius", *radius)?,
            half_length: positive("capsule length", *length)? * 0.5,
        },
        urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere { radius: positive("sphere radius", *radius)? },
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let file = resolve_uri(filename, path, base_dir, options, element)?;
            let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
            load_mesh(&file, scale, path, element)?
        }
    })
}

/// Finds the file a mesh URI names: `package://NAME/rest` in a folder NAME under one of the
/// search directories (or a search directory that is itself named NAME), `file://` as an
/// absolute path, anything else relative to the URDF's folder.
pub fn resolve_uri(
    uri: &str,
    path: &Path,
    base_dir: &Path,
    options: &LoadOptions,
    element: &str,
) -> Result<PathBuf, LoadError> {
    if let Some(rest) = uri.strip_prefix("package://") {
        let (package, relative) = rest.split_once('/').unwrap_or((rest, ""));
        let mut tried = Vec::new();
        for dir in options.search_dirs() {
            let mut candidates = vec![dir.join(package)];
            if dir.file_name().is_some_and(|n| n == package) {
                candidates.push(dir.clone());
            }
            for c in candidates {
                let file = c.join(relative);
                if file.is_file() {
                    return Ok(file);
                }
                tried.push(file);
            }
        }
        let searched = if tried.is_empty() {
            "no package search path is set (use ROS_PACKAGE_PATH or --package-path)".to_string()
        } else {
            format!("not found at {}", tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))
        };
        return Err(LoadError::new(path, element, format!("missing mesh \"{uri}\": package \"{package}\" {searched}")));
    }
    let file = match uri.strip_prefix("file://") {
        Some(abs) => PathBuf::from(abs),
        None => base_dir.join(uri),
    };
    if file.is_file() {
        Ok(file)
    } else {
        Err(LoadError::new(path, element, format!("missing mesh \"{uri}\": no file at {}", file.display())))
    }
}

fn load_mesh(file: &Path, scale: [f64; 3], path: &Path, element: &str) -> Result<Geometry, LoadError> {
    let ext = file.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if !matches!(ext.as_str(), "stl" | "obj" | "dae") {
        return Err(LoadError::new(
            path,
            element,
            format!("mesh {} has an unsupported format (supported: .stl, .obj, .dae)", file.display()),
        ));
    }
    let fail = |problem: String| LoadError::new(path, element, format!("mesh {}: {problem}", file.display()));
    let bytes = crate::files::read_bounded(file, MAX_MESH_BYTES).map_err(|e| fail(e.problem))?;
    if ext == "stl" {
        check_stl_size(&bytes).map_err(fail)?;
    }
    // mesh-loader reports the malformed files it foresaw as errors; a panic on one it did not
    // must not take the program down.
    let loaded = std::panic::catch_unwind(|| mesh_loader::Loader::default().load_from_slice(&bytes, file));
    let scene = match loaded {
        Ok(Ok(scene)) => scene,
        Ok(Err(e)) => return Err(fail(format!("cannot load: {e}"))),
        Err(_) => return Err(fail("the mesh parser failed on this file".into())),
    };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for mesh in &scene.meshes {
        let base = vertices.len();
        if let Some(bad) = mesh.vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
            return Err(fail(format!("vertex {bad} has a non-finite coordinate {:?}", mesh.vertices[bad])));
        }
        if base + mesh.vertices.len() > MAX_MESH_TRIANGLES * 3 {
            return Err(fail(format!("more than {} vertices", MAX_MESH_TRIANGLES * 3)));
        }
        vertices.extend(mesh.vertices.iter().map(|v| {
            [(v[0] as f64 * scale[0]) as f32, (v[1] as f64 * scale[1]) as f32, (v[2] as f64 * scale[2]) as f32]
        }));
        for f in &mesh.faces {
            if let Some(&i) = f.iter().find(|&&i| i as usize >= mesh.vertices.len()) {
                return Err(fail(format!("a face names vertex {i}, but the mesh has {}", mesh.vertices.len())));
            }
            triangles.push(f.map(|i| i + base as u32));
        }
        if triangles.len() > MAX_MESH_TRIANGLES {
            return Err(fail(format!("more than {MAX_MESH_TRIANGLES} triangles")));
        }
    }
    if triangles.is_empty() {
        return Err(fail("has no triangles".into()));
    }
    Ok(Geometry::Mesh { vertices, triangles })
}

/// Largest mesh file read (256 MiB), and most triangles kept (5 million, about a 256 MB
/// binary STL): link meshes are a few thousand triangles, and the collision checker works on
/// their convex hulls.
pub const MAX_MESH_BYTES: u64 = 256 << 20;
pub const MAX_MESH_TRIANGLES: usize = 5_000_000;

/// A binary STL states its triangle count; it must match the file's length, or the file is
/// truncated or corrupt (mesh-loader silently reads whatever is there). Text STLs begin with
/// `solid` and meet no such rule.
fn check_stl_size(bytes: &[u8]) -> Result<(), String> {
    let text = bytes.starts_with(b"solid");
    if bytes.len() >= 84 {
        let claimed = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        if 84 + 50 * claimed == bytes.len() as u64 || text {
            return Ok(());
        }
        return Err(format!(
            "binary STL header claims {claimed} triangles ({} bytes), but the file has {} bytes: truncated or corrupt",
            84 + 50 * claimed,
            bytes.len()
        ));
    }
    if text {
        Ok(())
    } else {
        Err(format!("{} bytes: too short for a binary STL, and not a text STL", bytes.len()))
    }
}
