//! Simulated construction sites, sensors and robots: the built-in mission data and its truth.
//!
//! Owns the world (site generation from a seed and a config, an acceleration structure for ray
//! casting and collision), the sensor models (Ouster OS1-128, a 2D laser of the RPLiDAR A1
//! class, an IMU), the robots (a robot dog, a holonomic UGV) and the ground truth. Deterministic:
//! the same seed, config and version give the same world and the same measurements. Seeds from
//! 10000 up are kept for evaluation by others; nothing here is tuned on them.
//!
//! The pieces meet at three small traits, so that sensors and robots can be tested against a
//! hand-made world and the site generator against hand-computed rays:
//! [`RayCaster`] (what a beam hits), [`Terrain`] (ground height) and [`Collider`] (what a
//! robot body would touch).

use nalgebra::{Point3, Vector3};

use crate::types::Pose3;

pub mod building;
mod bvh;
pub mod clutter;
pub mod config;
pub mod demo;
pub mod fan;
pub mod ground;
pub mod indoor;
pub mod layout;
pub mod render;
pub mod scaffold;
pub mod shapes;
pub mod site;
pub mod truth;
pub mod world;

pub use config::{ConfigError, SiteConfig};
pub use ground::Ground;
pub use indoor::{IndoorConfig, IndoorSite, IndoorTruth};
pub use render::render_top_view_png;
pub use shapes::{Primitive, Shape};
pub use site::Site;
pub use truth::{
    Cover, GroundTruth, PartKind, PartTruth, RunTruth, ScaffoldKind, ScaffoldState, ScaffoldTruth,
};
pub use world::{GROUND_OBJECT_ID, World};

/// What a surface is made of: sets the return intensity and whether a beam may pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Material {
    Ground,
    Concrete,
    /// Galvanised steel tubes and fittings of scaffolds, pipe racks, poles.
    Steel,
    /// Scaffold boards, toe boards, timber stacks.
    Timber,
    /// Debris netting: most beams pass through.
    Netting,
    /// Scaffold sheeting (monaflex): few beams pass.
    Sheeting,
    /// Painted metal: containers, vehicles, fences.
    PaintedMetal,
    Vegetation,
    /// Clothing, people.
    Fabric,
    Glass,
    Plastic,
}

impl Material {
    /// Diffuse reflectivity in [0, 1] (Lambertian), for the intensity model.
    pub fn reflectivity(self) -> f32 {
        match self {
            Material::Ground => 0.18,
            Material::Concrete => 0.35,
            Material::Steel => 0.55,
            Material::Timber => 0.45,
            Material::Netting => 0.25,
            Material::Sheeting => 0.6,
            Material::PaintedMetal => 0.4,
            Material::Vegetation => 0.3,
            Material::Fabric => 0.25,
            Material::Glass => 0.05,
            Material::Plastic => 0.5,
        }
    }

    /// Probability that a beam passes through the surface instead of returning from it.
    pub fn pass_through(self) -> f32 {
        match self {
            Material::Netting => 0.65,
            Material::Sheeting => 0.1,
            Material::Vegetation => 0.35,
            Material::Glass => 0.8,
            _ => 0.0,
        }
    }
}

/// What kind of thing an object of the site is (the label of the ground-truth cloud).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum ObjectClass {
    Ground,
    Building,
    Scaffold,
    /// Netting or sheeting on a scaffold (part of the scaffold, but not its steel).
    ScaffoldCover,
    Container,
    MaterialStack,
    PipeRack,
    Fence,
    Hoarding,
    Vehicle,
    Tree,
    Pole,
    Person,
    /// Indoor walls, doors and furniture.
    Interior,
}

impl ObjectClass {
    /// Stable numeric code for the label cloud.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// One object of the site: every ray hit names one.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectInfo {
    pub id: u32,
    pub class: ObjectClass,
    /// For scaffold parts and covers: the scaffold structure and the straight run they belong to.
    pub scaffold: Option<u32>,
    pub run: Option<u32>,
}

/// Where a beam first meets the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    pub distance_m: f64,
    /// Unit surface normal at the hit, facing the ray's origin.
    pub normal: Vector3<f64>,
    pub object_id: u32,
    pub material: Material,
}

/// What a beam hits.
pub trait RayCaster {
    /// The first hit along the ray from `origin` in unit direction `dir` within `max_range_m`.
    fn cast_ray(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_range_m: f64,
    ) -> Option<RayHit>;

    /// Gets ready to cast the beams of `fan` (one LiDAR column). The default only works out
    /// the beam directions; a caster that can share work between the beams does it here.
    fn prepare_fan(&self, fan: &fan::Fan<'_>, scratch: &mut fan::FanScratch) {
        scratch.set_directions(fan);
    }

    /// The first hit of beam `beam` of a fan prepared by [`RayCaster::prepare_fan`], along it
    /// from `start_m` past the origin, within `range_m` of there (distances from there): the
    /// answer of [`RayCaster::cast_ray`] from that point.
    fn cast_fan_beam(
        &self,
        fan: &fan::Fan<'_>,
        scratch: &fan::FanScratch,
        beam: usize,
        start_m: f64,
        range_m: f64,
    ) -> Option<RayHit> {
        let dir = scratch.dir(beam);
        let start = if start_m == 0.0 {
            fan.origin
        } else {
            fan.origin + dir * start_m
        };
        self.cast_ray(&start, &dir, range_m)
    }
}

/// The ground's height.
pub trait Terrain {
    /// Height of the ground surface at (x, y), metres in the world frame.
    fn ground_height_m(&self, x: f64, y: f64) -> f64;
}

/// What a robot body would touch.
pub trait Collider {
    /// The id of an object (other than the ground) that intersects the oriented box
    /// `world_from_body * [-half_extents, half_extents]`, if any.
    fn box_collision(&self, world_from_body: &Pose3, half_extents_m: &Vector3<f64>) -> Option<u32>;
}

// Sensors and robots.
pub mod beam;
pub mod imu;
pub mod laser2d;
pub mod lidar;
pub mod robot;
#[cfg(test)]
pub mod testworld;

pub use imu::{ImuConfig, ImuModel};
pub use laser2d::{Laser2d, Laser2dConfig};
pub use lidar::{LidarSweep, Os1Config, Os1Lidar};
pub use robot::{PoseTrack, RobotKind, RobotParams, RobotState, SimRobot, StepOutcome};
pub mod run;
pub mod survey;
pub mod survey_scan;
pub use run::{ColumnRunner, DriftConfig, SIM_EPOCH, Sequential, SimConfig, SimEvent, Simulation};
