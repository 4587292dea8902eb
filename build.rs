// Records the commit the program is built from, for result and demo files. The Python
// extension (`python/build.rs`) includes this file, so both name their commit alike.

fn main() {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let commit = run(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let root = run(&["rev-parse", "--show-toplevel"]);
    // Dirty means an uncommitted change to what the programs are built from (`WATCHED`), the
    // same paths whose changes rerun this script: an edit to a results table or the README
    // neither reruns it nor marks the build. `--no-optional-locks`: a plain `git status`
    // rewrites the index it reads, which is watched below, so every build would run this
    // script and relink the program again.
    let dirty = root.as_ref().is_some_and(|root| {
        let mut args = vec!["-C", root, "--no-optional-locks", "status", "--porcelain", "--untracked-files=no", "--"];
        args.extend(WATCHED);
        run(&args).is_some_and(|s| !s.is_empty())
    });
    println!("cargo:rustc-env=KT_GIT_COMMIT={}{}", commit, if dirty { "-dirty" } else { "" });
    if let Some(git_dir) = run(&["rev-parse", "--absolute-git-dir"]) {
        for f in ["HEAD", "index"] {
            println!("cargo:rerun-if-changed={git_dir}/{f}");
        }
    }
    // An edit that is not staged changes neither HEAD nor the index: without watching the
    // sources themselves, a build after it would keep the clean commit of the build before.
    if let Some(root) = &root {
        for d in WATCHED {
            let path = std::path::Path::new(root).join(d);
            if path.exists() {
                println!("cargo:rerun-if-changed={}", path.display());
            }
        }
    }
}

/// What the programs are built from, relative to the repository's root: an uncommitted change
/// to any of them makes the build dirty (a folder is watched whole, cargo scanning it).
const WATCHED: &[&str] = &[
    "Cargo.toml",
    "Cargo.lock",
    "build.rs",
    "src",
    "harness",
    "tasks",
    "policy",
    "scenes",
    "third_party",
    "python/Cargo.toml",
    "python/build.rs",
    "python/src",
];
