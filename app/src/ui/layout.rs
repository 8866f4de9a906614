//! The dock layout: which panes exist, the default arrangement, and the egui_tiles behaviour
//! that draws a pane with its panel.
//!
//! Owns [`Pane`], [`default_tree`] and [`Panels`] (every panel's state, persisted with the
//! layout). Does not own what a panel draws.

use eframe::egui;
use egui_tiles::{Container, Linear, LinearDir, Tile, TileId, Tiles, Tree, UiResponse};

use super::panels::Shared;
use super::panels::bev::BevPanel;
use super::panels::floor_plan::FloorPlanPanel;
use super::panels::log::LogPanel;
use super::panels::map3d::Map3dPanel;
use super::panels::plan::PlanPanel;
use super::panels::plots::PlotsPanel;
use super::panels::scaffolds::ScaffoldPanel;
use super::panels::teleop::TeleopPanel;
use super::view::MissionView;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Pane {
    Map3d,
    FloorPlan,
    Bev,
    Scaffolds,
    Plan,
    Teleop,
    Plots,
    Log,
}

impl Pane {
    pub const ALL: [Pane; 8] = [
        Pane::Map3d,
        Pane::FloorPlan,
        Pane::Bev,
        Pane::Scaffolds,
        Pane::Plan,
        Pane::Teleop,
        Pane::Plots,
        Pane::Log,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Pane::Map3d => "3D map",
            Pane::FloorPlan => "Floor plan & drone",
            Pane::Bev => "BEV & detections",
            Pane::Scaffolds => "Scaffolds",
            Pane::Plan => "Plan",
            Pane::Teleop => "Teleop",
            Pane::Plots => "Plots",
            Pane::Log => "Log",
        }
    }
}

/// Every panel's state.
#[derive(Default, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Panels {
    pub map3d: Map3dPanel,
    pub floor_plan: FloorPlanPanel,
    pub bev: BevPanel,
    pub scaffolds: ScaffoldPanel,
    pub teleop: TeleopPanel,
    #[serde(skip)]
    pub plan: PlanPanel,
    #[serde(skip)]
    pub plots: PlotsPanel,
    #[serde(skip)]
    pub log: LogPanel,
}

impl Panels {
    pub fn new() -> Self {
        Self {
            bev: BevPanel::new(),
            ..Self::default()
        }
    }
}

fn linear(tiles: &mut Tiles<Pane>, dir: LinearDir, children: &[(TileId, f32)]) -> TileId {
    let mut l = Linear::new(dir, children.iter().map(|c| c.0).collect());
    for &(id, share) in children {
        l.shares.set_share(id, share);
    }
    tiles.insert_container(Container::Linear(l))
}

/// The arrangement a first start shows: the 3D map large on the left (the floor plan in a tab
/// behind it) over the plots and log;
/// on the right the BEV beside plan and teleop, over the scaffold table.
pub fn default_tree() -> Tree<Pane> {
    let mut tiles = Tiles::default();
    let map3d = tiles.insert_pane(Pane::Map3d);
    let floor_plan = tiles.insert_pane(Pane::FloorPlan);
    let map = tiles.insert_tab_tile(vec![map3d, floor_plan]);
    let plots = tiles.insert_pane(Pane::Plots);
    let log = tiles.insert_pane(Pane::Log);
    let bottom_left = tiles.insert_tab_tile(vec![plots, log]);
    let left = linear(
        &mut tiles,
        LinearDir::Vertical,
        &[(map, 0.7), (bottom_left, 0.3)],
    );
    let bev = tiles.insert_pane(Pane::Bev);
    let plan = tiles.insert_pane(Pane::Plan);
    let teleop = tiles.insert_pane(Pane::Teleop);
    let steer = tiles.insert_tab_tile(vec![plan, teleop]);
    let top_right = linear(
        &mut tiles,
        LinearDir::Horizontal,
        &[(bev, 0.6), (steer, 0.4)],
    );
    let table = tiles.insert_pane(Pane::Scaffolds);
    let right = linear(
        &mut tiles,
        LinearDir::Vertical,
        &[(top_right, 0.6), (table, 0.4)],
    );
    let root = linear(
        &mut tiles,
        LinearDir::Horizontal,
        &[(left, 0.5), (right, 0.5)],
    );
    Tree::new(egui::Id::unique("sitescan layout"), root, tiles)
}

/// Whether every pane is in the tree (a stored layout from an older version may lack one).
pub fn has_every_pane(tree: &Tree<Pane>) -> bool {
    Pane::ALL.iter().all(|p| {
        tree.tiles
            .iter()
            .any(|(_, t)| matches!(t, Tile::Pane(q) if q == p))
    })
}

/// Draws panes with their panels.
pub struct Behavior<'a> {
    pub panels: &'a mut Panels,
    pub view: &'a MissionView,
    pub shared: &'a mut Shared,
}

impl egui_tiles::Behavior<Pane> for Behavior<'_> {
    fn pane_ui(&mut self, ui: &mut egui::Ui, _tile_id: TileId, pane: &mut Pane) -> UiResponse {
        let (view, shared) = (self.view, &mut *self.shared);
        egui::Frame::new()
            .inner_margin(4.0)
            .show(ui, |ui| match pane {
                Pane::Map3d => self.panels.map3d.ui(ui, view, shared),
                Pane::FloorPlan => self.panels.floor_plan.ui(ui),
                Pane::Bev => self.panels.bev.ui(ui, view, shared),
                Pane::Scaffolds => self.panels.scaffolds.ui(ui, view, shared),
                Pane::Plan => self.panels.plan.ui(ui, view, shared),
                Pane::Teleop => self.panels.teleop.ui(ui, view, shared),
                Pane::Plots => self.panels.plots.ui(ui, view),
                Pane::Log => self.panels.log.ui(ui, view),
            });
        UiResponse::None
    }

    fn tab_title_for_pane(&mut self, pane: &Pane) -> egui::WidgetText {
        pane.title().into()
    }

    fn simplification_options(&self) -> egui_tiles::SimplificationOptions {
        egui_tiles::SimplificationOptions {
            all_panes_must_have_tabs: true,
            ..Default::default()
        }
    }
}
