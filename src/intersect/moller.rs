//! Möller–Trumbore: the Cramer's-rule ray–triangle test.

use super::lane_mask::F4;
use super::{lanes, IntersectorKind, Lanes, TriangleIntersector, BLOCK_LANES};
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

impl MollerTriangle {
    #[inline(always)]
    fn plausible(&self, ray: &Ray, t: f32) -> bool {
        let (v1, v2) = (self.v0 + self.e1, self.v0 + self.e2);
        super::hit_is_plausible(self.v0.min(v1).min(v2), self.v0.max(v1).max(v2), ray, t)
    }
}

/// Up to [`BLOCK_LANES`] [`MollerTriangle`]s in SoA (`[axis][lane]`); unused lanes NaN.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct MollerBlock {
    v0: [Lanes; 3],
    e1: [Lanes; 3],
    e2: [Lanes; 3],
}

impl TriangleIntersector for MollerTrumbore {
    type Triangle = MollerTriangle;
    type RayData = ();
    const KIND: IntersectorKind = IntersectorKind::Moller;

    fn prepare_triangle(v: &[Vec3A; 3]) -> MollerTriangle {
        MollerTriangle { v0: v[0], e1: v[1] - v[0], e2: v[2] - v[0] }
    }

    #[inline(always)]
    fn prepare_ray(_: &Ray) {}

    #[inline(always)]
    fn winding_normal(tri: &MollerTriangle) -> Vec3A {
        tri.e1.cross(tri.e2)
    }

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
        if t >= ray.t_min && t <= t_max && tri.plausible(ray, t) {
            Some((t, v, w))
        } else {
            None
        }
    }

    type Block = MollerBlock;

    fn prepare_block(tris: &[[Vec3A; 3]]) -> MollerBlock {
        assert!(tris.len() <= BLOCK_LANES);
        let nan = [[f32::NAN; BLOCK_LANES]; 3];
        let mut b = MollerBlock { v0: nan, e1: nan, e2: nan };
        for (k, t) in tris.iter().enumerate() {
            let p = Self::prepare_triangle(t);
            for a in 0..3 {
                (b.v0[a][k], b.e1[a][k], b.e2[a][k]) = (p.v0[a], p.e1[a], p.e2[a]);
            }
        }
        b
    }

    #[inline(always)]
    fn block_triangle(b: &MollerBlock, k: usize) -> MollerTriangle {
        let g = |x: &[Lanes; 3]| Vec3A::new(x[0][k], x[1][k], x[2][k]);
        MollerTriangle { v0: g(&b.v0), e1: g(&b.e1), e2: g(&b.e2) }
    }

    /// [`Self::intersect`]'s arithmetic lane by lane in glam's evaluation order (cross product
    /// `a.y·b.z − b.y·a.z`, dot product `(x·x' + y·y') + z·z'`), so every lane's `det`, `v`, `w`,
    /// `t` are bitwise the scalar ones: a lane is a candidate iff it passes every scalar check but
    /// the plausibility one (left to the scalar confirmation).
    #[inline(always)]
    fn block_candidates(b: &MollerBlock, ray: &Ray, _: &(), t_max: f32) -> u32 {
        let (d, o) = (ray.dir, ray.origin);
        let (e1, e2) = (&b.e1, &b.e2);
        let p = [
            lanes(|k| d.y * e2[2][k] - e2[1][k] * d.z),
            lanes(|k| d.z * e2[0][k] - e2[2][k] * d.x),
            lanes(|k| d.x * e2[1][k] - e2[0][k] * d.y),
        ];
        let det = lanes(|k| e1[0][k] * p[0][k] + e1[1][k] * p[1][k] + e1[2][k] * p[2][k]);
        let inv = lanes(|k| 1.0 / det[k]);
        let s = [lanes(|k| o.x - b.v0[0][k]), lanes(|k| o.y - b.v0[1][k]), lanes(|k| o.z - b.v0[2][k])];
        let v = lanes(|k| (s[0][k] * p[0][k] + s[1][k] * p[1][k] + s[2][k] * p[2][k]) * inv[k]);
        let q = [
            lanes(|k| s[1][k] * e1[2][k] - e1[1][k] * s[2][k]),
            lanes(|k| s[2][k] * e1[0][k] - e1[2][k] * s[0][k]),
            lanes(|k| s[0][k] * e1[1][k] - e1[0][k] * s[1][k]),
        ];
        let w = lanes(|k| (d.x * q[0][k] + d.y * q[1][k] + d.z * q[2][k]) * inv[k]);
        let t = lanes(|k| (e2[0][k] * q[0][k] + e2[1][k] * q[1][k] + e2[2][k] * q[2][k]) * inv[k]);
        let vw = lanes(|k| v[k] + w[k]);
        let (det, v, w, vw, t) = (F4::load(&det), F4::load(&v), F4::load(&w), F4::load(&vw), F4::load(&t));
        let (zero, one) = (F4::splat(0.0), F4::splat(1.0));
        let det_ok = det.ne(zero) & det.is_finite();
        let v_ok = v.ge(zero) & v.le(one);
        let w_ok = w.ge(zero) & vw.le(one);
        (det_ok & v_ok & w_ok & t.ge(F4::splat(ray.t_min)) & t.le(F4::splat(t_max))).bits()
    }
}
