//! The perception crate's integration tests, one binary (a module per file), as the cell's are (tests/cell/main.rs): the harness
//! keeps both cores busy across every file's tests, and the tests' build links the crate once
//! instead of once per file.

mod support;

mod classifier;
mod fuzz_regressions;
mod pcl_roundtrip;
mod real_scans;
mod synthetic_scene;
