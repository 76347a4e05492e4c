//! The course's two-step test: hit the triangle's plane, then check the barycentrics.

use super::{IntersectorKind, TriangleIntersector, BLOCK_LANES};
use crate::ray::Ray;
use glam::Vec3A;

/// Two-step ray–triangle test from the course slides ("Ray-Triangle Intersection", step 1 and 2):
///
/// 1. plane `n·X + m = 0` with `n = e1 × e2`, `m = −n·V0`; `t = −(n·P + m)/(n·d)`, `Q = P + t·d`;
/// 2. with `r = Q − V0`, the barycentrics `v`, `w` are ratios of sub-triangle areas:
///    `v = (r × e2)·n / |n|²`, `w = (e1 × r)·n / |n|²`; inside iff `v, w ≥ 0` and `v + w ≤ 1`.
///
/// Precomputes `e1`, `e2`, `n`, `m` and `n/|n|²` per triangle.
#[derive(Clone, Copy, Debug, Default)]
pub struct PlaneBarycentric;

/// Per-triangle data of [`PlaneBarycentric`].
#[derive(Clone, Copy, Debug)]
pub struct PlaneTriangle {
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    /// `n / |n|²`, so that the area ratios need no division per test.
    n_scaled: Vec3A,
    n: Vec3A,
    m: f32,
}

/// Up to [`BLOCK_LANES`] [`PlaneTriangle`]s side by side. The course's test has no SIMD block
/// test: every used lane is a candidate and is tested one by one (it is the baseline the faster
/// tests are measured against, not a production path).
#[derive(Clone, Copy, Debug)]
pub struct PlaneBlock {
    tris: [PlaneTriangle; BLOCK_LANES],
    used: u32,
}

impl TriangleIntersector for PlaneBarycentric {
    type Triangle = PlaneTriangle;
    type RayData = ();
    const KIND: IntersectorKind = IntersectorKind::Plane;

    fn prepare_triangle(v: &[Vec3A; 3]) -> PlaneTriangle {
        let e1 = v[1] - v[0];
        let e2 = v[2] - v[0];
        let n = e1.cross(e2);
        let n2 = n.dot(n);
        // A zero-area triangle gets n_scaled = NaN·0 issues avoided: an all-zero normal makes the
        // plane test below fail (n·d == 0), so it is never hit.
        let n_scaled = if n2 > 0.0 { n / n2 } else { Vec3A::ZERO };
        PlaneTriangle { v0: v[0], e1, e2, n_scaled, n, m: -n.dot(v[0]) }
    }

    #[inline(always)]
    fn prepare_ray(_: &Ray) {}

    #[inline(always)]
    fn winding_normal(tri: &PlaneTriangle) -> Vec3A {
        tri.e1.cross(tri.e2)
    }

    #[inline(always)]
    fn intersect(tri: &PlaneTriangle, ray: &Ray, _: &(), t_max: f32) -> Option<(f32, f32, f32)> {
        let denom = tri.n.dot(ray.dir);
        if denom == 0.0 {
            return None;
        }
        let t = -(tri.n.dot(ray.origin) + tri.m) / denom;
        // Written so that NaN fails every comparison and is rejected.
        if !(t >= ray.t_min && t <= t_max) {
            return None;
        }
        let q = ray.origin + ray.dir * t;
        let r = q - tri.v0;
        let v = r.cross(tri.e2).dot(tri.n_scaled);
        let w = tri.e1.cross(r).dot(tri.n_scaled);
        if v >= 0.0 && w >= 0.0 && v + w <= 1.0 && {
            let (v1, v2) = (tri.v0 + tri.e1, tri.v0 + tri.e2);
            super::hit_is_plausible(tri.v0.min(v1).min(v2), tri.v0.max(v1).max(v2), ray, t)
        } {
            Some((t, v, w))
        } else {
            None
        }
    }

    type Block = PlaneBlock;

    fn prepare_block(tris: &[[Vec3A; 3]]) -> PlaneBlock {
        assert!(tris.len() <= BLOCK_LANES);
        let mut b = PlaneBlock { tris: [Self::prepare_triangle(&[Vec3A::NAN; 3]); BLOCK_LANES], used: 0 };
        for (k, t) in tris.iter().enumerate() {
            b.tris[k] = Self::prepare_triangle(t);
            b.used |= 1 << k;
        }
        b
    }

    #[inline(always)]
    fn block_triangle(b: &PlaneBlock, k: usize) -> PlaneTriangle {
        b.tris[k]
    }

    #[inline(always)]
    fn block_candidates(b: &PlaneBlock, _: &Ray, _: &(), _: f32) -> u32 {
        b.used
    }
}
