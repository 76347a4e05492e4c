//! Texture slots: which texture a material input reads, through which texture-coordinate set and
//! which transform, and which channel a scalar input takes.

use super::point::SurfacePoint;
use crate::texture::Texture;
use glam::{Affine2, Mat2, Vec2, Vec4};
use std::fmt;
use std::sync::Arc;

/// Where a transform's texture coordinates have their origin: glTF's at the top left
/// (KHR_texture_transform is defined there), MTL's at the bottom left (the renderer's own, in
/// which meshes store their uvs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UvOrigin {
    /// glTF 2.0 (§3.8.5: the origin is the top-left corner of the image).
    TopLeft,
    /// OBJ/MTL and the renderer.
    BottomLeft,
}

/// A texture-coordinate transform: `uv' = T·R·S·uv` (KHR_texture_transform, "Overview": offset,
/// then a rotation by `rotation` radians, counter-clockwise in the image, then a scale), in the
/// convention of `origin`. [`UvTransform::apply`] takes and returns the renderer's coordinates
/// (origin at the bottom left): for a glTF transform it flips `v` around it, `F·T·R·S·F` with
/// `F(u, v) = (u, 1 − v)`, because meshes store glTF uvs flipped on load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    offset: Vec2,
    rotation: f32,
    scale: Vec2,
    origin: UvOrigin,
    /// The whole map in the renderer's coordinates.
    matrix: Affine2,
    /// `½·log2 |det|` of the map's linear part: how many octaves the map enlarges a footprint
    /// (the geometric mean of its two axes' scales; rotation and the flips do not count).
    lod_offset: f32,
}

impl UvTransform {
    /// KHR_texture_transform's `offset`, `rotation` and `scale`, in glTF's coordinates.
    pub fn gltf(offset: Vec2, rotation: f32, scale: Vec2) -> Self {
        let (s, c) = rotation.sin_cos();
        // The extension's rotation matrix [[c, s], [−s, c]] (rows), i.e. columns (c, −s), (s, c).
        let trs = Affine2::from_mat2_translation(Mat2::from_cols(Vec2::new(c, -s), Vec2::new(s, c)), offset)
            * Affine2::from_scale(scale);
        let flip = Affine2::from_mat2_translation(Mat2::from_diagonal(Vec2::new(1.0, -1.0)), Vec2::new(0.0, 1.0));
        let matrix = flip * trs * flip;
        UvTransform { offset, rotation, scale, origin: UvOrigin::TopLeft, matrix, lod_offset: lod_offset(&matrix) }
    }

    /// MTL's `-o` (origin offset) and `-s` (scale) texture options: `uv' = uv·scale + offset`, in
    /// the renderer's coordinates (MTL spec, "Options for texture map statements").
    pub fn mtl(offset: Vec2, scale: Vec2) -> Self {
        let matrix = Affine2::from_scale_angle_translation(scale, 0.0, offset);
        UvTransform {
            offset,
            rotation: 0.0,
            scale,
            origin: UvOrigin::BottomLeft,
            matrix,
            lod_offset: lod_offset(&matrix),
        }
    }

    /// Maps texture coordinates of the renderer's convention (origin at the bottom left).
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        self.matrix.transform_point2(uv)
    }

    /// The octaves by which the map enlarges a texture footprint, `½·log2 |sx·sy|` (a map that
    /// scales uvs by `s` on both axes reads `s` times as many texels under the same footprint:
    /// `log2 s` levels coarser).
    #[inline]
    pub fn lod_offset(&self) -> f32 {
        self.lod_offset
    }

    /// The offset as the file gave it.
    pub fn offset(&self) -> Vec2 {
        self.offset
    }

    /// The rotation in radians as the file gave it.
    pub fn rotation(&self) -> f32 {
        self.rotation
    }

    /// The scale as the file gave it.
    pub fn scale(&self) -> Vec2 {
        self.scale
    }

    /// The convention the file's values are in.
    pub fn origin(&self) -> UvOrigin {
        self.origin
    }
}

/// `½·log2 |det|` of `m`'s linear part.
fn lod_offset(m: &Affine2) -> f32 {
    0.5 * m.matrix2.determinant().abs().log2()
}

impl fmt::Display for UvTransform {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (o, s) = (self.offset, self.scale);
        match self.origin {
            UvOrigin::TopLeft => write!(
                f,
                "KHR_texture_transform offset ({}, {}), rotation {} rad, scale ({}, {})",
                o.x, o.y, self.rotation, s.x, s.y
            ),
            UvOrigin::BottomLeft => write!(f, "-o {} {} -s {} {}", o.x, o.y, s.x, s.y),
        }
    }
}

/// One texture input of a material: the texture, the texture-coordinate set it reads (glTF
/// `texCoord`: 0 = `TEXCOORD_0`, 1 = `TEXCOORD_1`) and its own transform.
#[derive(Clone, Debug)]
pub struct TextureSlot {
    /// The texture (linear RGBA when sampled).
    pub texture: Arc<Texture>,
    /// 0 or 1.
    pub tex_coord: u8,
    /// KHR_texture_transform or MTL `-o`/`-s`, when the file gives one.
    pub transform: Option<UvTransform>,
}

impl TextureSlot {
    /// A slot reading uv set 0 without a transform.
    pub fn new(texture: Arc<Texture>) -> Self {
        TextureSlot { texture, tex_coord: 0, transform: None }
    }

    /// The texture coordinates this slot reads at `p` (its set, transformed).
    #[inline]
    pub fn uv(&self, p: &SurfacePoint) -> Vec2 {
        let uv = p.uv[(self.tex_coord & 1) as usize];
        match &self.transform {
            Some(t) => t.apply(uv),
            None => uv,
        }
    }

    /// The texture's linear RGBA at `p`: bilinear on level 0 where `p` has no footprint,
    /// else trilinear at the footprint's level of detail for this slot's uv set, texture size and
    /// transform (`p.lod[set] + texture.lod_bias() + transform.lod_offset()`, see
    /// [`crate::texture::ray_cone_lod`]).
    #[inline]
    pub fn sample(&self, p: &SurfacePoint) -> Vec4 {
        let lod = p.lod[(self.tex_coord & 1) as usize];
        if lod == f32::NEG_INFINITY {
            return self.texture.sample(self.uv(p));
        }
        let scale = self.transform.as_ref().map_or(0.0, UvTransform::lod_offset);
        self.texture.sample_lod(self.uv(p), lod + self.texture.lod_bias() + scale)
    }

    /// True when `other` reads the same texels (same texture, set and transform), so that one
    /// lookup serves both.
    pub fn same_lookup(&self, other: &TextureSlot) -> bool {
        Arc::ptr_eq(&self.texture, &other.texture)
            && self.tex_coord == other.tex_coord
            && self.transform == other.transform
    }
}

impl fmt::Display for TextureSlot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.texture;
        write!(f, "{} ({}×{}), texCoord {}", t.name, t.width, t.height, self.tex_coord)?;
        match &self.transform {
            Some(tr) => write!(f, ", {tr}"),
            None => f.write_str(", no transform"),
        }
    }
}

/// A channel of an RGBA texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Red.
    R,
    /// Green.
    G,
    /// Blue.
    B,
    /// Alpha.
    A,
}

impl Channel {
    /// The channel's value in `texel`.
    #[inline]
    pub fn of(self, texel: Vec4) -> f32 {
        match self {
            Channel::R => texel.x,
            Channel::G => texel.y,
            Channel::B => texel.z,
            Channel::A => texel.w,
        }
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Channel::R => "R",
            Channel::G => "G",
            Channel::B => "B",
            Channel::A => "A",
        })
    }
}

/// A scalar input read from one channel of a texture (glTF metallic from B, roughness from G,
/// occlusion and transmission from R; MTL `map_Pr`, `map_Pm`, `map_Ns`, `map_d`).
#[derive(Clone, Debug)]
pub struct ScalarMap {
    /// Where it is read.
    pub slot: TextureSlot,
    /// Which channel.
    pub channel: Channel,
}

impl ScalarMap {
    /// The channel's value at `p`.
    #[inline]
    pub fn sample(&self, p: &SurfacePoint) -> f32 {
        self.channel.of(self.slot.sample(p))
    }
}

impl fmt::Display for ScalarMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} of {}", self.channel, self.slot)
    }
}

/// A tangent-space normal map (glTF `normalTexture`, MTL `norm`/`bump` taken as one): RGB in
/// [0, 1] encodes the normal `2·rgb − 1` in the frame (tangent, bitangent, normal), OpenGL's
/// convention (+Y up in the image), whose x and y are multiplied by `scale` (glTF 2.0 §3.9.3,
/// `normalTexture.scale`; MTL `-bm`).
#[derive(Clone, Debug)]
pub struct NormalMap {
    /// Where it is read (a data texture: linear).
    pub slot: TextureSlot,
    /// The scale of x and y.
    pub scale: f32,
}

impl NormalMap {
    /// The scaled tangent-space normal at `p`, not normalized
    /// (`(2r − 1)·s, (2g − 1)·s, 2b − 1`).
    #[inline]
    pub fn sample(&self, p: &SurfacePoint) -> glam::Vec3A {
        let t = self.slot.sample(p);
        glam::Vec3A::new((2.0 * t.x - 1.0) * self.scale, (2.0 * t.y - 1.0) * self.scale, 2.0 * t.z - 1.0)
    }
}

/// An occlusion map (glTF `occlusionTexture`, R channel, with `strength`): the occlusion is
/// `1 + strength·(R − 1)` (glTF 2.0 §3.9.3). Kept for environment light; nothing in a
/// point-lit Whitted image uses it.
#[derive(Clone, Debug)]
pub struct OcclusionMap {
    /// Where it is read (a data texture: linear).
    pub slot: TextureSlot,
    /// `strength` in [0, 1].
    pub strength: f32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::Color;

    fn at(uv0: Vec2, uv1: Vec2) -> SurfacePoint {
        SurfacePoint { uv: [uv0, uv1], color: Vec4::ONE, ..SurfacePoint::default() }
    }

    #[test]
    fn gltf_transform_in_the_flipped_convention() {
        // glTF point (u, v) is stored as (u, 1 − v). KHR_texture_transform offset (0.5, 0.25),
        // rotation 90°, scale (2, 1): glTF (0.25, 0.5) → S (0.5, 0.5) → R (c·x + s·y, −s·x + c·y)
        // = (0.5, −0.5) → T (1.0, −0.25). Stored: in (0.25, 0.5), out (1.0, 1.25).
        let t = UvTransform::gltf(Vec2::new(0.5, 0.25), std::f32::consts::FRAC_PI_2, Vec2::new(2.0, 1.0));
        let p = t.apply(Vec2::new(0.25, 0.5));
        assert!((p - Vec2::new(1.0, 1.25)).length() < 1e-6, "{p}");
        // Offset only: glTF v + 0.25 is stored v − 0.25.
        let o = UvTransform::gltf(Vec2::new(0.1, 0.25), 0.0, Vec2::ONE);
        assert!((o.apply(Vec2::new(0.5, 0.5)) - Vec2::new(0.6, 0.25)).length() < 1e-6);
        let m = UvTransform::mtl(Vec2::new(0.5, 0.0), Vec2::new(2.0, 3.0));
        assert_eq!(m.apply(Vec2::ONE), Vec2::new(2.5, 3.0));
    }

    #[test]
    fn a_slot_reads_its_own_set_through_its_own_transform() {
        // 2×1 texture: left red, right green. Set 0 points at the left texel, set 1 at the right.
        let tex =
            Arc::new(Texture::new("t", 2, 1, vec![Color::new(1.0, 0.0, 0.0), Color::new(0.0, 1.0, 0.0)]).unwrap());
        let p = at(Vec2::new(0.25, 0.5), Vec2::new(0.75, 0.5));
        let slot0 = TextureSlot::new(tex.clone());
        let slot1 = TextureSlot { tex_coord: 1, ..slot0.clone() };
        assert_eq!(slot0.sample(&p), Vec4::new(1.0, 0.0, 0.0, 1.0));
        assert_eq!(slot1.sample(&p), Vec4::new(0.0, 1.0, 0.0, 1.0));
        // An offset of half the texture on set 0 reaches the right texel too.
        let shifted = TextureSlot { transform: Some(UvTransform::gltf(Vec2::new(0.5, 0.0), 0.0, Vec2::ONE)), ..slot0 };
        assert!((shifted.sample(&p) - Vec4::new(0.0, 1.0, 0.0, 1.0)).length() < 1e-6);
        assert!(!shifted.same_lookup(&slot1) && slot1.same_lookup(&slot1.clone()));
    }

    #[test]
    fn a_slot_reads_the_level_of_its_sets_footprint_and_its_transforms_scale() {
        // 4 × 4 ramp (lod_bias 2). Set 0's footprint lod −1 → level 1; set 1 without a footprint
        // → level 0; a transform scaling uvs by 2 (½·log2 4 = 1 octave) on set 0's lod −2 →
        // level 1 again, read at the transformed uv.
        let texels = (0..16).map(|i| Vec4::splat(i as f32 / 16.0)).collect();
        let tex = Arc::new(Texture::from_texels("t", 4, 4, crate::texture::Texels::Float(texels)).unwrap());
        let (uv0, uv1) = (Vec2::new(0.3, 0.6), Vec2::new(0.7, 0.2));
        let mut p = at(uv0, uv1);
        p.lod = [-1.0, f32::NEG_INFINITY];
        let slot0 = TextureSlot::new(tex.clone());
        let slot1 = TextureSlot { tex_coord: 1, ..slot0.clone() };
        assert_eq!(slot0.sample(&p), tex.sample_level(uv0, 1));
        assert_eq!(slot1.sample(&p), tex.sample(uv1));
        let scaled = UvTransform::mtl(Vec2::ZERO, Vec2::splat(2.0));
        assert_eq!(scaled.lod_offset(), 1.0);
        assert_eq!(UvTransform::gltf(Vec2::ONE, 0.7, Vec2::new(8.0, 0.5)).lod_offset(), 1.0, "√(8·0.5) = 2");
        p.lod[0] = -2.0;
        let s = TextureSlot { transform: Some(scaled), ..slot0 };
        assert_eq!(s.sample(&p), tex.sample_level(uv0 * 2.0, 1));
    }
}
