//! The orbit camera of the 3D view: where it looks from, its projection, and the transforms
//! between the world (z up, metres) and the pixels of the view.
//!
//! Owns [`OrbitCamera`]. Does not own input handling (the panel turns drags and scrolls into
//! [`OrbitCamera::orbit`], [`OrbitCamera::pan`] and [`OrbitCamera::zoom`]).

use nalgebra::{Matrix4, Point3, Vector3};

/// A camera that orbits a target point (z up).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    pub target: [f32; 3],
    /// Azimuth of the eye around the target, from +x towards +y.
    pub yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane.
    pub pitch_rad: f32,
    pub distance_m: f32,
    pub fov_y_rad: f32,
}

/// Steepest elevation: just short of straight down, so that "up" on screen stays defined.
const MAX_PITCH_RAD: f32 = 1.5697;
const MIN_DISTANCE_M: f32 = 1.0;
const MAX_DISTANCE_M: f32 = 2000.0;

impl Default for OrbitCamera {
    /// Oblique from the south-west, 45 m out: a 30 m site fills the view.
    fn default() -> Self {
        Self {
            target: [0.0, 0.0, 0.0],
            yaw_rad: -2.2,
            pitch_rad: 0.75,
            distance_m: 45.0,
            fov_y_rad: 50f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// Looking straight down at the target (north up on screen).
    pub fn top_view(&mut self) {
        self.pitch_rad = MAX_PITCH_RAD;
        self.yaw_rad = -std::f32::consts::FRAC_PI_2;
    }

    pub fn eye(&self) -> Point3<f32> {
        let (sp, cp) = self.pitch_rad.sin_cos();
        let (sy, cy) = self.yaw_rad.sin_cos();
        let t = Point3::from(self.target);
        t + Vector3::new(cp * cy, cp * sy, sp) * self.distance_m
    }

    /// Turns the eye around the target by a screen drag (pixels).
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32) {
        self.yaw_rad -= dx_px * 0.008;
        self.pitch_rad = (self.pitch_rad + dy_px * 0.008).clamp(0.02, MAX_PITCH_RAD);
    }

    /// Moves the target in the view plane by a screen drag (pixels) of a view `height_px` tall.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32, height_px: f32) {
        let m_per_px = 2.0 * self.distance_m * (self.fov_y_rad * 0.5).tan() / height_px.max(1.0);
        let (right, up) = self.screen_axes();
        let t = Vector3::from(self.target) - right * dx_px * m_per_px + up * dy_px * m_per_px;
        self.target = [t.x, t.y, t.z];
    }

    /// Zooms by a factor (> 1 moves in).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m / factor).clamp(MIN_DISTANCE_M, MAX_DISTANCE_M);
        }
    }

    /// World directions of the screen's right and up.
    fn screen_axes(&self) -> (Vector3<f32>, Vector3<f32>) {
        let forward = (Point3::from(self.target) - self.eye()).normalize();
        let right = forward.cross(&Vector3::z()).normalize();
        let up = right.cross(&forward);
        (right, up)
    }

    /// Clip from world, for wgpu's depth range 0..1.
    pub fn clip_from_world(&self, aspect: f32) -> Matrix4<f32> {
        let eye = self.eye();
        let view = Matrix4::look_at_rh(&eye, &Point3::from(self.target), &Vector3::z());
        let near = (self.distance_m * 0.01).max(0.05);
        let far = self.distance_m * 20.0 + 500.0;
        let proj = nalgebra::Perspective3::new(aspect.max(1e-3), self.fov_y_rad, near, far);
        // OpenGL's z in -1..1 to wgpu's 0..1.
        #[rustfmt::skip]
        let gl_to_wgpu = Matrix4::new(
            1.0, 0.0, 0.0, 0.0,
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 0.5, 0.5,
            0.0, 0.0, 0.0, 1.0,
        );
        gl_to_wgpu * proj.to_homogeneous() * view
    }

    /// Where a world point lands in a view of `size_px` (origin top left), or None behind the
    /// eye.
    pub fn project(&self, point_in_world: [f32; 3], size_px: [f32; 2]) -> Option<[f32; 2]> {
        let m = self.clip_from_world(size_px[0] / size_px[1].max(1.0));
        let p = m * nalgebra::Vector4::new(
            point_in_world[0],
            point_in_world[1],
            point_in_world[2],
            1.0,
        );
        if p.w <= 1e-6 {
            return None;
        }
        let (x, y) = (p.x / p.w, p.y / p.w);
        Some([(x + 1.0) * 0.5 * size_px[0], (1.0 - y) * 0.5 * size_px[1]])
    }

    /// Where the ray through view pixel `at_px` meets the horizontal plane z = `z_m`.
    pub fn ground_point(&self, at_px: [f32; 2], size_px: [f32; 2], z_m: f32) -> Option<[f32; 3]> {
        let m = self.clip_from_world(size_px[0] / size_px[1].max(1.0));
        let inv = m.try_inverse()?;
        let x = at_px[0] / size_px[0].max(1.0) * 2.0 - 1.0;
        let y = 1.0 - at_px[1] / size_px[1].max(1.0) * 2.0;
        let unproject = |z: f32| {
            let p = inv * nalgebra::Vector4::new(x, y, z, 1.0);
            Vector3::new(p.x / p.w, p.y / p.w, p.z / p.w)
        };
        let (a, b) = (unproject(0.0), unproject(1.0));
        let dir = b - a;
        if dir.z.abs() < 1e-9 {
            return None;
        }
        let s = (z_m - a.z) / dir.z;
        (s > 0.0).then(|| {
            let p = a + dir * s;
            [p.x, p.y, p.z]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_middle_of_the_view() {
        let cam = OrbitCamera {
            target: [3.0, -2.0, 1.0],
            ..OrbitCamera::default()
        };
        let p = cam.project([3.0, -2.0, 1.0], [800.0, 600.0]).unwrap();
        assert!(
            (p[0] - 400.0).abs() < 0.01 && (p[1] - 300.0).abs() < 0.01,
            "{p:?}"
        );
    }

    #[test]
    fn a_ground_point_picked_on_screen_projects_back_to_that_pixel() {
        let mut cam = OrbitCamera::default();
        cam.top_view();
        let size = [640.0, 480.0];
        let g = cam.ground_point([100.0, 350.0], size, 0.0).unwrap();
        assert!(g[2].abs() < 1e-3);
        let p = cam.project(g, size).unwrap();
        assert!(
            (p[0] - 100.0).abs() < 0.05 && (p[1] - 350.0).abs() < 0.05,
            "{p:?}"
        );
    }

    #[test]
    fn top_view_puts_north_up_and_east_right() {
        let mut cam = OrbitCamera::default();
        cam.top_view();
        let size = [500.0, 500.0];
        let centre = cam.project([0.0, 0.0, 0.0], size).unwrap();
        let north = cam.project([0.0, 5.0, 0.0], size).unwrap();
        let east = cam.project([5.0, 0.0, 0.0], size).unwrap();
        assert!(
            north[1] < centre[1] - 10.0,
            "north is up: {north:?} vs {centre:?}"
        );
        assert!(
            east[0] > centre[0] + 10.0,
            "east is right: {east:?} vs {centre:?}"
        );
    }
}
