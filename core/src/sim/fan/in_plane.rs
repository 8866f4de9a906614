//! A primitive as the beams of one fan see it: the ray tests of `shapes` with everything that
//! depends only on the fan's origin and plane worked out once per (fan, primitive).
//!
//! Owns [`InPlane`]. A beam of the fan is `d = cos h + sin u` from the shared origin `o`, so each
//! dot product of `d` with a fixed vector is `cos (h . v) + sin (u . v)`, two products instead of
//! a matrix; what involves `o` alone (the offset to a tube's axis, a box's local origin) is done
//! once. The tests are the ones of `Shape::ray_hit` (same cases, same order of cases), so a beam
//! hits what the single-ray cast hits, to rounding; the normal is worked out afterwards, for the
//! nearest hit only, by [`InPlane::normal`].

use nalgebra::{Point3, Vector3};

use crate::sim::shapes::Shape;

/// Which surface of a shape a beam met, for its normal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Surface {
    Side,
    Cap,
    /// The box face entered on this local axis.
    Face(u8),
}

/// One primitive in one fan's plane coordinates.
#[derive(Debug, Clone, Copy)]
pub(super) enum InPlane {
    /// No beam from this origin can hit it (the origin is inside the solid).
    Never,
    Cylinder {
        /// `d . axis = cos * axis_h + sin * axis_u`.
        axis_h: f64,
        axis_u: f64,
        /// `d . m_perp` likewise, `m_perp` the origin's offset from the axis.
        perp_h: f64,
        perp_u: f64,
        /// The origin's height along the axis, its squared distance from the axis, and that
        /// minus the squared radius.
        m_axial: f64,
        perp_sq: f64,
        c: f64,
        length_m: f64,
        radius_sq: f64,
    },
    Cuboid {
        /// The origin and the two in-plane axes in the box frame.
        o: [f64; 3],
        h: [f64; 3],
        u: [f64; 3],
        half_m: [f64; 3],
    },
    Sphere {
        /// `d . (o - center)` likewise, and `|o - center|^2 - r^2`.
        m_h: f64,
        m_u: f64,
        c: f64,
    },
}

impl InPlane {
    /// `shape` seen from `o` by beams `cos h + sin u`.
    pub(super) fn new(shape: &Shape, o: &Point3<f64>, h: &Vector3<f64>, u: &Vector3<f64>) -> Self {
        match shape {
            Shape::Cylinder {
                base,
                axis,
                length_m,
                radius_m,
            } => {
                let m = o - base;
                let m_axial = m.dot(axis);
                let m_perp = m - axis * m_axial;
                let radius_sq = radius_m * radius_m;
                let perp_sq = m_perp.norm_squared();
                let c = perp_sq - radius_sq;
                if c <= 0.0 && (0.0..=*length_m).contains(&m_axial) {
                    return InPlane::Never;
                }
                InPlane::Cylinder {
                    axis_h: h.dot(axis),
                    axis_u: u.dot(axis),
                    perp_h: h.dot(&m_perp),
                    perp_u: u.dot(&m_perp),
                    m_axial,
                    perp_sq,
                    c,
                    length_m: *length_m,
                    radius_sq,
                }
            }
            Shape::Cuboid {
                center,
                rotation,
                half_m,
            } => {
                let local = |v: &Vector3<f64>| -> [f64; 3] { rotation.tr_mul(v).into() };
                InPlane::Cuboid {
                    o: local(&(o - center)),
                    h: local(h),
                    u: local(u),
                    half_m: (*half_m).into(),
                }
            }
            Shape::Sphere { center, radius_m } => {
                let m = o - center;
                let c = m.norm_squared() - radius_m * radius_m;
                if c <= 0.0 {
                    return InPlane::Never;
                }
                InPlane::Sphere {
                    m_h: h.dot(&m),
                    m_u: u.dot(&m),
                    c,
                }
            }
        }
    }

    /// The first hit of the beam `(cos, sin)` from the origin before `t_max`.
    #[inline]
    pub(super) fn hit(&self, cos: f64, sin: f64, t_max: f64) -> Option<(f64, Surface)> {
        match *self {
            InPlane::Never => None,
            InPlane::Cylinder {
                axis_h,
                axis_u,
                perp_h,
                perp_u,
                m_axial,
                perp_sq,
                c,
                length_m,
                radius_sq,
            } => {
                let d_axial = cos * axis_h + sin * axis_u;
                // |d_perp|^2 and m_perp . d_perp (m_perp is orthogonal to the axis).
                let a = (1.0 - d_axial * d_axial).max(0.0);
                let b = cos * perp_h + sin * perp_u;
                let mut best: Option<(f64, Surface)> = None;
                if c > 0.0 && a > 1e-18 {
                    let disc = b * b - a * c;
                    if b < 0.0 && disc >= 0.0 {
                        let t = (-b - disc.sqrt()) / a;
                        if t >= 0.0 && t < t_max {
                            let z = m_axial + t * d_axial;
                            if (0.0..=length_m).contains(&z) {
                                best = Some((t, Surface::Side));
                            }
                        }
                    }
                }
                if d_axial.abs() > 1e-12 {
                    let cap_z = if d_axial > 0.0 { 0.0 } else { length_m };
                    let t = (cap_z - m_axial) / d_axial;
                    if t >= 0.0
                        && t < best.map_or(t_max, |b| b.0)
                        && perp_sq + t * (2.0 * b + t * a) <= radius_sq
                    {
                        best = Some((t, Surface::Cap));
                    }
                }
                best
            }
            InPlane::Cuboid { o, h, u, half_m } => {
                let mut t_near = f64::NEG_INFINITY;
                let mut t_far = f64::INFINITY;
                let mut near_axis = 0u8;
                for i in 0..3 {
                    let d = cos * h[i] + sin * u[i];
                    if d.abs() < 1e-15 {
                        if o[i].abs() > half_m[i] {
                            return None;
                        }
                        continue;
                    }
                    let inv = 1.0 / d;
                    let (mut t0, mut t1) = ((-half_m[i] - o[i]) * inv, (half_m[i] - o[i]) * inv);
                    if inv < 0.0 {
                        std::mem::swap(&mut t0, &mut t1);
                    }
                    if t0 > t_near {
                        t_near = t0;
                        near_axis = i as u8;
                    }
                    t_far = t_far.min(t1);
                    if t_near > t_far {
                        return None;
                    }
                }
                (t_near >= 0.0 && t_near < t_max).then_some((t_near, Surface::Face(near_axis)))
            }
            InPlane::Sphere { m_h, m_u, c } => {
                let b = cos * m_h + sin * m_u;
                if b >= 0.0 {
                    return None;
                }
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let t = -b - disc.sqrt();
                (t >= 0.0 && t < t_max).then_some((t, Surface::Side))
            }
        }
    }

    /// The outward normal where the ray `o + t dir` met `surface` of `shape`.
    pub(super) fn normal(
        shape: &Shape,
        o: &Point3<f64>,
        dir: &Vector3<f64>,
        t: f64,
        surface: Surface,
    ) -> Vector3<f64> {
        match (shape, surface) {
            (
                Shape::Cylinder {
                    base,
                    axis,
                    radius_m,
                    ..
                },
                Surface::Side,
            ) => {
                let m = o - base;
                let m_perp = m - axis * m.dot(axis);
                let d_perp = dir - axis * dir.dot(axis);
                (m_perp + d_perp * t) / *radius_m
            }
            (Shape::Cylinder { axis, .. }, _) => {
                if dir.dot(axis) > 0.0 {
                    -axis
                } else {
                    *axis
                }
            }
            (Shape::Cuboid { rotation, .. }, Surface::Face(k)) => {
                let k = usize::from(k.min(2));
                // The face entered: -half for a ray going + along the axis, +half going -.
                let axis: Vector3<f64> = rotation.column(k).into_owned();
                if dir.dot(&axis) < 0.0 { axis } else { -axis }
            }
            (Shape::Cuboid { rotation, .. }, _) => rotation.column(0).into_owned(),
            (Shape::Sphere { center, radius_m }, _) => (o + dir * t - center) / *radius_m,
        }
    }
}
