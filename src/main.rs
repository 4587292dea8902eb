//! `kt`: the command line of the Keyframe Transporter harness.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use harness::math::{pose_json, DPose3};
use harness::model::{JointKind, RobotModel};
use harness::urdf::{load_urdf, LoadOptions};
use harness::{scenarios, Outcome, Robot, StepControl};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// `kt --version`: the crate version and the commit the program was built from, so that a
/// benchmark run with a binary from another build names that build, not the checkout's.
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), ", commit ", env!("KT_GIT_COMMIT"));

#[derive(Parser)]
#[command(name = "kt", version = VERSION, about = "Simulation-in-the-loop harness for keyframe imitation learning")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a robot's kinematic chain and, with --fk, the pose of its tool frame.
    Robot {
        /// URDF file (default: the built-in UR5 with a Robotiq 2F-85).
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Joint values (rad or m) in the order of the printed chain; missing trailing ones are 0.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        fk: Option<Vec<f64>>,
        /// Report this link instead of the tool frame.
        #[arg(long)]
        link: Option<String>,
        /// Extra directories searched for package:// URIs (before ROS_PACKAGE_PATH).
        #[arg(long = "package-path")]
        package_path: Vec<PathBuf>,
    },
    /// Pick a block from the table and lift it with the planner and physics.
    PickDemo {
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Render the four cameras to PNG files and the fused point cloud to cloud.ply.
    Render {
        /// Task scene to draw (default: the built-in scene: robot, table, three blocks).
        #[arg(long)]
        task: Option<String>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Image width and height (pixels).
        #[arg(long, default_value_t = 128)]
        size: u32,
        #[arg(long)]
        out: PathBuf,
    },
    /// List the tasks, one per line with a short description.
    Tasks,
    /// Run a task's scripted demonstration in the episode environment (planner and physics).
    RunDemo {
        #[arg(long)]
        task: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A variation index, or "all".
        #[arg(long, default_value = "0")]
        variation: String,
    },
    /// Record scripted demonstrations as MCAP files (one per successful episode).
    Demos {
        #[arg(long)]
        task: String,
        #[arg(long, default_value_t = 10)]
        episodes: u64,
        /// Base seed; episode i of a split gets a seed derived from it, the split and i.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value = "train")]
        split: String,
        /// A variation index, or "all" (episode i records variation i modulo the count).
        #[arg(long, default_value = "0")]
        variation: String,
        #[arg(long)]
        out: PathBuf,
        /// A dense frame every this many physics steps while the arm moves (240 Hz physics).
        #[arg(long, default_value_t = 24)]
        dense_every: usize,
        #[arg(long, default_value_t = 128)]
        size: u32,
    },
    /// Train one Keyframe Transporter for a task from its demo files.
    Train {
        #[arg(long)]
        task: String,
        /// Folder of demo files (DIR/TASK/*.mcap, or DIR/*.mcap).
        #[arg(long)]
        demos: PathBuf,
        /// A preset (cpu-small, cpu-medium, paper) or a config JSON file.
        #[arg(long, default_value = "cpu-small")]
        config: String,
        /// Change one key of --config, keeping its others (repeatable): a training key
        /// (learning_rate=3e-4), a model key (use_mask=false, or model.use_mask=false); the
        /// value is JSON.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Total Adam steps; with --resume, the run goes on until the checkpoint reaches it.
        #[arg(long, default_value_t = 500)]
        steps: usize,
        /// Checkpoint folder (written every 100 steps and at the end).
        #[arg(long)]
        out: PathBuf,
        /// Continue from the checkpoint in --out: the same batches and augmentations as a run
        /// that never stopped.
        #[arg(long)]
        resume: bool,
        /// Seed of the weights and of every step's batch (a resumed run keeps its own).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Go on past demo files that cannot be read or were recorded for another task or
        /// split, reporting each, instead of stopping at the first.
        #[arg(long)]
        skip_bad: bool,
        /// Held-out demos (recorded with --split test, DIR/TASK/*.mcap or DIR/*.mcap): their
        /// keyframes' loss and accuracies go into the checkpoint's curves.csv and curves.png.
        #[arg(long)]
        validation: Option<PathBuf>,
        /// Evaluate the held-out demos every this many steps (and at the last).
        #[arg(long, default_value_t = 50)]
        validate_every: usize,
        /// PerAct's demo augmentation: every K-th dense frame of a demo is a training sample
        /// too, towards the keyframe it is on the way to (0: keyframes only).
        #[arg(long, default_value_t = 0)]
        demo_augmentation_every: usize,
        /// Leave out the dense frames whose tool point is closer than this many metres to the
        /// keyframe they lead to (0: none, as PerAct). They ask the policy to stay put, which
        /// no test-time observation asks.
        #[arg(long, default_value_t = 0.0)]
        demo_augmentation_min_distance: f64,
    },
    /// Evaluate a policy on test episodes and write result tables and plots.
    Eval {
        /// Task names, comma separated (default: every implemented task).
        #[arg(long, value_delimiter = ',')]
        task: Vec<String>,
        /// scripted, random, replay:DEMOS (the keyframes PerAct's heuristic finds in demos
        /// recorded with `kt demos --split test` on the same seeds), or transporter:CKPT (one
        /// checkpoint per task: the folder CKPT/checkpoints.json names for it, which `kt train`
        /// writes; without that file CKPT/TASK, or CKPT itself). Several tasks' checkpoints give
        /// one folder per task under --out and one table over all of them in --out itself.
        #[arg(long, default_value = "scripted")]
        policy: String,
        #[arg(long, default_value_t = 25)]
        episodes: u64,
        /// A variation index, or "all" (episode i runs variation i modulo the count).
        #[arg(long, default_value = "0")]
        variation: String,
        /// Let ignore_collisions skip the table too, as RLBench does (off: the arm is kinematic
        /// and would be driven through the table top).
        #[arg(long)]
        ignore_collisions_skips_table: bool,
        /// Episodes run at once (default: every core), each worker with its own environment,
        /// renderer and policy; the results are the same for any number.
        #[arg(long)]
        jobs: Option<usize>,
        /// A learned policy's observations per forward pass. Above 1, one model serves every
        /// worker, batching the observations waiting when it is free, up to this many (for a
        /// GPU, where one copy per worker costs memory). 1 (the default) gives every worker a
        /// copy of its own: on a CPU that is faster, as the workers' forward passes then overlap
        /// each other's simulation and rendering.
        #[arg(long, default_value_t = 1)]
        inference_batch: usize,
        /// Base seed of the test episodes (test seeds are disjoint from training seeds).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output folder (default: eval-results/<policy>_seed<S>_<N>ep, resumed if it exists).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue an interrupted run in --out.
        #[arg(long)]
        resume: bool,
        /// Run every N-th episode starting at I ("I/N"); defaults from Slurm or Kubernetes.
        #[arg(long)]
        shard: Option<String>,
        /// Shard count for a Kubernetes indexed Job (JOB_COMPLETION_INDEX gives the index).
        #[arg(long)]
        shards: Option<u64>,
    },
    /// Offline evaluation: the policy's own proposal on each keyframe observation of recorded
    /// demos (free coarse-to-fine inference, as in an episode), against the keyframe the demo
    /// took, with a table per keyframe index.
    Offline {
        #[arg(long)]
        task: String,
        /// transporter:CKPT, as `kt eval --policy` takes it.
        #[arg(long)]
        policy: String,
        /// Folder of demo files (DIR/TASK/*.mcap, or DIR/*.mcap), e.g. test-split demos recorded
        /// on the evaluation's seeds.
        #[arg(long)]
        demos: PathBuf,
        /// The demos' split.
        #[arg(long, default_value = "test")]
        split: String,
        /// Output folder: offline.jsonl (one line per keyframe), offline.md and offline.json
        /// (the table per keyframe index, with the run's commit, checkpoint and demos).
        #[arg(long)]
        out: PathBuf,
    },
    /// Result folders: merge shards.
    Results {
        #[command(subcommand)]
        what: ResultsWhat,
    },
    /// Benchmarks, printed as a table.
    Bench {
        #[command(subcommand)]
        what: BenchWhat,
    },
}

#[derive(Subcommand)]
enum ResultsWhat {
    /// Merge result folders (the shards of a run, runs of different tasks, or both) into one
    /// summary.
    Merge {
        dirs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        /// Write a summary even if some episodes of the run are in none of the folders; the
        /// summary then says which are missing.
        #[arg(long)]
        allow_partial: bool,
    },
}

#[derive(Subcommand)]
enum BenchWhat {
    /// Four-view RGB-D frames and voxelization.
    Render {
        #[arg(long, default_value_t = 128)]
        size: u32,
        #[arg(long, default_value_t = 100)]
        frames: usize,
    },
    /// Forward and SGD-step times, and candidates and multiply-adds per level.
    Policy {
        #[arg(long, default_value = "cpu-small")]
        config: String,
        /// Change one key of --config, keeping its others (repeatable), as `kt train --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Time inference and SGD steps even for a config sized for a GPU (the paper's).
        #[arg(long)]
        timings: bool,
        /// Timed repetitions of inference and of the SGD step, after one warm-up each.
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
    /// Scripted-demo success and wall time per task (and variation) over seeds 0..N.
    Tasks {
        #[arg(long, default_value_t = 100)]
        seeds: u64,
        /// Task names, comma separated (default: every task).
        #[arg(long, value_delimiter = ',')]
        task: Vec<String>,
        /// A variation index, or "all" (one row per variation).
        #[arg(long, default_value = "0")]
        variation: String,
    },
    /// Steps per second of the episode loop (the scripted oracle through `Env::step`), with
    /// rendering off and on: the figures the Python package's `python -m kt.bench` compares.
    Env {
        /// Test episodes per task.
        #[arg(long, default_value_t = 10)]
        episodes: u64,
        #[arg(long, default_value_t = 128)]
        size: u32,
        /// Task names, comma separated (default: every task).
        #[arg(long, value_delimiter = ',')]
        task: Vec<String>,
    },
    /// IK, collision checks, planning and physics stepping.
    World {
        /// Planning problems (seeds) to time.
        #[arg(long, default_value_t = 100)]
        plans: usize,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Whether `command` draws camera images (so the adapter it draws with matters).
fn renders(command: &Command) -> bool {
    match command {
        Command::Render { .. } | Command::Demos { .. } => true,
        Command::Bench { what: BenchWhat::Render { .. } | BenchWhat::Env { .. } } => true,
        Command::Eval { policy, .. } => policy.starts_with("transporter"),
        _ => false,
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    // A machine without a Vulkan driver draws through GL without being asked to, and its images
    // differ from lavapipe's: a demo set or a table made so should not pass unnoticed.
    if renders(&cli.command) {
        if let Some(adapter) = harness::render::unrequested_gl_adapter() {
            eprintln!("warning: {}", harness::render::unrequested_gl_warning(&adapter));
        }
    }
    match cli.command {
        Command::Robot { urdf, fk, link, package_path } => robot(urdf, fk, link, package_path),
        Command::PickDemo { seed } => pick_demo(seed),
        Command::Render { task, seed, size, out } => render(task, seed, size, out),
        Command::Tasks => {
            for t in tasks::all() {
                println!("{:<30} {:>3} variations  {}", t.name(), t.variation_count(), t.description());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::RunDemo { task, seed, variation } => run_demo(&task, seed, &variation),
        Command::Eval {
            task,
            policy,
            episodes,
            variation,
            ignore_collisions_skips_table,
            jobs,
            inference_batch,
            seed,
            out,
            resume,
            shard,
            shards,
        } => {
            // Without --out, results go to a folder named after the run, and a rerun of the
            // same command continues (or just re-summarizes) it.
            let (out, resume) = match out {
                Some(o) => (o, resume),
                None => {
                    let name: String =
                        policy.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
                    let v = if variation == "0" { String::new() } else { format!("_v{variation}") };
                    (PathBuf::from("eval-results").join(format!("{name}_seed{seed}_{episodes}ep{v}")), true)
                }
            };
            let variations = harness::eval::Variations::parse(&variation).map_err(anyhow::Error::msg)?;
            let options = harness::eval::BatchOptions {
                episodes,
                base_seed: seed,
                variations,
                resume,
                ignore_collisions_skips_table,
                jobs: jobs.unwrap_or_else(harness::eval::available_cores),
                ..Default::default()
            };
            if shards == Some(0) {
                bail!("--shards must be at least 1");
            }
            if options.jobs == 0 {
                bail!("--jobs must be at least 1");
            }
            if inference_batch == 0 {
                bail!("--inference-batch must be at least 1");
            }
            eval(&task, &policy, options, inference_batch, &out, shard, shards)
        }
        Command::Offline { task, policy, demos, split, out } => offline(&task, &policy, &demos, &split, &out),
        Command::Results { what: ResultsWhat::Merge { dirs, out, allow_partial } } => {
            let refs: Vec<&std::path::Path> = dirs.iter().map(|d| d.as_path()).collect();
            let s = harness::eval::merge(&refs, &out, allow_partial).map_err(anyhow::Error::msg)?;
            print!("{}", s.markdown());
            Ok(ExitCode::SUCCESS)
        }
        Command::Demos { task, episodes, seed, split, variation, out, dense_every, size } => {
            let variations = harness::eval::Variations::parse(&variation).map_err(anyhow::Error::msg)?;
            demos(&task, episodes, seed, &split, variations, &out, dense_every, size)
        }
        Command::Bench { what: BenchWhat::Render { size, frames } } => {
            let rows = harness::bench::render_benchmarks(size, frames.max(1)).map_err(|e| anyhow::anyhow!("{e}"))?;
            print!("{}", harness::bench::format_table(&rows));
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench { what: BenchWhat::Tasks { seeds, task, variation } } => {
            let variations = harness::eval::Variations::parse(&variation).map_err(anyhow::Error::msg)?;
            bench_tasks(seeds, &task, variations)
        }
        Command::Bench { what: BenchWhat::Policy { config, set, timings, repeats } } => {
            bench_policy(&config, &set, timings, repeats.max(1))
        }
        Command::Train {
            task,
            demos,
            config,
            set,
            steps,
            out,
            resume,
            seed,
            skip_bad,
            validation,
            validate_every,
            demo_augmentation_every,
            demo_augmentation_min_distance,
        } => {
            if validate_every == 0 {
                bail!("--validate-every must be at least 1");
            }
            if !(demo_augmentation_min_distance.is_finite() && demo_augmentation_min_distance >= 0.0) {
                bail!("--demo-augmentation-min-distance must be a finite number of metres, at least 0 (got {demo_augmentation_min_distance})");
            }
            if demo_augmentation_min_distance > 0.0 && demo_augmentation_every == 0 {
                bail!("--demo-augmentation-min-distance leaves out dense frames, so it needs --demo-augmentation-every K (K > 0)");
            }
            let validation = validation.as_deref().map(|d| (d, validate_every));
            let augmentation = harness::demo::DemoAugmentation {
                every: demo_augmentation_every,
                min_distance: demo_augmentation_min_distance,
            };
            let run = TrainRun { steps, out: &out, resume, seed, skip_bad, validation, augmentation };
            train(&task, &demos, &config, &set, run)
        }
        Command::Bench { what: BenchWhat::Env { episodes, size, task } } => bench_env(episodes.max(1), size, &task),
        Command::Bench { what: BenchWhat::World { plans } } => {
            let rows = harness::bench::world_benchmarks(plans.max(1), &mut |stage| eprintln!("running: {stage}"))?;
            print!("{}", harness::bench::format_table(&rows));
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `task`'s checkpoint folder under `root` (through its manifest, as `kt train` writes it) and
/// the model in it, refused if it was trained for another task.
fn task_checkpoint(root: &std::path::Path, task: &str) -> Result<(PathBuf, policy::InferenceModel)> {
    let dir = policy::manifest::resolve(root, task).map_err(anyhow::Error::msg)?;
    let model = policy::InferenceModel::load(&dir, None)?;
    if let Some(trained) = model.task.as_deref().filter(|&trained| trained != task) {
        bail!(
            "{}: the checkpoint was trained for task {trained}, not {task} (give a folder holding one checkpoint per task, DIR/TASK/)",
            dir.display()
        );
    }
    Ok((dir, model))
}

/// `kt offline`: loads the task's checkpoint as `kt eval` does, proposes on every keyframe
/// observation of the demos and writes the rows and the table per keyframe index.
fn offline(
    task: &str,
    policy_spec: &str,
    demos: &std::path::Path,
    split: &str,
    out: &std::path::Path,
) -> Result<ExitCode> {
    let Some(ckpt) = policy_spec.strip_prefix("transporter:") else {
        bail!("--policy must be transporter:CKPT (got {policy_spec})");
    };
    tasks::by_name(task).map_err(|e| anyhow::anyhow!("{e}"))?;
    let split = harness::demo::Split::parse(split)
        .ok_or_else(|| anyhow::anyhow!("--split must be train or test (got {split})"))?;
    let (dir, model) = task_checkpoint(std::path::Path::new(ckpt), task)?;
    let cell = model.config.model.cell(model.config.model.levels - 1);
    let config = serde_json::to_value(&model.config)?;
    let policy = policy::TransporterPolicy::new(model, policy_spec);
    let rows = policy::offline::propose_on_demos(&policy, demos, task, split).map_err(anyhow::Error::msg)?;
    let summary = policy::offline::summarize(&rows, cell);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut lines = String::new();
    for r in &rows {
        lines.push_str(&serde_json::to_string(r)?);
        lines.push('\n');
    }
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write("offline.jsonl", &lines)?;
    let table = policy::offline::markdown(&summary, cell);
    let header = format!(
        "# Offline evaluation: {task}\n\nPolicy {policy_spec} ({}), {} keyframes of the {} demos in {}, commit {}.\n\n",
        dir.display(),
        rows.len(),
        split.name(),
        demos.display(),
        git_commit()
    );
    write("offline.md", &format!("{header}{table}"))?;
    let record = serde_json::json!({
        "task": task,
        "policy": policy_spec,
        "checkpoint": dir.display().to_string(),
        "demos": demos.display().to_string(),
        "split": split.name(),
        "git_commit": git_commit(),
        "within_m": cell,
        "config": config,
        "keyframes": summary,
    });
    write("offline.json", &serde_json::to_string_pretty(&record)?)?;
    print!("{table}");
    Ok(ExitCode::SUCCESS)
}

fn robot(
    urdf: Option<PathBuf>,
    fk: Option<Vec<f64>>,
    link: Option<String>,
    package_path: Vec<PathBuf>,
) -> Result<ExitCode> {
    let model: RobotModel = match &urdf {
        Some(path) => load_urdf(path, &LoadOptions { package_paths: package_path })?,
        None => Robot::ur5_robotiq()?.model,
    };
    let origin = |p: &DPose3| {
        let (x, y, z) = p.rotation.to_euler(harness::math::EulerRot::ZYX);
        format!(
            "xyz [{:.6}, {:.6}, {:.6}] rpy [{:.6}, {:.6}, {:.6}]",
            p.translation.x, p.translation.y, p.translation.z, z, y, x
        )
    };
    let source = urdf.as_ref().map_or("built-in UR5 + Robotiq 2F-85".to_string(), |p| p.display().to_string());
    println!(
        "robot \"{}\" ({source}): {} links, {} joints, root link \"{}\"",
        model.name,
        model.links.len(),
        model.joints.len(),
        model.links[model.root].name
    );
    println!("chain (the order of --fk values):");
    let actuated = model.actuated_joints();
    for (k, &j) in actuated.iter().enumerate() {
        let joint = &model.joints[j];
        println!(
            "  {:>2}  {:<32} {:<10} {} -> {}  limits [{}, {}]  velocity {}  axis [{}, {}, {}]  {}",
            k + 1,
            joint.name,
            joint.kind.name(),
            model.links[joint.parent].name,
            model.links[joint.child].name,
            joint.lower,
            joint.upper,
            joint.velocity,
            joint.axis.x,
            joint.axis.y,
            joint.axis.z,
            origin(&joint.origin)
        );
    }
    for joint in &model.joints {
        if let Some(m) = joint.mimic {
            println!("  mimic: {} = {} * {} + {}", joint.name, m.multiplier, model.joints[m.joint].name, m.offset);
        }
    }
    println!("fixed frames:");
    for joint in model.joints.iter().filter(|j| j.kind == JointKind::Fixed) {
        println!(
            "  {:<36} {} -> {}  {}",
            joint.name,
            model.links[joint.parent].name,
            model.links[joint.child].name,
            origin(&joint.origin)
        );
    }
    let target = match &link {
        Some(name) => model.link_index(name).with_context(|| format!("no link named \"{name}\" in {source}"))?,
        None => model.default_tool_link(),
    };
    let base = model.link_index("base_link").unwrap_or(model.root);
    println!("tool frame: {}  (relative to {})", model.links[target].name, model.links[base].name);
    if let Some(values) = fk {
        if values.len() > actuated.len() {
            bail!("--fk has {} values but the chain has {} joints", values.len(), actuated.len());
        }
        for (k, (&v, &j)) in values.iter().zip(&actuated).enumerate() {
            let joint = &model.joints[j];
            if !v.is_finite() || v < joint.lower - 1e-9 || v > joint.upper + 1e-9 {
                bail!(
                    "--fk value {} ({v}) is outside the limits [{}, {}] of joint \"{}\"",
                    k + 1,
                    joint.lower,
                    joint.upper,
                    joint.name
                );
            }
        }
        let poses = model.link_poses(&model.expand(&values));
        let pose = poses[base].inverse() * poses[target];
        println!("{}", pose_json(&pose));
    }
    Ok(ExitCode::SUCCESS)
}

fn pick_demo(seed: u64) -> Result<ExitCode> {
    let t_start = Instant::now();
    let (mut world, block) = scenarios::pick_scene(seed)?;
    let t_scene = t_start.elapsed();
    let start = world.object_pose(block).translation;
    println!(
        "pick-demo seed {seed}: block at [{:.3}, {:.3}, {:.3}], scene built in {:.1} ms",
        start.x,
        start.y,
        start.z,
        t_scene.as_secs_f64() * 1e3
    );
    let keyframes = scenarios::pick_keyframes(&world, block);
    let names = ["pre-grasp", "grasp", "lift"];
    for (kf, name) in keyframes.iter().zip(names) {
        let t = Instant::now();
        let report = world.execute_keyframe(kf, &mut |_| StepControl::Continue);
        println!(
            "  {name:<9} {:?}{}  plan {:.1} ms, motion {:.2} s simulated in {} steps, wall {:.1} ms{}{}",
            report.outcome,
            if report.detail.is_empty() { String::new() } else { format!(" ({})", report.detail) },
            report.plan_wall_seconds * 1e3,
            report.motion_seconds,
            report.steps,
            t.elapsed().as_secs_f64() * 1e3,
            if report.attached.is_empty() {
                String::new()
            } else {
                format!(", grasped {}", report.attached.join(", "))
            },
            if report.ignored_collisions { ", planned ignoring task objects" } else { "" },
        );
        if report.outcome != Outcome::Reached {
            println!("result: FAILED at {name}");
            return Ok(ExitCode::FAILURE);
        }
    }
    let lifted = world.object_pose(block).translation.z - harness::world::TABLE_TOP - scenarios::BLOCK_HALF;
    let held = world.held_objects().contains(&block);
    println!("  lifted: block bottom {:.3} m above the table, held: {held}", lifted);
    let t = Instant::now();
    world.open_gripper(&mut |_| {})?;
    world.settle(240)?;
    let after = world.object_pose(block).translation.z - harness::world::TABLE_TOP - scenarios::BLOCK_HALF;
    println!(
        "  released: block bottom {:.3} m above the table after 1 s, wall {:.1} ms",
        after,
        t.elapsed().as_secs_f64() * 1e3
    );
    println!("total wall time {:.2} s, simulated {:.2} s", t_start.elapsed().as_secs_f64(), world.time());
    let ok = held && lifted >= 0.10 && after < 0.01;
    println!("result: {}", if ok { "SUCCESS" } else { "FAILED" });
    Ok(if ok { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn render(task: Option<String>, seed: u64, size: u32, out: PathBuf) -> Result<ExitCode> {
    let world = match task {
        Some(name) => harness::task::instantiate(tasks::by_name(&name)?.as_ref(), seed, 0)?.world,
        None => scenarios::render_scene(seed)?,
    };
    let cameras = harness::camera::rlbench_cameras(size, size);
    let t = Instant::now();
    let mut renderer = harness::render::Renderer::new(size, size, cameras.len() as u32)?;
    let t_init = t.elapsed();
    let t = Instant::now();
    let images = renderer.render(&world, &cameras)?;
    let t_frame = t.elapsed();
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    for img in &images {
        harness::image_io::write_rgb_png(&out.join(format!("{}_rgb.png", img.name)), img)
            .with_context(|| format!("writing {}", out.display()))?;
        harness::image_io::write_depth_png(&out.join(format!("{}_depth.png", img.name)), img)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    let cloud = harness::pointcloud::PointCloud::fuse(&images);
    cloud.write_ply(&out.join("cloud.ply")).with_context(|| format!("writing {}", out.join("cloud.ply").display()))?;
    println!("adapter: {}", renderer.adapter_name());
    println!(
        "rendered {} cameras at {size}x{size} in {:.1} ms (renderer start {:.0} ms); {} points",
        images.len(),
        t_frame.as_secs_f64() * 1e3,
        t_init.as_secs_f64() * 1e3,
        cloud.len()
    );
    for img in &images {
        println!("  {}_rgb.png, {}_depth.png", img.name, img.name);
    }
    println!("  cloud.ply\nwritten to {}", out.display());
    Ok(ExitCode::SUCCESS)
}

/// Prints each step of a scripted episode as it runs.
struct StepPrinter {
    names: Vec<String>,
}

impl harness::env::StepHooks for StepPrinter {}

impl harness::env::RolloutHooks for StepPrinter {
    fn reset(&mut self, env: &harness::env::Env, _: &harness::observation::Observation) {
        if let Some(e) = env.episode() {
            self.names = e.demo.iter().map(|s| s.name.clone()).collect();
            println!(
                "{} seed {} variation {} (\"{}\"): {} resamples, {} scripted keyframes",
                e.task,
                e.seed,
                e.variation,
                e.descriptions.first().map_or("", |d| d.as_str()),
                e.resamples,
                e.demo.len()
            );
        }
    }

    fn step(&mut self, _: &harness::env::Env, _: &harness::Keyframe, r: &harness::env::StepResult) {
        let i = r.info.step - 1;
        let Some(rep) = &r.info.report else { return };
        println!(
            "  {:>2} {:<28} {}{}  ({} steps, plan {:.1} ms{}{}){}",
            i + 1,
            self.names.get(i).map_or("", |n| n.as_str()),
            rep.outcome.name(),
            if rep.detail.is_empty() { String::new() } else { format!(": {}", rep.detail) },
            rep.steps,
            rep.plan_wall_seconds * 1e3,
            if rep.attached.is_empty() { String::new() } else { format!(", grasped {}", rep.attached.join(", ")) },
            if rep.released.is_empty() { String::new() } else { format!(", released {}", rep.released.join(", ")) },
            if r.reward > 0.0 { "  -> success" } else { "" },
        );
    }
}

fn run_demo(name: &str, seed: u64, variation: &str) -> Result<ExitCode> {
    use harness::env::{Env, EnvConfig};
    let task = tasks::by_name(name)?;
    let variations: Vec<usize> = match harness::eval::Variations::parse(variation).map_err(anyhow::Error::msg)? {
        harness::eval::Variations::One(v) => vec![v],
        harness::eval::Variations::All => (0..task.variation_count()).collect(),
    };
    // The whole script, as a demo is recorded (RLBench's demo generation).
    let mut env = Env::new(task, EnvConfig { render: false, stop_at_success: false, ..Default::default() });
    let mut all_ok = true;
    for v in variations {
        let t = Instant::now();
        let run = harness::demo::play_script(&mut env, seed, v, &mut StepPrinter { names: Vec::new() });
        let info = &run.info;
        if info.failure == Some(harness::env::Failure::InfeasibleScene) {
            bail!("{}", info.detail);
        }
        println!(
            "conditions after {} keyframes ({:.2} s wall, {:.1} s simulated):",
            run.steps.len(),
            t.elapsed().as_secs_f64(),
            env.world().map_or(0.0, |w| w.time())
        );
        println!("{}", info.evaluation);
        if let Some(f) = info.failure.filter(|_| !run.success) {
            println!(
                "  ended: {f}{}",
                if info.detail.is_empty() { String::new() } else { format!(" ({})", info.detail) }
            );
        }
        all_ok &= run.success;
    }
    Ok(if all_ok { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn bench_tasks(seeds: u64, names: &[String], variations: harness::eval::Variations) -> Result<ExitCode> {
    use harness::env::{rollout, Env, EnvConfig, NoRolloutHooks};
    let task_list = if names.is_empty() {
        tasks::all()
    } else {
        names.iter().map(|n| tasks::by_name(n)).collect::<Result<Vec<_>, _>>()?
    };
    let mut rows = Vec::new();
    for task in task_list {
        let vs: Vec<usize> = match variations {
            harness::eval::Variations::One(v) => vec![v],
            harness::eval::Variations::All => (0..task.variation_count()).collect(),
        };
        let mut env = Env::new(task.clone(), EnvConfig { render: false, ..Default::default() });
        for v in vs {
            let (mut ok, mut wall, mut keyframes, mut failed) = (0usize, 0.0f64, 0usize, Vec::new());
            for seed in 0..seeds {
                let t = Instant::now();
                let r = rollout(&mut env, &mut harness::eval::ScriptedPolicy::default(), seed, v, &mut NoRolloutHooks);
                wall += t.elapsed().as_secs_f64();
                keyframes += r.steps.len();
                if r.success {
                    ok += 1;
                } else {
                    failed.push(format!("{seed} ({})", r.info.failure.map_or("?", |f| f.name())));
                }
            }
            eprintln!("{} variation {v}: {ok}/{seeds}", task.name());
            rows.push(harness::bench::BenchRow {
                name: format!("{} v{v}", task.name()),
                value: format!("{ok}/{seeds}, {:.1} ms/demo", wall / seeds.max(1) as f64 * 1e3),
                detail: format!(
                    "{:.1} keyframes per demo; failed seeds: {}",
                    keyframes as f64 / seeds.max(1) as f64,
                    if failed.is_empty() { "none".to_string() } else { failed.join(", ") }
                ),
            });
        }
    }
    print!("{}", harness::bench::format_table(&rows));
    Ok(ExitCode::SUCCESS)
}

fn bench_env(episodes: u64, size: u32, names: &[String]) -> Result<ExitCode> {
    let list: Vec<_> = if names.is_empty() {
        tasks::all()
    } else {
        names.iter().map(|n| tasks::by_name(n)).collect::<Result<_, _>>()?
    };
    if size == 0 || size > 2048 {
        bail!("--size {size}: expected 1 to 2048");
    }
    let mut rows = Vec::new();
    for render in [false, true] {
        let (mut steps, mut seconds) = (0usize, 0.0f64);
        for task in &list {
            let r = harness::bench::env_step_rate(task.clone(), episodes, render, size)?;
            steps += r.steps;
            seconds += r.seconds;
            rows.push(harness::bench::BenchRow {
                name: format!("{} rendering {}", task.name(), if render { "on" } else { "off" }),
                value: format!("{:.1} steps/s", r.steps as f64 / r.seconds.max(1e-9)),
                detail: format!("{} steps in {:.2} s, {}/{episodes} successes", r.steps, r.seconds, r.successes),
            });
        }
        rows.push(harness::bench::BenchRow {
            name: format!("all rendering {}", if render { "on" } else { "off" }),
            value: format!("{:.1} steps/s", steps as f64 / seconds.max(1e-9)),
            detail: format!("{steps} steps in {seconds:.2} s, {size}x{size} images, one core"),
        });
    }
    print!("{}", harness::bench::format_table(&rows));
    Ok(ExitCode::SUCCESS)
}

/// The commit this program was built from (with `-dirty` if the tree had uncommitted changes).
fn git_commit() -> String {
    env!("KT_GIT_COMMIT").to_string()
}

#[allow(clippy::too_many_arguments)]
fn demos(
    name: &str,
    episodes: u64,
    seed: u64,
    split: &str,
    variations: harness::eval::Variations,
    out: &std::path::Path,
    dense_every: usize,
    size: u32,
) -> Result<ExitCode> {
    use harness::demo::{record_demos, DemoBatch, DemoConfig, Split};
    let task = tasks::by_name(name)?;
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let split = Split::parse(split).with_context(|| format!("--split must be train or test, not \"{split}\""))?;
    if dense_every == 0 || size == 0 {
        bail!("--dense-every and --size must be positive");
    }
    let batch = DemoBatch {
        episodes,
        base_seed: seed,
        split,
        variations,
        config: DemoConfig { image_size: size, dense_every },
        git_commit: git_commit(),
    };
    let bar = indicatif::ProgressBar::new(episodes);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] {pos}/{len} episodes, {elapsed_precise} elapsed, eta {eta}",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(name.to_string());
    let report = record_demos(task, &batch, out, &|| bar.inc(1)).map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    let mb: f64 = report.written.iter().map(|w| w.1).sum::<u64>() as f64 / 1e6;
    let ran = report.written.len() + report.failed.len();
    println!(
        "{name} ({} split, base seed {seed}): {} written, {} already there, {} failed; {:.1} MB, {:.2} MB per demo; {:.1} s, {:.1} demos/min",
        split.name(),
        report.written.len(),
        report.existing.len(),
        report.failed.len(),
        mb,
        mb / report.written.len().max(1) as f64,
        report.wall_seconds,
        ran as f64 / report.wall_seconds.max(1e-9) * 60.0
    );
    for f in &report.failed {
        println!("  episode {} (seed {}) failed: {}", f.index, f.seed, f.reason.lines().next().unwrap_or(""));
    }
    println!("files in {}", report.dir.display());
    Ok(if report.written.len() + report.existing.len() > 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// How a run names its config in its report: the preset or file, then each override.
fn config_label(name: &str, overrides: &[String]) -> String {
    std::iter::once(name.to_string())
        .chain(overrides.iter().map(|o| format!("--set {o}")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The preset or config file `name`, with the `--set` overrides applied.
fn policy_config(name: &str, overrides: &[String]) -> Result<policy::TrainingConfig> {
    let base = if let Some(c) = policy::TrainingConfig::preset(name) {
        c
    } else if std::path::Path::new(name).is_file() {
        policy::TrainingConfig::from_json_file(std::path::Path::new(name)).map_err(anyhow::Error::msg)?
    } else {
        bail!("unknown config \"{name}\": use {}, or a config JSON file", policy::TrainingConfig::PRESETS.join(", "))
    };
    base.with_overrides(overrides).map_err(|e| anyhow::anyhow!("config {name}: {e}"))
}

/// How one `kt train` run goes.
struct TrainRun<'a> {
    steps: usize,
    out: &'a std::path::Path,
    resume: bool,
    seed: u64,
    skip_bad: bool,
    /// Held-out demos and how often to evaluate them.
    validation: Option<(&'a std::path::Path, usize)>,
    /// The dense frames that are training samples too (PerAct's demo augmentation).
    augmentation: harness::demo::DemoAugmentation,
}

/// Which demo frames a run trains on, in words: "keyframes only", or "a sample every K dense
/// frames too[ unless within D m of its keyframe]".
fn augmentation_label(a: harness::demo::DemoAugmentation) -> String {
    match a {
        harness::demo::DemoAugmentation { every: 0, .. } => "keyframes only".to_string(),
        harness::demo::DemoAugmentation { every, min_distance } => format!(
            "a sample every {every} dense frames too{}",
            if min_distance > 0.0 { format!(" unless within {min_distance} m of its keyframe") } else { String::new() }
        ),
    }
}

/// `policy::data::load_demo_samples`, each skipped file reported as it is skipped.
fn load_samples(
    t: &policy::Transporter,
    demos: &std::path::Path,
    task: &str,
    split: harness::demo::Split,
    skip_bad: bool,
    augmentation: harness::demo::DemoAugmentation,
) -> Result<policy::data::DemoSamples> {
    policy::data::load_demo_samples(t, demos, task, split, skip_bad, augmentation, &mut |e| eprintln!("skipped: {e}"))
        .map_err(anyhow::Error::msg)
}

fn train(task: &str, demos: &std::path::Path, config: &str, set: &[String], run: TrainRun) -> Result<ExitCode> {
    tasks::by_name(task)?;
    let cfg = policy_config(config, set)?;
    let config = &config_label(config, set);
    let out = run.out;
    let mut t = if run.resume && out.join("config.json").exists() {
        let t = policy::Transporter::load(out, Some(&cfg.model))?;
        if t.task.as_deref().is_some_and(|t| t != task) {
            bail!("{}: the checkpoint was trained for task {}, not {task}", out.display(), t.task.unwrap_or_default());
        }
        if t.seed != run.seed {
            bail!("{}: the checkpoint was trained with --seed {}; resume it with the same seed", out.display(), t.seed);
        }
        let differences = t.config.training_differences(&cfg);
        if !differences.is_empty() {
            bail!(
                "{}: the checkpoint was trained with {}; a resumed run keeps its own training config, so resume it with the --config and --set it was started with",
                out.display(),
                differences.join(", ")
            );
        }
        match t.demo_augmentation {
            Some(recorded) if recorded != run.augmentation => bail!(
                "{}: the checkpoint was trained on {}; resume it with the same --demo-augmentation-every and --demo-augmentation-min-distance (asked: {})",
                out.display(),
                augmentation_label(recorded),
                augmentation_label(run.augmentation)
            ),
            Some(_) => {}
            None => println!(
                "{}: the checkpoint does not record its demo augmentation (written before it was); going on with {}",
                out.display(),
                augmentation_label(run.augmentation)
            ),
        }
        println!("resuming {} at step {} of {}", out.display(), t.step, run.steps);
        t
    } else {
        policy::Transporter::new(cfg.clone(), run.seed).map_err(|e| anyhow::anyhow!("config {config}: {e}"))?
    };
    t.task = Some(task.to_string());
    t.demo_augmentation = Some(run.augmentation);
    let train = load_samples(&t, demos, task, harness::demo::Split::Train, run.skip_bad, run.augmentation)?;
    let held_out = match run.validation {
        Some((d, every)) => {
            // Keyframes only: the held-out figures measure what the policy is asked at test time.
            let v = load_samples(&t, d, task, harness::demo::Split::Test, run.skip_bad, Default::default())?;
            println!(
                "{task}: {} held-out samples from {} ({} outside the scene bounds, {} bad files skipped), evaluated every {every} steps",
                v.samples.len(),
                v.dir.display(),
                v.outside,
                v.skipped
            );
            Some((v.samples, every))
        }
        None => None,
    };
    println!(
        "{task}: {} samples from {} ({} outside the scene bounds skipped, {} bad files skipped{}), config {config}",
        train.samples.len(),
        train.dir.display(),
        train.outside,
        train.skipped,
        match run.augmentation.every {
            0 => String::new(),
            _ => format!(", {}", augmentation_label(run.augmentation)),
        }
    );
    if t.step >= run.steps {
        println!("{} is already at step {} (--steps {}): nothing to do", out.display(), t.step, run.steps);
        return Ok(ExitCode::SUCCESS);
    }
    let bar = indicatif::ProgressBar::new(run.steps as u64);
    bar.set_position(t.step as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("[{bar:30}] {pos}/{len} steps {elapsed_precise} eta {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let start = Instant::now();
    let first = t.step;
    let validation =
        held_out.as_ref().map(|(v, every)| policy::fit::Validation { samples: v.as_slice(), every: *every });
    let last = policy::fit::fit_validated(&mut t, &train.samples, validation, run.steps, 100, out, |stats, held| {
        if let Some(h) = held {
            let acc: Vec<String> = h.level_exact.iter().map(|a| format!("{a:.2}")).collect();
            // println on the bar itself prints nothing when the output is not a terminal.
            bar.suspend(|| println!("step {}: held-out loss {:.3}, level acc [{}]", stats.step, h.loss, acc.join(" ")));
        }
        let acc: Vec<String> = stats.level_accuracy.iter().map(|a| format!("{a:.2}")).collect();
        bar.set_message(format!(
            "loss {:.3}, level acc [{}], open {:.2}, collide {:.2}",
            stats.loss,
            acc.join(" "),
            stats.open_accuracy,
            stats.collide_accuracy
        ));
        bar.inc(1);
    });
    bar.finish_and_clear();
    let last = last.map_err(anyhow::Error::msg)?;
    if let Some(s) = last {
        println!(
            "step {}: loss {:.4}, level accuracy {:?}, open {:.2}, collide {:.2}",
            s.step, s.loss, s.level_accuracy, s.open_accuracy, s.collide_accuracy
        );
    }
    println!(
        "{} steps in {:.1} s ({:.2} s per step); checkpoint {}",
        t.step - first,
        start.elapsed().as_secs_f64(),
        start.elapsed().as_secs_f64() / (t.step - first).max(1) as f64,
        out.display()
    );
    if let Some(manifest) = policy::manifest::record(out, task).map_err(anyhow::Error::msg)? {
        println!("{task} -> {} recorded in {}", out.display(), manifest.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_policy(config: &str, set: &[String], timings: bool, repeats: usize) -> Result<ExitCode> {
    let cfg = policy_config(config, set)?;
    let config = &config_label(config, set);
    let (rows, params) = policy::bench::policy_benchmarks(&cfg, timings, repeats, &mut |what| eprintln!("{what}"))
        .map_err(|e| anyhow::anyhow!("config {config}: {e}"))?;
    println!("config {config}: {params} parameters");
    print!("{}", harness::bench::format_table(&rows));
    Ok(ExitCode::SUCCESS)
}

fn eval(
    task_names: &[String],
    policy_spec: &str,
    mut options: harness::eval::BatchOptions,
    inference_batch: usize,
    out: &std::path::Path,
    shard: Option<String>,
    shards: Option<u64>,
) -> Result<ExitCode> {
    let (episodes, variations, seed) = (options.episodes, options.variations, options.base_seed);
    use harness::eval::{run_batch, RandomPolicy, ReplayPolicy, RunInfo, ScriptedPolicy, Shard};
    use std::sync::Arc;
    let task_list: Vec<Arc<dyn harness::task::Task>> = if task_names.is_empty() {
        tasks::all()
    } else {
        task_names.iter().map(|n| tasks::by_name(n)).collect::<Result<_, _>>()?
    };
    for (i, name) in task_names.iter().enumerate() {
        if task_names[..i].contains(name) {
            bail!("--task names {name} twice; each task runs once per episode seed");
        }
    }
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let shard = match shard {
        Some(s) => Some(Shard::parse(&s).map_err(anyhow::Error::msg)?),
        None => Shard::from_env(shards).map_err(anyhow::Error::msg)?,
    };
    if let harness::eval::Variations::One(v) = variations {
        if let Some(t) = task_list.iter().find(|t| v >= t.variation_count()) {
            bail!("{} has variations 0 to {} (got {v})", t.name(), t.variation_count() - 1);
        }
    }
    options.shard = shard;
    let mut total = Vec::new();
    let start = Instant::now();
    type Factory = Box<harness::eval::PolicyFactory<'static>>;
    // One run per checkpoint: the transporter has one per task. Its workers share one model
    // behind an inference server (or, with --inference-batch 1, each loads its own copy).
    type Group =
        (Vec<Arc<dyn harness::task::Task>>, Factory, String, serde_json::Value, Option<Arc<policy::InferenceServer>>);
    let groups: Vec<Group> = if let Some(ckpt) = policy_spec.strip_prefix("transporter:") {
        let root = std::path::PathBuf::from(ckpt);
        let mut g = Vec::new();
        for t in task_list {
            // Loaded here so a bad checkpoint is reported before any episode runs.
            let (dir, tr) = task_checkpoint(&root, t.name())?;
            let config = serde_json::to_value(&tr.config).unwrap_or_default();
            let name = format!("transporter:{ckpt}");
            let label = name.clone();
            let (factory, server): (Factory, _) = if inference_batch > 1 {
                let server = Arc::new(policy::InferenceServer::start(
                    policy::TransporterPolicy::new(tr, label),
                    inference_batch,
                ));
                let serving = server.clone();
                (
                    Box::new(move |_: &dyn harness::task::Task| {
                        Ok(Box::new(serving.client()) as Box<dyn harness::policy::Policy>)
                    }),
                    Some(server),
                )
            } else {
                drop(tr);
                (
                    Box::new(move |_: &dyn harness::task::Task| {
                        let tr = policy::InferenceModel::load(&dir, None).map_err(|e| e.to_string())?;
                        Ok(Box::new(policy::TransporterPolicy::new(tr, label.clone()))
                            as Box<dyn harness::policy::Policy>)
                    }),
                    None,
                )
            };
            g.push((vec![t], factory, name, config, server));
        }
        g
    } else {
        let factory: Factory = match policy_spec {
            "scripted" => Box::new(|_: &dyn harness::task::Task| {
                Ok(Box::new(ScriptedPolicy::default()) as Box<dyn harness::policy::Policy>)
            }),
            "random" => Box::new(|_: &dyn harness::task::Task| {
                Ok(Box::new(RandomPolicy::default()) as Box<dyn harness::policy::Policy>)
            }),
            other if other.starts_with("replay:") => {
                let dir = std::path::PathBuf::from(&other["replay:".len()..]);
                if !dir.is_dir() {
                    bail!("replay:{}: not a folder of demo files", dir.display());
                }
                Box::new(move |_: &dyn harness::task::Task| {
                    Ok(Box::new(ReplayPolicy::new(dir.clone())) as Box<dyn harness::policy::Policy>)
                })
            }
            other => bail!("unknown policy \"{other}\": use scripted, random, replay:DEMOS or transporter:CKPT"),
        };
        let name = factory(task_list[0].as_ref()).map_err(anyhow::Error::msg)?.name();
        vec![(task_list, factory, name, serde_json::json!({}), None)]
    };
    let multi = groups.len() > 1;
    let mut summaries = Vec::new();
    for (ts, factory, name, config, server) in groups {
        let dir = if multi { out.join(ts[0].name()) } else { out.to_path_buf() };
        let info = RunInfo {
            policy: name,
            tasks: ts.iter().map(|t| t.name().to_string()).collect(),
            episodes,
            base_seed: seed,
            split: "test".into(),
            variation: variations.name(),
            ignore_collisions_skips_table: options.ignore_collisions_skips_table,
            max_keyframes: options.max_keyframes,
            git_commit: git_commit(),
            config,
            renderers: Vec::new(),
        };
        let n = ts.len() as u64 * options.episodes.div_ceil(options.shard.map_or(1, |s| s.count));
        let bar = indicatif::ProgressBar::new(n);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "[{bar:30}] {pos}/{len} episodes {elapsed_precise} eta {eta} {msg}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        let mut ran = 0usize;
        let s = run_batch(&ts, factory.as_ref(), &options, info, &dir, &mut |r| {
            ran += 1;
            bar.set_message(format!(
                "{} {}: {}",
                r.task,
                r.index,
                if r.success {
                    "success".to_string()
                } else {
                    r.failure.map(|f| f.name().to_string()).unwrap_or_default()
                }
            ));
            bar.inc(1);
        })
        .map_err(anyhow::Error::msg)?;
        bar.finish_and_clear();
        if let Some(server) = &server {
            let stats = server.stats();
            let sizes: Vec<String> = stats
                .batches
                .iter()
                .enumerate()
                .filter(|(_, &n)| n > 0)
                .map(|(k, n)| format!("{n} of {}", k + 1))
                .collect();
            println!(
                "{}: {} observations in {} forward passes ({})",
                ts[0].name(),
                stats.observations(),
                stats.batches.iter().sum::<usize>(),
                sizes.join(", ")
            );
        }
        total.push(ran);
        summaries.push((dir, s));
    }
    let wall = start.elapsed().as_secs_f64();
    if multi {
        // One table over every task: the per-task folders joined in OUT itself, as `kt results
        // merge` joins them. A shard's table is partial by nature, and says which are missing.
        let dirs: Vec<&std::path::Path> = summaries.iter().map(|(d, _)| d.as_path()).collect();
        let s = harness::eval::merge(&dirs, out, options.shard.is_some()).map_err(anyhow::Error::msg)?;
        summaries = vec![(out.to_path_buf(), s)];
    }
    for (dir, s) in &summaries {
        print!("{}", s.markdown());
        println!("results in {}", dir.display());
    }
    let ran: usize = total.iter().sum();
    let summarized: usize = summaries.iter().map(|(_, s)| s.tasks.iter().map(|t| t.episodes).sum::<usize>()).sum();
    println!(
        "{ran} episodes run in {wall:.1} s ({:.1} episodes/min) on {} workers; {summarized} in the summary",
        ran as f64 / wall.max(1e-9) * 60.0,
        options.jobs
    );
    Ok(ExitCode::SUCCESS)
}
