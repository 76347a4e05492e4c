//! Instancing: a mesh stored once in object space (a [`Prototype`]) and drawn by several
//! [`Instance`]s, each with its own object-to-world transform; and the object-space primitive
//! sets the two-level accelerator is built over ([`InstanceSet`]).

use std::sync::Arc;

use glam::{Affine3A, Vec3A};

use super::{Bounds, Geometry, Mesh};

/// A mesh stored once and drawn by instances: the primitives (glTF) of one file mesh, each a
/// [`Mesh`] with its own material, in object space (their transforms are the identity).
#[derive(Clone, Debug, Default)]
pub struct Prototype {
    /// The file's name of the mesh.
    pub name: String,
    /// Its parts, in object space.
    pub meshes: Vec<Mesh>,
}

impl Prototype {
    /// Triangles of all parts.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(Mesh::triangle_count).sum()
    }

    /// Bytes of the vertex and index arrays (what sharing saves per extra instance).
    pub fn bytes(&self) -> usize {
        self.meshes.iter().map(mesh_bytes).sum()
    }
}

/// Bytes of a mesh's vertex attributes and indices.
pub fn mesh_bytes(m: &Mesh) -> usize {
    use std::mem::size_of_val;
    size_of_val(m.positions.as_slice())
        + size_of_val(m.normals.as_slice())
        + size_of_val(m.uvs.as_slice())
        + size_of_val(m.uvs1.as_slice())
        + size_of_val(m.colors.as_slice())
        + size_of_val(m.tangents.as_slice())
        + size_of_val(m.indices.as_slice())
}

/// One placement of a [`Prototype`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// Index into [`Scene::prototypes`](crate::Scene::prototypes).
    pub prototype: u32,
    /// Object-to-world transform (finite and invertible: [`Scene::validate`](crate::Scene::validate)).
    pub transform: Affine3A,
}

impl Instance {
    /// The world-space bounds of the finite vertices `prototype`'s triangles use, each vertex
    /// transformed exactly as [`Mesh::world_triangle`] transforms it (so they equal the bounds of
    /// the flattened copy).
    pub fn world_bounds(&self, prototype: &Prototype) -> Bounds {
        let mut b = Bounds::EMPTY;
        for m in &prototype.meshes {
            let mut used = vec![false; m.positions.len()];
            m.indices.iter().flatten().for_each(|&k| used[k as usize] = true);
            for (p, _) in m.positions.iter().zip(&used).filter(|(_, &u)| u) {
                let w = Vec3A::from(self.transform.transform_point3(*p));
                if w.is_finite() {
                    b.grow(w);
                }
            }
        }
        b
    }

    /// The prototype's meshes copied to world space through this instance's transform (what
    /// `--flatten-instances` draws).
    pub fn flattened(&self, prototype: &Prototype) -> Vec<Mesh> {
        prototype
            .meshes
            .iter()
            .map(|m| {
                let mut copy = m.clone();
                copy.transform = self.transform * m.transform;
                copy
            })
            .collect()
    }
}

/// `‖A‖∞·‖A⁻¹‖∞` of the linear part of `m` (≥ 1; 1 for axis-aligned uniform scaling; up to 3 for
/// a rotation): how much more the rounding of a transformed point can grow, relatively, than
/// the point's own (Higham 2002, "Accuracy and Stability of Numerical Algorithms", §7.1).
pub fn condition_number(m: &Affine3A) -> f32 {
    let norm = |a: &glam::Mat3A| {
        let r = a.transpose();
        [r.x_axis, r.y_axis, r.z_axis].iter().map(|row| row.abs().element_sum()).fold(0.0f32, f32::max)
    };
    let k = norm(&m.matrix3) * norm(&m.matrix3.inverse());
    if k.is_finite() {
        k.max(1.0)
    } else {
        f32::INFINITY
    }
}

/// One instance as the two-level accelerator sees it.
#[derive(Clone, Copy, Debug)]
pub struct PlacedInstance {
    /// Index into [`InstanceSet::prototypes`].
    pub prototype: u32,
    /// World-to-object transform (the inverse of the instance's).
    pub world_to_object: Affine3A,
    /// Object-to-world transform (the instance's).
    pub object_to_world: Affine3A,
    /// The inverse transpose of its linear part, for normals (as [`Mesh::bake_transform`]).
    pub normal_matrix: glam::Mat3A,
    /// Negative determinant: the transform mirrors, reversing the winding.
    pub mirrors: bool,
    /// World-space bounds of its hittable triangles.
    pub bounds: Bounds,
    /// The scene-wide primitive index of its first triangle: its triangle `i` is primitive
    /// `first_prim + i`.
    pub first_prim: u32,
    /// [`condition_number`] of its transform.
    pub condition: f32,
}

/// The instanced part of a prepared scene: each prototype's primitives once, in object space
/// (with their own hit filter), and the instances placing them.
#[derive(Clone, Debug, Default)]
pub struct InstanceSet {
    /// Object-space triangles (and filter) of each prototype, in the prototype's triangle order.
    pub prototypes: Vec<Geometry>,
    /// The instances, in scene order.
    pub instances: Vec<PlacedInstance>,
}

impl InstanceSet {
    /// Triangles drawn: each instance counts its prototype's.
    pub fn drawn_triangles(&self) -> u64 {
        self.instances.iter().map(|i| self.prototypes[i.prototype as usize].triangles.len() as u64).sum()
    }

    /// The instance a scene-wide primitive index at or beyond the first instance's belongs to.
    #[inline]
    pub fn instance_of(&self, prim: u32) -> usize {
        self.instances.partition_point(|i| i.first_prim <= prim) - 1
    }

    /// Places prototype `prototype` with object-to-world `transform` after the instances so far:
    /// its triangles are numbered on from the last instance's, or from `first_prim` for the first.
    /// Its box holds its hittable triangles' vertices, transformed.
    pub fn push(&mut self, prototype: u32, transform: Affine3A, first_prim: u32) {
        let first_prim = match self.instances.last() {
            Some(l) => l.first_prim + self.prototypes[l.prototype as usize].triangles.len() as u32,
            None => first_prim,
        };
        let g = &self.prototypes[prototype as usize];
        let mut bounds = Bounds::EMPTY;
        for t in g.hittable_triangles() {
            g.triangles.at(t as usize).iter().for_each(|&p| bounds.grow(transform.transform_point3a(p)));
        }
        self.instances.push(PlacedInstance {
            prototype,
            world_to_object: transform.inverse(),
            object_to_world: transform,
            normal_matrix: transform.matrix3.inverse().transpose(),
            mirrors: transform.matrix3.determinant() < 0.0,
            bounds,
            first_prim,
            condition: condition_number(&transform),
        });
    }

    /// Every instance's triangles in world space, in scene-wide primitive order.
    pub fn flattened_triangles(&self) -> Vec<[Vec3A; 3]> {
        let mut out = Vec::new();
        for i in &self.instances {
            let g = &self.prototypes[i.prototype as usize];
            out.extend(g.triangles.iter().map(|t| t.map(|p| i.object_to_world.transform_point3a(p))));
        }
        out
    }

    /// Shared, for accelerators that keep it.
    pub fn shared(self) -> Arc<InstanceSet> {
        Arc::new(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    /// ‖diag(2, 1, 1)‖∞ = 2, ‖diag(½, 1, 1)‖∞ = 1: κ = 2. A rotation by 45° about z has rows
    /// (c, −s, 0), (s, c, 0), (0, 0, 1) with c = s = √½: ‖R‖∞ = 2·√½ = √2, and so has Rᵀ = R⁻¹,
    /// κ = 2. Translation does not count.
    #[test]
    fn condition_numbers_on_paper() {
        let scale = Affine3A::from_scale_rotation_translation(Vec3::new(2.0, 1.0, 1.0), Quat::IDENTITY, Vec3::X * 9.0);
        assert!((condition_number(&scale) - 2.0).abs() < 1e-6);
        let rot = Affine3A::from_rotation_z(std::f32::consts::FRAC_PI_4);
        assert!((condition_number(&rot) - 2.0).abs() < 1e-5, "{}", condition_number(&rot));
        assert_eq!(condition_number(&Affine3A::from_scale(Vec3::splat(3.0))), 1.0);
    }
}
