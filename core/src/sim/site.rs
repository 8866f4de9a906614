//! A simulated construction site: a seed and a config in, a world and its ground truth out.
//!
//! Owns [`Site`] (the world to ray cast, the object table, the ground truth and the start pose),
//! [`Site::generate`] (seeded layout, then building) and the [`Assembly`] that hands out object
//! and run ids while the parts are built. Deterministic: the random streams are `rand_pcg`
//! generators seeded from the seed (one per concern, so a change to clutter settings does not
//! move the scaffolds), nothing iterates a hash map. Seeds below 10000 are for development;
//! seeds from 10000 up are kept for evaluation by others and nothing here is tuned on them.

use nalgebra::Vector2;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::building::build_building;
use super::clutter::build_clutter;
use super::config::SiteConfig;
use super::ground::Ground;
use super::layout::{self, Layout};
use super::scaffold::build_scaffold;
use super::shapes::{Primitive, Shape};
use super::truth::{GroundTruth, Region, StartTruth, TRUTH_FORMAT_VERSION};
use super::world::{GROUND_OBJECT_ID, World};
use super::{Material, ObjectClass, ObjectInfo};
use crate::types::Pose2;

/// Primitives and the object table while a site is being built. Object ids are indices into
/// `objects`; id 0 is the ground.
#[derive(Debug, Clone, PartialEq)]
pub struct Assembly {
    pub primitives: Vec<Primitive>,
    pub objects: Vec<ObjectInfo>,
    next_run: u32,
}

impl Default for Assembly {
    fn default() -> Self {
        Self::new()
    }
}

impl Assembly {
    pub fn new() -> Assembly {
        let ground = ObjectInfo {
            id: GROUND_OBJECT_ID,
            class: ObjectClass::Ground,
            scaffold: None,
            run: None,
        };
        Assembly {
            primitives: Vec::new(),
            objects: vec![ground],
            next_run: 1,
        }
    }

    /// A new object id.
    pub fn object(&mut self, class: ObjectClass, scaffold: Option<u32>, run: Option<u32>) -> u32 {
        let id = self.objects.len() as u32;
        self.objects.push(ObjectInfo {
            id,
            class,
            scaffold,
            run,
        });
        id
    }

    pub fn add(&mut self, shape: Shape, material: Material, object_id: u32) {
        self.primitives.push(Primitive {
            shape,
            material,
            object_id,
        });
    }

    /// A new run id (unique in the site, from 1).
    pub fn next_run_id(&mut self) -> u32 {
        self.next_run += 1;
        self.next_run - 1
    }
}

/// One site, ready to ray cast.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    pub seed: u64,
    pub config: SiteConfig,
    /// Every object; `objects[id].id == id`, and `RayHit::object_id` indexes it.
    pub objects: Vec<ObjectInfo>,
    pub truth: GroundTruth,
    pub world: World,
}

/// The random streams of a site, one per concern.
#[derive(Debug, Clone, Copy)]
#[repr(u64)]
pub(crate) enum Stream {
    Ground = 0x67726f756e64,
    Layout = 0x6c61796f7574,
    Details = 0x64657461696c,
}

pub(crate) fn stream(seed: u64, which: Stream) -> Pcg64 {
    Pcg64::seed_from_u64(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ which as u64)
}

impl Site {
    /// The site of this seed and config. An invalid config (see `SiteConfig::validate`) is
    /// replaced by the default one, so this never fails; check configs from outside first.
    pub fn generate(seed: u64, config: &SiteConfig) -> Site {
        let config = if config.validate().is_ok() {
            config.clone()
        } else {
            SiteConfig::default()
        };
        let ground = Ground::generate(
            &config.ground,
            config.region_size_m,
            &mut stream(seed, Stream::Ground),
        );
        let layout = layout::plan(&config, &mut stream(seed, Stream::Layout));
        Site::assemble(seed, config, ground, &layout)
    }

    /// The built-in demo site (no file needed): what the workstation shows on first start.
    pub fn demo() -> Site {
        super::demo::demo_site()
    }

    /// Builds the layout's objects over the ground.
    pub fn assemble(seed: u64, config: SiteConfig, ground: Ground, layout: &Layout) -> Site {
        let mut rng = stream(seed, Stream::Details);
        let mut asm = Assembly::new();
        let buildings: Vec<_> = layout
            .buildings
            .iter()
            .map(|b| build_building(b, &config.buildings, &ground, &mut rng, &mut asm))
            .collect();
        let scaffolds: Vec<_> = layout
            .scaffolds
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let building_object = s
                    .building
                    .and_then(|b| buildings.get(b))
                    .map(|b| b.object_id);
                build_scaffold(
                    s,
                    i as u32 + 1,
                    building_object,
                    &config.scaffolds,
                    &ground,
                    &mut rng,
                    &mut asm,
                )
            })
            .collect();
        let clutter: Vec<_> = layout
            .clutter
            .iter()
            .map(|c| build_clutter(c, &ground, &mut rng, &mut asm))
            .collect();
        let half = config.region_size_m * 0.5;
        let truth = GroundTruth {
            format_version: TRUTH_FORMAT_VERSION,
            generator_version: env!("CARGO_PKG_VERSION").to_string(),
            seed,
            region: Region {
                min_x_m: -half,
                min_y_m: -half,
                max_x_m: half,
                max_y_m: half,
            },
            start: StartTruth {
                x_m: 0.0,
                y_m: 0.0,
                yaw_rad: 0.0,
                clear_radius_m: config.start_clear_radius_m,
            },
            scaffolds,
            buildings,
            clutter,
        };
        let mut truth = truth;
        truth.round();
        let world = World::new(asm.primitives, ground);
        Site {
            seed,
            config,
            objects: asm.objects,
            truth,
            world,
        }
    }

    /// Where the robot starts: (0, 0) facing +x, in the middle of a clear disc.
    pub fn start_pose(&self) -> Pose2 {
        Pose2::new(
            Vector2::new(self.truth.start.x_m, self.truth.start.y_m),
            self.truth.start.yaw_rad,
        )
    }

    /// The object a ray hit names.
    pub fn object(&self, id: u32) -> Option<&ObjectInfo> {
        self.objects.get(id as usize)
    }

    /// The ground truth as pretty JSON (docs/ground_truth.md).
    pub fn truth_json(&self) -> String {
        serde_json::to_string_pretty(&self.truth).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests;
