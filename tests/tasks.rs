//! Per-task regression tests: initial states are not successes, scripted demos succeed,
//! sabotaged demos fail, and seeds reproduce episodes exactly.

use harness::env::{rollout, Env, EnvConfig, NoRolloutHooks};
use harness::math::DVec3;
use harness::observation::Observation;
use harness::policy::Policy;
use harness::task::{instantiate, TaskInstance, MAX_KEYFRAMES};
use harness::Keyframe;

const SEEDS: u64 = 20;

/// The scripted demo with its keyframes edited.
struct Edited<'a> {
    edit: &'a dyn Fn(&mut Vec<Keyframe>),
    keyframes: Vec<Keyframe>,
}

impl Policy for Edited<'_> {
    fn name(&self) -> String {
        "edited".into()
    }
    fn reset(&mut self, e: &TaskInstance) {
        self.keyframes = e.demo_keyframes();
        (self.edit)(&mut self.keyframes);
        self.keyframes.reverse();
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, _: &Observation) -> Result<Keyframe, String> {
        self.keyframes.pop().ok_or_else(|| "no more keyframes".into())
    }
}

fn run(task: &str, seed: u64, edit: &dyn Fn(&mut Vec<Keyframe>)) -> (bool, usize, String) {
    let t = tasks::by_name(task).unwrap();
    let mut env = Env::new(t, EnvConfig { render: false, ..Default::default() });
    let r = rollout(&mut env, &mut Edited { edit, keyframes: Vec::new() }, seed, 0, &mut NoRolloutHooks);
    let why = format!(
        "{}\n{:?} {}\n{:?}",
        r.info.evaluation,
        r.info.failure,
        r.info.detail,
        r.reports.iter().map(|k| (k.outcome, k.detail.clone())).collect::<Vec<_>>()
    );
    (r.success, r.steps.len(), why)
}

fn initial_states_are_not_successes(task: &str) {
    for seed in 0..SEEDS {
        let t = tasks::by_name(task).unwrap();
        let mut inst = instantiate(t.as_ref(), seed, 0).unwrap();
        let e = inst.evaluate();
        assert!(!e.success, "{task} seed {seed} starts solved:\n{e}");
    }
}

fn demos_succeed(task: &str) {
    let mut ok = 0;
    let mut failures = Vec::new();
    for seed in 0..SEEDS {
        let (success, used, why) = run(task, seed, &|_| {});
        assert!(used <= MAX_KEYFRAMES);
        if success {
            ok += 1;
        } else {
            failures.push(format!("seed {seed}: {why}"));
        }
    }
    assert!(ok >= 19, "{task}: the scripted demo succeeded on {ok} of {SEEDS} seeds:\n{}", failures.join("\n"));
}

/// Drops the demo's last `n` keyframes: 1 for a demo that ends by letting go, more for one
/// that retreats after it (which the episode may not reach: it ends once the task is solved).
fn dropping_the_last_keyframes_fails(task: &str, n: usize) {
    for seed in 0..5 {
        let (success, _, why) = run(task, seed, &|k| {
            k.truncate(k.len() - n);
        });
        assert!(!success, "{task} seed {seed} succeeds without its last {n} keyframes:\n{why}");
    }
}

/// Moves the last `n` keyframes (the placing motion) `offset` metres sideways, so the held
/// object is released that far from its target.
fn releasing_off_target_fails(task: &str, n: usize, offset: DVec3) {
    for seed in 0..5 {
        let (success, _, why) = run(task, seed, &|k| {
            let len = k.len();
            for kf in &mut k[len - n..] {
                kf.pose.translation += offset;
            }
        });
        assert!(
            !success,
            "{task} seed {seed} succeeds with the object released {:.0} cm off:\n{why}",
            offset.length() * 100.0
        );
    }
}

fn same_seed_same_episode(task: &str) {
    let final_state = || {
        let t = tasks::by_name(task).unwrap();
        let mut env = Env::new(t, EnvConfig { render: false, ..Default::default() });
        rollout(&mut env, &mut harness::eval::ScriptedPolicy::default(), 3, 0, &mut NoRolloutHooks);
        let world = env.world().unwrap();
        let poses: Vec<_> = (0..world.objects().len())
            .map(|o| {
                let p = world.object_pose(o);
                (p.translation.to_array(), p.rotation.to_array())
            })
            .collect();
        (poses, world.arm_q().to_vec(), world.steps())
    };
    assert_eq!(final_state(), final_state());
}

/// The range of task-frame centres, per axis, at which the task's footprint fits strictly
/// inside the workspace rectangle for some yaw of its range (a fine grid of yaws).
fn feasible_centre_range(task: &dyn harness::task::Task) -> [(f64, f64); 2] {
    use harness::task::{WORKSPACE_CENTRE, WORKSPACE_SIZE};
    let (lo, hi) = task.footprint();
    let (ymin, ymax) = task.yaw_range();
    let mut range = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    for k in 0..=20_000 {
        let yaw = ymin + (ymax - ymin) * k as f64 / 20_000.0;
        let (s, c) = yaw.sin_cos();
        let xs = [lo[0], hi[0]];
        let ys = [lo[1], hi[1]];
        let mut ext = [(f64::INFINITY, f64::NEG_INFINITY); 2];
        for x in xs {
            for y in ys {
                let p = [c * x - s * y, s * x + c * y];
                for a in 0..2 {
                    ext[a] = (ext[a].0.min(p[a]), ext[a].1.max(p[a]));
                }
            }
        }
        let fit: Vec<(f64, f64)> = (0..2)
            .map(|a| {
                (
                    WORKSPACE_CENTRE[a] - WORKSPACE_SIZE[a] / 2.0 - ext[a].0,
                    WORKSPACE_CENTRE[a] + WORKSPACE_SIZE[a] / 2.0 - ext[a].1,
                )
            })
            .collect();
        if fit.iter().all(|(l, h)| h > l) {
            for a in 0..2 {
                range[a] = (range[a].0.min(fit[a].0), range[a].1.max(fit[a].1));
            }
        }
    }
    range
}

/// Over 200 seeds, the task frame's x and y each spread over at least 60% of the feasible
/// range, and no coordinate (to the micrometre) recurs in more than 5% of the seeds: a clamp
/// to a midpoint or a border would.
fn placement_covers_the_workspace(task: &str) {
    let t = tasks::by_name(task).unwrap();
    let range = feasible_centre_range(t.as_ref());
    assert!(range.iter().all(|(l, h)| h > l), "{task}: its footprint fits the workspace at no yaw");
    let mut xy: Vec<[f64; 2]> = Vec::new();
    for seed in 0..200 {
        let inst = instantiate(t.as_ref(), seed, 0).unwrap_or_else(|e| panic!("{e}"));
        let p = inst.task_pose.translation;
        xy.push([p.x, p.y]);
    }
    for a in 0..2 {
        let (lo, hi) = xy.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| (l.min(p[a]), h.max(p[a])));
        let coverage = (hi - lo) / (range[a].1 - range[a].0);
        assert!(
            coverage >= 0.6,
            "{task}: axis {a} covers {:.0}% of [{:.3}, {:.3}] ({lo:.3} to {hi:.3})",
            coverage * 100.0,
            range[a].0,
            range[a].1
        );
        let mut counts = std::collections::HashMap::new();
        for p in &xy {
            *counts.entry((p[a] * 1e6).round() as i64).or_insert(0usize) += 1;
        }
        let most = counts.values().max().copied().unwrap_or(0);
        assert!(most <= 10, "{task}: axis {a} sits at one value in {most} of 200 seeds");
    }
}

macro_rules! task_tests {
    ($module:ident, $name:literal, $($extra:tt)*) => {
        task_tests!(drop_last 1, $module, $name, $($extra)*);
    };
    (drop_last $n:literal, $module:ident, $name:literal, $($extra:tt)*) => {
        mod $module {
            #[test]
            fn placement_covers_the_workspace() {
                super::placement_covers_the_workspace($name);
            }
            #[test]
            fn initial_states_are_not_successes() {
                super::initial_states_are_not_successes($name);
            }
            #[test]
            fn scripted_demo_succeeds_on_19_of_20_seeds() {
                super::demos_succeed($name);
            }
            #[test]
            fn dropping_the_last_keyframes_fails() {
                super::dropping_the_last_keyframes_fails($name, $n);
            }
            #[test]
            fn the_same_seed_gives_the_same_episode() {
                super::same_seed_same_episode($name);
            }
            $($extra)*
        }
    };
}

task_tests!(open_drawer, "open_drawer",);
task_tests!(push_buttons, "push_buttons",);
task_tests!(reach_and_drag, "reach_and_drag",);
task_tests!(slide_block_to_color_target, "slide_block_to_color_target",);

/// Runs slide_block_to_color_target's demo with its push edited: `along` metres added to the
/// push's end along the push, `beside` metres to both keyframes across it.
fn slide_block_with_push_moved(along: f64, beside: f64) {
    for seed in 0..5 {
        let (success, _, why) = run("slide_block_to_color_target", seed, &|k| {
            let dir = (k[1].pose.translation - k[0].pose.translation).normalize();
            let across = dir.cross(DVec3::Z);
            k[1].pose.translation += dir * along;
            for kf in k.iter_mut() {
                kf.pose.translation += across * beside;
            }
        });
        assert!(!success, "seed {seed} succeeds with the push moved {along} m along and {beside} m across:\n{why}");
    }
}

#[test]
fn slide_block_stopping_the_push_12cm_short_fails() {
    slide_block_with_push_moved(-0.12, 0.0);
}

#[test]
fn slide_block_pushing_8cm_beside_the_block_fails() {
    slide_block_with_push_moved(0.0, 0.08);
}

// RLBench's success volumes for the lid and the bottle are lenient (rlbench18.md 3): a lid
// released 5 cm off still lies across the rim box, and a bottle 5 cm off still touches the
// 2 cm slot cylinder, so both count as placed there too. Those two are moved 8 cm instead.
task_tests!(
    close_jar,
    "close_jar",
    #[test]
    fn releasing_the_lid_8cm_off_fails() {
        super::releasing_off_target_fails("close_jar", 2, harness::math::DVec3::X * 0.08);
    }
);
task_tests!(
    stack_blocks,
    "stack_blocks",
    #[test]
    fn releasing_the_block_5cm_off_fails() {
        super::releasing_off_target_fails("stack_blocks", 2, harness::math::DVec3::X * 0.05);
    }
);
task_tests!(
    place_wine_at_rack_location,
    "place_wine_at_rack_location",
    #[test]
    fn releasing_the_bottle_8cm_off_fails() {
        super::releasing_off_target_fails("place_wine_at_rack_location", 3, harness::math::DVec3::X * 0.08);
    }
);

task_tests! {
    turn_tap,
    "turn_tap",
    #[test]
    fn turning_the_handle_only_1_2_rad_fails() {
        super::edited_demo_fails_its_check("turn_tap", "the left handle turned > 1.57 rad", &|k| {
            // The turn's end brought back from 1.745 to 1.2 rad about the vertical axis.
            let back = harness::math::DQuat::from_rotation_z(1.2 - 1.745);
            k[2].pose.rotation = (back * k[2].pose.rotation).normalize();
        });
    }
    #[test]
    fn turning_the_other_handle_fails() {
        super::edited_demo_fails_its_check("turn_tap", "the left handle turned > 1.57 rad", &|k| {
            // The pads close across T's y, which is also the line from the left handle to the
            // right one, 0.24 m apart.
            let to_other = k[0].pose.rotation * harness::math::DVec3::Y * -0.24;
            for kf in k.iter_mut() {
                kf.pose.translation += to_other;
            }
        });
    }
}

// meat_off_grill's last keyframe backs the arm away while the released piece falls: the chicken
// lands before it (the demo's success comes at the release), the steak during it. So it is the
// release that must not be left out, not the last keyframe.
mod meat_off_grill {
    #[test]
    fn placement_covers_the_workspace() {
        super::placement_covers_the_workspace("meat_off_grill");
    }
    #[test]
    fn initial_states_are_not_successes() {
        super::initial_states_are_not_successes("meat_off_grill");
    }
    #[test]
    fn scripted_demo_succeeds_on_19_of_20_seeds() {
        super::demos_succeed("meat_off_grill");
    }
    #[test]
    fn the_same_seed_gives_the_same_episode() {
        super::same_seed_same_episode("meat_off_grill");
    }
    #[test]
    fn dropping_the_release_and_what_follows_fails() {
        super::edited_demo_fails_its_check("meat_off_grill", "nothing grasped", &|k| {
            let n = k.len();
            k.truncate(n - 2);
        });
    }
    #[test]
    fn releasing_the_chicken_over_the_grill_fails() {
        super::edited_demo_fails_its_check("meat_off_grill", "the chicken beside the grill", &|k| {
            // The pads close across T's x: back 0.30 m along it is over the grill.
            let back = k[0].pose.rotation * harness::math::DVec3::Y * -0.30;
            let n = k.len();
            for kf in &mut k[n - 3..] {
                kf.pose.translation += back;
            }
        });
    }
    #[test]
    fn keeping_hold_of_the_chicken_fails() {
        super::edited_demo_fails_its_check("meat_off_grill", "nothing grasped", &|k| {
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.gripper_open = 0.0;
            }
        });
    }
}

task_tests! {
    put_item_in_drawer,
    "put_item_in_drawer",
    #[test]
    fn leaving_the_drawer_shut_fails() {
        super::edited_demo_fails_its_check("put_item_in_drawer", "the block in the bottom drawer", &|k| {
            // Without the grip, the pull and the back-off, the block is dropped in front of
            // the shut drawer.
            k.drain(1..4);
        });
    }
    #[test]
    fn releasing_the_block_beside_the_drawer_fails() {
        super::edited_demo_fails_its_check("put_item_in_drawer", "the block in the bottom drawer", &|k| {
            // The block's pads close across T's y: 0.3 m along T's x is past the drawer's side.
            let aside = k[5].pose.rotation * harness::math::DVec3::X;
            let aside = harness::math::DVec3::new(aside.x, aside.y, 0.0).normalize() * 0.30;
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.pose.translation += aside;
            }
        });
    }
}

task_tests! {
    put_money_in_safe,
    "put_money_in_safe",
    #[test]
    fn sliding_the_money_onto_the_middle_shelf_fails() {
        super::edited_demo_fails_its_check("put_money_in_safe", "the money on the bottom shelf", &|k| {
            // The middle shelf's floor is 0.145 m above the bottom one's.
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.pose.translation.z += 0.145;
            }
        });
    }
    #[test]
    fn the_money_lies_on_the_roof_turned_0_to_90_degrees() {
        let t = tasks::by_name("put_money_in_safe").unwrap();
        let mut yaws = Vec::new();
        for seed in 0..60 {
            let inst = harness::task::instantiate(t.as_ref(), seed, 0).unwrap();
            let w = &inst.world;
            let safe = w.objects().iter().position(|o| o.name.starts_with("safe")).unwrap();
            let money = w.object_id("money").unwrap();
            let rel = w.object_pose(safe).inverse() * w.object_pose(money);
            let p = rel.translation;
            // The spawn plane, 0.283 x 0.223 m on the roof (0.494 m up); the stack 32 mm thick.
            assert!(p.x.abs() <= 0.1415 && p.y.abs() <= 0.1115, "seed {seed}: money at {p:?}");
            assert!((p.z - 0.510).abs() < 0.002, "seed {seed}: money at height {}", p.z);
            let x = rel.rotation * harness::math::DVec3::X;
            yaws.push(x.y.atan2(x.x));
        }
        let (lo, hi) = yaws.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
        assert!(lo >= -1e-3 && hi <= std::f64::consts::FRAC_PI_2 + 1e-3, "yaws from {lo} to {hi}");
        assert!(lo < 0.15 && hi > 1.42, "yaws cover only {lo} to {hi}");
    }
    #[test]
    fn keeping_hold_of_the_money_fails() {
        super::edited_demo_fails_its_check("put_money_in_safe", "nothing grasped", &|k| {
            k.last_mut().unwrap().gripper_open = 0.0;
        });
    }
}

task_tests! {
    insert_onto_square_peg,
    "insert_onto_square_peg",
    use harness::math::DVec3;
    use harness::task::instantiate;
    #[test]
    fn a_ring_turned_45_degrees_stays_on_the_pegs_top() {
        // The peg's diagonal, 35 mm, is wider than the 30 mm hole: turned 45 degrees over the
        // peg and let go 1 cm above its top, the ring comes to rest on the peg's corners.
        super::edited_demo_fails_its_check(
            "insert_onto_square_peg",
            "ring on the red peg's +x side",
            &super::turned_45_degrees_and_let_go_2cm_higher,
        );
    }
    #[test]
    fn any_of_the_three_pegs_can_be_the_target_and_the_others_differ() {
        let t = tasks::by_name("insert_onto_square_peg").unwrap();
        let variation = 4; // blue
        let blue = [0.0, 0.0, 1.0, 1.0];
        let mut red_at = [0usize; 3];
        for seed in 0..60 {
            let inst = instantiate(t.as_ref(), seed, variation).unwrap();
            let colours: Vec<[f32; 4]> = (0..3)
                .map(|i| inst.world.objects().iter().find(|o| o.name == format!("peg_{i}/peg")).unwrap().rgba)
                .collect();
            let targets: Vec<usize> = (0..3).filter(|&i| colours[i] == blue).collect();
            assert_eq!(targets.len(), 1, "seed {seed}: pegs coloured {colours:?}");
            let others: Vec<[f32; 4]> = (0..3).filter(|&i| i != targets[0]).map(|i| colours[i]).collect();
            assert_ne!(others[0], others[1], "seed {seed}: the other pegs share a colour");
            red_at[targets[0]] += 1;
        }
        assert!(red_at.iter().all(|&n| n >= 10), "the blue peg's place over 60 seeds: {red_at:?}");
    }
    #[test]
    fn the_ring_put_on_a_peg_of_another_colour_fails() {
        for seed in 0..5 {
            let t = tasks::by_name("insert_onto_square_peg").unwrap();
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let w = &inst.world;
            let release = inst.demo_keyframes().last().unwrap().pose.translation;
            let mut pegs: Vec<DVec3> = w
                .objects()
                .iter()
                .enumerate()
                .filter(|(_, o)| o.name.ends_with("/peg"))
                .map(|(i, _)| w.object_pose(i).translation)
                .collect();
            assert_eq!(pegs.len(), 3);
            let horizontal = |a: DVec3, b: DVec3| (a - b).truncate().length();
            pegs.sort_by(|a, b| horizontal(*a, release).total_cmp(&horizontal(*b, release)));
            assert!(horizontal(pegs[0], release) < 1e-6, "the demo lets go over a peg");
            let shift = DVec3::new(pegs[1].x - pegs[0].x, pegs[1].y - pegs[0].y, 0.0);
            let (success, _, why) = super::run("insert_onto_square_peg", seed, &|k| {
                let n = k.len();
                for kf in &mut k[n - 2..] {
                    kf.pose.translation += shift;
                }
            });
            assert!(!success, "seed {seed} succeeds on the wrong peg:\n{why}");
            assert!(why.contains("[ ] ring on the red peg's -y side"), "seed {seed}:\n{why}");
        }
    }
}

task_tests! {
    light_bulb_in,
    "light_bulb_in",
    use harness::math::DVec3;
    use harness::task::instantiate;
    #[test]
    fn screwing_the_other_holders_bulb_in_fails() {
        for seed in 0..5 {
            let t = tasks::by_name("light_bulb_in").unwrap();
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let w = &inst.world;
            let at = |name: &str| w.object_pose(w.object_id(name).unwrap()).translation;
            let shift = (at("bulb_1") - at("bulb_0")) * DVec3::new(1.0, 1.0, 0.0);
            let (success, _, why) = super::run("light_bulb_in", seed, &|k| {
                for kf in &mut k[..3] {
                    kf.pose.translation += shift;
                }
            });
            assert!(!success, "seed {seed} succeeds with the other bulb:\n{why}");
            assert!(why.contains("[ ] the red holder's bulb in the socket"), "seed {seed}:\n{why}");
        }
    }
    #[test]
    fn letting_go_4cm_beside_the_socket_fails() {
        super::edited_demo_fails_its_check("light_bulb_in", "the red holder's bulb in the socket", &|k| {
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.pose.translation.x += 0.04;
            }
        });
    }
    #[test]
    fn keeping_hold_of_the_bulb_fails() {
        super::edited_demo_fails_its_check("light_bulb_in", "nothing grasped", &|k| {
            k.last_mut().unwrap().gripper_open = 0.0;
        });
    }
}

task_tests! {
    place_shape_in_shape_sorter,
    "place_shape_in_shape_sorter",
    #[test]
    fn a_cube_turned_45_degrees_stays_on_the_lid() {
        // Its diagonal, 59 mm, is wider than the 46 mm hole: let go 1 cm above the lid, turned
        // 45 degrees over the hole, it comes to rest on the lid.
        super::edited_demo_fails_its_check(
            "place_shape_in_shape_sorter",
            "the cube inside the sorter",
            &super::turned_45_degrees_and_let_go_2cm_higher,
        );
    }
    #[test]
    fn a_cube_over_the_stars_hole_stays_on_the_lid() {
        // The star's hole is 49 mm to the cube's +x and 48 mm to its -y in the sorter's frame.
        for seed in 0..5 {
            let t = tasks::by_name("place_shape_in_shape_sorter").unwrap();
            let inst = harness::task::instantiate(t.as_ref(), seed, 0).unwrap();
            let w = &inst.world;
            let sorter = w.object_pose(w.object_id("shape_sorter").unwrap());
            let shift = sorter.rotation * harness::math::DVec3::new(0.049, -0.048, 0.0);
            let (success, _, why) = super::run("place_shape_in_shape_sorter", seed, &|k| {
                let n = k.len();
                for kf in &mut k[n - 2..] {
                    kf.pose.translation += shift;
                }
            });
            assert!(!success, "seed {seed}: the cube went through the star's hole:\n{why}");
        }
    }
    #[test]
    fn the_moon_turned_half_round_does_not_go_in() {
        // The moon maps onto itself by no turn: the wrong way round over its hole, its horns
        // rest on the lid.
        for seed in 0..5 {
            let t = tasks::by_name("place_shape_in_shape_sorter").unwrap();
            let mut env = harness::env::Env::new(t, harness::env::EnvConfig { render: false, ..Default::default() });
            env.reset(seed, 4).unwrap();
            let mut keyframes = env.episode().unwrap().demo_keyframes();
            let n = keyframes.len();
            let release = keyframes[n - 1].pose.translation;
            let turn = harness::math::DQuat::from_rotation_z(std::f64::consts::PI);
            for kf in &mut keyframes[n - 2..] {
                // Turned about the hole's centre (the tool centre is off the moon's middle).
                let hole = env.world().unwrap().object_pose(env.world().unwrap().object_id("shape_sorter").unwrap())
                    * harness::math::DVec3::new(0.059, -0.052, 0.0);
                let about = harness::math::DVec3::new(hole.x, hole.y, release.z);
                kf.pose.translation = about + turn * (kf.pose.translation - about);
                kf.pose.rotation = turn * kf.pose.rotation;
            }
            let mut success = false;
            for kf in &keyframes {
                let r = env.step_keyframe(kf).unwrap();
                success = r.info.evaluation.success;
            }
            assert!(!success, "seed {seed}: the moon went in the wrong way round");
        }
    }
}

task_tests! {
    put_groceries_in_cupboard,
    "put_groceries_in_cupboard",
    use harness::math::DVec3;
    use harness::task::{instantiate, WORKSPACE_CENTRE, WORKSPACE_SIZE};
    const NAMES: [&str; 9] =
        ["crackers", "chocolate_jello", "strawberry_jello", "soup", "tuna", "spam", "coffee", "mustard", "sugar"];
    #[test]
    fn letting_go_where_the_insertion_starts_fails() {
        // The crackers' far end is then 4 cm inside the opening, over the shelf's front edge.
        super::edited_demo_fails_its_check("put_groceries_in_cupboard", "the crackers on the bottom shelf", &|k| {
            let n = k.len();
            k[n - 1].pose = k[n - 2].pose;
        });
    }
    #[test]
    fn putting_the_crackers_beside_the_cupboard_fails() {
        // The insertion 30 cm to the side: the crackers go down on the table beside the
        // cupboard's side wall, 20 cm from its middle.
        for seed in 0..5 {
            let t = tasks::by_name("put_groceries_in_cupboard").unwrap();
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let side = inst.task_pose.rotation * DVec3::Y * 0.30;
            let (success, _, why) = super::run("put_groceries_in_cupboard", seed, &|k| {
                let n = k.len();
                for kf in &mut k[n - 2..] {
                    kf.pose.translation += side;
                }
            });
            assert!(!success, "seed {seed} succeeds beside the cupboard:\n{why}");
            assert!(why.contains("[ ] the crackers on the bottom shelf"), "seed {seed}:\n{why}");
        }
    }
    #[test]
    fn keeping_hold_of_the_crackers_fails() {
        super::edited_demo_fails_its_check("put_groceries_in_cupboard", "nothing grasped", &|k| {
            k.last_mut().unwrap().gripper_open = 0.0;
        });
    }
    #[test]
    fn groceries_spread_over_the_workspace_clear_of_the_cupboard_and_its_front() {
        let t = tasks::by_name("put_groceries_in_cupboard").unwrap();
        let mut spread = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        for seed in 0..30 {
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let w = &inst.world;
            let xy: Vec<DVec3> = NAMES.iter().map(|n| w.object_pose(w.object_id(n).unwrap()).translation).collect();
            for (i, p) in xy.iter().enumerate() {
                for a in 0..2 {
                    let (c, h) = (WORKSPACE_CENTRE[a], WORKSPACE_SIZE[a] / 2.0);
                    assert!((p[a] - c).abs() < h, "seed {seed}: the {} outside the workspace at {p:?}", NAMES[i]);
                    spread[a] = [spread[a][0].min(p[a]), spread[a][1].max(p[a])];
                }
                // In the cupboard's frame: not on it, nor in the 15 cm before its opening.
                let local = inst.task_pose.inverse() * *p;
                let on_it = local.x > -0.15 && local.x < 0.32 && local.y.abs() < 0.22;
                assert!(!on_it, "seed {seed}: the {} at {local:?} in the cupboard's frame", NAMES[i]);
                for (j, q) in xy.iter().enumerate().take(i) {
                    let d = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2)).sqrt();
                    assert!(d > 0.099, "seed {seed}: the {} and the {} {d:.3} apart", NAMES[i], NAMES[j]);
                }
            }
        }
        for a in 0..2 {
            let covered = (spread[a][1] - spread[a][0]) / WORKSPACE_SIZE[a];
            assert!(covered > 0.8, "axis {a}: groceries only over {:.0}% of the workspace", covered * 100.0);
        }
    }
}

task_tests! {
    stack_cups,
    "stack_cups",
    use harness::task::instantiate;
    /// The keyframes `range` (a cup's carry over the base cup and its release) moved 12 cm
    /// along x.
    fn moved_aside(k: &mut Vec<harness::Keyframe>, range: std::ops::Range<usize>) {
        for kf in &mut k[range] {
            kf.pose.translation.x += 0.12;
        }
    }
    #[test]
    fn letting_the_first_cup_go_beside_the_base_cup_fails() {
        // Seeds where the moved release lands over the third cup are left out: the first cup
        // then nests in it, and carrying the third cup in completes the stack.
        let t = tasks::by_name("stack_cups").unwrap();
        let mut tried = 0;
        for seed in 0..10 {
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let release = inst.demo[4].keyframe.pose.translation;
            let third = inst.world.object_pose(inst.world.object_id("cup3").unwrap()).translation;
            if (release.x + 0.12 - third.x).hypot(release.y - third.y) < 0.15 {
                continue;
            }
            tried += 1;
            let (success, _, why) = super::run("stack_cups", seed, &|k| moved_aside(k, 3..5));
            assert!(!success, "seed {seed}:\n{why}");
            assert!(why.contains("[ ] the first cup in the red cup"), "seed {seed}:\n{why}");
        }
        assert!(tried >= 5, "only {tried} seeds tried");
    }
    #[test]
    fn letting_the_second_cup_go_beside_the_base_cup_fails() {
        super::edited_demo_fails_its_check("stack_cups", "the second cup in the red cup", &|k| moved_aside(k, 9..11));
    }
    #[test]
    fn keeping_hold_of_the_second_cup_fails() {
        // Held 3 cm above its nest, the cup already overlaps the sensor: only the gripper's
        // hold fails the task.
        super::edited_demo_fails_its_check("stack_cups", "nothing grasped", &|k| {
            k.last_mut().unwrap().gripper_open = 0.0;
        });
    }
    #[test]
    fn the_stacked_cups_stand_upright_one_nest_rise_apart() {
        use harness::env::{Env, EnvConfig};
        let t = tasks::by_name("stack_cups").unwrap();
        let mut env = Env::new(t, EnvConfig { render: false, ..Default::default() });
        for seed in 0..6 {
            env.reset(seed, 0).unwrap();
            for kf in env.episode().unwrap().demo_keyframes() {
                env.step_keyframe(&kf).unwrap();
            }
            let w = env.world().unwrap();
            let pose = |n: &str| w.object_pose(w.object_id(n).unwrap());
            let base = pose("cup2");
            let mut below = 0.0;
            for (k, name) in ["cup1", "cup3"].iter().enumerate() {
                let p = pose(name);
                let local = base.inverse() * p.translation;
                assert!(local.x.hypot(local.y) < 0.004, "seed {seed}: {name} {:?} off the base cup's axis", local);
                assert!((p.rotation * harness::math::DVec3::Z).z > 0.999, "seed {seed}: {name} tilted");
                let rise = local.z - below;
                assert!(
                    (rise - tasks::stack_cups::NEST_RISE).abs() < 0.006,
                    "seed {seed}: {name} {rise:.4} above the cup below it (cup {k})"
                );
                below = local.z;
            }
        }
    }
    #[test]
    fn the_other_cups_never_take_the_base_colour_and_are_drawn_apart() {
        let t = tasks::by_name("stack_cups").unwrap();
        let mut equal = 0;
        for seed in 0..100 {
            let inst = instantiate(t.as_ref(), seed, 0).unwrap();
            let rgba = |name: &str| inst.world.objects().iter().find(|o| o.name == name).unwrap().rgba;
            assert_eq!(rgba("cup2"), [1.0, 0.0, 0.0, 1.0], "seed {seed}: the base cup is red");
            assert_ne!(rgba("cup1"), rgba("cup2"), "seed {seed}");
            assert_ne!(rgba("cup3"), rgba("cup2"), "seed {seed}");
            equal += usize::from(rgba("cup1") == rgba("cup3"));
        }
        // Two independent draws from 19 colours agree about one time in 19.
        assert!((1..=15).contains(&equal), "the other two cups share a colour in {equal} of 100 seeds");
    }
}

task_tests! {
    sweep_to_dustpan_of_size,
    "sweep_to_dustpan_of_size",
    #[test]
    fn stopping_the_sweep_halfway_fails() {
        super::edited_demo_fails_its_check("sweep_to_dustpan_of_size", "dirt 0 in the tall dustpan", &|k| {
            let n = k.len();
            let (from, to) = (k[n - 2].pose.translation, k[n - 1].pose.translation);
            k[n - 1].pose.translation = (from + to) / 2.0;
        });
    }
    #[test]
    fn sweeping_with_the_head_2cm_up_passes_over_the_dirt() {
        super::edited_demo_fails_its_check("sweep_to_dustpan_of_size", "dirt 4 in the tall dustpan", &|k| {
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.pose.translation.z += 0.02;
            }
        });
    }
    #[test]
    fn a_head_beside_part_of_the_dirt_sweeps_only_that_part() {
        // The head moved 14.1 cm along the task's x: its end at x = 0.035 covers the two bits
        // at x = 0.05 (dirt 0 and 3) and misses the three at x = 0.025 and 0. Seeds whose moved
        // sweep the arm cannot reach are left out.
        let mut tried = 0;
        for seed in 0..20 {
            let t = tasks::by_name("sweep_to_dustpan_of_size").unwrap();
            let inst = harness::task::instantiate(t.as_ref(), seed, 0).unwrap();
            let along = inst.task_pose.rotation * harness::math::DVec3::X * 0.141;
            let (success, _, why) = super::run("sweep_to_dustpan_of_size", seed, &|k| {
                let n = k.len();
                for kf in &mut k[n - 2..] {
                    kf.pose.translation += along;
                }
            });
            if why.contains("NoIk") || why.contains("PlannerFailure") || why.contains("OutsideWorkspace") {
                continue;
            }
            tried += 1;
            assert!(!success, "seed {seed}:\n{why}");
            for missed in [1, 2, 4] {
                assert!(why.contains(&format!("[ ] dirt {missed} in the tall dustpan")), "seed {seed}:\n{why}");
            }
            for swept in [0, 3] {
                assert!(why.contains(&format!("[x] dirt {swept} in the tall dustpan")), "seed {seed}:\n{why}");
            }
        }
        assert!(tried >= 5, "only {tried} of 20 seeds could make the moved sweep");
    }
}

// The demo ends by letting go and backing the pad out of the mug's rim.
task_tests! {
    drop_last 2,
    place_cups,
    "place_cups",
    #[test]
    fn letting_go_before_the_spoke_fails() {
        // The threading (with the release) and the back-out moved back along the thread by
        // twice its length: the mug is let go with its handle 9 cm beyond the spoke's tip and
        // falls. (Let go at the threading's start, 4 cm beyond it, the falling mug's body can
        // still catch on the spoke.)
        super::edited_demo_fails_its_check("place_cups", "mug 0 on a spoke", &|k| {
            let n = k.len();
            let back = (k[n - 3].pose.translation - k[n - 2].pose.translation) * 2.0;
            for kf in &mut k[n - 2..] {
                kf.pose.translation += back;
            }
        });
    }
    #[test]
    fn keeping_hold_of_the_mug_fails() {
        super::edited_demo_fails_its_check("place_cups", "nothing grasped", &|k| {
            let n = k.len();
            for kf in &mut k[n - 2..] {
                kf.gripper_open = 0.0;
            }
        });
    }
}

/// The last two keyframes (over the fixture, and down and let go) turned 45 degrees about the
/// tool axis, and the release 2 cm higher: a square part then meets its square hole or peg
/// corner first.
fn turned_45_degrees_and_let_go_2cm_higher(k: &mut Vec<Keyframe>) {
    let n = k.len();
    let turn = harness::math::DQuat::from_rotation_z(std::f64::consts::FRAC_PI_4);
    for kf in &mut k[n - 2..] {
        kf.pose.rotation = kf.pose.rotation * turn;
    }
    k[n - 1].pose.translation.z += 0.02;
}

/// The edited demo fails on seeds 0 to 4, and the named check is among the unmet ones.
fn edited_demo_fails_its_check(task: &str, check: &str, edit: &dyn Fn(&mut Vec<Keyframe>)) {
    for seed in 0..5 {
        let (success, _, why) = run(task, seed, edit);
        assert!(!success, "{task} seed {seed} succeeds with the edited demo:\n{why}");
        assert!(why.contains(&format!("[ ] {check}")), "{task} seed {seed}: \"{check}\" held:\n{why}");
    }
}

#[test]
fn every_task_is_listed_with_a_description() {
    let names: Vec<&str> = tasks::all().iter().map(|t| t.name()).collect();
    for expected in [
        "open_drawer",
        "slide_block_to_color_target",
        "push_buttons",
        "stack_blocks",
        "place_wine_at_rack_location",
        "reach_and_drag",
        "close_jar",
        "turn_tap",
        "meat_off_grill",
        "put_item_in_drawer",
        "put_money_in_safe",
        "insert_onto_square_peg",
        "light_bulb_in",
        "place_shape_in_shape_sorter",
        "put_groceries_in_cupboard",
        "stack_cups",
        "sweep_to_dustpan_of_size",
        "place_cups",
    ] {
        assert!(names.contains(&expected), "{expected} missing from {names:?}");
    }
    assert!(tasks::all().iter().all(|t| !t.description().is_empty()));
    let err = tasks::by_name("no_such_task").err().unwrap().to_string();
    assert!(err.contains("unknown task \"no_such_task\"") && err.contains("open_drawer"), "{err}");
}
