//! Every RLBench variation of every task: its scripted demonstration succeeds, and each
//! variation states its language goals.
//!
//! A task runs at least [`EPISODES`] episodes in all, spread over its variations, and every
//! variation at least [`MIN_SEEDS`] seeds (at most [`MAX_SEEDS`]): a task with 3 variations runs
//! 20 seeds of each, one with 60 variations 5 of each. Tasks with many variations vary a
//! colour, a size or a count over the same randomised scenes, so a few seeds a variation check
//! that each one is named and solvable, and the task's total checks the script's reliability.
//! A variation may fail once per 20 of its episodes, rounded up (so once with 5 to 20 seeds),
//! and the task at most 5% of its episodes.

use harness::env::{rollout, Env, EnvConfig, NoRolloutHooks};
use harness::eval::ScriptedPolicy;

const EPISODES: u64 = 60;
const MIN_SEEDS: u64 = 5;
const MAX_SEEDS: u64 = 20;

/// Seeds per variation for a task of `variations` variations.
fn seeds_per_variation(variations: usize) -> u64 {
    EPISODES.div_ceil(variations as u64).clamp(MIN_SEEDS, MAX_SEEDS)
}

/// `distinct_goals`: how many different lists of language goals RLBench's variations give.
fn every_variation_succeeds(task: &str, variations: usize, distinct_goals: usize) {
    let t = tasks::by_name(task).unwrap();
    assert_eq!(t.variation_count(), variations, "{task}: RLBench defines {variations} variations");
    let mut env = Env::new(t.clone(), EnvConfig { render: false, ..Default::default() });
    let seeds = seeds_per_variation(variations);
    let allowed = seeds.div_ceil(20);
    let mut bad = Vec::new();
    let mut goals = std::collections::HashSet::new();
    let mut failed = 0;
    for v in 0..variations {
        let mut failures = Vec::new();
        for seed in 0..seeds {
            let r = rollout(&mut env, &mut ScriptedPolicy::default(), seed, v, &mut NoRolloutHooks);
            assert_eq!(r.info.variation, v);
            assert!(!r.info.descriptions.is_empty(), "{task} v{v}: no language goal");
            goals.insert(r.info.descriptions.clone());
            if !r.success {
                failures.push(format!("seed {seed}: {:?} {}\n{}", r.info.failure, r.info.detail, r.info.evaluation));
            }
        }
        failed += failures.len() as u64;
        if failures.len() as u64 > allowed {
            bad.push(format!(
                "{task} variation {v}: {} of {seeds} failed (at most {allowed} may)\n{}",
                failures.len(),
                failures.join("\n")
            ));
        }
    }
    let total = seeds * variations as u64;
    if failed * 20 > total {
        bad.push(format!("{task}: {failed} of {total} episodes failed, more than 5%"));
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert_eq!(goals.len(), distinct_goals, "{task}: distinct language goals");
}

#[test]
fn seeds_cover_every_variation_and_the_task_total() {
    assert_eq!(seeds_per_variation(1), 20);
    assert_eq!(seeds_per_variation(3), 20);
    assert_eq!(seeds_per_variation(4), 15);
    assert_eq!(seeds_per_variation(9), 7);
    assert_eq!(seeds_per_variation(20), 5);
    assert_eq!(seeds_per_variation(60), 5);
}

#[test]
fn every_variation_of_open_drawer() {
    every_variation_succeeds("open_drawer", 3, 3);
}

#[test]
fn every_variation_of_slide_block_to_color_target() {
    every_variation_succeeds("slide_block_to_color_target", 4, 4);
}

#[test]
fn every_variation_of_close_jar() {
    every_variation_succeeds("close_jar", 20, 20);
}

#[test]
fn every_variation_of_reach_and_drag() {
    every_variation_succeeds("reach_and_drag", 20, 20);
}

#[test]
fn every_variation_of_stack_blocks() {
    every_variation_succeeds("stack_blocks", 60, 60);
}

#[test]
fn every_variation_of_place_wine_at_rack_location() {
    every_variation_succeeds("place_wine_at_rack_location", 3, 3);
}

#[test]
fn every_variation_of_push_buttons() {
    // RLBench's first 17 colour triples all start maroon, green: the one- and two-button
    // variations repeat their goals, the three-button ones name 17 different third buttons.
    every_variation_succeeds("push_buttons", 50, 19);
}

#[test]
fn every_variation_of_turn_tap() {
    every_variation_succeeds("turn_tap", 2, 2);
}

#[test]
fn every_variation_of_meat_off_grill() {
    every_variation_succeeds("meat_off_grill", 2, 2);
}

#[test]
fn every_variation_of_put_item_in_drawer() {
    every_variation_succeeds("put_item_in_drawer", 3, 3);
}

#[test]
fn every_variation_of_put_money_in_safe() {
    every_variation_succeeds("put_money_in_safe", 3, 3);
}

#[test]
fn every_variation_of_insert_onto_square_peg() {
    every_variation_succeeds("insert_onto_square_peg", 20, 20);
}

#[test]
fn every_variation_of_light_bulb_in() {
    every_variation_succeeds("light_bulb_in", 20, 20);
}

#[test]
fn every_variation_of_place_shape_in_shape_sorter() {
    every_variation_succeeds("place_shape_in_shape_sorter", 5, 5);
}

#[test]
fn every_variation_of_put_groceries_in_cupboard() {
    every_variation_succeeds("put_groceries_in_cupboard", 9, 9);
}

#[test]
fn every_variation_of_stack_cups() {
    every_variation_succeeds("stack_cups", 20, 20);
}

#[test]
fn every_variation_of_sweep_to_dustpan_of_size() {
    every_variation_succeeds("sweep_to_dustpan_of_size", 2, 2);
}

#[test]
fn every_variation_of_place_cups() {
    every_variation_succeeds("place_cups", 3, 3);
}

#[test]
fn an_unknown_variation_is_refused() {
    let t = tasks::by_name("open_drawer").unwrap();
    let e = harness::task::instantiate(t.as_ref(), 0, 3).err().unwrap().to_string();
    assert!(e.contains("variations 0 to 2") && e.contains("got 3"), "{e}");
}
