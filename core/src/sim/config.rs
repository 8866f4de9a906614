//! The site generator's parameters: [`SiteConfig`], read from TOML, every key with a default.
//!
//! Owns the parameter names, their defaults and their one-line reasons ([`SiteConfig::default_toml`]
//! prints them for `sitescan sim --print-config`), parsing with errors that name the bad key, and
//! range checks. It does not own what the parameters do: see `layout`, `scaffold`, `building`,
//! `clutter` and `ground`. Ranges are `[min, max]`, lengths in metres, angles in radians.

use serde::{Deserialize, Serialize};

/// Everything that shapes a generated site. `Default` is the documented default site.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SiteConfig {
    pub region_size_m: f64,
    pub start_clear_radius_m: f64,
    pub walkable_gap_m: f64,
    pub ground: GroundConfig,
    pub buildings: BuildingConfig,
    pub scaffolds: ScaffoldConfig,
    pub clutter: ClutterConfig,
}

/// The ground heightfield.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundConfig {
    pub cell_size_m: f64,
    pub undulation_amplitude_m: f64,
    pub undulation_wavelength_m: f64,
    pub roughness_m: f64,
    pub margin_m: f64,
}

/// Buildings: boxes of walls with window and door openings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BuildingConfig {
    pub count: [u32; 2],
    pub length_m: [f64; 2],
    pub width_m: [f64; 2],
    pub height_m: [f64; 2],
    pub storey_height_m: f64,
    pub wall_thickness_m: f64,
    pub window_spacing_m: f64,
    pub glazed_fraction: f64,
}

/// Scaffolds, built from their parts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScaffoldConfig {
    pub count: [u32; 2],
    pub length_m: [f64; 2],
    pub height_m: [f64; 2],
    pub bay_length_m: [f64; 2],
    pub lift_height_m: [f64; 2],
    pub bays_deep: [u32; 2],
    pub bay_depth_m: [f64; 2],
    pub wall_gap_m: f64,
    pub min_spacing_m: f64,
    pub brace_every_bays: u32,
    pub tube_diameter_m: f64,
    pub deck_board_width_m: f64,
    pub deck_thickness_m: f64,
    pub toe_board_height_m: f64,
    pub covered_bays_fraction: [f64; 2],
    pub kind_weights: KindWeights,
    pub state_weights: StateWeights,
    pub cover_weights: CoverWeights,
}

/// How often each scaffold layout is drawn (relative weights).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KindWeights {
    pub straight: f64,
    pub l_shape: f64,
    pub corner_wrap: f64,
    pub tower: f64,
}

/// How often a scaffold is complete, being erected or being dismantled (relative weights).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StateWeights {
    pub complete: f64,
    pub partly_erected: f64,
    pub partly_dismantled: f64,
}

/// How often a scaffold is bare, netted or sheeted (relative weights).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoverWeights {
    pub none: f64,
    pub netting: f64,
    pub sheeting: f64,
}

/// Clutter: things a detector could take for a scaffold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClutterConfig {
    pub count: [u32; 2],
    pub weights: ClutterWeights,
}

/// How often each clutter kind is drawn (relative weights).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClutterWeights {
    pub container: f64,
    pub material_stack: f64,
    pub pipe_rack: f64,
    pub fence: f64,
    pub hoarding: f64,
    pub vehicle: f64,
    pub tree: f64,
    pub pole: f64,
    pub person: f64,
}

impl Default for SiteConfig {
    fn default() -> Self {
        SiteConfig {
            region_size_m: 60.0,
            start_clear_radius_m: 3.0,
            walkable_gap_m: 1.5,
            ground: GroundConfig::default(),
            buildings: BuildingConfig::default(),
            scaffolds: ScaffoldConfig::default(),
            clutter: ClutterConfig::default(),
        }
    }
}

impl Default for GroundConfig {
    fn default() -> Self {
        GroundConfig {
            cell_size_m: 0.5,
            undulation_amplitude_m: 0.4,
            undulation_wavelength_m: 45.0,
            roughness_m: 0.03,
            margin_m: 50.0,
        }
    }
}

impl Default for BuildingConfig {
    fn default() -> Self {
        BuildingConfig {
            count: [1, 2],
            length_m: [10.0, 22.0],
            width_m: [8.0, 14.0],
            height_m: [6.0, 18.0],
            storey_height_m: 3.0,
            wall_thickness_m: 0.3,
            window_spacing_m: 3.0,
            glazed_fraction: 0.5,
        }
    }
}

impl Default for ScaffoldConfig {
    fn default() -> Self {
        ScaffoldConfig {
            count: [2, 6],
            length_m: [4.0, 30.0],
            height_m: [4.0, 20.0],
            bay_length_m: [1.8, 3.0],
            lift_height_m: [1.9, 2.1],
            bays_deep: [1, 2],
            bay_depth_m: [0.7, 1.3],
            wall_gap_m: 0.3,
            min_spacing_m: 3.0,
            brace_every_bays: 4,
            tube_diameter_m: 0.0483,
            deck_board_width_m: 0.6,
            deck_thickness_m: 0.04,
            toe_board_height_m: 0.15,
            covered_bays_fraction: [0.5, 1.0],
            kind_weights: KindWeights::default(),
            state_weights: StateWeights::default(),
            cover_weights: CoverWeights::default(),
        }
    }
}

impl Default for KindWeights {
    fn default() -> Self {
        KindWeights {
            straight: 0.35,
            l_shape: 0.2,
            corner_wrap: 0.25,
            tower: 0.2,
        }
    }
}

impl Default for StateWeights {
    fn default() -> Self {
        StateWeights {
            complete: 0.6,
            partly_erected: 0.2,
            partly_dismantled: 0.2,
        }
    }
}

impl Default for CoverWeights {
    fn default() -> Self {
        CoverWeights {
            none: 0.6,
            netting: 0.25,
            sheeting: 0.15,
        }
    }
}

impl Default for ClutterConfig {
    fn default() -> Self {
        ClutterConfig {
            count: [10, 30],
            weights: ClutterWeights::default(),
        }
    }
}

impl Default for ClutterWeights {
    fn default() -> Self {
        ClutterWeights {
            container: 1.0,
            material_stack: 1.5,
            pipe_rack: 1.0,
            fence: 1.0,
            hoarding: 0.7,
            vehicle: 1.0,
            tree: 1.0,
            pole: 0.8,
            person: 1.2,
        }
    }
}

/// A config that cannot be used; the message names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// Not TOML, an unknown key or a value of the wrong type (toml's message names the key).
    #[error("site config: {0}")]
    Parse(String),
    /// A value out of its range.
    #[error("site config: `{key}` {reason}")]
    Invalid { key: String, reason: String },
}

/// Every key in print order, with its one-line reason. A path without a dot that names a table
/// opens a section. `default_toml` prints from this list; a test checks it covers every field.
#[rustfmt::skip]
const DOCS: &[(&str, &str)] = &[
    ("region_size_m", "side of the square region of interest around the origin (m); everything is placed inside"),
    ("start_clear_radius_m", "radius of the empty disc around the robot's start at (0, 0) (m)"),
    ("walkable_gap_m", "least free gap between any two objects, so a robot dog can walk between them (m)"),
    ("ground", "the ground: smooth undulations plus a few cm of roughness, a triangulated heightfield"),
    ("ground.cell_size_m", "heightfield cell size (m); rays and ground_height_m use the same triangles"),
    ("ground.undulation_amplitude_m", "peak height of the gentle slopes (m), a sum of three long waves"),
    ("ground.undulation_wavelength_m", "typical wavelength of the slopes (m)"),
    ("ground.roughness_m", "per-vertex roughness, uniform in [-r, r] (m)"),
    ("ground.margin_m", "how far the heightfield reaches beyond the region (m); it tapers to the plane z = 0, which goes on beyond"),
    ("buildings", "buildings: walls with windows and doors, floor slabs and a roof"),
    ("buildings.count", "how many buildings [min, max]"),
    ("buildings.length_m", "long side [min, max] (m)"),
    ("buildings.width_m", "short side [min, max] (m)"),
    ("buildings.height_m", "height [min, max] (m)"),
    ("buildings.storey_height_m", "floor-to-floor height (m); one row of windows per storey"),
    ("buildings.wall_thickness_m", "wall thickness (m)"),
    ("buildings.window_spacing_m", "centre distance of windows along a wall (m)"),
    ("buildings.glazed_fraction", "fraction of windows with glass in them"),
    ("scaffolds", "scaffolds: standards, ledgers, transoms, decks, braces, toe boards, covers"),
    ("scaffolds.count", "how many scaffold structures [min, max] (fewer if they do not fit)"),
    ("scaffolds.length_m", "length of one straight run [min, max] (m); towers are two bays"),
    ("scaffolds.height_m", "height of the top guardrail above the base [min, max] (m)"),
    ("scaffolds.bay_length_m", "distance between standards along a run [min, max] (m)"),
    ("scaffolds.lift_height_m", "vertical distance between decked lifts [min, max] (m)"),
    ("scaffolds.bays_deep", "bays across a run [min, max]"),
    ("scaffolds.bay_depth_m", "depth of one bay across the run [min, max] (m)"),
    ("scaffolds.wall_gap_m", "gap between a building face and the inner standards (m)"),
    ("scaffolds.min_spacing_m", "least gap between two scaffold structures (m)"),
    ("scaffolds.brace_every_bays", "a braced bay every this many bays on the outer face (end bays always)"),
    ("scaffolds.tube_diameter_m", "outer diameter of all tubes (m); 48.3 mm steel"),
    ("scaffolds.deck_board_width_m", "widest deck board (m); a bay's depth is split into equal boards"),
    ("scaffolds.deck_thickness_m", "deck board thickness (m)"),
    ("scaffolds.toe_board_height_m", "toe board height (m)"),
    ("scaffolds.covered_bays_fraction", "fraction of bays under netting or sheeting on a covered scaffold [min, max]"),
    ("scaffolds.kind_weights", "how often each layout is drawn (relative)"),
    ("scaffolds.kind_weights.straight", "one straight run, along a building face or free-standing"),
    ("scaffolds.kind_weights.l_shape", "two runs at a right angle, free-standing"),
    ("scaffolds.kind_weights.corner_wrap", "two runs wrapped round a building corner"),
    ("scaffolds.kind_weights.tower", "a free-standing tower of two by two bays, braced on all faces"),
    ("scaffolds.state_weights", "how often each state is drawn (relative)"),
    ("scaffolds.state_weights.complete", "every lift decked, braced and guarded"),
    ("scaffolds.state_weights.partly_erected", "the lifts step down towards the erection front; the top lift is bare"),
    ("scaffolds.state_weights.partly_dismantled", "top lifts gone at one end; decks, braces and rails missing here and there"),
    ("scaffolds.cover_weights", "how often each cover is drawn (relative)"),
    ("scaffolds.cover_weights.none", "bare steel"),
    ("scaffolds.cover_weights.netting", "debris netting on the outer face (most beams pass)"),
    ("scaffolds.cover_weights.sheeting", "sheeting on the outer face (few beams pass)"),
    ("clutter", "clutter: things a detector could confuse with a scaffold"),
    ("clutter.count", "how many clutter objects [min, max] (fewer if they do not fit)"),
    ("clutter.weights", "how often each kind is drawn (relative)"),
    ("clutter.weights.container", "shipping and site containers, sometimes stacked"),
    ("clutter.weights.material_stack", "stacked timber, boards and bundles of scaffold tubes"),
    ("clutter.weights.pipe_rack", "cantilever racks holding pipes and tubes"),
    ("clutter.weights.fence", "mesh fence panels on feet"),
    ("clutter.weights.hoarding", "solid timber hoarding on posts"),
    ("clutter.weights.vehicle", "vans and trucks"),
    ("clutter.weights.tree", "trees"),
    ("clutter.weights.pole", "lamp and utility poles"),
    ("clutter.weights.person", "people"),
];

impl SiteConfig {
    /// Parses a TOML config; missing keys keep their defaults, unknown keys are errors.
    pub fn from_toml_str(text: &str) -> Result<SiteConfig, ConfigError> {
        let config: SiteConfig =
            toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Every parameter with its default and a one-line comment, as TOML that parses back to
    /// `SiteConfig::default()`.
    pub fn default_toml() -> String {
        let Ok(toml::Value::Table(table)) = toml::Value::try_from(SiteConfig::default()) else {
            return String::new();
        };
        let mut out = String::from(
            "# sitescan site generator config: every key with its default (lengths m, angles rad).\n\
             # Seeds below 10000 are for development; seeds from 10000 up are kept for evaluation.\n",
        );
        for (path, doc) in DOCS {
            let Some(value) = lookup(&table, path) else {
                continue;
            };
            if let toml::Value::Table(_) = value {
                out.push_str(&format!("\n# {doc}\n[{path}]\n"));
            } else {
                let key = path.rsplit('.').next().unwrap_or(path);
                out.push_str(&format!("# {doc}\n{key} = {value}\n"));
            }
        }
        out
    }

    /// Checks every value against its range; the error names the first bad key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("region_size_m", self.region_size_m)?;
        non_negative("start_clear_radius_m", self.start_clear_radius_m)?;
        non_negative("walkable_gap_m", self.walkable_gap_m)?;
        if self.start_clear_radius_m * 2.0 >= self.region_size_m {
            return Err(invalid(
                "start_clear_radius_m",
                "leaves no room in the region",
            ));
        }
        let g = &self.ground;
        positive("ground.cell_size_m", g.cell_size_m)?;
        non_negative("ground.undulation_amplitude_m", g.undulation_amplitude_m)?;
        positive("ground.undulation_wavelength_m", g.undulation_wavelength_m)?;
        non_negative("ground.roughness_m", g.roughness_m)?;
        non_negative("ground.margin_m", g.margin_m)?;
        if g.cell_size_m > 10.0 || (self.region_size_m + 2.0 * g.margin_m) / g.cell_size_m > 8192.0
        {
            return Err(invalid(
                "ground.cell_size_m",
                "gives a heightfield wider than 8192 cells",
            ));
        }
        let b = &self.buildings;
        count_range("buildings.count", b.count, 8)?;
        range("buildings.length_m", b.length_m, 2.0)?;
        range("buildings.width_m", b.width_m, 2.0)?;
        range("buildings.height_m", b.height_m, 1.0)?;
        positive("buildings.storey_height_m", b.storey_height_m)?;
        positive("buildings.wall_thickness_m", b.wall_thickness_m)?;
        positive("buildings.window_spacing_m", b.window_spacing_m)?;
        fraction("buildings.glazed_fraction", b.glazed_fraction)?;
        let s = &self.scaffolds;
        count_range("scaffolds.count", s.count, 32)?;
        range("scaffolds.bay_length_m", s.bay_length_m, 0.5)?;
        range("scaffolds.length_m", s.length_m, s.bay_length_m[0])?;
        range("scaffolds.lift_height_m", s.lift_height_m, 1.0)?;
        range("scaffolds.height_m", s.height_m, s.lift_height_m[1] + 1.0)?;
        count_range("scaffolds.bays_deep", s.bays_deep, 4)?;
        if s.bays_deep[0] == 0 {
            return Err(invalid("scaffolds.bays_deep", "must be at least 1"));
        }
        range("scaffolds.bay_depth_m", s.bay_depth_m, 0.3)?;
        non_negative("scaffolds.wall_gap_m", s.wall_gap_m)?;
        non_negative("scaffolds.min_spacing_m", s.min_spacing_m)?;
        if s.brace_every_bays == 0 {
            return Err(invalid("scaffolds.brace_every_bays", "must be at least 1"));
        }
        positive("scaffolds.tube_diameter_m", s.tube_diameter_m)?;
        if s.tube_diameter_m > 0.3 {
            return Err(invalid("scaffolds.tube_diameter_m", "must be below 0.3 m"));
        }
        positive("scaffolds.deck_board_width_m", s.deck_board_width_m)?;
        positive("scaffolds.deck_thickness_m", s.deck_thickness_m)?;
        positive("scaffolds.toe_board_height_m", s.toe_board_height_m)?;
        fraction(
            "scaffolds.covered_bays_fraction[0]",
            s.covered_bays_fraction[0],
        )?;
        fraction(
            "scaffolds.covered_bays_fraction[1]",
            s.covered_bays_fraction[1],
        )?;
        if s.covered_bays_fraction[0] > s.covered_bays_fraction[1] {
            return Err(invalid(
                "scaffolds.covered_bays_fraction",
                "has min above max",
            ));
        }
        let k = &s.kind_weights;
        weights(
            "scaffolds.kind_weights",
            &[k.straight, k.l_shape, k.corner_wrap, k.tower],
        )?;
        let st = &s.state_weights;
        weights(
            "scaffolds.state_weights",
            &[st.complete, st.partly_erected, st.partly_dismantled],
        )?;
        let c = &s.cover_weights;
        weights("scaffolds.cover_weights", &[c.none, c.netting, c.sheeting])?;
        count_range("clutter.count", self.clutter.count, 500)?;
        weights("clutter.weights", &self.clutter.weights.as_array())?;
        Ok(())
    }
}

impl ClutterWeights {
    /// The weights in the order of `clutter::ClutterKind::ALL`.
    pub fn as_array(&self) -> [f64; 9] {
        [
            self.container,
            self.material_stack,
            self.pipe_rack,
            self.fence,
            self.hoarding,
            self.vehicle,
            self.tree,
            self.pole,
            self.person,
        ]
    }
}

fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let mut parts = path.split('.');
    let mut value = table.get(parts.next()?)?;
    for part in parts {
        value = value.as_table()?.get(part)?;
    }
    Some(value)
}

fn invalid(key: &str, reason: &str) -> ConfigError {
    ConfigError::Invalid {
        key: key.to_string(),
        reason: reason.to_string(),
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, "must be a positive number"))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, "must be zero or more"))
    }
}

fn fraction(key: &str, v: f64) -> Result<(), ConfigError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(invalid(key, "must be in [0, 1]"))
    }
}

fn range(key: &str, r: [f64; 2], least: f64) -> Result<(), ConfigError> {
    if !(r[0].is_finite() && r[1].is_finite()) {
        return Err(invalid(key, "must be finite"));
    }
    if r[0] > r[1] {
        return Err(invalid(key, "has min above max"));
    }
    if r[0] < least {
        return Err(ConfigError::Invalid {
            key: key.to_string(),
            reason: format!("must be at least {least}"),
        });
    }
    if r[1] > 1000.0 {
        return Err(invalid(key, "must be at most 1000"));
    }
    Ok(())
}

fn count_range(key: &str, r: [u32; 2], most: u32) -> Result<(), ConfigError> {
    if r[0] > r[1] {
        return Err(invalid(key, "has min above max"));
    }
    if r[1] > most {
        return Err(ConfigError::Invalid {
            key: key.to_string(),
            reason: format!("must be at most {most}"),
        });
    }
    Ok(())
}

fn weights(key: &str, w: &[f64]) -> Result<(), ConfigError> {
    if w.iter().any(|v| !v.is_finite() || *v < 0.0) {
        return Err(invalid(key, "must all be zero or more"));
    }
    if w.iter().sum::<f64>() <= 0.0 {
        return Err(invalid(key, "must not all be zero"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leaf_paths(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (key, value) in table {
            let path = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            if let toml::Value::Table(t) = value {
                out.push(path.clone());
                leaf_paths(t, &path, out);
            } else {
                out.push(path);
            }
        }
    }

    #[test]
    fn default_toml_documents_every_key_and_parses_back_to_default() {
        let text = SiteConfig::default_toml();
        let parsed = SiteConfig::from_toml_str(&text).expect("default toml parses");
        assert_eq!(parsed, SiteConfig::default());

        let toml::Value::Table(table) = toml::Value::try_from(SiteConfig::default()).unwrap()
        else {
            panic!("config serializes to a table")
        };
        let mut paths = Vec::new();
        leaf_paths(&table, "", &mut paths);
        let documented: Vec<&str> = DOCS.iter().map(|(p, _)| *p).collect();
        for path in &paths {
            assert!(
                documented.contains(&path.as_str()),
                "`{path}` has no line in default_toml"
            );
        }
        assert_eq!(
            paths.len(),
            documented.len(),
            "DOCS names a key the config does not have"
        );
        // Each key's comment sits on the line above it.
        assert!(text.contains("# how many scaffold structures"));
        assert!(text.contains("[scaffolds.kind_weights]\n"));
    }

    #[test]
    fn a_misspelt_key_is_an_error_that_names_it() {
        let err =
            SiteConfig::from_toml_str("[scaffolds]\nbay_lenght_m = [2.0, 2.5]\n").unwrap_err();
        assert!(err.to_string().contains("bay_lenght_m"), "{err}");
        let err = SiteConfig::from_toml_str("regoin_size_m = 40.0\n").unwrap_err();
        assert!(err.to_string().contains("regoin_size_m"), "{err}");
    }

    #[test]
    fn a_value_of_the_wrong_type_or_range_is_an_error_that_names_its_key() {
        let err = SiteConfig::from_toml_str("[clutter]\ncount = \"many\"\n").unwrap_err();
        assert!(err.to_string().contains("count"), "{err}");
        let err = SiteConfig::from_toml_str("[scaffolds]\nheight_m = [12.0, 6.0]\n").unwrap_err();
        assert!(err.to_string().contains("scaffolds.height_m"), "{err}");
        let err = SiteConfig::from_toml_str("[ground]\ncell_size_m = -1.0\n").unwrap_err();
        assert!(err.to_string().contains("ground.cell_size_m"), "{err}");
    }

    #[test]
    fn a_partial_config_keeps_the_other_defaults() {
        let config = SiteConfig::from_toml_str("[scaffolds]\ncount = [3, 3]\n").unwrap();
        assert_eq!(config.scaffolds.count, [3, 3]);
        assert_eq!(
            config.scaffolds.length_m,
            ScaffoldConfig::default().length_m
        );
        assert_eq!(config.clutter, ClutterConfig::default());
    }
}
