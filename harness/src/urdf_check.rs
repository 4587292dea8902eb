//! The first pass over a URDF file: its XML, read with line numbers, checked before any typed
//! parser sees it.
//!
//! urdf-rs reports bad numbers without saying where they are, accepts NaN and infinities, and
//! recurses on nested elements; this pass gives every such problem the element and the line,
//! and bounds what a file may ask for (size, nesting) before anything is allocated for it.

use crate::error::LoadError;
use std::collections::HashMap;
use std::path::Path;

/// Largest URDF file read (64 MiB): a generous bound over real robots (a UR5 is 10 KB), and
/// what stops `/dev/zero` or a runaway generator from being read until memory runs out.
pub const MAX_URDF_BYTES: u64 = 64 << 20;

/// Deepest element nesting accepted. A URDF nests five deep (`robot/link/visual/geometry/box`);
/// vendor extensions add a few. Deeper files are refused before a recursive parser sees them.
pub const MAX_NESTING: usize = 32;

/// Reads a URDF file as text: bounded in size, refusing bytes that are not UTF-8.
pub fn read_urdf_text(path: &Path) -> Result<String, LoadError> {
    let bytes = crate::files::read_bounded(path, MAX_URDF_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        LoadError::new(
            path,
            "",
            format!("the file is not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()),
        )
    })
}

/// What a number of an attribute must be.
#[derive(Clone, Copy)]
enum Range {
    Finite,
    NonNegative,
    Positive,
    NonZero,
    UnitInterval,
}

impl Range {
    fn holds(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Finite => true,
                Range::NonNegative => v >= 0.0,
                Range::Positive => v > 0.0,
                Range::NonZero => v != 0.0,
                Range::UnitInterval => (0.0..=1.0).contains(&v),
            }
    }
    fn says(self) -> &'static str {
        match self {
            Range::Finite => "a finite number",
            Range::NonNegative => "a finite number >= 0",
            Range::Positive => "a finite number > 0",
            Range::NonZero => "a finite, non-zero number",
            Range::UnitInterval => "a number in [0, 1]",
        }
    }
}

/// The numeric attributes of each URDF element: name, how many numbers, their range, and
/// whether the attribute must be there.
fn numeric_attributes(tag: &str) -> &'static [(&'static str, usize, Range, bool)] {
    use Range::*;
    match tag {
        "origin" => &[("xyz", 3, Finite, false), ("rpy", 3, Finite, false)],
        "axis" => &[("xyz", 3, Finite, false)],
        "limit" => &[
            ("lower", 1, Finite, false),
            ("upper", 1, Finite, false),
            ("effort", 1, NonNegative, false),
            ("velocity", 1, NonNegative, false),
        ],
        "mass" => &[("value", 1, NonNegative, true)],
        "inertia" => &[
            // A principal moment cannot be negative; products of inertia can.
            ("ixx", 1, NonNegative, false),
            ("ixy", 1, Finite, false),
            ("ixz", 1, Finite, false),
            ("iyy", 1, NonNegative, false),
            ("iyz", 1, Finite, false),
            ("izz", 1, NonNegative, false),
        ],
        "box" => &[("size", 3, Positive, true)],
        "cylinder" | "capsule" => &[("radius", 1, Positive, true), ("length", 1, Positive, true)],
        "sphere" => &[("radius", 1, Positive, true)],
        "mesh" => &[("scale", 3, NonZero, false)],
        "mimic" => &[("multiplier", 1, Finite, false), ("offset", 1, Finite, false)],
        "dynamics" => &[("damping", 1, NonNegative, false), ("friction", 1, NonNegative, false)],
        "color" => &[("rgba", 4, UnitInterval, true)],
        "safety_controller" => &[
            ("soft_lower_limit", 1, Finite, false),
            ("soft_upper_limit", 1, Finite, false),
            ("k_position", 1, Finite, false),
            ("k_velocity", 1, Finite, false),
        ],
        "calibration" => &[("rising", 1, Finite, false), ("falling", 1, Finite, false)],
        "spring" => &[("stiffness", 1, NonNegative, true), ("rest", 1, Finite, true)],
        _ => &[],
    }
}

const SHAPES: [&str; 5] = ["box", "cylinder", "sphere", "capsule", "mesh"];

/// Checks a URDF document's structure and every number in it; errors name the element (the
/// link or joint it belongs to) and the line.
pub fn check_document(text: &str, path: &Path) -> Result<(), LoadError> {
    check_nesting(text, path)?;
    let doc = roxmltree::Document::parse(text).map_err(|e| LoadError::new(path, "", format!("malformed XML: {e}")))?;
    let root = doc.root_element();
    let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row;
    // "link \"base\" <origin> at line 12": the owning link or joint, the element, the line.
    let place = |n: roxmltree::Node| {
        let owner = n
            .ancestors()
            .find(|a| a.is_element() && matches!(a.tag_name().name(), "link" | "joint") && a.parent() == Some(root))
            .map(|a| format!("{} \"{}\" ", a.tag_name().name(), a.attribute("name").unwrap_or("?")))
            .unwrap_or_default();
        if n == root {
            format!("<robot> at line {}", line(n))
        } else if matches!(n.tag_name().name(), "link" | "joint") && n.parent() == Some(root) {
            format!("{owner}at line {}", line(n))
        } else {
            format!("{owner}<{}> at line {}", n.tag_name().name(), line(n))
        }
    };
    if root.tag_name().name() != "robot" {
        return Err(LoadError::new(
            path,
            format!("line {}", line(root)),
            format!("the root element is <{}>, expected <robot>", root.tag_name().name()),
        ));
    }
    if root.attribute("name").is_none_or(|n| n.trim().is_empty()) {
        return Err(LoadError::new(path, place(root), "has no name=\"...\" (the URDF standard requires one)"));
    }
    for node in root.descendants().filter(|n| n.is_element()) {
        for &(attr, count, range, required) in numeric_attributes(node.tag_name().name()) {
            match node.attribute(attr) {
                None if required => {
                    return Err(LoadError::new(path, place(node), format!("has no {attr}=\"...\"")));
                }
                None => {}
                Some(value) => check_numbers(value, count, range)
                    .map_err(|problem| LoadError::new(path, place(node), format!("{attr}=\"{value}\": {problem}")))?,
            }
        }
        if node.has_tag_name("geometry") {
            let shapes: Vec<_> = node.children().filter(|n| n.is_element()).collect();
            match shapes.as_slice() {
                [] => {
                    return Err(LoadError::new(
                        path,
                        place(node),
                        "holds no shape (box, cylinder, sphere, capsule or mesh)",
                    ))
                }
                [shape] if !SHAPES.contains(&shape.tag_name().name()) => {
                    return Err(LoadError::new(
                        path,
                        place(*shape),
                        format!(
                            "unsupported geometry <{}> (supported: {})",
                            shape.tag_name().name(),
                            SHAPES.join(", ")
                        ),
                    ))
                }
                [_] => {}
                [_, second, ..] => {
                    return Err(LoadError::new(path, place(*second), "a <geometry> holds exactly one shape"))
                }
            }
        }
        if node.has_tag_name("mesh") && node.attribute("filename").is_none_or(|f| f.trim().is_empty()) {
            return Err(LoadError::new(path, place(node), "has no filename=\"...\""));
        }
    }

    let mut links = HashMap::new();
    for link in root.children().filter(|n| n.has_tag_name("link")) {
        let name = link.attribute("name").ok_or_else(|| LoadError::new(path, place(link), "<link> has no name"))?;
        if links.insert(name, link).is_some() {
            return Err(LoadError::new(path, place(link), "is defined twice"));
        }
    }
    if links.is_empty() {
        return Err(LoadError::new(path, place(root), "the robot has no <link>"));
    }
    let mut joint_names = HashMap::new();
    for joint in root.children().filter(|n| n.has_tag_name("joint")) {
        let name = joint.attribute("name").ok_or_else(|| LoadError::new(path, place(joint), "<joint> has no name"))?;
        // The line is found by scanning the text, so it is looked up only for an error.
        let element = || place(joint);
        if joint_names.insert(name, ()).is_some() {
            return Err(LoadError::new(path, element(), "is defined twice"));
        }
        match joint.attribute("type") {
            Some("fixed" | "revolute" | "continuous" | "prismatic") => {}
            Some(t @ ("floating" | "planar" | "spherical")) => {
                return Err(LoadError::new(
                    path,
                    element(),
                    format!("joint type \"{t}\" is not supported (supported: fixed, revolute, continuous, prismatic)"),
                ))
            }
            Some(t) => {
                return Err(LoadError::new(
                    path,
                    element(),
                    format!("unknown joint type \"{t}\" (supported: fixed, revolute, continuous, prismatic)"),
                ))
            }
            None => return Err(LoadError::new(path, element(), "has no type")),
        }
        for role in ["parent", "child"] {
            let node = joint.children().find(|n| n.has_tag_name(role));
            match node.and_then(|n| n.attribute("link")) {
                None => return Err(LoadError::new(path, element(), format!("has no <{role} link=...>"))),
                Some(l) if !links.contains_key(l) => {
                    return Err(LoadError::new(path, element(), format!("{role} link \"{l}\" is not defined")))
                }
                _ => {}
            }
        }
        if let Some(mimic) = joint.children().find(|n| n.has_tag_name("mimic")) {
            if mimic.attribute("joint").is_none() {
                return Err(LoadError::new(path, place(mimic), "has no joint=\"...\""));
            }
        }
        let movable = !matches!(joint.attribute("type"), Some("fixed") | Some("continuous"));
        if movable && !joint.children().any(|n| n.has_tag_name("limit")) {
            return Err(LoadError::new(path, element(), "a revolute or prismatic joint needs a <limit>"));
        }
    }
    Ok(())
}

/// `count` whitespace-separated numbers, each in `range`.
fn check_numbers(value: &str, count: usize, range: Range) -> Result<(), String> {
    let words: Vec<&str> = value.split_whitespace().collect();
    if words.len() != count {
        let want = if count == 1 { "one number".to_string() } else { format!("{count} numbers") };
        return Err(format!("expected {want}, found {}", words.len()));
    }
    for w in words {
        let v: f64 = w.parse().map_err(|_| format!("\"{w}\" is not a number"))?;
        if !range.holds(v) {
            return Err(format!("{w} is not {}", range.says()));
        }
    }
    Ok(())
}

/// Refuses files nested deeper than [`MAX_NESTING`], scanning the text once without recursion
/// (tags are counted; comments, CDATA, declarations and processing instructions are skipped).
fn check_nesting(text: &str, path: &Path) -> Result<(), LoadError> {
    let bytes = text.as_bytes();
    let (mut depth, mut line, mut i) = (0usize, 1usize, 0usize);
    let skip_to = |from: usize, end: &[u8]| {
        bytes[from..].windows(end.len()).position(|w| w == end).map_or(bytes.len(), |p| from + p + end.len())
    };
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b'<' => {
                let rest = &bytes[i..];
                let end = if rest.starts_with(b"<!--") {
                    skip_to(i, b"-->")
                } else if rest.starts_with(b"<![CDATA[") {
                    skip_to(i, b"]]>")
                } else if rest.starts_with(b"<?") {
                    skip_to(i, b"?>")
                } else {
                    let close = tag_end(bytes, i);
                    let tag = &bytes[i..close];
                    if rest.starts_with(b"</") {
                        depth = depth.saturating_sub(1);
                    } else if !rest.starts_with(b"<!") && !tag.ends_with(b"/>") {
                        depth += 1;
                        if depth > MAX_NESTING {
                            return Err(LoadError::new(
                                path,
                                format!("line {line}"),
                                format!("elements are nested more than {MAX_NESTING} deep"),
                            ));
                        }
                    }
                    close
                };
                line += bytes[i..end].iter().filter(|&&b| b == b'\n').count();
                i = end;
            }
            _ => i += 1,
        }
    }
    Ok(())
}

/// The index just past the `>` that closes the tag starting at `start`, ignoring any `>` inside
/// a quoted attribute value.
fn tag_end(bytes: &[u8], start: usize) -> usize {
    let mut quote = None;
    for (k, &b) in bytes[start..].iter().enumerate() {
        match (quote, b) {
            (None, b'"' | b'\'') => quote = Some(b),
            (Some(q), _) if b == q => quote = None,
            (None, b'>') => return start + k + 1,
            _ => {}
        }
    }
    bytes.len()
}
