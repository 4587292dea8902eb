//! Every RLBench variation of every task: its scripted demonstration succeeds on at least 19 of
//! 20 seeds, and each variation states its language goals.

use harness::env::{rollout, Env, EnvConfig, NoRolloutHooks};
use harness::eval::ScriptedPolicy;

const SEEDS: u64 = 20;

/// `distinct_goals`: how many different lists of language goals RLBench's variations give.
fn every_variation_succeeds(task: &str, variations: usize, distinct_goals: usize) {
    let t = tasks::by_name(task).unwrap();
    assert_eq!(t.variation_count(), variations, "{task}: RLBench defines {variations} variations");
    let mut env = Env::new(t.clone(), EnvConfig { render: false, ..Default::default() });
    let mut bad = Vec::new();
    let mut goals = std::collections::HashSet::new();
    for v in 0..variations {
        let mut ok = 0;
        let mut failures = Vec::new();
        for seed in 0..SEEDS {
            let r = rollout(&mut env, &mut ScriptedPolicy::default(), seed, v, &mut NoRolloutHooks);
            assert_eq!(r.info.variation, v);
            assert!(!r.info.descriptions.is_empty(), "{task} v{v}: no language goal");
            goals.insert(r.info.descriptions.clone());
            if r.success {
                ok += 1;
            } else {
                failures.push(format!("seed {seed}: {:?} {}\n{}", r.info.failure, r.info.detail, r.info.evaluation));
            }
        }
        if ok < 19 {
            bad.push(format!("{task} variation {v}: {ok}/{SEEDS}\n{}", failures.join("\n")));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    assert_eq!(goals.len(), distinct_goals, "{task}: distinct language goals");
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
