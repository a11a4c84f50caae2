//! The twin's integration tests, one binary (a module per file), as the cell's are (tests/cell/main.rs): the harness
//! keeps both cores busy across every file's tests, and the tests' build links the crate once
//! instead of once per file.

mod support;

mod arm;
mod belt;
mod camera;
mod catalog;
mod clutter;
mod determinism;
mod faults;
mod feed;
mod grasp;
mod moves;
mod names;
mod server;
mod third_party;
mod tipped;
mod visual;
