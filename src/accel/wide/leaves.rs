//! The wide BVH's leaves: primitives in SoA blocks of [`BLOCK_LANES`], tested together.
//!
//! A leaf test is "reject in SIMD, confirm in scalar": the intersector's block test
//! ([`TriangleIntersector::block_candidates`]) computes its scalar arithmetic lane by lane and
//! returns a superset of the lanes the scalar test accepts; each candidate (usually none, at most
//! the one or two hits of the ray) is then run through the scalar [`TriangleIntersector::intersect`]
//! on exactly the triangle data the list accelerator uses. So the hits are bitwise the list's,
//! the watertight test keeps its f64 fallback, and the identical-hits contract holds by
//! construction. Why blocks: four triangles tested in the instructions of one, from three cache
//! lines, where slots tested one by one read a line each.

use crate::accel::huge_pages::HugePageArray;
use std::sync::Arc;

use crate::accel::confirm::confirm_triangle;
use crate::geometry::{Geometry, HitFilter, Sphere};
use crate::intersect::{TriangleIntersector, BLOCK_LANES};
use crate::ray::{Hit, Ray};
use glam::Vec3A;

/// One block: the intersector's SoA data of up to [`BLOCK_LANES`] triangles and their primitive
/// indices (`u32::MAX` in an unused lane). A lane whose primitive is a sphere holds a never-hit
/// NaN triangle; the sphere is tested from [`LeafBlocks::spheres`].
///
/// 160 bytes for the watertight and Möller blocks: in an array starting on a cache line a block
/// then always spans 3 lines. (A stored sphere-lane mask would make half the blocks span 4; the
/// mask is derived from `prim` instead, only in scenes with spheres.)
#[derive(Clone, Copy)]
#[repr(C, align(16))]
pub(crate) struct LeafBlock<I: TriangleIntersector> {
    tris: I::Block,
    prim: [u32; BLOCK_LANES],
}

const _: () = assert!(size_of::<LeafBlock<crate::intersect::Watertight>>() == 160);
const _: () = assert!(size_of::<LeafBlock<crate::intersect::MollerTrumbore>>() == 160);

/// Every leaf block of a wide BVH, in tree order.
pub(crate) struct LeafBlocks<I: TriangleIntersector> {
    pub(crate) blocks: HugePageArray<LeafBlock<I>>,
    spheres: Vec<Sphere>,
    /// Primitive index of the first sphere (spheres follow the triangles).
    first_sphere: u32,
    filter: Option<Arc<HitFilter>>,
}

impl<I: TriangleIntersector> LeafBlocks<I> {
    /// Packs the blocks `blocks[b] = (start, len)` of `leaf_prims` (scene primitive indices:
    /// triangles below `geometry.triangles.len()`, spheres from there on).
    pub(crate) fn new(geometry: &Geometry, leaf_prims: &[u32], blocks: &[(u32, u32)]) -> Self {
        let n_tri = geometry.triangles.len();
        let blocks = HugePageArray::from_fn(blocks.len(), |b| {
            let (start, len) = blocks[b];
            {
                let mut tris = [[Vec3A::NAN; 3]; BLOCK_LANES];
                let mut prim = [u32::MAX; BLOCK_LANES];
                for (lane, &k) in leaf_prims[start as usize..(start + len) as usize].iter().enumerate() {
                    prim[lane] = k;
                    if (k as usize) < n_tri {
                        tris[lane] = geometry.triangles.at(k as usize);
                    }
                }
                LeafBlock { tris: I::prepare_block(&tris[..len as usize]), prim }
            }
        });
        LeafBlocks {
            blocks,
            spheres: geometry.spheres.clone(),
            first_sphere: geometry.triangles.len() as u32,
            filter: geometry.filter.clone(),
        }
    }

    /// Tests lane `lane` of block `b` up to `t_max`, in scalar.
    #[inline(always)]
    fn confirm(&self, b: &LeafBlock<I>, lane: usize, ray: &Ray, rd: &I::RayData, t_max: f32) -> Option<Hit> {
        let prim = b.prim[lane];
        if prim < self.first_sphere {
            confirm_triangle::<I>(&self.filter, &I::block_triangle(&b.tris, lane), prim, ray, rd, t_max)
        } else {
            self.spheres[(prim - self.first_sphere) as usize].intersect(ray, t_max, prim)
        }
    }

    /// The lanes of `b` holding spheres (none in a scene without: one predictable branch).
    #[inline(always)]
    fn sphere_lanes(&self, b: &LeafBlock<I>) -> u32 {
        if self.spheres.is_empty() {
            return 0;
        }
        (0..BLOCK_LANES).filter(|&k| b.prim[k] != u32::MAX && b.prim[k] >= self.first_sphere).fold(0, |m, k| m | 1 << k)
    }

    /// The closest hit (by [`Hit::is_closer_than`]) among blocks `first..first + n`, if closer
    /// than `best`; lowers `t_best` to it.
    #[inline(always)]
    pub(crate) fn closest(
        &self,
        first: u32,
        n: u32,
        ray: &Ray,
        rd: &I::RayData,
        t_best: &mut f32,
        best: &mut Option<Hit>,
    ) {
        for b in &self.blocks[first as usize..(first + n) as usize] {
            let mut m = I::block_candidates(&b.tris, ray, rd, *t_best) | self.sphere_lanes(b);
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                if let Some(h) = self.confirm(b, lane, ray, rd, *t_best) {
                    if best.is_none_or(|c| h.is_closer_than(&c)) {
                        *best = Some(h);
                        *t_best = h.t;
                    }
                }
            }
        }
    }

    /// True when any primitive of blocks `first..first + n` is hit within `[t_min, t_max]`.
    #[inline(always)]
    pub(crate) fn any(&self, first: u32, n: u32, ray: &Ray, rd: &I::RayData) -> bool {
        // A plain loop: `Iter::any` with this closure stayed an out-of-line call (perf), compiled
        // without AVX.
        for b in &self.blocks[first as usize..(first + n) as usize] {
            let mut m = I::block_candidates(&b.tris, ray, rd, ray.t_max) | self.sphere_lanes(b);
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                if self.confirm(b, lane, ray, rd, ray.t_max).is_some() {
                    return true;
                }
            }
        }
        false
    }

    /// Address and size of blocks `first..first + n` (for prefetching).
    #[inline(always)]
    pub(crate) fn span(&self, first: u32, n: u32) -> (*const i8, usize) {
        (self.blocks.as_ptr().wrapping_add(first as usize) as *const i8, n as usize * size_of::<LeafBlock<I>>())
    }
}
