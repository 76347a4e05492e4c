//! Shapes: spheres, triangles and triangle meshes, and the flat world-space primitive list the
//! accelerators are built over.

mod filter;
mod instance;
mod mesh;
mod sphere;
mod tangents;
mod triangles;

pub use filter::{AlphaSource, HitFilter};
pub use instance::{condition_number, mesh_bytes, Instance, InstanceSet, PlacedInstance, Prototype};
pub use mesh::{Mesh, MeshStats};
pub use sphere::Sphere;
pub use tangents::{tangent_frame, TangentReport};
pub use triangles::Triangles;

use glam::Vec3A;

/// An axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Smallest corner.
    pub min: Vec3A,
    /// Largest corner.
    pub max: Vec3A,
}

impl Bounds {
    /// The empty box (min = +inf, max = −inf); growing it by a point gives that point.
    pub const EMPTY: Bounds = Bounds { min: Vec3A::splat(f32::INFINITY), max: Vec3A::splat(f32::NEG_INFINITY) };

    /// Grows the box to contain `p`.
    pub fn grow(&mut self, p: Vec3A) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The union of two boxes.
    pub fn union(&self, o: &Bounds) -> Bounds {
        Bounds { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    /// True when nothing was added.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    /// Centre of the box.
    pub fn center(&self) -> Vec3A {
        (self.min + self.max) * 0.5
    }

    /// True when `p` lies in the closed box.
    pub fn contains(&self, p: Vec3A) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f32 {
        if self.is_empty() {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }
}

impl std::fmt::Display for Bounds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            write!(f, "empty")
        } else {
            write!(f, "{} .. {}", self.min, self.max)
        }
    }
}

/// Why a triangle was left out of the accelerator (it keeps its primitive index).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriangleDefect {
    /// A vertex has a NaN or infinite coordinate.
    NonFinite,
    /// Zero area: repeated or collinear vertices.
    ZeroArea,
}

/// Classifies a triangle: `None` when it can be hit.
pub fn triangle_defect(v: &[Vec3A; 3]) -> Option<TriangleDefect> {
    if !(v[0].is_finite() && v[1].is_finite() && v[2].is_finite()) {
        return Some(TriangleDefect::NonFinite);
    }
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    // Zero in f32 means no ray can see it: every intersector's determinant would be zero too.
    if n == Vec3A::ZERO || !n.is_finite() {
        return Some(TriangleDefect::ZeroArea);
    }
    None
}

/// The world-space primitives of a prepared scene, in scene-wide primitive order: triangle `i` is
/// primitive `i`, sphere `j` is primitive `triangles.len() + j`.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    /// World-space triangles.
    pub triangles: Triangles,
    /// World-space spheres.
    pub spheres: Vec<Sphere>,
    /// The checks every accelerator applies to triangle hits (alpha masks, single-sided
    /// surfaces); `None` when no triangle needs one.
    pub filter: Option<std::sync::Arc<HitFilter>>,
}

impl Geometry {
    /// Total number of primitives.
    pub fn len(&self) -> usize {
        self.triangles.len() + self.spheres.len()
    }

    /// True when there is nothing to hit.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Primitive index of sphere `j`.
    pub fn sphere_prim(&self, j: usize) -> u32 {
        (self.triangles.len() + j) as u32
    }

    /// The indices of triangles an accelerator should contain (finite, non-zero area), in order.
    pub fn hittable_triangles(&self) -> impl Iterator<Item = u32> + '_ {
        self.triangles.iter().enumerate().filter(|(_, t)| triangle_defect(t).is_none()).map(|(i, _)| i as u32)
    }

    /// [`Self::hittable_triangles`] collected, in parallel (the same list whatever the thread count).
    pub fn hittable_triangles_par(&self) -> Vec<u32> {
        use rayon::prelude::*;
        (0..self.triangles.len() as u32)
            .into_par_iter()
            .filter(|&i| triangle_defect(&self.triangles.at(i as usize)).is_none())
            .collect()
    }

    /// Bounds of everything.
    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for t in self.triangles.iter() {
            if triangle_defect(&t) != Some(TriangleDefect::NonFinite) {
                t.iter().for_each(|&p| b.grow(p));
            }
        }
        for s in &self.spheres {
            b = b.union(&s.bounds());
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defects_are_classified() {
        let good = [Vec3A::ZERO, Vec3A::X, Vec3A::Y];
        assert_eq!(triangle_defect(&good), None);
        assert_eq!(triangle_defect(&[Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0]), Some(TriangleDefect::ZeroArea));
        assert_eq!(triangle_defect(&[Vec3A::ZERO, Vec3A::ZERO, Vec3A::Y]), Some(TriangleDefect::ZeroArea));
        assert_eq!(triangle_defect(&[Vec3A::NAN, Vec3A::X, Vec3A::Y]), Some(TriangleDefect::NonFinite));
        assert_eq!(
            triangle_defect(&[Vec3A::splat(f32::INFINITY), Vec3A::X, Vec3A::Y]),
            Some(TriangleDefect::NonFinite)
        );
    }

    #[test]
    fn hittable_skips_defects_but_keeps_indices() {
        let g = Geometry {
            triangles: Triangles::from(vec![
                [Vec3A::ZERO, Vec3A::ZERO, Vec3A::ZERO],
                [Vec3A::ZERO, Vec3A::X, Vec3A::Y],
                [Vec3A::NAN, Vec3A::X, Vec3A::Y],
            ]),
            spheres: vec![],
            filter: None,
        };
        assert_eq!(g.hittable_triangles().collect::<Vec<_>>(), vec![1]);
        assert_eq!(g.bounds().max, Vec3A::new(1.0, 1.0, 0.0));
    }
}
