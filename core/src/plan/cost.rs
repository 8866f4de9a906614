//! What a step on the grid costs: its length, more near obstacles and in unseen space.
//!
//! Owns [`PathCostParams`] and [`CostField`] (the per-cell weight, computed once per grid and
//! shared by A*, the tour's Dijkstra searches and their path lengths). Does not own the grid or
//! the searches.
//!
//! A cell's weight is `1 + w (1 / (c + eps) - 1 / (comfort + eps))` where its clearance `c` is
//! under `comfort_m` (the penalty `w / (c + eps)` of the clearance, made continuous at the
//! comfort distance), 1 beyond, times the unknown policy's factor; infinite where the robot
//! cannot stand. A step between neighbours costs its length times the mean of their weights, so
//! costs are symmetric and a shortest path is the same found from either end.

use super::TraversabilityGrid;

/// One cell, metres: keeps the penalty finite at zero clearance.
const EPS_M: f64 = 0.1;

/// How much clearance is worth.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PathCostParams {
    /// `w`. 1.0: a metre walked at the inflation edge (0.4 m from a wall) costs about two in
    /// the open, so the robot takes the middle of a corridor but does not go far around.
    pub clearance_weight: f64,
    /// Beyond this clearance a cell costs its length. 1.0 m: far enough that the map's noise
    /// and the robot's tracking error (a few cm) no longer matter.
    pub comfort_m: f64,
}

impl Default for PathCostParams {
    fn default() -> Self {
        Self {
            clearance_weight: 1.0,
            comfort_m: 1.0,
        }
    }
}

/// The grid with a weight per cell (see the module doc).
#[derive(Debug, Clone)]
pub struct CostField<'g> {
    grid: &'g TraversabilityGrid,
    weight: Vec<f32>,
}

impl<'g> CostField<'g> {
    pub fn new(grid: &'g TraversabilityGrid, params: &PathCostParams) -> CostField<'g> {
        let w = params.clearance_weight.max(0.0);
        let comfort = params.comfort_m.max(0.0);
        let at_comfort = 1.0 / (comfort + EPS_M);
        let weight = (0..grid.len())
            .map(|i| {
                if !grid.is_traversable(i) {
                    return f32::INFINITY;
                }
                let c = f64::from(grid.clearance_m(i));
                let penalty = if c < comfort {
                    w * (1.0 / (c + EPS_M) - at_comfort)
                } else {
                    0.0
                };
                ((1.0 + penalty) * f64::from(grid.unknown_factor(i))) as f32
            })
            .collect();
        CostField { grid, weight }
    }

    pub fn grid(&self) -> &'g TraversabilityGrid {
        self.grid
    }

    /// The weight of a cell (infinite: the robot cannot stand there).
    pub fn weight(&self, cell: usize) -> f32 {
        self.weight[cell]
    }

    /// The cost of the step from `a` to its neighbour `b`, `len_cells` cells long.
    #[inline]
    pub(crate) fn step_cost(&self, a: usize, b: usize, len_cells: f64) -> f64 {
        len_cells * self.grid.cell_m() * 0.5 * f64::from(self.weight[a] + self.weight[b])
    }
}
