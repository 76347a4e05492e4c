//! The primitives of an obvhs-built tree in the tree's slot order, as the BVH2/CWBVH layouts
//! test them (the wide BVH packs its leaves into SoA blocks instead: `wide/leaves.rs`).

use std::sync::Arc;

use crate::accel::confirm::confirm_triangle;
use crate::geometry::{Geometry, HitFilter, Sphere};
use crate::intersect::TriangleIntersector;
use crate::ray::{Hit, Ray};
use glam::Vec3A;

/// One slot (a placeholder triangle for a sphere): the intersector's data and the primitive
/// index side by side, so that a leaf's test reads one contiguous run of memory.
#[derive(Clone, Copy)]
pub(crate) struct PrimSlot<I: TriangleIntersector> {
    pub(crate) tri: I::Triangle,
    pub(crate) prim: u32,
}

/// Per slot (tree order) the primitive to test, plus the spheres (by `prim − first_sphere`).
pub(crate) struct PrimitiveSlots<I: TriangleIntersector> {
    pub(crate) slots: Vec<PrimSlot<I>>,
    spheres: Vec<Sphere>,
    first_sphere: u32,
    filter: Option<Arc<HitFilter>>,
}

impl<I: TriangleIntersector> PrimitiveSlots<I> {
    /// Lays out `geometry`'s primitives in the tree's slot order `order` (build primitive `k`:
    /// triangle `tri_ids[k]` for `k < tri_ids.len()`, else sphere primitive `sphere_ids[k − n_tri]`).
    pub(crate) fn new(geometry: &Geometry, order: &[u32], tri_ids: &[u32], sphere_ids: &[u32]) -> Self {
        let n_tri = tri_ids.len();
        let placeholder = I::prepare_triangle(&[Vec3A::ZERO; 3]);
        use rayon::prelude::*;
        // In parallel: one intersector set-up per triangle, a large part of a layout's build.
        let slots = order
            .par_iter()
            .map(|&k| {
                let k = k as usize;
                if k < n_tri {
                    let prim = tri_ids[k];
                    PrimSlot { tri: I::prepare_triangle(&geometry.triangles.at(prim as usize)), prim }
                } else {
                    PrimSlot { tri: placeholder, prim: sphere_ids[k - n_tri] }
                }
            })
            .collect();
        PrimitiveSlots {
            slots,
            spheres: geometry.spheres.clone(),
            first_sphere: geometry.triangles.len() as u32,
            filter: geometry.filter.clone(),
        }
    }

    /// Number of slots.
    pub(crate) fn len(&self) -> usize {
        self.slots.len()
    }

    /// Tests slot `slot` against `ray` up to `t_max`.
    #[inline(always)]
    pub(crate) fn test(&self, slot: u32, ray: &Ray, rd: &I::RayData, t_max: f32) -> Option<Hit> {
        let s = &self.slots[slot as usize];
        let prim = s.prim;
        if prim < self.first_sphere {
            confirm_triangle::<I>(&self.filter, &s.tri, prim, ray, rd, t_max)
        } else {
            self.spheres[(prim - self.first_sphere) as usize].intersect(ray, t_max, prim)
        }
    }
}
