//! What a material needs to know of a surface point.

use glam::{Vec2, Vec4};

/// The per-hit inputs of [`Material::evaluate`](super::Material::evaluate): both texture
/// coordinate sets and the interpolated vertex colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Texture coordinates of sets 0 and 1 (glTF `TEXCOORD_0`/`TEXCOORD_1`; OBJ has set 0), origin at
    /// the bottom left; zero where the mesh has no such set.
    pub uv: [Vec2; 2],
    /// Linear RGBA vertex colour (glTF `COLOR_0`, OBJ `v x y z r g b`); (1, 1, 1, 1) where the
    /// mesh has none.
    pub color: Vec4,
}

impl SurfacePoint {
    /// A point at `uv` (both sets) without a vertex colour.
    pub fn at_uv(uv: Vec2) -> Self {
        SurfacePoint { uv: [uv; 2], color: Vec4::ONE }
    }
}

impl Default for SurfacePoint {
    fn default() -> Self {
        SurfacePoint::at_uv(Vec2::ZERO)
    }
}
