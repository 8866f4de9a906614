//! sitescan's end-to-end tests, one module per story, all in one test binary.
//!
//! One binary, not one per file: each test binary links the whole app (wgpu, egui, tract), and
//! on a 2-core CI machine fifteen such links took several minutes of the suite. Run one story
//! with `cargo test --test e2e link_robot::` (module paths filter like test names).

mod common;
mod link_support;

mod bad_input;
mod cli;
mod eval_detect;
mod explore;
mod export_peers;
mod link_peers;
mod link_robot;
mod mission_loop;
mod peer_fixtures;
mod real_recordings;
mod sim_recording;
mod slam2d;
mod ui_floor_plan;
mod ui_link;
mod ui_replay;
mod ui_support;
mod ui_workstation;
mod writer_roundtrip;
mod yolo_peers;
