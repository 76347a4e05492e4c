//! Ray–triangle intersection tests behind one small trait.
//!
//! An intersector is chosen once per render; accelerators are generic over it, so the inner loop
//! calls a concrete, inlinable function (no dynamic dispatch per triangle test).

mod moller;
mod plane;
mod watertight;

pub use moller::MollerTrumbore;
pub use plane::PlaneBarycentric;
pub use watertight::Watertight;

use crate::ray::Ray;
use glam::Vec3A;

/// A ray–triangle test. Implementations may precompute per-triangle data at build time
/// ([`Self::Triangle`]) and per-ray data once per ray ([`Self::RayData`]).
///
/// Contract (all implementations, so that accelerators can be compared bit for bit):
/// a hit is reported iff `ray.t_min <= t <= t_max` and the barycentrics are inside the triangle;
/// `u`, `v` are the weights of vertices 1 and 2. Degenerate triangles, NaN rays and rays parallel
/// to the triangle's plane report a miss, never NaN.
pub trait TriangleIntersector: Copy + Send + Sync + 'static {
    /// Per-triangle data stored by accelerators.
    type Triangle: Copy + Send + Sync;
    /// Per-ray data computed once before traversal.
    type RayData: Copy;
    /// The name used by `--intersector`.
    const NAME: &'static str;

    /// Precomputes the triangle `v`.
    fn prepare_triangle(v: &[Vec3A; 3]) -> Self::Triangle;
    /// Precomputes what the test needs of `ray`.
    fn prepare_ray(ray: &Ray) -> Self::RayData;
    /// The test: `(t, u, v)` on a hit within `[ray.t_min, t_max]`.
    fn intersect(tri: &Self::Triangle, ray: &Ray, rd: &Self::RayData, t_max: f32) -> Option<(f32, f32, f32)>;
}

/// Relative tolerance of [`hit_is_plausible`]: 2⁻¹⁷ = 128 ε (ε = 2⁻²⁴).
pub const PLAUSIBLE_REL: f32 = 1.0 / 131072.0;

/// The one check every intersector applies to a hit before reporting it: the point `o + t·d`
/// must lie in the triangle's bounding box `[lo, hi]` enlarged by `2⁻¹⁷·(‖o‖∞ + ‖tri‖∞)`.
///
/// Why: an accurate hit point is within a few ε·(‖o‖ + ‖v‖) of the triangle, far inside that
/// tolerance (for the watertight test this holds for every ray: its `t` is a convex combination of
/// the sheared vertex depths, Woop et al. 2013, sec. 3.4). Möller–Trumbore and the plane test,
/// however, divide by `d·n`, so for nearly grazing rays their `t` error grows like 1/sin θ and a
/// "hit" can lie far from the triangle. Such a hit is numerical noise, and it is the only kind
/// that a conservative BVH could legitimately skip (its point is outside the leaf's box), so it is
/// dropped here, identically for every accelerator. This makes the BVH's identical-hits contract
/// hold by construction: the BVH traversal enlarges boxes by twice this tolerance
/// (see `accel::traverse`). Costs a few operations per *accepted* hit only.
#[inline(always)]
pub fn hit_is_plausible(lo: Vec3A, hi: Vec3A, ray: &Ray, t: f32) -> bool {
    let p = ray.origin + ray.dir * t;
    let tol = PLAUSIBLE_REL * (ray.origin.abs().max_element() + lo.abs().max(hi.abs()).max_element());
    p.cmpge(lo - Vec3A::splat(tol)).all() && p.cmple(hi + Vec3A::splat(tol)).all()
}

/// Which intersector to use, as chosen on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IntersectorKind {
    /// [`PlaneBarycentric`].
    Plane,
    /// [`MollerTrumbore`].
    Moller,
    /// [`Watertight`].
    #[default]
    Watertight,
}

impl IntersectorKind {
    /// Every kind, in a fixed order.
    pub const ALL: [IntersectorKind; 3] =
        [IntersectorKind::Plane, IntersectorKind::Moller, IntersectorKind::Watertight];

    /// The `--intersector` name.
    pub fn name(self) -> &'static str {
        match self {
            IntersectorKind::Plane => PlaneBarycentric::NAME,
            IntersectorKind::Moller => MollerTrumbore::NAME,
            IntersectorKind::Watertight => Watertight::NAME,
        }
    }
}

impl std::str::FromStr for IntersectorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        IntersectorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown intersector '{s}' (expected plane, moller or watertight)"))
    }
}

impl std::fmt::Display for IntersectorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<I: TriangleIntersector>() {
        let tri =
            I::prepare_triangle(&[Vec3A::new(0.0, 0.0, -2.0), Vec3A::new(1.0, 0.0, -2.0), Vec3A::new(0.0, 1.0, -2.0)]);
        let hit = |o: Vec3A, d: Vec3A, tmax: f32| {
            let r = Ray::new(o, d);
            I::intersect(&tri, &r, &I::prepare_ray(&r), tmax)
        };
        let (t, u, v) = hit(Vec3A::new(0.25, 0.5, 0.0), -Vec3A::Z, f32::INFINITY).expect(I::NAME);
        assert_eq!(t, 2.0, "{}", I::NAME);
        assert!((u - 0.25).abs() < 1e-6 && (v - 0.5).abs() < 1e-6, "{}: {u} {v}", I::NAME);
        // Both sides are hit (no culling).
        assert!(hit(Vec3A::new(0.25, 0.25, -4.0), Vec3A::Z, f32::INFINITY).is_some(), "{}", I::NAME);
        // Outside the triangle, behind the ray, beyond t_max, parallel, NaN: misses.
        assert!(hit(Vec3A::new(0.75, 0.75, 0.0), -Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), -Vec3A::Z, 1.5).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, -2.0), Vec3A::X, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::NAN, -Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), Vec3A::NAN, f32::INFINITY).is_none(), "{}", I::NAME);
        // Degenerate triangles are never hit.
        let deg = I::prepare_triangle(&[Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0]);
        let r = Ray::new(Vec3A::new(0.5, 0.0, 1.0), -Vec3A::Z);
        assert!(I::intersect(&deg, &r, &I::prepare_ray(&r), f32::INFINITY).is_none(), "{}", I::NAME);
    }

    #[test]
    fn every_intersector_hits_and_misses_correctly() {
        check::<PlaneBarycentric>();
        check::<MollerTrumbore>();
        check::<Watertight>();
    }

    #[test]
    fn names_round_trip() {
        for k in IntersectorKind::ALL {
            assert_eq!(k.name().parse::<IntersectorKind>().unwrap(), k);
        }
        assert!("fast".parse::<IntersectorKind>().is_err());
    }
}
