//! The conservative slab test of all children of a wide node at once: SSE (4 lanes, x86-64
//! baseline), AVX (8 lanes, detected at run time) and a portable scalar loop for any width.
//!
//! The arithmetic is the BVH2 traversal's ([`crate::accel::slab`], whose module docs give the
//! reasoning): boxes enlarged by `δ = 2⁻¹⁶·(‖o‖∞ + B)` through two shifted origins, `1/d` clamped
//! to ±2⁶⁴ (sign kept, so −0.0 acts as a tiny negative component), and inclusive culling
//! `max(t_near, t_min) <= min(t_far, t_best)`. Per axis the near plane is picked once per ray by
//! the sign of `1/d` (the min plane and `o + δ` for `1/d > 0`, else the max plane and `o − δ`),
//! which equals the BVH2 test's `min(ta, tb)` / `max(ta, tb)`: rounding is monotone, so
//! `fl(min − (o + δ)) <= fl(max − (o − δ))`. No NaN can arise (finite `1/d`, finite shifted
//! origins; an empty lane's `±inf` bounds give `±inf`, never `0·inf`), so `minps`/`maxps` and
//! `f32::min`/`max` agree and every variant returns the same lane mask.

use glam::Vec3A;

use super::node::WideNode;
use crate::accel::slab::{clamped_inverse, enlargement};
use crate::ray::Ray;

/// Per-ray constants of the wide node test.
#[derive(Clone, Copy, Debug)]
pub struct NodeRay {
    /// Per axis, the `bounds` row of the near plane (`2a` = min, `2a + 1` = max).
    near: [usize; 3],
    /// Per axis, the row of the far plane.
    far: [usize; 3],
    /// δ-shifted origin for the near planes.
    o_near: [f32; 3],
    /// δ-shifted origin for the far planes.
    o_far: [f32; 3],
    /// Clamped `1/d`.
    inv: [f32; 3],
    t_min: f32,
}

impl NodeRay {
    /// Sets up `ray` for a scene whose coordinates are at most `scene_magnitude` in absolute value.
    #[inline(always)]
    pub fn new(ray: &Ray, scene_magnitude: f32) -> Self {
        let inv = clamped_inverse(ray.dir);
        let delta = enlargement(ray.origin, scene_magnitude);
        let (o_min, o_max) = (ray.origin + delta, ray.origin - delta);
        // Branch-free: the per-axis `if` form compiled to several times the instructions.
        let neg = inv.cmplt(Vec3A::ZERO);
        let bits = neg.bitmask() as usize;
        let (nx, ny, nz) = (bits & 1, (bits >> 1) & 1, (bits >> 2) & 1);
        NodeRay {
            near: [nx, 2 + ny, 4 + nz],
            far: [1 - nx, 3 - ny, 5 - nz],
            o_near: Vec3A::select(neg, o_max, o_min).into(),
            o_far: Vec3A::select(neg, o_min, o_max).into(),
            inv: inv.into(),
            t_min: ray.t_min,
        }
    }
}

/// The interval form of [`NodeRay`] for a packet of rays that share the signs of their direction
/// components (so the same near and far planes), of any origins and `t_min`: per axis the range
/// `[inv_lo, inv_hi]` of the rays' `1/d` (all of one sign), and one shifted origin per plane
/// chosen as the rays' extreme on the conservative side; `t_min` the rays' least.
///
/// Its test is conservative for every ray of the packet, bit for bit. A ray's entry distance on
/// an axis is `fl(fl(b − o′) · inv)`, and rounding is monotone, so `fl(b − o′)` falls as `o′`
/// grows and `fl(x · inv)` is monotone in `x` (rising for `inv > 0`) and in `inv`. With `o′` the
/// rays' largest near-plane origin where `inv > 0` (their least where `inv < 0`), `fl(b − o′)`
/// is on every ray's lower side of its own difference in its `fl(x · inv)`, and
/// `min(fl(d · inv_lo), fl(d · inv_hi))` is below that; the far planes mirror this (the smallest
/// far-plane origin where `inv > 0`, then the `max`). So a lane the packet test culls (`max` of
/// the lower entry bounds beyond `min` of the upper exit bounds) is culled by every ray's own
/// test (Reshetov, Soupikov, Hurley 2005, "Multi-level ray tracing algorithm", interval form of
/// the slab test; Boulos et al. 2007, interval arithmetic over origins and directions). For rays
/// of one origin this is the shared origin's test.
#[derive(Clone, Copy, Debug)]
pub struct PacketRay {
    /// The planes every ray shares, the conservative shifted origins and the least `t_min`.
    shared: NodeRay,
    inv_lo: [f32; 3],
    inv_hi: [f32; 3],
}

impl NodeRay {
    /// The octant of the ray's direction (bit `a` set: `1/d` negative along axis `a`), which
    /// fixes its near and far planes.
    #[inline(always)]
    pub fn octant(&self) -> usize {
        self.near[0] | (self.near[1] - 2) << 1 | (self.near[2] - 4) << 2
    }
}

impl PacketRay {
    /// The packet of `rays[k]` for `k` in `members` (at least one), or `None` when they do not
    /// share their direction signs ([`NodeRay::octant`]). Inlined by force into the traversal
    /// functions (compiled with AVX there; out of line it cost a call per packet and ran without
    /// AVX).
    #[inline(always)]
    pub fn new(rays: &[NodeRay], members: &[u8]) -> Option<Self> {
        let r0 = rays[members[0] as usize];
        let mut p = PacketRay { shared: r0, inv_lo: r0.inv, inv_hi: r0.inv };
        for &k in &members[1..] {
            let r = &rays[k as usize];
            if r.near != r0.near {
                return None;
            }
            let s = &mut p.shared;
            s.t_min = s.t_min.min(r.t_min);
            for a in 0..3 {
                p.inv_lo[a] = p.inv_lo[a].min(r.inv[a]);
                p.inv_hi[a] = p.inv_hi[a].max(r.inv[a]);
                if r0.near[a] & 1 == 0 {
                    // 1/d > 0: near = min plane, the largest origin; far = max plane, the least.
                    s.o_near[a] = s.o_near[a].max(r.o_near[a]);
                    s.o_far[a] = s.o_far[a].min(r.o_far[a]);
                } else {
                    // 1/d < 0: near = max plane, the least origin; far = min plane, the largest.
                    s.o_near[a] = s.o_near[a].min(r.o_near[a]);
                    s.o_far[a] = s.o_far[a].max(r.o_far[a]);
                }
            }
        }
        Some(p)
    }

    /// The lanes some ray of the packet may hit, for rays whose `t_best` is at most `t_best_max`
    /// (a superset of every such ray's [`BoxTest`] mask); `t_lo` gets a lower bound of every
    /// ray's entry distance per lane.
    #[inline(always)]
    pub fn test<const W: usize>(&self, node: &WideNode<W>, t_best_max: f32, t_lo: &mut [f32; W]) -> u32 {
        let (b, r) = (&node.bounds, &self.shared);
        let mut mask = 0;
        for i in 0..W {
            let (mut tn, mut tf) = (r.t_min, t_best_max);
            for a in 0..3 {
                let dn = b[r.near[a]][i] - r.o_near[a];
                let df = b[r.far[a]][i] - r.o_far[a];
                tn = tn.max((dn * self.inv_lo[a]).min(dn * self.inv_hi[a]));
                tf = tf.min((df * self.inv_lo[a]).max(df * self.inv_hi[a]));
            }
            t_lo[i] = tn;
            mask |= ((tn <= tf) as u32) << i;
        }
        mask
    }
}

/// A way to test the `W` child boxes of a node: returns the mask of children whose enlarged box
/// overlaps `[t_min, t_best]` and writes every lane's entry distance to `t_near`.
pub trait BoxTest<const W: usize> {
    /// The test.
    fn test(node: &WideNode<W>, r: &NodeRay, t_best: f32, t_near: &mut [f32; W]) -> u32;

    /// [`PacketRay::test`] (the same mask and bounds; a SIMD form where there is one).
    #[inline(always)]
    fn packet_test(p: &PacketRay, node: &WideNode<W>, t_best_max: f32, t_lo: &mut [f32; W]) -> u32 {
        p.test(node, t_best_max, t_lo)
    }
}

/// The portable loop (any width, any target).
pub struct Scalar;

impl<const W: usize> BoxTest<W> for Scalar {
    #[inline(always)]
    fn test(node: &WideNode<W>, r: &NodeRay, t_best: f32, t_near: &mut [f32; W]) -> u32 {
        let b = &node.bounds;
        let mut mask = 0;
        for i in 0..W {
            let tnx = (b[r.near[0]][i] - r.o_near[0]) * r.inv[0];
            let tny = (b[r.near[1]][i] - r.o_near[1]) * r.inv[1];
            let tnz = (b[r.near[2]][i] - r.o_near[2]) * r.inv[2];
            let tfx = (b[r.far[0]][i] - r.o_far[0]) * r.inv[0];
            let tfy = (b[r.far[1]][i] - r.o_far[1]) * r.inv[1];
            let tfz = (b[r.far[2]][i] - r.o_far[2]) * r.inv[2];
            let tn = tnx.max(tny).max(tnz).max(r.t_min);
            let tf = tfx.min(tfy).min(tfz).min(t_best);
            t_near[i] = tn;
            mask |= ((tn <= tf) as u32) << i;
        }
        mask
    }
}

/// SSE, 4 lanes: part of the x86-64 baseline, so no run-time check is needed.
#[cfg(target_arch = "x86_64")]
pub struct Sse;

#[cfg(target_arch = "x86_64")]
impl BoxTest<4> for Sse {
    #[inline(always)]
    fn test(node: &WideNode<4>, r: &NodeRay, t_best: f32, t_near: &mut [f32; 4]) -> u32 {
        use std::arch::x86_64::*;
        let b = &node.bounds;
        // SAFETY: SSE is enabled on every x86-64 target; the loads and the store read/write
        // 4 f32 inside `[f32; 4]` arrays (unaligned access allowed).
        unsafe {
            let axis = |a: usize| {
                let n = _mm_loadu_ps(b[r.near[a]].as_ptr());
                let f = _mm_loadu_ps(b[r.far[a]].as_ptr());
                let inv = _mm_set1_ps(r.inv[a]);
                (
                    _mm_mul_ps(_mm_sub_ps(n, _mm_set1_ps(r.o_near[a])), inv),
                    _mm_mul_ps(_mm_sub_ps(f, _mm_set1_ps(r.o_far[a])), inv),
                )
            };
            let (nx, fx) = axis(0);
            let (ny, fy) = axis(1);
            let (nz, fz) = axis(2);
            let tn = _mm_max_ps(_mm_max_ps(_mm_max_ps(nx, ny), nz), _mm_set1_ps(r.t_min));
            let tf = _mm_min_ps(_mm_min_ps(_mm_min_ps(fx, fy), fz), _mm_set1_ps(t_best));
            _mm_storeu_ps(t_near.as_mut_ptr(), tn);
            _mm_movemask_ps(_mm_cmple_ps(tn, tf)) as u32
        }
    }
}

/// AVX, 8 lanes. Only sound where AVX is available: `WideIsa::detect` checks it once per
/// build, and the traversal that uses it runs inside a `#[target_feature(enable = "avx")]` function.
#[cfg(target_arch = "x86_64")]
pub struct Avx;

#[cfg(target_arch = "x86_64")]
impl BoxTest<8> for Avx {
    // No `#[target_feature]` here: such a function cannot be `#[inline(always)]`, and LLVM then
    // kept it out of line (perf: the call alone dominated). Instead this body is inlined into
    // the `#[target_feature(enable = "avx")]` traversal functions of `WideBvh`, where the
    // intrinsics inline (the pattern of the `memchr` crate).
    #[inline(always)]
    fn test(node: &WideNode<8>, r: &NodeRay, t_best: f32, t_near: &mut [f32; 8]) -> u32 {
        use std::arch::x86_64::*;
        let b = &node.bounds;
        // SAFETY: `Avx` is only selected when AVX was detected (see the type's docs); the loads
        // and the store access 8 f32 inside `[f32; 8]` arrays (unaligned access allowed).
        unsafe {
            let n0 = _mm256_loadu_ps(b[r.near[0]].as_ptr());
            let n1 = _mm256_loadu_ps(b[r.near[1]].as_ptr());
            let n2 = _mm256_loadu_ps(b[r.near[2]].as_ptr());
            let f0 = _mm256_loadu_ps(b[r.far[0]].as_ptr());
            let f1 = _mm256_loadu_ps(b[r.far[1]].as_ptr());
            let f2 = _mm256_loadu_ps(b[r.far[2]].as_ptr());
            let (i0, i1, i2) = (_mm256_set1_ps(r.inv[0]), _mm256_set1_ps(r.inv[1]), _mm256_set1_ps(r.inv[2]));
            let nx = _mm256_mul_ps(_mm256_sub_ps(n0, _mm256_set1_ps(r.o_near[0])), i0);
            let ny = _mm256_mul_ps(_mm256_sub_ps(n1, _mm256_set1_ps(r.o_near[1])), i1);
            let nz = _mm256_mul_ps(_mm256_sub_ps(n2, _mm256_set1_ps(r.o_near[2])), i2);
            let fx = _mm256_mul_ps(_mm256_sub_ps(f0, _mm256_set1_ps(r.o_far[0])), i0);
            let fy = _mm256_mul_ps(_mm256_sub_ps(f1, _mm256_set1_ps(r.o_far[1])), i1);
            let fz = _mm256_mul_ps(_mm256_sub_ps(f2, _mm256_set1_ps(r.o_far[2])), i2);
            let tn = _mm256_max_ps(_mm256_max_ps(_mm256_max_ps(nx, ny), nz), _mm256_set1_ps(r.t_min));
            let tf = _mm256_min_ps(_mm256_min_ps(_mm256_min_ps(fx, fy), fz), _mm256_set1_ps(t_best));
            _mm256_storeu_ps(t_near.as_mut_ptr(), tn);
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32
        }
    }

    /// [`PacketRay::test`] in 8 lanes: the same operations in the same order per lane (no NaN
    /// can arise, as in [`Avx::test`], so `minps`/`maxps` equal `f32::min`/`max`).
    #[inline(always)]
    fn packet_test(p: &PacketRay, node: &WideNode<8>, t_best_max: f32, t_lo: &mut [f32; 8]) -> u32 {
        use std::arch::x86_64::*;
        let (b, r) = (&node.bounds, &p.shared);
        // SAFETY: as in `test`.
        unsafe {
            let mut tn = _mm256_set1_ps(r.t_min);
            let mut tf = _mm256_set1_ps(t_best_max);
            for a in 0..3 {
                let (lo, hi) = (_mm256_set1_ps(p.inv_lo[a]), _mm256_set1_ps(p.inv_hi[a]));
                let dn = _mm256_sub_ps(_mm256_loadu_ps(b[r.near[a]].as_ptr()), _mm256_set1_ps(r.o_near[a]));
                let df = _mm256_sub_ps(_mm256_loadu_ps(b[r.far[a]].as_ptr()), _mm256_set1_ps(r.o_far[a]));
                tn = _mm256_max_ps(tn, _mm256_min_ps(_mm256_mul_ps(dn, lo), _mm256_mul_ps(dn, hi)));
                tf = _mm256_min_ps(tf, _mm256_max_ps(_mm256_mul_ps(df, lo), _mm256_mul_ps(df, hi)));
            }
            _mm256_storeu_ps(t_lo.as_mut_ptr(), tn);
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32
        }
    }
}

/// Runs the AVX packet test from a context with AVX enabled (for the unit test).
#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx")]
fn packet_test_avx(p: &PacketRay, node: &WideNode<8>, t_best: f32, t_lo: &mut [f32; 8]) -> u32 {
    <Avx as BoxTest<8>>::packet_test(p, node, t_best, t_lo)
}

/// Runs the AVX box test from a context with AVX enabled (for the unit test).
#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx")]
fn test_avx(node: &WideNode<8>, r: &NodeRay, t_best: f32, t_near: &mut [f32; 8]) -> u32 {
    <Avx as BoxTest<8>>::test(node, r, t_best, t_near)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random boxes (some empty, some flat, some touching the ray's origin) and rays with ±0.0 and
    /// tiny components: every SIMD variant gives the scalar loop's mask and entry distances, and a
    /// box that contains a point of the ray within `[t_min, t_best]` is never culled.
    #[test]
    fn simd_variants_equal_the_scalar_loop_and_are_conservative() {
        let mut rng = crate::rng::Rng::new(99);
        let mut f = move || rng.range(-1.0, 1.0);
        let mut containing = 0;
        for n in 0..20000 {
            let mut node8 = WideNode::<8> { bounds: [[0.0; 8]; 6], child: [0; 8] };
            for lane in 0..8 {
                for a in 0..3 {
                    let (x, y) = (f(), f());
                    let (lo, hi) = match (n + lane) % 7 {
                        0 => (f32::INFINITY, f32::NEG_INFINITY),
                        1 => (x, x),
                        _ => (x.min(y), x.max(y)),
                    };
                    node8.bounds[2 * a][lane] = lo;
                    node8.bounds[2 * a + 1][lane] = hi;
                }
            }
            let mut d = Vec3A::new(f(), f(), f());
            match n % 5 {
                0 => d[n % 3] = -0.0,
                1 => d[n % 3] = 0.0,
                2 => d[n % 3] = 1e-30,
                _ => {}
            }
            if d == Vec3A::ZERO {
                d = Vec3A::X;
            }
            let ray = Ray::with_range(Vec3A::new(f(), f(), f()) * 2.0, d, f().abs() * 0.1, 0.5 + f().abs() * 3.0);
            let r = NodeRay::new(&ray, 1.0);
            let t_best = ray.t_max;
            let mut want8 = [0f32; 8];
            let m8 = <Scalar as BoxTest<8>>::test(&node8, &r, t_best, &mut want8);
            // Conservativeness, on sample points of the ray.
            for k in 0..=16 {
                let t = ray.t_min + (t_best - ray.t_min) * k as f32 / 16.0;
                let p = ray.origin + ray.dir * t;
                for lane in 0..8 {
                    let b = &node8.bounds;
                    let inside = (0..3).all(|a| p[a] >= b[2 * a][lane] && p[a] <= b[2 * a + 1][lane]);
                    if inside {
                        containing += 1;
                        assert!(m8 & (1 << lane) != 0, "{ray}: lane {lane} culled, point at t={t}");
                    }
                }
            }
            // A packet of this ray and two of other origins and directions of the same signs:
            // the AVX packet test equals the scalar one and keeps every member's lanes.
            let members: Vec<NodeRay> = (0..3)
                .map(|k| {
                    let o = ray.origin + Vec3A::new(f(), f(), f()) * 0.1 * k as f32;
                    let dk = d * Vec3A::new(1.0 + f().abs(), 1.0 + f().abs(), 1.0 + f().abs());
                    NodeRay::new(&Ray::with_range(o, dk, ray.t_min, ray.t_max), 1.0)
                })
                .collect();
            if let Some(p) = PacketRay::new(&members, &[0, 1, 2]) {
                let mut lo = [0f32; 8];
                let pm = p.test(&node8, t_best, &mut lo);
                for m in &members {
                    assert_eq!(<Scalar as BoxTest<8>>::test(&node8, m, t_best, &mut [0f32; 8]) & !pm, 0, "{ray}");
                }
                #[cfg(target_arch = "x86_64")]
                if std::is_x86_feature_detected!("avx") {
                    let mut got = [0f32; 8];
                    // SAFETY: AVX was detected just above.
                    assert_eq!(unsafe { packet_test_avx(&p, &node8, t_best, &mut got) }, pm, "{ray}");
                    assert_eq!(got, lo);
                }
            }
            let mut node4 = WideNode::<4> { bounds: [[0.0; 4]; 6], child: [0; 4] };
            for row in 0..6 {
                node4.bounds[row].copy_from_slice(&node8.bounds[row][..4]);
            }
            let mut want4 = [0f32; 4];
            let m4 = <Scalar as BoxTest<4>>::test(&node4, &r, t_best, &mut want4);
            assert_eq!(m4, m8 & 0xf);
            #[cfg(target_arch = "x86_64")]
            {
                let mut got4 = [0f32; 4];
                assert_eq!(<Sse as BoxTest<4>>::test(&node4, &r, t_best, &mut got4), m4, "{ray}");
                assert_eq!(got4, want4);
                if std::is_x86_feature_detected!("avx") {
                    let mut got8 = [0f32; 8];
                    // SAFETY: AVX was detected just above.
                    assert_eq!(unsafe { test_avx(&node8, &r, t_best, &mut got8) }, m8, "{ray}");
                    assert_eq!(got8, want8);
                }
            }
        }
        assert!(containing > 1000, "{containing}");
    }
}
