//! RLBench tasks, one file each, built on `harness`. None are implemented yet.
