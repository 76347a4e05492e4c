//! The baseline accelerator: test every primitive.

use std::sync::Arc;

use super::config::AccelConfig;
use super::confirm::confirm_triangle;
use super::report::{AccelBuildError, AccelInfo};
use super::{AccelStructure, RayAccelerator};
use crate::geometry::{Geometry, HitFilter, Sphere};
use crate::intersect::TriangleIntersector;
use crate::ray::{Hit, Ray};

/// Tests every primitive, in primitive order. O(n) per ray; the reference the BVH is checked
/// against, and the cheapest choice for a handful of primitives.
pub struct ListAccelerator<I: TriangleIntersector> {
    triangles: Vec<I::Triangle>,
    triangle_ids: Vec<u32>,
    spheres: Vec<Sphere>,
    sphere_ids: Vec<u32>,
    filter: Option<Arc<HitFilter>>,
}

impl<I: TriangleIntersector> ListAccelerator<I> {
    /// Collects the hittable primitives of `geometry` (defective triangles and invalid spheres
    /// are left out; they keep their indices).
    pub fn build(geometry: &Geometry) -> Self {
        let triangle_ids: Vec<u32> = geometry.hittable_triangles().collect();
        let triangles = triangle_ids.iter().map(|&i| I::prepare_triangle(&geometry.triangles.at(i as usize))).collect();
        let (sphere_ids, spheres) = geometry
            .spheres
            .iter()
            .enumerate()
            .filter(|(_, s)| s.is_valid())
            .map(|(j, s)| (geometry.sphere_prim(j), *s))
            .unzip();
        ListAccelerator { triangles, triangle_ids, spheres, sphere_ids, filter: geometry.filter.clone() }
    }
}

impl<I: TriangleIntersector> RayAccelerator for ListAccelerator<I> {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        let rd = I::prepare_ray(ray);
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        for (tri, &prim) in self.triangles.iter().zip(&self.triangle_ids) {
            if let Some(h) = confirm_triangle::<I>(&self.filter, tri, prim, ray, &rd, t_max) {
                if best.is_none_or(|b| h.is_closer_than(&b)) {
                    best = Some(h);
                    t_max = h.t;
                }
            }
        }
        for (s, &prim) in self.spheres.iter().zip(&self.sphere_ids) {
            if let Some(h) = s.intersect(ray, t_max, prim) {
                if best.is_none_or(|b| h.is_closer_than(&b)) {
                    best = Some(h);
                    t_max = h.t;
                }
            }
        }
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        let rd = I::prepare_ray(ray);
        let filter = &self.filter;
        self.triangles
            .iter()
            .zip(&self.triangle_ids)
            .any(|(tri, &prim)| confirm_triangle::<I>(filter, tri, prim, ray, &rd, ray.t_max).is_some())
            || self.spheres.iter().any(|s| s.intersect(ray, ray.t_max, 0).is_some())
    }
}

impl<I: TriangleIntersector> AccelStructure for ListAccelerator<I> {
    fn build_from(geometry: &Geometry, _: &AccelConfig) -> Result<Self, AccelBuildError> {
        Ok(Self::build(geometry))
    }

    fn info(&self) -> AccelInfo {
        AccelInfo::list()
    }
}
