//! Embeds the `scenes/` folder (URDF and assets, a few tens of kB) in the library, so an
//! installed `kt` finds its robot and props without the source tree.

use std::path::{Path, PathBuf};

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    // An unreadable folder fails the build: embedding nothing would give a library that cannot
    // load its own robot.
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()));
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn main() {
    // Read when the script runs, not baked in when it is compiled: cargo reuses a compiled
    // build script for a checkout at another path (a worktree sharing the target folder), and
    // the path baked into it may no longer exist.
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest).join("..").join("scenes");
    println!("cargo:rerun-if-changed={}", root.display());
    let mut files = Vec::new();
    walk(&root, &mut files);
    assert!(!files.is_empty(), "no files under {}", root.display());
    let mut code = String::from(
        "/// Every file under `scenes/`: path relative to it, contents.\npub static FILES: &[(&str, &[u8])] = &[\n",
    );
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
        let rel = f.strip_prefix(&root).expect("under scenes").to_string_lossy().replace('\\', "/");
        let abs = f.canonicalize().expect("readable scene file");
        code += &format!("    ({rel:?}, include_bytes!({:?})),\n", abs.display().to_string());
    }
    code += "];\n";
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("embedded_scenes.rs");
    std::fs::write(out, code).expect("OUT_DIR is writable");
}
