//! Export of a scaffold's points from the window: the Scaffolds panel's "export #id points…"
//! asks where (the system's save dialog), and the points of the map shown inside the scaffold's
//! footprint go into a PLY or LAS file (by its extension) on a worker thread.
//!
//! Owns the `WorkstationApp` side of the export; the cut is `sitescan_core::scaffold::extract`,
//! the writers are `sitescan_core::io` (PLY, LAS).

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use sitescan_core::io::{LasOptions, PlyFormat, write_las, write_ply};
use sitescan_core::scaffold::{ExtractRegion, extract_points};
use sitescan_core::types::{PointCloud, Time};

use super::WorkstationApp;

/// The footprint grows by this much on every side (clamps and covers stick out; points scatter).
pub const EXPORT_MARGIN_M: f64 = 0.3;

/// What an export ended with, for the log.
pub type ExportResult = Result<String, String>;

impl WorkstationApp {
    /// The panel asked for an export: ask where on a thread (the dialog must not hold the frame).
    pub(super) fn export_requested(&mut self) {
        let Some(id) = self.shared.export_request.take() else {
            return;
        };
        let (tx, rx) = mpsc::channel();
        let spawned = std::thread::Builder::new()
            .name("sitescan save dialog".into())
            .spawn(move || {
                let picked = rfd::FileDialog::new()
                    .set_title(format!("Export the points of scaffold #{id}"))
                    .set_file_name(format!("scaffold-{id}.ply"))
                    .add_filter("PLY", &["ply"])
                    .add_filter("LAS", &["las"])
                    .save_file();
                let _ = tx.send(picked.map(|p| (id, p)));
            });
        match spawned {
            Ok(_) => self.export_pick = Some(rx),
            Err(e) => self
                .view
                .log
                .push_back(format!("cannot open the save dialog: {e}")),
        }
    }

    /// The save dialog's answer starts the export; a finished export goes to the log.
    pub(super) fn export_progress(&mut self) {
        if let Some(rx) = &self.export_pick {
            match rx.try_recv() {
                Ok(Some((id, path))) => {
                    self.export_pick = None;
                    self.export_scaffold(id, &path);
                }
                Ok(None) | Err(mpsc::TryRecvError::Disconnected) => self.export_pick = None,
                Err(mpsc::TryRecvError::Empty) => {}
            }
        }
        let finished: Vec<ExportResult> = self.exports.try_iter().collect();
        for r in finished {
            self.view.log.push_back(match r {
                Ok(line) | Err(line) => line,
            });
        }
    }

    /// Writes the points of scaffold `id` (as the map shows them now) into `path` on a worker
    /// thread: LAS for `.las`, else binary PLY. The result comes to the log.
    pub fn export_scaffold(&mut self, id: u32, path: &Path) {
        let Some(row) = self.view.scaffold(id) else {
            self.view
                .log
                .push_back(format!("export: no scaffold #{id} in view"));
            return;
        };
        let region = ExtractRegion {
            footprint: row.scaffold.footprint,
            margin_m: EXPORT_MARGIN_M,
            min_z_m: f64::NEG_INFINITY,
            max_z_m: f64::INFINITY,
        };
        let points = self.view.points.clone();
        let visible = self
            .view
            .replay
            .as_ref()
            .map_or(usize::MAX, |r| r.visible_points);
        let (path, tx) = (path.to_path_buf(), self.exports_tx.clone());
        let spawned = std::thread::Builder::new()
            .name("sitescan export".into())
            .spawn(move || {
                let cloud = match points.read() {
                    Ok(store) => extract_points(
                        &region,
                        store
                            .chunks()
                            .iter()
                            .flatten()
                            .take(visible)
                            .map(|p| ([p[0], p[1], p[2]], p[3])),
                        Time::ZERO,
                    ),
                    Err(_) => return,
                };
                let _ = tx.send(write_cloud(&cloud, &path).map_or_else(
                    |e| Err(format!("export of #{id} to {}: {e}", path.display())),
                    |()| {
                        Ok(format!(
                            "exported {} points of scaffold #{id} to {}",
                            cloud.len(),
                            path.display()
                        ))
                    },
                ));
            });
        if let Err(e) = spawned {
            self.view
                .log
                .push_back(format!("cannot start the export: {e}"));
        }
    }
}

fn write_cloud(cloud: &PointCloud, path: &PathBuf) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("cannot create it: {e}"))?;
    let out = std::io::BufWriter::new(file);
    let is_las = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("las"));
    if is_las {
        write_las(out, cloud, &LasOptions::default())
            .map(|_| ())
            .map_err(|e| e.to_string())
    } else {
        write_ply(out, cloud, PlyFormat::BinaryLittleEndian).map_err(|e| e.to_string())
    }
}
