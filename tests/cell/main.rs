//! The cell's integration tests, one binary: scenario runs, the CLI, hardware mode over
//! loopback, recordings and the deployment files. One binary rather than one per file, so
//! that the test harness keeps both cores busy across all of them (a file of one long
//! scenario run no longer leaves the other core idle until it ends) and the tests' build links
//! the cell's library once instead of nineteen times (docs/performance.md#builds).

mod common;
mod rerun_check;

mod calibration_clearance;
mod cell_isolation;
mod cli_calibrate;
mod cli_classifier;
mod cli_perceive;
mod cli_render;
mod cli_segmentation;
mod cli_sim;
mod deploy;
mod faults;
mod hardware_mode;
mod main_job;
mod recording;
mod ros2_bag;
mod ros2_live;
mod scenario_files;
mod scenarios;
mod scripted_picks;
mod sweep;
mod twin_perception;
mod twin_poses;
mod twin_soak;
