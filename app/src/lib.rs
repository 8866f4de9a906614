//! The workstation half of the `sitescan` package, as a library so that the end-to-end UI
//! tests (`tests/ui_*.rs`) can drive the real app headless.
//!
//! Owns nothing itself: [`explore`] (seed 1's closed loop in the simulator, for `sitescan
//! explore` and the floor plan panel), [`map_picture`] (grids as PNG), [`renderer`] (wgpu points, lines, boxes; no panels, no mission types),
//! [`ui`] (the eframe app, its panels and the live sources) and [`link`] (the live link's
//! server and client, used by the window and by `sitescan robot` / `sitescan connect`).

pub mod explore;
pub mod link;
pub mod map_picture;
pub mod renderer;
pub mod ui;
