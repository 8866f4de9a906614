//! The plots panel: what people would rather look at than read, over mission time: the map
//! size, scaffolds known and detections per detector run, the robot's speed, the loop's step
//! time.
//!
//! Owns nothing but its drawing; the series are the view's samples.

use eframe::egui;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use crate::ui::view::MissionView;

#[derive(Default)]
pub struct PlotsPanel;

impl PlotsPanel {
    pub fn ui(&mut self, ui: &mut egui::Ui, view: &MissionView) {
        let s = &view.samples;
        let link = egui::Id::unique("sitescan plots x");
        let height = ((ui.available_height() - 12.0) / 4.0).max(60.0);
        let series = |f: &dyn Fn(&crate::ui::view::Sample) -> Option<f64>| -> PlotPoints<'static> {
            s.iter()
                .filter_map(|x| f(x).map(|y| [x.time_s, y]))
                .collect()
        };
        let plot = |id: &str| {
            Plot::new(id.to_owned())
                .height(height)
                .link_axis(link, [true, false])
                .legend(Legend::default())
                .allow_scroll(false)
                .y_axis_min_width(40.0)
        };
        plot("map").show(ui, |p| {
            p.line(Line::new(
                "map points (thousands)",
                series(&|x| Some(x.map_points as f64 / 1e3)),
            ));
        });
        plot("detections").show(ui, |p| {
            p.line(Line::new(
                "scaffolds known",
                series(&|x| Some(x.scaffolds as f64)),
            ));
            p.points(
                Points::new(
                    "detections per run",
                    series(&|x| x.detections.map(|d| d as f64)),
                )
                .radius(2.5),
            );
        });
        plot("speed").show(ui, |p| {
            p.line(Line::new(
                "robot speed (m/s)",
                series(&|x| Some(x.speed_mps)),
            ));
        });
        plot("timing").show(ui, |p| {
            p.line(Line::new(
                "loop step (ms per 100 ms simulated)",
                series(&|x| (x.step_ms > 0.0).then_some(x.step_ms)),
            ));
        });
    }
}
