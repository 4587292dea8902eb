//! RLBench tasks, one file each, built on `harness`: each builds a seeded scene, a scripted
//! demonstration, and a success check read from simulator state.

mod frames;

pub mod open_drawer;

use harness::task::{Task, TaskError};

/// Every implemented task, in RLBench's order.
pub fn all() -> Vec<Box<dyn Task>> {
    vec![Box::new(open_drawer::OpenDrawer)]
}

pub fn by_name(name: &str) -> Result<Box<dyn Task>, TaskError> {
    all().into_iter().find(|t| t.name() == name).ok_or_else(|| TaskError::UnknownTask {
        name: name.to_string(),
        known: all().iter().map(|t| t.name().to_string()).collect(),
    })
}
