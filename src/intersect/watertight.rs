//! The watertight ray–triangle test of Woop, Benthin and Wald 2013.

use super::lane_mask::F4;
use super::{lanes, IntersectorKind, Lanes, TriangleIntersector, VertexBlock, BLOCK_LANES};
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
///
/// Conservative bounds: the paper notes that a watertight test is only watertight inside a BVH
/// whose traversal is conservative too ("dynamically enlarge bounds"); ours enlarges every box by
/// δ at query time (`accel::traverse`). pbrt-v4 also rejects `t ≤ δt`, a bound on `t`'s rounding
/// error, against self-intersection; here that is the job of the ray-origin offset
/// ([`crate::numerics::offset_ray_origin`]) and `t_min`, so that every hit in `[t_min, t_max]`
/// counts, as the [`TriangleIntersector`] contract says. `t` itself is accurate to a few ε of the
/// vertex distances for every ray (it is a convex combination of the sheared vertex depths, sec. 3.4),
/// so [`super::hit_is_plausible`] never rejects one of its hits.
#[derive(Clone, Copy, Debug, Default)]
pub struct Watertight;

/// The per-ray permutation and shear of [`Watertight`], as the columns of the 3×3 matrix `M`
/// whose rows are `e_kx − Sx·e_kz`, `e_ky − Sy·e_kz` and `Sz·e_kz`: `M·(v − o)` gives the sheared
/// `(x, y, z·Sz)` of a vertex in three SIMD multiply-adds, without indexing by `kx, ky, kz` (which
/// forces the vectors through memory). Each row has one zero entry and a unit or `Sz` entry, so
/// every component is rounded exactly once, as `a[kx] − Sx·a[kz]` is in the paper: the results are
/// bitwise those of the indexed form (up to the sign of an exact zero, which no test reads).
///
/// The block test ([`Watertight::block_candidates`]) uses the indexed form itself — the block's
/// SoA rows are picked by `kx, ky, kz` like the node test's near and far planes, so nothing goes
/// through memory — and so also keeps the permutation, the shear and the permuted origin.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    cols: [Vec3A; 3],
    /// `(kx, ky, kz)`.
    k: [usize; 3],
    /// `(Sx, Sy, Sz)`.
    shear: [f32; 3],
    /// `(o[kx], o[ky], o[kz])`.
    origin: [f32; 3],
}

impl ShearedRay {
    /// The permutation `(kx, ky, kz)` and shear `(Sx, Sy, Sz)` of Woop et al. 2013, sec. 3.1.
    #[inline(always)]
    fn permutation(d: Vec3A) -> ([usize; 3], [f32; 3]) {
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
        ([kx, ky, kz], [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]])
    }

    /// [`Self::permutation`] without branches (comparisons turned into integers, components read
    /// from an array): the same result for every direction, NaN components included.
    #[inline(always)]
    fn permutation_branch_free(d: Vec3A) -> ([usize; 3], [f32; 3]) {
        let a = d.abs();
        let (xy, xz, yz) = ((a.x > a.y) as usize, (a.x > a.z) as usize, (a.y > a.z) as usize);
        // x > y: x if x > z, else z; otherwise y if y > z, else z — the `if` chain above.
        let kz = xy * (2 - 2 * xz) + (1 - xy) * (2 - yz);
        let d: [f32; 3] = d.into();
        let (kx, ky) = ([1, 2, 0][kz], [2, 0, 1][kz]);
        let swap = (d[kz] < 0.0) as usize;
        let (kx, ky) = (kx * (1 - swap) + ky * swap, ky * (1 - swap) + kx * swap);
        ([kx, ky, kz], [d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]])
    }

    #[inline(always)]
    fn shear(&self, p: Vec3A) -> Vec3A {
        self.cols[0] * p.x + self.cols[1] * p.y + self.cols[2] * p.z
    }
}

impl TriangleIntersector for Watertight {
    type Triangle = [Vec3A; 3];
    type RayData = ShearedRay;
    const KIND: IntersectorKind = IntersectorKind::Watertight;

    fn prepare_triangle(v: &[Vec3A; 3]) -> [Vec3A; 3] {
        // A zero-area triangle's sheared edge functions are rounding noise that can share a
        // sign (rays along a collinear triangle's line hit it); NaN vertices make every test on
        // it fail the finite-determinant check, as the trait contract requires.
        if crate::geometry::triangle_defect(v).is_some() {
            return [Vec3A::NAN; 3];
        }
        *v
    }

    #[inline(always)]
    fn prepare_ray(ray: &Ray) -> ShearedRay {
        let ([kx, ky, kz], [sx, sy, sz]) = ShearedRay::permutation(ray.dir);
        // Column i of M, entry by entry with selects (kx, ky ≠ kz). Not through a 3×3 array
        // written at run-time indices and read back as vectors: that store-to-load round trip
        // stalls the first vector load (perf).
        let col = |i: usize| {
            let x = if i == kx {
                1.0
            } else if i == kz {
                -sx
            } else {
                0.0
            };
            let y = if i == ky {
                1.0
            } else if i == kz {
                -sy
            } else {
                0.0
            };
            let z = if i == kz { sz } else { 0.0 };
            Vec3A::new(x, y, z)
        };
        let o = ray.origin;
        ShearedRay {
            cols: [col(0), col(1), col(2)],
            k: [kx, ky, kz],
            shear: [sx, sy, sz],
            origin: [o[kx], o[ky], o[kz]],
        }
    }

    /// Branch-free: the rows of M (`e_kx − Sx·e_kz`, `e_ky − Sy·e_kz`, `Sz·e_kz`) by selects on
    /// the axes' masks, each entry the same literal or shear factor as in [`Self::prepare_ray`],
    /// transposed to its columns. For incoherent rays the branches of `prepare_ray` (the axis
    /// choice and the column entries) mispredict, so this is faster; for coherent rays, well
    /// predicted, the branches are cheaper (BENCHMARKS.md, "Tuned constants").
    #[inline(always)]
    fn prepare_ray_incoherent(ray: &Ray) -> ShearedRay {
        const AXIS: [glam::BVec3A; 3] = [
            glam::BVec3A::new(true, false, false),
            glam::BVec3A::new(false, true, false),
            glam::BVec3A::new(false, false, true),
        ];
        let ([kx, ky, kz], [sx, sy, sz]) = ShearedRay::permutation_branch_free(ray.dir);
        let row = |k: usize, s: f32| {
            Vec3A::select(AXIS[kz], Vec3A::splat(s), Vec3A::select(AXIS[k], Vec3A::ONE, Vec3A::ZERO))
        };
        // Mᵀ: M's rows as columns.
        let m_transposed =
            glam::Mat3A::from_cols(row(kx, -sx), row(ky, -sy), Vec3A::select(AXIS[kz], Vec3A::splat(sz), Vec3A::ZERO));
        let m = m_transposed.transpose();
        let o: [f32; 3] = ray.origin.into();
        ShearedRay {
            cols: [m.x_axis, m.y_axis, m.z_axis],
            k: [kx, ky, kz],
            shear: [sx, sy, sz],
            origin: [o[kx], o[ky], o[kz]],
        }
    }

    #[inline(always)]
    fn winding_normal(tri: &[Vec3A; 3]) -> Vec3A {
        (tri[1] - tri[0]).cross(tri[2] - tri[0])
    }

    #[inline(always)]
    fn intersect(tri: &[Vec3A; 3], ray: &Ray, s: &ShearedRay, t_max: f32) -> Option<(f32, f32, f32)> {
        let a = s.shear(tri[0] - ray.origin);
        let b = s.shear(tri[1] - ray.origin);
        let c = s.shear(tri[2] - ray.origin);
        let (ax, ay, bx, by, cx, cy) = (a.x, a.y, b.x, b.y, c.x, c.y);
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
        // a.z, b.z, c.z are already Sz·a[kz] etc. (the third row of M).
        let t_scaled = u * a.z + v * b.z + w * c.z;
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

    type Block = VertexBlock;

    fn prepare_block(tris: &[[Vec3A; 3]]) -> VertexBlock {
        let mut prepared = [[Vec3A::NAN; 3]; BLOCK_LANES];
        for (p, t) in prepared.iter_mut().zip(tris) {
            *p = Self::prepare_triangle(t);
        }
        VertexBlock::new(&prepared[..tris.len()])
    }

    #[inline(always)]
    fn block_triangle(block: &VertexBlock, lane: usize) -> [Vec3A; 3] {
        block.triangle(lane)
    }

    /// [`Self::intersect`]'s arithmetic lane by lane (the shear in the indexed form, whose every
    /// component is the matrix form's rounded once the same way), so every lane's edge functions
    /// and `t` are bitwise the scalar ones (up to the sign of an exact zero, which no check reads;
    /// where a coordinate difference overflows to ±∞, the product's `0·∞` makes the scalar values
    /// NaN and the scalar test rejects, so a lane the indexed form accepts is only confirmed away): a lane is a candidate iff the scalar test passes its sign,
    /// determinant and `t` checks, or an edge function is exactly zero (the f64 re-test of
    /// sec. 3.3 is left to the scalar confirmation). NaN lanes (unused, defective) fail the
    /// determinant check, as in the scalar test.
    #[inline(always)]
    fn block_candidates(b: &VertexBlock, ray: &Ray, s: &ShearedRay, t_max: f32) -> u32 {
        // The indexed form, `(p[kx] − Sx·p[kz], p[ky] − Sy·p[kz], Sz·p[kz])` with `p = v − o`:
        // bitwise the scalar's `M·p` (see [`ShearedRay`]), in 8 operations per vertex instead of
        // the product's 18. A function inlined by force: as a closure LLVM left it an out-of-line
        // call, compiled without AVX outside the wide BVH's AVX functions (perf).
        #[inline(always)]
        fn sheared(v: &[Lanes; 3], s: &ShearedRay) -> [Lanes; 3] {
            let ([kx, ky, kz], [sx, sy, sz], [ox, oy, oz]) = (s.k, s.shear, s.origin);
            let px = lanes(|k| v[kx][k] - ox);
            let py = lanes(|k| v[ky][k] - oy);
            let pz = lanes(|k| v[kz][k] - oz);
            [lanes(|k| px[k] - sx * pz[k]), lanes(|k| py[k] - sy * pz[k]), lanes(|k| sz * pz[k])]
        }
        let (a, bb, c) = (sheared(&b.v[0], s), sheared(&b.v[1], s), sheared(&b.v[2], s));
        let u = lanes(|k| c[0][k] * bb[1][k] - c[1][k] * bb[0][k]);
        let v = lanes(|k| a[0][k] * c[1][k] - a[1][k] * c[0][k]);
        let w = lanes(|k| bb[0][k] * a[1][k] - bb[1][k] * a[0][k]);
        let det = lanes(|k| u[k] + v[k] + w[k]);
        let t = lanes(|k| (u[k] * a[2][k] + v[k] * bb[2][k] + w[k] * c[2][k]) * (1.0 / det[k]));
        let (u, v, w, det, t) = (F4::load(&u), F4::load(&v), F4::load(&w), F4::load(&det), F4::load(&t));
        let z = F4::splat(0.0);
        let zero = u.eq(z) | v.eq(z) | w.eq(z);
        let mixed = (u.lt(z) | v.lt(z) | w.lt(z)) & (u.gt(z) | v.gt(z) | w.gt(z));
        let det_ok = det.ne(z) & det.is_finite();
        (zero | (!mixed & det_ok & t.ge(F4::splat(ray.t_min)) & t.le(F4::splat(t_max)))).bits()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's indexed form (Woop et al. 2013, fig. 1 / listing), kept as the reference.
    fn reference(tri: &[Vec3A; 3], ray: &Ray, t_max: f32) -> Option<(f32, f32, f32)> {
        let ([kx, ky, kz], [sx, sy, sz]) = ShearedRay::permutation(ray.dir);
        let (a, b, c) = (tri[0] - ray.origin, tri[1] - ray.origin, tri[2] - ray.origin);
        let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
        let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
        let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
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
        let t = (u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz])) * (1.0 / det);
        if !(t >= ray.t_min && t <= t_max) {
            return None;
        }
        if !crate::intersect::hit_is_plausible(tri[0].min(tri[1]).min(tri[2]), tri[0].max(tri[1]).max(tri[2]), ray, t) {
            return None;
        }
        Some((t, v * (1.0 / det), w * (1.0 / det)))
    }

    #[test]
    fn branch_free_ray_setup_equals_the_usual_one_bit_for_bit() {
        let mut rng = crate::rng::Rng::new(777);
        let mut f = move || rng.range(-1.0, 1.0);
        let bits = |s: &ShearedRay| {
            let c = s.cols.map(|v| v.to_array().map(f32::to_bits));
            (c, s.k, s.shear.map(f32::to_bits), s.origin.map(f32::to_bits))
        };
        // Ties between |components| (every axis order), signed zeros, infinities and NaN among
        // the random directions.
        let special = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 1e-40];
        let mut n = 0;
        for a in special {
            for b in special {
                for c in special {
                    for d in [Vec3A::new(a, b, c), Vec3A::new(a, b, c) * f(), Vec3A::new(f(), f(), f())] {
                        let r = Ray::new(Vec3A::new(f(), f(), f()) * 10.0, d);
                        let (x, y) = (Watertight::prepare_ray(&r), Watertight::prepare_ray_incoherent(&r));
                        assert!(bits(&x) == bits(&y), "{d}: {x:?} vs {y:?}");
                        n += 1;
                    }
                }
            }
        }
        assert_eq!(n, 3000);
    }

    #[test]
    fn matrix_form_equals_the_indexed_form() {
        let mut rng = crate::rng::Rng::new(12345);
        let mut f = move || rng.range(-1.0, 1.0);
        let (mut hits, mut n) = (0, 0);
        for _ in 0..20000 {
            let tri = [Vec3A::new(f(), f(), f()), Vec3A::new(f(), f(), f()), Vec3A::new(f(), f(), f())];
            // Directions along axes (±0.0 components) too, and targets at the vertices.
            let o = Vec3A::new(f(), f(), f()) * 3.0;
            let d = match n % 4 {
                0 => Vec3A::new(f(), f(), f()),
                1 => tri[n % 3] - o,
                2 => Vec3A::new(0.0, -0.0, f()),
                _ => (tri[0] + tri[1]) * 0.5 - o,
            };
            n += 1;
            let r = Ray::new(o, d);
            let got = Watertight::intersect(&tri, &r, &Watertight::prepare_ray(&r), f32::INFINITY);
            let want = reference(&tri, &r, f32::INFINITY);
            match (got, want) {
                (None, None) => {}
                (Some((t, u, v)), Some((t2, u2, v2))) => {
                    // Equal as numbers (the sign of an exact zero may differ, see ShearedRay).
                    assert!(t.to_bits() == t2.to_bits() && u == u2 && v == v2, "{r}: {got:?} vs {want:?}");
                    hits += 1;
                }
                _ => panic!("{r}: {got:?} vs {want:?}"),
            }
        }
        assert!(hits > 1000, "{hits}");
    }
}
