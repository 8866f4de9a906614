//! sitescan-core: the autonomy core of sitescan, shared by the robot and the workstation.
//!
//! Every algorithm and data type lives here; no GUI, and no threads inside the algorithms (I/O
//! and threads live at the edges: the readers in [`io`] may decompress chunks in parallel, the
//! app runs the mission on a worker thread). Modules, one per capability:
//!
//! - [`types`]: time, poses, point clouds, twists, laser scans, occupancy grids, images.
//! - [`io`]: recordings in (MCAP with ROS 2 CDR or ROS 1 messages, ROS 1 `.bag`) and out
//!   (sitescan's own MCAP), message decoding, topic roles.
//! - [`map`]: the registered 3D map (voxel hash, ROI crop, chunked store with versions) and
//!   its ground height estimate.
//! - [`bev`]: bird's-eye-view projection of the map: height, density and intensity planes,
//!   pixel <-> map transforms, images.
//! - [`detect`]: the detection types and the `Detector` trait; non-maximum suppression; the YOLO
//!   ONNX detector (`detect::yolo`, feature `yolo`, on by default).
//! - [`scaffold`]: the scaffold registry, scan distance (seed 0, Eq. 1), scaffold point extraction.
//! - [`plan`]: planning on the robot's own map: traversability grid with clearance, A* with a
//!   clearance cost, smoothing, replan checks, tour order (2-opt over nearest-first), scan
//!   viewpoints (seed 0, Eq. 1, several per long or tall scaffold).
//! - [`metrics`]: detection precision, recall and F1 at IoU; which truths count as visible.
//! - [`mission`]: the one pipeline (seed 0, Fig. 6): sensor messages in, events and robot
//!   commands out, operator commands applied, a journal of every decision.
//! - [`slam2d`]: Hector-style 2D SLAM from a laser (seed 1, Eq. 1-5): multi-resolution log-odds
//!   map, bilinear value and gradient, Gauss-Newton coarse to fine; occupancy grid and poses out.
//! - [`sim`]: simulated construction sites, sensors, robots and their ground truth.
//! - [`link`]: the live link's protocol (Foxglove WebSocket), the operator command and its
//!   acknowledgement; a pure codec, the sockets are the app's.
//! - [`closed_loop`]: the simulator closing the loop around a mission (headless runs, the
//!   workstation's live site, the simulated robot behind the live link).

pub mod bev;
pub mod closed_loop;
pub mod detect;
pub mod io;
pub mod link;
pub mod map;
pub mod metrics;
pub mod mission;
pub mod plan;
pub mod scaffold;
pub mod sim;
pub mod slam2d;
pub mod types;
