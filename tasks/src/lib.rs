//! RLBench tasks, one file each, built on `harness`: each builds a seeded scene, a scripted
//! demonstration, and a success check read from simulator state.

mod colors;
mod frames;
mod outline;
mod sampling;

pub mod close_jar;
pub mod insert_onto_square_peg;
pub mod light_bulb_in;
pub mod meat_off_grill;
pub mod open_drawer;
pub mod place_cups;
pub mod place_shape_in_shape_sorter;
pub mod place_wine_at_rack_location;
pub mod push_buttons;
pub mod put_groceries_in_cupboard;
pub mod put_item_in_drawer;
pub mod put_money_in_safe;
pub mod reach_and_drag;
pub mod slide_block_to_color_target;
pub mod stack_blocks;
pub mod stack_cups;
pub mod sweep_to_dustpan_of_size;
pub mod turn_tap;

use harness::task::{Task, TaskError};
use std::sync::Arc;

/// Every implemented task, in RLBench's order.
pub fn all() -> Vec<Arc<dyn Task>> {
    vec![
        Arc::new(open_drawer::OpenDrawer),
        Arc::new(slide_block_to_color_target::SlideBlockToColorTarget),
        Arc::new(close_jar::CloseJar),
        Arc::new(reach_and_drag::ReachAndDrag),
        Arc::new(stack_blocks::StackBlocks),
        Arc::new(place_wine_at_rack_location::PlaceWineAtRackLocation),
        Arc::new(push_buttons::PushButtons),
        Arc::new(turn_tap::TurnTap),
        Arc::new(meat_off_grill::MeatOffGrill),
        Arc::new(put_item_in_drawer::PutItemInDrawer),
        Arc::new(put_money_in_safe::PutMoneyInSafe),
        Arc::new(insert_onto_square_peg::InsertOntoSquarePeg),
        Arc::new(light_bulb_in::LightBulbIn),
        Arc::new(place_shape_in_shape_sorter::PlaceShapeInShapeSorter),
        Arc::new(put_groceries_in_cupboard::PutGroceriesInCupboard),
        Arc::new(stack_cups::StackCups),
        Arc::new(sweep_to_dustpan_of_size::SweepToDustpanOfSize),
        Arc::new(place_cups::PlaceCups),
    ]
}

pub fn by_name(name: &str) -> Result<Arc<dyn Task>, TaskError> {
    all().into_iter().find(|t| t.name() == name).ok_or_else(|| TaskError::UnknownTask {
        name: name.to_string(),
        known: all().iter().map(|t| t.name().to_string()).collect(),
    })
}
