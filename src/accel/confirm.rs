//! Confirming a candidate triangle: the intersector's exact test, then the scene's hit filter
//! (alpha masks, single-sided surfaces). Every accelerator confirms through here, so all of them
//! accept exactly the same hits.

use std::sync::Arc;

use crate::geometry::HitFilter;
use crate::intersect::TriangleIntersector;
use crate::ray::{Hit, Ray};

/// The hit of `ray` on triangle `tri` (primitive `prim`) within `[ray.t_min, t_max]`, if the
/// intersector reports one and the filter keeps it. Without a filter this is the intersector's
/// test and one predictable branch.
#[inline(always)]
pub(crate) fn confirm_triangle<I: TriangleIntersector>(
    filter: &Option<Arc<HitFilter>>,
    tri: &I::Triangle,
    prim: u32,
    ray: &Ray,
    rd: &I::RayData,
    t_max: f32,
) -> Option<Hit> {
    let (t, u, v) = I::intersect(tri, ray, rd, t_max)?;
    if let Some(f) = filter {
        if !f.accepts(prim, u, v, ray.cull_back_faces, || I::sees_back_face(tri, ray)) {
            return None;
        }
    }
    Some(Hit { t, u, v, prim })
}
