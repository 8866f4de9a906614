//! The workstation half of the `sitescan` package, as a library so that the end-to-end UI
//! tests (`tests/ui_*.rs`) can drive the real app headless.
//!
//! Owns nothing itself: [`renderer`] (wgpu points, lines, boxes; no panels, no mission types)
//! and [`ui`] (the eframe app, its panels and the live source).

pub mod renderer;
pub mod ui;
