//! The analytic sphere.

use super::Bounds;
use crate::ray::{Hit, Ray};
use glam::Vec3A;

/// A sphere with a material (an index into the scene's materials).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3A,
    /// Radius (> 0).
    pub radius: f32,
    /// Index into [`Scene::materials`](crate::Scene::materials).
    pub material: u32,
}

impl Sphere {
    /// A sphere at `center` with `radius` and material index `material`.
    pub fn new(center: impl Into<Vec3A>, radius: f32, material: u32) -> Self {
        Sphere { center: center.into(), radius, material }
    }

    /// Its bounding box.
    pub fn bounds(&self) -> Bounds {
        let r = Vec3A::splat(self.radius);
        Bounds { min: self.center - r, max: self.center + r }
    }

    /// True when centre and radius are finite and the radius positive.
    pub fn is_valid(&self) -> bool {
        self.center.is_finite() && self.radius.is_finite() && self.radius > 0.0
    }

    /// The nearest intersection with `t` in `[ray.t_min, t_max]`.
    ///
    /// Uses the numerically careful form of Haines, Günther, Akenine-Möller, "Precision
    /// Improvements for Ray/Sphere Intersection", Ray Tracing Gems (2019) ch. 7, eqs. 7.5–7.7:
    /// the discriminant as `r² − |f − (f·d̂)d̂|²` (no cancellation for small spheres far away) and
    /// the near root from `q = −b − sign(b)√Δ` (no cancellation between `b` and `√Δ`).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32, prim: u32) -> Option<Hit> {
        let d = ray.dir;
        let a = d.dot(d);
        let f = ray.origin - self.center;
        let b = -f.dot(d);
        let l = f + d * (b / a); // f − (f·d/|d|²)d: offset of the closest approach
        let disc = a * (self.radius * self.radius - l.dot(l));
        if !(disc >= 0.0) {
            return None;
        }
        let c = f.dot(f) - self.radius * self.radius;
        let q = b + disc.sqrt().copysign(b);
        let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        for t in [t0, t1] {
            if t >= ray.t_min && t <= t_max {
                return Some(Hit { t, u: 0.0, v: 0.0, prim });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_front_then_back_and_misses_beside() {
        let s = Sphere::new(Vec3A::new(0.0, 0.0, -5.0), 1.0, 0);
        let r = Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 0.0, -1.0));
        let h = s.intersect(&r, f32::INFINITY, 7).unwrap();
        assert_eq!((h.t, h.prim), (4.0, 7));
        // From inside: the far side.
        let inside = Ray::new(Vec3A::new(0.0, 0.0, -5.0), Vec3A::X);
        assert_eq!(s.intersect(&inside, f32::INFINITY, 0).unwrap().t, 1.0);
        // Beside it: a miss; behind the ray: a miss; beyond t_max: a miss.
        assert!(s.intersect(&Ray::new(Vec3A::new(1.5, 0.0, 0.0), -Vec3A::Z), f32::INFINITY, 0).is_none());
        assert!(s.intersect(&Ray::new(Vec3A::ZERO, Vec3A::Z), f32::INFINITY, 0).is_none());
        assert!(s.intersect(&r, 3.5, 0).is_none());
    }

    #[test]
    fn small_sphere_far_away_is_found_accurately() {
        let s = Sphere::new(Vec3A::new(0.0, 0.0, -1e4), 1e-2, 0);
        let h = s.intersect(&Ray::new(Vec3A::ZERO, -Vec3A::Z), f32::INFINITY, 0).unwrap();
        assert!((h.t - (1e4 - 1e-2)).abs() < 2e-3, "{}", h.t);
    }

    #[test]
    fn nan_ray_misses() {
        let s = Sphere::new(Vec3A::ZERO, 1.0, 0);
        assert!(s.intersect(&Ray::new(Vec3A::NAN, Vec3A::X), f32::INFINITY, 0).is_none());
    }
}
