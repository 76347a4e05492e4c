//! Möller–Trumbore: the Cramer's-rule ray–triangle test.

use super::TriangleIntersector;
use crate::ray::Ray;
use glam::Vec3A;

/// Möller & Trumbore 1997, "Fast, Minimum Storage Ray/Triangle Intersection" (JGT 2(1)):
/// solve `P + t·d = V0 + v·e1 + w·e2` by Cramer's rule — one division, two cross products,
/// four dot products (the course slides' "More optimized" test). With `s = P − V0`,
/// `p = d × e2`, `q = s × e1`: `det = e1·p`, `v = s·p/det`, `w = d·q/det`, `t = e2·q/det`.
///
/// No determinant epsilon: a scale-relative test is not needed for correctness (a zero
/// determinant is rejected exactly) and an absolute one would cull small valid triangles.
#[derive(Clone, Copy, Debug, Default)]
pub struct MollerTrumbore;

/// Per-triangle data of [`MollerTrumbore`]: a vertex and two edges.
#[derive(Clone, Copy, Debug)]
pub struct MollerTriangle {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
}

impl TriangleIntersector for MollerTrumbore {
    type Triangle = MollerTriangle;
    type RayData = ();
    const NAME: &'static str = "moller";

    fn prepare_triangle(v: &[Vec3A; 3]) -> MollerTriangle {
        MollerTriangle { v0: v[0], e1: v[1] - v[0], e2: v[2] - v[0] }
    }

    #[inline(always)]
    fn prepare_ray(_: &Ray) {}

    #[inline(always)]
    fn intersect(tri: &MollerTriangle, ray: &Ray, _: &(), t_max: f32) -> Option<(f32, f32, f32)> {
        let p = ray.dir.cross(tri.e2);
        let det = tri.e1.dot(p);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv_det = 1.0 / det;
        let s = ray.origin - tri.v0;
        let v = s.dot(p) * inv_det;
        if !(0.0..=1.0).contains(&v) {
            return None;
        }
        let q = s.cross(tri.e1);
        let w = ray.dir.dot(q) * inv_det;
        if !(w >= 0.0 && v + w <= 1.0) {
            return None;
        }
        let t = tri.e2.dot(q) * inv_det;
        if t >= ray.t_min && t <= t_max {
            Some((t, v, w))
        } else {
            None
        }
    }
}
