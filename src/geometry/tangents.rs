//! MikkTSpace tangents (Mikkelsen 2008, "Simulation of Wrinkled Surfaces Revisited") for meshes
//! that are normal-mapped but come without tangents: glTF 2.0 (§3.7.2.1, `TANGENT`) requires
//! that clients then generate them with MikkTSpace, the frame normal maps are baked in.
//!
//! MikkTSpace works on face corners: two corners of one vertex get different tangents where the
//! frame is discontinuous (a mirrored uv seam whose vertices are shared). Such vertices are split
//! here — one copy per distinct tangent, with the other attributes copied — so that each corner
//! keeps its own frame; triangles and their order do not change.

use super::Mesh;
use bevy_mikktspace::{Geometry, TangentSpace};
use glam::{Vec2, Vec3, Vec4};
use std::collections::HashMap;

/// What [`Mesh::generate_tangents`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TangentReport {
    /// Vertices split because their corners got different tangents.
    pub split_vertices: usize,
    /// Corners MikkTSpace gave no tangent (degenerate faces without neighbours): their tangent is
    /// zero, and a normal map does not bend the normal there.
    pub without_tangent: usize,
}

/// The mesh as MikkTSpace reads it, with a tangent slot per corner.
struct Corners<'a> {
    mesh: &'a Mesh,
    uvs: Vec<Vec2>,
    /// Faces MikkTSpace may read (finite data); the others report 0 corners and are skipped.
    usable: Vec<bool>,
    tangents: Vec<Option<[f32; 4]>>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, corner: usize) -> usize {
        self.mesh.indices[face][corner] as usize
    }
}

impl Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len()
    }

    fn num_vertices_of_face(&self, face: usize) -> usize {
        if self.usable[face] {
            3
        } else {
            0
        }
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)].to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)].to_array()
    }

    fn set_tangent(&mut self, tangent: Option<TangentSpace>, face: usize, vert: usize) {
        self.tangents[face * 3 + vert] = tangent.map(|t| t.tangent_encoded());
    }
}

impl Mesh {
    /// Generates MikkTSpace tangents (`w` = handedness) from the normals and the uv set `uv_set`
    /// (0 or 1), in the mesh's own space, replacing any tangents it has. The uvs are those stored
    /// (origin at the bottom left), so the bitangent `w·(n × t)` points towards +v, up in the
    /// image: +Y of an OpenGL-convention normal map, which glTF 2.0 (§3.9.3) prescribes.
    ///
    /// Errors (nothing is changed) when the mesh has no normals or no such uv set.
    pub fn generate_tangents(&mut self, uv_set: u8) -> Result<TangentReport, String> {
        self.generate_tangents_mapped(uv_set, &|uv| uv)
    }

    /// [`Mesh::generate_tangents`] from the uv set `uv_set` mapped by `map`: the coordinates the
    /// normal map is read at when its slot has a transform (KHR_texture_transform, MTL `-o`/`-s`),
    /// so that the frame follows the texture's axes (a rotated normal map rotates its frame).
    pub fn generate_tangents_mapped(
        &mut self,
        uv_set: u8,
        map: &dyn Fn(Vec2) -> Vec2,
    ) -> Result<TangentReport, String> {
        let uvs: Vec<Vec2> = if uv_set == 0 { &self.uvs } else { &self.uvs1 }.iter().map(|&uv| map(uv)).collect();
        if self.normals.is_empty() || uvs.is_empty() {
            return Err(format!(
                "mesh '{}': MikkTSpace tangents need normals and texture coordinates of set {uv_set}",
                self.name
            ));
        }
        let finite = |k: u32| {
            let k = k as usize;
            self.positions[k].is_finite() && self.normals[k].is_finite() && uvs[k].is_finite()
        };
        let usable = self.indices.iter().map(|t| t.iter().all(|&k| finite(k))).collect();
        let mut corners = Corners { mesh: self, uvs, usable, tangents: vec![None; self.indices.len() * 3] };
        // The crate's error type has no variants: generation cannot fail.
        let _ = bevy_mikktspace::generate_tangents(&mut corners);
        let tangents = corners.tangents;
        let mut report = TangentReport::default();
        let mut out = vec![Vec4::ZERO; self.positions.len()];
        let mut first: Vec<Option<Vec4>> = vec![None; self.positions.len()];
        // (vertex, tangent bits) → the vertex that carries that tangent.
        let mut copies: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
        for (face, tri) in self.indices.clone().iter().enumerate() {
            for (corner, &k) in tri.iter().enumerate() {
                let t = match tangents[face * 3 + corner] {
                    Some(t) => Vec4::from_array(t),
                    None => {
                        report.without_tangent += self.usable_corner(face) as usize;
                        Vec4::ZERO
                    }
                };
                let v = k as usize;
                match first[v] {
                    None => {
                        first[v] = Some(t);
                        out[v] = t;
                    }
                    Some(f) if f.to_array().map(f32::to_bits) == t.to_array().map(f32::to_bits) => {}
                    Some(_) => {
                        let key = (k, t.to_array().map(f32::to_bits));
                        let copy = *copies.entry(key).or_insert_with(|| {
                            report.split_vertices += 1;
                            let c = self.copy_vertex(v);
                            out.push(t);
                            c
                        });
                        self.indices[face][corner] = copy;
                    }
                }
            }
        }
        self.tangents = out;
        Ok(report)
    }

    fn usable_corner(&self, face: usize) -> bool {
        self.indices[face].iter().all(|&k| self.positions[k as usize].is_finite())
    }

    /// Appends a copy of vertex `v` (every attribute but the tangent) and returns its index.
    fn copy_vertex(&mut self, v: usize) -> u32 {
        fn dup<T: Copy>(a: &mut Vec<T>, v: usize) {
            if !a.is_empty() {
                a.push(a[v]);
            }
        }
        let n = self.positions.len() as u32;
        self.positions.push(self.positions[v]);
        dup(&mut self.normals, v);
        dup(&mut self.uvs, v);
        dup(&mut self.uvs1, v);
        dup(&mut self.colors, v);
        n
    }
}

/// The normal map's frame at a point on a triangle, as glTF 2.0 (§3.7.2.1) defines it: the
/// interpolated tangent made orthogonal to the interpolated normal `n` (Gram–Schmidt), and the
/// bitangent `w·(n × t)`. `None` where the tangent vanishes or is parallel to `n`.
pub fn tangent_frame(n: Vec3, tangent: Vec4) -> Option<(Vec3, Vec3)> {
    let t = (tangent.truncate() - n * n.dot(tangent.truncate())).normalize_or_zero();
    if t == Vec3::ZERO || !t.is_finite() {
        return None;
    }
    let w = if tangent.w < 0.0 { -1.0 } else { 1.0 };
    Some((t, n.cross(t) * w))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The quad (0,0)–(1,1) in the z = 0 plane, normals +z, uvs `uv` at its corners
    /// (0,0), (1,0), (1,1), (0,1).
    fn quad(uv: [Vec2; 4]) -> Mesh {
        let mut m = Mesh::new("quad", 0);
        m.positions = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        m.normals = vec![Vec3::Z; 4];
        m.uvs = uv.to_vec();
        m.indices = vec![[0, 1, 2], [0, 2, 3]];
        m
    }

    fn assert_frame(m: &Mesh, t: Vec3, w: f32) {
        for (k, tan) in m.tangents.iter().enumerate() {
            assert!((tan.truncate() - t).length() < 1e-6 && tan.w == w, "vertex {k}: {tan}");
        }
    }

    #[test]
    fn uvs_along_xy_give_t_x_b_y_and_w_1() {
        // u grows along +x, v along +y: ∂p/∂u = +x, ∂p/∂v = +y = n × t, so w = +1.
        let mut m = quad([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        let r = m.generate_tangents(0).unwrap();
        assert_eq!(r, TangentReport::default());
        assert_frame(&m, Vec3::X, 1.0);
        let (t, b) = tangent_frame(Vec3::Z, m.tangents[0]).unwrap();
        assert_eq!((t, b), (Vec3::X, Vec3::Y));
    }

    #[test]
    fn mirrored_uvs_give_w_minus_1() {
        // u mirrored (grows along −x), v along +y: ∂p/∂u = −x, ∂p/∂v = +y = −(n × t), so w = −1 and
        // the bitangent is still +y.
        let mut m = quad([Vec2::X, Vec2::ZERO, Vec2::Y, Vec2::ONE]);
        m.generate_tangents(0).unwrap();
        assert_frame(&m, -Vec3::X, -1.0);
        let (t, b) = tangent_frame(Vec3::Z, m.tangents[0]).unwrap();
        assert_eq!((t, b), (-Vec3::X, Vec3::Y));
    }

    #[test]
    fn mapped_uvs_turn_the_frame_with_them() {
        // (u, v) → (v, −u): u' grows along +y and v' along −x, so t = +y and the bitangent
        // n × t = z × y = −x, w = +1.
        let mut m = quad([Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        m.generate_tangents_mapped(0, &|uv| Vec2::new(uv.y, -uv.x)).unwrap();
        assert_frame(&m, Vec3::Y, 1.0);
        assert_eq!(m.uvs, vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y], "the stored uvs are kept");
    }

    #[test]
    fn uv_set_1_and_missing_inputs() {
        let mut m = quad([Vec2::ZERO; 4]);
        m.uvs1 = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        m.generate_tangents(1).unwrap();
        assert_frame(&m, Vec3::X, 1.0);
        m.normals.clear();
        assert!(m.generate_tangents(0).unwrap_err().contains("need normals"));
        let mut bare = quad([Vec2::ZERO; 4]);
        bare.uvs.clear();
        assert!(bare.generate_tangents(0).is_err() && bare.tangents.is_empty());
    }

    #[test]
    fn a_shared_vertex_on_a_mirror_seam_is_split() {
        // Two quads side by side sharing the edge x = 1 (vertices 1 and 2), the right one with
        // u mirrored about the seam — as a mirrored model shares its seam vertices. The left
        // quad's frame is t = +x, w = 1, the right one's t = −x, w = −1: the seam vertices need
        // both, so each is split once and the triangles keep their order.
        let mut m = Mesh::new("seam", 0);
        m.positions = vec![
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
        ];
        m.normals = vec![Vec3::Z; 6];
        m.uvs = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y, Vec2::ZERO, Vec2::Y];
        m.indices = vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]];
        let r = m.generate_tangents(0).unwrap();
        assert_eq!(r.split_vertices, 2, "{r:?}");
        assert_eq!(m.positions.len(), 8);
        m.validate().unwrap();
        for (face, want) in [(0, 1.0), (1, 1.0), (2, -1.0), (3, -1.0)] {
            for &k in &m.indices[face] {
                let t = m.tangents[k as usize];
                assert_eq!(t.w, want, "face {face}, vertex {k}: {t}");
                assert!((t.truncate() - Vec3::X * want).length() < 1e-5, "face {face}: {t}");
            }
        }
    }
}
