//! The watertight ray–triangle test of Woop, Benthin and Wald 2013.

use super::TriangleIntersector;
use crate::ray::Ray;
use glam::Vec3A;

/// Woop, Benthin, Wald 2013, "Watertight Ray/Triangle Intersection" (JCGT 2(1)), section 3.
///
/// Per ray: permute the axes so that `kz = argmax |d|` (swapping `kx`, `ky` when `d[kz] < 0` to
/// keep the winding), and shear with `Sx = d[kx]/d[kz]`, `Sy = d[ky]/d[kz]`, `Sz = 1/d[kz]`, so the
/// ray becomes the +z axis. Per triangle: the 2D edge functions `U, V, W` of the sheared vertices
/// decide inside/outside; an edge function that is exactly zero in `f32` is recomputed in `f64`
/// (section 3.3), which makes the test watertight along shared edges and at shared vertices.
/// No epsilons: a triangle is hit iff all edge functions have one sign.
#[derive(Clone, Copy, Debug, Default)]
pub struct Watertight;

/// The per-ray permutation and shear of [`Watertight`].
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl TriangleIntersector for Watertight {
    type Triangle = [Vec3A; 3];
    type RayData = ShearedRay;
    const NAME: &'static str = "watertight";

    fn prepare_triangle(v: &[Vec3A; 3]) -> [Vec3A; 3] {
        *v
    }

    #[inline(always)]
    fn prepare_ray(ray: &Ray) -> ShearedRay {
        let d = ray.dir;
        let a = d.abs();
        let kz = if a.x > a.y {
            if a.x > a.z {
                0
            } else {
                2
            }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        ShearedRay { kx, ky, kz, sx: d[kx] / d[kz], sy: d[ky] / d[kz], sz: 1.0 / d[kz] }
    }

    #[inline(always)]
    fn intersect(tri: &[Vec3A; 3], ray: &Ray, s: &ShearedRay, t_max: f32) -> Option<(f32, f32, f32)> {
        let a = tri[0] - ray.origin;
        let b = tri[1] - ray.origin;
        let c = tri[2] - ray.origin;
        let (kx, ky, kz) = (s.kx, s.ky, s.kz);
        let ax = a[kx] - s.sx * a[kz];
        let ay = a[ky] - s.sy * a[kz];
        let bx = b[kx] - s.sx * b[kz];
        let by = b[ky] - s.sy * b[kz];
        let cx = c[kx] - s.sx * c[kz];
        let cy = c[ky] - s.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        // Section 3.3: an exact zero in f32 may be a rounding artefact on a shared edge; the f64
        // products of the (exact) f32 differences decide consistently for both neighbours.
        if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64);
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = s.sz * a[kz];
        let bz = s.sz * b[kz];
        let cz = s.sz * c[kz];
        let t_scaled = u * az + v * bz + w * cz;
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if !(t >= ray.t_min && t <= t_max) {
            return None;
        }
        if !super::hit_is_plausible(tri[0].min(tri[1]).min(tri[2]), tri[0].max(tri[1]).max(tri[2]), ray, t) {
            return None;
        }
        Some((t, v * inv_det, w * inv_det))
    }
}
