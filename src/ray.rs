//! Rays and the accelerators' small hit record.

use glam::Vec3A;
use std::fmt;

/// A ray `origin + t·dir` for `t` in `[t_min, t_max]` (both ends inclusive).
///
/// Directions are normalized everywhere in the renderer, so `t` is a distance; the accelerators do
/// not require it, but depth AOVs and light distances rely on it.
#[derive(Clone, Copy, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3A,
    /// Where it goes (unit length in the renderer).
    pub dir: Vec3A,
    /// Smallest accepted hit distance.
    pub t_min: f32,
    /// Largest accepted hit distance.
    pub t_max: f32,
    /// Single-sided surfaces seen from behind are not hits (camera and reflection rays; see
    /// [`crate::geometry::HitFilter`]). In the padding after `t_max`: a ray stays 48 bytes.
    pub cull_back_faces: bool,
}

impl Ray {
    /// A ray over `[0, +inf]` that sees both sides of every surface.
    pub fn new(origin: Vec3A, dir: Vec3A) -> Self {
        Ray { origin, dir, t_min: 0.0, t_max: f32::INFINITY, cull_back_faces: false }
    }

    /// A ray over `[t_min, t_max]` that sees both sides of every surface.
    pub fn with_range(origin: Vec3A, dir: Vec3A, t_min: f32, t_max: f32) -> Self {
        Ray { origin, dir, t_min, t_max, cull_back_faces: false }
    }

    /// The same ray, not seeing single-sided surfaces from behind.
    pub fn culling_back_faces(self) -> Self {
        Ray { cull_back_faces: true, ..self }
    }

    /// The point at distance parameter `t`.
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.dir * t
    }

    /// True when origin, direction and range hold no NaN (infinite `t_max` is fine).
    pub fn is_valid(&self) -> bool {
        self.origin.is_finite() && self.dir.is_finite() && !self.t_min.is_nan() && !self.t_max.is_nan()
    }
}

/// A ray cone (Akenine-Möller et al. 2019, "Texture Level of Detail Strategies for Real-Time
/// Ray Tracing", Ray Tracing Gems ch. 20, §20.3.4): the footprint a ray stands for, as a width
/// at its origin and a spread angle, so that its width at distance `t` is `width + spread·t`
/// (the chapter's small-angle form of `2·t·tan(γ/2)`). Camera rays start with the pixel's
/// ([`crate::Camera::ray_cone`]); [`RayCone::NONE`] (width and spread 0) asks for no texture
/// filtering beyond level 0.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RayCone {
    /// Width (diameter) at the ray's origin, world units.
    pub width: f32,
    /// Spread angle in radians: the width grows by this per unit of distance.
    pub spread: f32,
}

impl RayCone {
    /// No footprint: textures are read at level 0.
    pub const NONE: RayCone = RayCone { width: 0.0, spread: 0.0 };

    /// The width at distance `t` along the (unit-direction) ray.
    #[inline]
    pub fn width_at(self, t: f32) -> f32 {
        self.width + self.spread * t
    }

    /// The cone of a ray leaving the hit at distance `t` by perfect mirror reflection or
    /// refraction: its width is the width at the hit and its spread grows by the surface's
    /// spread angle `β` (the chapter's `γ' = γ + β`). The tracer passes `β = 0`, the
    /// chapter's value for planar surfaces; see `WhittedTracer::shade`.
    #[inline]
    pub fn continued(self, t: f32, surface_spread: f32) -> RayCone {
        RayCone { width: self.width_at(t), spread: self.spread + surface_spread }
    }
}

impl fmt::Debug for Ray {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Ray {{ o: {}, d: {}, t: [{}, {}]", self.origin, self.dir, self.t_min, self.t_max)?;
        if self.cull_back_faces {
            write!(f, ", culling back faces")?;
        }
        write!(f, " }}")
    }
}
impl fmt::Display for Ray {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// What an accelerator returns for a closest hit: which primitive, where along the ray, and the
/// barycentrics. Shading data (an [`Intersection`](crate::Intersection)) is derived from it once.
///
/// `u`, `v` are the barycentric weights of a triangle's second and third vertex (the first has
/// `1 − u − v`); spheres report `u = v = 0`.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Hit {
    /// Distance along the ray.
    pub t: f32,
    /// Weight of vertex 1.
    pub u: f32,
    /// Weight of vertex 2.
    pub v: f32,
    /// The scene-wide primitive index (triangles first, then spheres).
    pub prim: u32,
}

impl Hit {
    /// The one ordering rule every accelerator uses, so that they can be compared bit for bit:
    /// the smaller `t` wins; on equal `t` the smaller primitive index wins.
    #[inline(always)]
    pub fn is_closer_than(&self, other: &Hit) -> bool {
        self.t < other.t || (self.t == other.t && self.prim < other.prim)
    }
}

impl fmt::Display for Hit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "hit prim {} at t={} (u={}, v={})", self.prim, self.t, self.u, self.v)
    }
}

// The culling flag lives in the padding: a ray stays three 16-byte lanes.
const _: () = assert!(std::mem::size_of::<Ray>() == 48);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_go_to_the_smaller_primitive() {
        let a = Hit { t: 1.0, u: 0.0, v: 0.0, prim: 3 };
        let b = Hit { t: 1.0, u: 0.0, v: 0.0, prim: 7 };
        assert!(a.is_closer_than(&b));
        assert!(!b.is_closer_than(&a));
        let c = Hit { t: 0.5, prim: 9, ..a };
        assert!(c.is_closer_than(&a));
    }

    #[test]
    fn at_walks_along_the_direction() {
        let r = Ray::new(Vec3A::new(1.0, 2.0, 3.0), Vec3A::X);
        assert_eq!(r.at(2.0), Vec3A::new(3.0, 2.0, 3.0));
        assert!(r.is_valid());
        assert!(!Ray::new(Vec3A::NAN, Vec3A::X).is_valid());
    }
}
