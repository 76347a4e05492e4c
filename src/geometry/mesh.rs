//! Indexed triangle meshes.

use super::{triangle_defect, Bounds, TriangleDefect};
use glam::{Affine3A, Vec2, Vec3, Vec3A, Vec4};

/// An indexed triangle mesh with one material.
///
/// Attributes are per vertex; `normals`, `uvs`, `uvs1`, `colors` and `tangents` are either empty or
/// as long as `positions`. With normals the mesh is shaded smoothly (interpolated), without them flat.
/// `transform` takes the mesh to world space; [`Scene::prepare`](crate::Scene::prepare) applies it.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Name from the file (object/group or glTF mesh name), for summaries and errors.
    pub name: String,
    /// Vertex positions (object space).
    pub positions: Vec<Vec3>,
    /// Vertex normals (object space), or empty.
    pub normals: Vec<Vec3>,
    /// Texture coordinates of set 0 with the origin at the bottom left (OBJ's convention; glTF
    /// loaders flip v), or empty.
    pub uvs: Vec<Vec2>,
    /// Texture coordinates of set 1 (glTF `TEXCOORD_1`), as `uvs`, or empty.
    pub uvs1: Vec<Vec2>,
    /// Linear RGBA vertex colours (glTF `COLOR_0`, OBJ `v x y z r g b`), or empty.
    pub colors: Vec<Vec4>,
    /// Tangents `xyz` with handedness `w` (glTF's convention: bitangent = `w·(normal × tangent)`),
    /// or empty.
    pub tangents: Vec<Vec4>,
    /// True when the tangents were generated on load (MikkTSpace) rather than read from the file.
    pub tangents_generated: bool,
    /// Triangles as vertex indices.
    pub indices: Vec<[u32; 3]>,
    /// Index into [`Scene::materials`](crate::Scene::materials).
    pub material: u32,
    /// Object-to-world transform.
    pub transform: Affine3A,
}

/// Counts of a mesh's triangles that cannot be hit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshStats {
    /// Triangles with a NaN/Inf vertex.
    pub non_finite: usize,
    /// Triangles of zero area.
    pub zero_area: usize,
}

impl Mesh {
    /// An empty mesh with `material`, identity transform.
    pub fn new(name: impl Into<String>, material: u32) -> Self {
        Mesh {
            name: name.into(),
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            uvs1: Vec::new(),
            colors: Vec::new(),
            tangents: Vec::new(),
            tangents_generated: false,
            indices: Vec::new(),
            material,
            transform: Affine3A::IDENTITY,
        }
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    /// Appends a triangle with its own three vertices (no sharing).
    pub fn push_triangle(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let base = self.positions.len() as u32;
        self.positions.extend([a, b, c]);
        self.indices.push([base, base + 1, base + 2]);
    }

    /// Checks that attribute arrays have matching lengths and that every index is in range.
    /// Returns a description of the first problem.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        let lengths = [
            ("normals", self.normals.len()),
            ("uvs", self.uvs.len()),
            ("uvs of set 1", self.uvs1.len()),
            ("colours", self.colors.len()),
            ("tangents", self.tangents.len()),
        ];
        for (what, len) in lengths {
            if len != 0 && len != n {
                return Err(format!("mesh '{}': {len} {what} for {n} positions", self.name));
            }
        }
        if let Some((i, tri)) = self.indices.iter().enumerate().find(|(_, t)| t.iter().any(|&k| k as usize >= n)) {
            return Err(format!(
                "mesh '{}': triangle {i} has vertex index {:?} out of range (only {n} vertices)",
                self.name, tri
            ));
        }
        Ok(())
    }

    /// The world-space vertices of triangle `i` (transform applied).
    pub fn world_triangle(&self, i: usize) -> [Vec3A; 3] {
        let [a, b, c] = self.indices[i];
        let p = |k: u32| Vec3A::from(self.transform.transform_point3(self.positions[k as usize]));
        [p(a), p(b), p(c)]
    }

    /// Counts triangles that cannot be hit (in world space).
    pub fn defect_stats(&self) -> MeshStats {
        let mut s = MeshStats::default();
        for i in 0..self.indices.len() {
            match triangle_defect(&self.world_triangle(i)) {
                Some(TriangleDefect::NonFinite) => s.non_finite += 1,
                Some(TriangleDefect::ZeroArea) => s.zero_area += 1,
                None => {}
            }
        }
        s
    }

    /// World-space bounds of the finite vertices that triangles use.
    pub fn world_bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for tri in &self.indices {
            for &k in tri {
                let p = Vec3A::from(self.transform.transform_point3(self.positions[k as usize]));
                if p.is_finite() {
                    b.grow(p);
                }
            }
        }
        b
    }

    /// Takes the mesh to world space: positions, normals (by the inverse transpose) and tangents
    /// are transformed, and the transform becomes the identity. A transform that mirrors
    /// (negative determinant) also reverses the winding, so geometric normals keep facing out, and
    /// negates the tangents' handedness: the bitangent `M·b` of the mirrored frame is
    /// `−(n' × t')` for the transformed normal `n'` and tangent `t'`.
    pub fn bake_transform(&mut self) {
        if self.transform == Affine3A::IDENTITY {
            return;
        }
        let m = self.transform;
        let normal_matrix = m.matrix3.inverse().transpose();
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        for n in &mut self.normals {
            *n = Vec3::from(normal_matrix * Vec3A::from(*n)).normalize_or_zero();
        }
        let mirrors = m.matrix3.determinant() < 0.0;
        for t in &mut self.tangents {
            let v = Vec3::from(m.matrix3 * Vec3A::from(t.truncate())).normalize_or_zero();
            *t = v.extend(if mirrors { -t.w } else { t.w });
        }
        if mirrors {
            for tri in &mut self.indices {
                tri.swap(1, 2);
            }
            // Swapping vertices 1 and 2 swaps the barycentric roles too; attributes stay per vertex.
        }
        self.transform = Affine3A::IDENTITY;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_finds_bad_indices_and_lengths() {
        let mut m = Mesh::new("m", 0);
        m.push_triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
        assert!(m.validate().is_ok());
        m.indices.push([0, 1, 9]);
        assert!(m.validate().unwrap_err().contains("out of range"));
        m.indices.pop();
        m.normals.push(Vec3::Z);
        assert!(m.validate().unwrap_err().contains("normals"));
    }

    #[test]
    fn mirroring_transform_keeps_the_geometric_normal_outward() {
        let mut m = Mesh::new("m", 0);
        m.push_triangle(Vec3::ZERO, Vec3::X, Vec3::Y); // normal +Z
        m.normals = vec![Vec3::Z; 3];
        m.transform = Affine3A::from_scale(Vec3::new(1.0, 1.0, -1.0));
        m.bake_transform();
        let [a, b, c] = m.world_triangle(0);
        let ng = (b - a).cross(c - a);
        assert!(ng.z < 0.0, "winding follows the mirror: {ng}");
        assert_eq!(m.normals[0], -Vec3::Z);
    }

    #[test]
    fn mirroring_transform_negates_the_handedness() {
        // n = z, t = x, w = 1: b = w·(n × t) = y. Mirrored in z: n' = −z, t' = x, b' = M·b = y,
        // and n' × t' = −z × x = −y, so w' = −1 keeps b' = w'·(n' × t').
        let mut m = Mesh::new("m", 0);
        m.push_triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
        m.normals = vec![Vec3::Z; 3];
        m.tangents = vec![Vec4::new(1.0, 0.0, 0.0, 1.0); 3];
        m.transform = Affine3A::from_scale(Vec3::new(1.0, 1.0, -1.0));
        m.bake_transform();
        let (n, t) = (m.normals[0], m.tangents[0]);
        assert_eq!(t, Vec4::new(1.0, 0.0, 0.0, -1.0));
        assert_eq!(n.cross(t.truncate()) * t.w, Vec3::Y);
    }
}
