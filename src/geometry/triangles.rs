//! The triangles of a [`Geometry`](super::Geometry): indexed, so that a vertex shared by several
//! triangles is stored once.
//!
//! A mesh's triangles share their vertices (a closed mesh has about half as many vertices as
//! triangles): three corners per triangle (three `Vec3A`) take several times the memory of
//! 12-byte vertices and one triple of `u32` indices per triangle. Every accelerator copies what it
//! needs into its own layout at build time; after the build only the shading (a hit's vertices)
//! reads these.

use glam::{Vec3, Vec3A};

use super::Mesh;

/// Triangles as indices into one vertex array. Triangle `i` is
/// `[vertices[indices[i][0]], vertices[indices[i][1]], vertices[indices[i][2]]]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Triangles {
    vertices: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
}

impl Triangles {
    /// No triangles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Room for `vertices` more vertices and `triangles` more triangles.
    pub fn reserve(&mut self, vertices: usize, triangles: usize) {
        self.vertices.reserve_exact(vertices);
        self.indices.reserve_exact(triangles);
    }

    /// Number of triangles.
    #[inline]
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True when there is none.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The vertices of triangle `i` (panics when out of range, as indexing a slice does).
    #[inline]
    pub fn at(&self, i: usize) -> [Vec3A; 3] {
        self.indices[i].map(|k| Vec3A::from(self.vertices[k as usize]))
    }

    /// The vertices of triangle `i`, or `None` when out of range.
    pub fn get(&self, i: usize) -> Option<[Vec3A; 3]> {
        (i < self.len()).then(|| self.at(i))
    }

    /// Every triangle's vertices, in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = [Vec3A; 3]> + '_ {
        self.indices.iter().map(|t| t.map(|k| Vec3A::from(self.vertices[k as usize])))
    }

    /// Appends a triangle with three vertices of its own.
    pub fn push(&mut self, t: [Vec3A; 3]) {
        let base = self.vertices.len() as u32;
        self.vertices.extend(t.map(Vec3::from));
        self.indices.push([base, base + 1, base + 2]);
    }

    /// Appends the triangles of `mesh` taken through its transform, exactly as
    /// [`Mesh::world_triangle`] gives them (so triangle `len() + i` afterwards equals
    /// `mesh.world_triangle(i)` bitwise), its vertices stored once. The mesh must be valid
    /// ([`Mesh::validate`]).
    pub fn extend_mesh(&mut self, mesh: &Mesh) {
        let base = u32::try_from(self.vertices.len()).expect("vertex count fits u32");
        self.vertices.extend(mesh.positions.iter().map(|&p| mesh.transform.transform_point3(p)));
        self.indices.extend(mesh.indices.iter().map(|t| t.map(|k| base + k)));
    }

    /// Bytes of the vertex and index arrays (their lengths: they are reserved exactly where it
    /// matters, [`Self::reserve`]).
    pub fn bytes(&self) -> usize {
        size_of_val(&self.vertices[..]) + size_of_val(&self.indices[..])
    }

    /// Number of stored vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }
}

impl From<Vec<[Vec3A; 3]>> for Triangles {
    fn from(tris: Vec<[Vec3A; 3]>) -> Self {
        tris.into_iter().collect()
    }
}

impl FromIterator<[Vec3A; 3]> for Triangles {
    fn from_iter<T: IntoIterator<Item = [Vec3A; 3]>>(iter: T) -> Self {
        let mut t = Triangles::new();
        t.extend(iter);
        t
    }
}

impl Extend<[Vec3A; 3]> for Triangles {
    fn extend<T: IntoIterator<Item = [Vec3A; 3]>>(&mut self, iter: T) {
        for t in iter {
            self.push(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Affine3A;

    #[test]
    fn a_mesh_is_stored_once_per_vertex_and_reads_back_as_its_world_triangles() {
        // A unit square of 4 vertices and 2 triangles, moved by (1, 2, 3).
        let mut m = Mesh::new("quad", 0);
        m.positions = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        m.indices = vec![[0, 1, 2], [0, 2, 3]];
        m.transform = Affine3A::from_translation(Vec3::new(1.0, 2.0, 3.0));
        let mut t = Triangles::new();
        t.push([Vec3A::ZERO, Vec3A::X, Vec3A::Y]);
        t.extend_mesh(&m);
        assert_eq!(t.len(), 3);
        assert_eq!(t.vertex_count(), 3 + 4);
        // 7 vertices × 12 bytes + 3 triangles × 12 bytes.
        assert_eq!(t.bytes(), 7 * 12 + 3 * 12);
        assert_eq!(t.at(0), [Vec3A::ZERO, Vec3A::X, Vec3A::Y]);
        assert_eq!(t.at(2), [Vec3A::new(1.0, 2.0, 3.0), Vec3A::new(2.0, 3.0, 3.0), Vec3A::new(1.0, 3.0, 3.0)]);
        for i in 0..2 {
            assert_eq!(t.at(1 + i), m.world_triangle(i));
        }
        assert_eq!(t.get(3), None);
        assert_eq!(t.iter().collect::<Vec<_>>(), (0..3).map(|i| t.at(i)).collect::<Vec<_>>());
    }

    #[test]
    fn stored_vertices_keep_their_bits() {
        // −0.0 and NaN survive the round trip through the 12-byte vertices unchanged.
        let tri = [Vec3A::new(-0.0, 1.0, 2.0), Vec3A::NAN, Vec3A::new(f32::MIN_POSITIVE, -0.0, 1e30)];
        let t = Triangles::from(vec![tri]);
        let bits = |v: [Vec3A; 3]| v.map(|p| p.to_array().map(f32::to_bits));
        assert_eq!(bits(t.at(0)), bits(tri));
    }
}
