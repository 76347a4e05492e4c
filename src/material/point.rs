//! What a material needs to know of a surface point.

use glam::{Vec2, Vec4};

/// The per-hit inputs of [`Material::evaluate`](super::Material::evaluate): both texture
/// coordinate sets, the interpolated vertex colour and the texture footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Texture coordinates of sets 0 and 1 (glTF `TEXCOORD_0`/`TEXCOORD_1`; OBJ has set 0), origin at
    /// the bottom left; zero where the mesh has no such set.
    pub uv: [Vec2; 2],
    /// Linear RGBA vertex colour (glTF `COLOR_0`, OBJ `v x y z r g b`); (1, 1, 1, 1) where the
    /// mesh has none.
    pub color: Vec4,
    /// The texture-independent level of detail of each uv set's footprint
    /// ([`ray_cone_lod`](crate::texture::ray_cone_lod)): a slot reads its texture at
    /// `lod[set] + texture.lod_bias()` plus its transform's scale
    /// ([`TextureSlot::sample`](super::TextureSlot::sample)). −∞ (no footprint) reads level 0.
    pub lod: [f32; 2],
}

impl SurfacePoint {
    /// A point at `uv` (both sets) without a vertex colour.
    pub fn at_uv(uv: Vec2) -> Self {
        SurfacePoint { uv: [uv; 2], color: Vec4::ONE, lod: [f32::NEG_INFINITY; 2] }
    }
}

impl Default for SurfacePoint {
    fn default() -> Self {
        SurfacePoint::at_uv(Vec2::ZERO)
    }
}
