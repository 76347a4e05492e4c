//! Image textures: RGBA texels in linear space, wrapped per axis, sampled bilinearly on one level
//! or trilinearly between the levels of a mip pyramid.
//!
//! Texels are stored as the image held them — 8-bit sRGB-encoded colour, 8-bit linear data, or
//! float — and decoded when read (8-bit through a 256-entry table), so a 4K colour texture costs
//! 4 bytes a texel, not 16. Colour textures with integer texels are sRGB-encoded by convention
//! (glTF 2.0 §3.9.2; MTL files carry no colour space and every exporter writes sRGB), so their RGB
//! is decoded with the IEC 61966-2-1 curve; alpha is always linear. Data textures (glTF
//! metallicRoughness, occlusion, normal maps) are read as stored.
//!
//! # Mip maps
//!
//! Every texture carries its mip pyramid (Williams 1983, "Pyramidal Parametrics"), built once
//! when the texture is made ([`Texture::from_texels`], so at load). Level `l + 1` is level `l`
//! box-filtered in linear space — colour decoded, averaged, re-encoded into the texture's own
//! storage, so the levels of an sRGB texture stay sRGB-encoded bytes and those of a data texture
//! linear bytes; alpha is averaged as the linear quantity it is. A box of 2 × 2 texels while a
//! side is even; a side of odd length `n = 2m + 1` shrinks to `m` with the polyphase box filter
//! of Guthe and Heckbert (NVIDIA TR-01838-001, 2005, "Non-Power-of-Two Mipmap Creation"): texel
//! `i` of the new level covers exactly `n / m` texels of the old one, so it averages texels
//! `2i, 2i + 1, 2i + 2` with weights `(m − i) / n, m / n, (i + 1) / n`. Sizes therefore halve
//! rounding down, as in OpenGL and Vulkan (`max(1, ⌊w / 2^l⌋)`), down to 1 × 1; every old texel
//! contributes exactly its area, so each level keeps the mean of the one above, and the 1 × 1
//! level is the texture's mean (up to rounding, and the 8-bit re-encoding of each level).
//! Each level is filtered from the level above as stored, as GPU drivers generate mip maps:
//! nothing larger than the level itself is held while it is built. Filtering never reaches
//! across the image's border, so the levels do not depend on the wrap modes (which may change
//! after the texture is made).
//!
//! Memory: the levels below 0 add `1/4 + 1/16 + … < 1/3` of level 0 for a square texture, so the
//! whole pyramid is at most 4/3 of level 0 (less when odd sides round down); a non-square
//! texture adds the tail of levels one texel thick once its short side is 1, fewer than
//! `2·max(w, h) / min(w, h)` texels, which matters only for strips (a `w × 1` strip costs `2w`).
//! [`Texture::memory_bytes`] counts it.

use crate::color::Color;
use glam::{Vec2, Vec4};
use rayon::prelude::*;
use std::sync::OnceLock;

/// How texture coordinates outside [0, 1] are folded back (glTF sampler wrap modes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum WrapMode {
    /// Tile.
    #[default]
    Repeat,
    /// Tile, mirroring every other copy.
    MirroredRepeat,
    /// Clamp to the edge texel.
    ClampToEdge,
}

impl WrapMode {
    /// Folds texel index `i` into `0..n`.
    #[inline]
    fn apply(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        match self {
            WrapMode::Repeat => i.rem_euclid(n) as usize,
            WrapMode::ClampToEdge => i.clamp(0, n - 1) as usize,
            WrapMode::MirroredRepeat => {
                let p = i.rem_euclid(2 * n);
                (if p < n { p } else { 2 * n - 1 - p }) as usize
            }
        }
    }
}

/// How surfaces read their textures (`--texture-filter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum TextureFilter {
    /// Bilinear on level 0 whatever the distance ([`Texture::sample`]).
    Bilinear,
    /// Trilinear between mip levels, the level from the ray cone's footprint
    /// ([`Texture::sample_lod`], [`ray_cone_lod`]).
    #[default]
    Trilinear,
}

impl TextureFilter {
    /// The name `--texture-filter` takes.
    pub fn name(self) -> &'static str {
        match self {
            TextureFilter::Bilinear => "bilinear",
            TextureFilter::Trilinear => "trilinear",
        }
    }
}

impl std::fmt::Display for TextureFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for TextureFilter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "bilinear" => Ok(TextureFilter::Bilinear),
            "trilinear" => Ok(TextureFilter::Trilinear),
            _ => Err(format!("unknown texture filter '{s}' (expected bilinear or trilinear)")),
        }
    }
}

/// How a texture's texels are stored.
#[derive(Clone, Debug, PartialEq)]
pub enum Texels {
    /// 8-bit RGBA, RGB sRGB-encoded (colour textures from 8-bit images).
    Srgb8(Vec<[u8; 4]>),
    /// 8-bit RGBA, all channels linear (data textures from 8-bit images).
    Linear8(Vec<[u8; 4]>),
    /// Linear float RGBA (float images, 16-bit images after decoding).
    Float(Vec<Vec4>),
}

impl Texels {
    fn len(&self) -> usize {
        match self {
            Texels::Srgb8(t) | Texels::Linear8(t) => t.len(),
            Texels::Float(t) => t.len(),
        }
    }

    /// Bytes held.
    fn bytes(&self) -> usize {
        match self {
            Texels::Srgb8(t) | Texels::Linear8(t) => std::mem::size_of_val(t.as_slice()),
            Texels::Float(t) => std::mem::size_of_val(t.as_slice()),
        }
    }

    /// Texel `i`, linear RGBA.
    #[inline(always)]
    fn decode(&self, i: usize) -> Vec4 {
        match self {
            Texels::Srgb8(t) => {
                let (srgb, linear) = tables();
                let p = t[i];
                Vec4::new(srgb[p[0] as usize], srgb[p[1] as usize], srgb[p[2] as usize], linear[p[3] as usize])
            }
            Texels::Linear8(t) => {
                let (_, linear) = tables();
                let p = t[i];
                Vec4::new(linear[p[0] as usize], linear[p[1] as usize], linear[p[2] as usize], linear[p[3] as usize])
            }
            Texels::Float(t) => t[i],
        }
    }
}

/// The sRGB decoding table of 8-bit values, and the identity one (`i / 255`).
fn tables() -> &'static ([f32; 256], [f32; 256]) {
    static TABLES: OnceLock<([f32; 256], [f32; 256])> = OnceLock::new();
    TABLES.get_or_init(|| {
        let linear: [f32; 256] = std::array::from_fn(|i| i as f32 / 255.0);
        (linear.map(srgb_to_linear), linear)
    })
}

/// One level of the pyramid below level 0.
#[derive(Clone, Debug)]
struct Level {
    width: usize,
    height: usize,
    texels: Texels,
}

/// A level, 0 or below, as the samplers and the filter read it.
#[derive(Clone, Copy)]
struct LevelRef<'a> {
    width: usize,
    height: usize,
    texels: &'a Texels,
}

impl LevelRef<'_> {
    #[inline(always)]
    fn texel(self, x: usize, y: usize) -> Vec4 {
        self.texels.decode(y * self.width + x)
    }

    /// Bilinear sample at a finite `uv` (texel centres at half-integers), wrapping per axis.
    #[inline(always)]
    fn bilinear(self, wrap_u: WrapMode, wrap_v: WrapMode, uv: Vec2) -> Vec4 {
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        // Saturating casts and adds: coordinates too large for i64 stay at the far edge.
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (xa, xb) = (wrap_u.apply(x0, self.width), wrap_u.apply(x0.saturating_add(1), self.width));
        let (ya, yb) = (wrap_v.apply(y0, self.height), wrap_v.apply(y0.saturating_add(1), self.height));
        let top = lerp(self.texel(xa, ya), self.texel(xb, ya), fx);
        let bottom = lerp(self.texel(xa, yb), self.texel(xb, yb), fx);
        lerp(top, bottom, fy)
    }

    /// `acc[x] += weight · texel(x, y)` along row `y` (the storage matched once per row).
    fn accumulate_row(self, y: usize, weight: f32, acc: &mut [Vec4]) {
        let row = y * self.width..(y + 1) * self.width;
        match self.texels {
            Texels::Srgb8(t) => {
                let (srgb, linear) = tables();
                for (a, p) in acc.iter_mut().zip(&t[row]) {
                    let v =
                        Vec4::new(srgb[p[0] as usize], srgb[p[1] as usize], srgb[p[2] as usize], linear[p[3] as usize]);
                    *a += v * weight;
                }
            }
            Texels::Linear8(t) => {
                let (_, linear) = tables();
                for (a, p) in acc.iter_mut().zip(&t[row]) {
                    let v = Vec4::from_array(p.map(|c| linear[c as usize]));
                    *a += v * weight;
                }
            }
            Texels::Float(t) => {
                for (a, v) in acc.iter_mut().zip(&t[row]) {
                    *a += *v * weight;
                }
            }
        }
    }
}

/// A linear-RGBA texture with its mip pyramid. Row 0 is the top of the image; `v = 0` is the
/// bottom (OBJ's convention: glTF loaders flip `v` when they read it).
#[derive(Clone, Debug)]
pub struct Texture {
    /// Where it came from (file name or glTF image index), for summaries.
    pub name: String,
    /// Width in texels (> 0).
    pub width: usize,
    /// Height in texels (> 0).
    pub height: usize,
    /// Texels, row-major from the top row.
    texels: Texels,
    /// Levels 1, 2, … of the pyramid, each half the size of the one above (rounding down), the
    /// last 1 × 1; empty for a 1 × 1 texture.
    mips: Vec<Level>,
    /// `½·log2(width·height)` ([`Self::lod_bias`]).
    lod_bias: f32,
    /// Wrap mode along u.
    pub wrap_u: WrapMode,
    /// Wrap mode along v.
    pub wrap_v: WrapMode,
}

impl Texture {
    /// A texture of `width × height` texels, with its mip pyramid; `None` when the size does not
    /// match or is zero.
    pub fn from_texels(name: impl Into<String>, width: usize, height: usize, texels: Texels) -> Option<Self> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return None;
        }
        let mips = build_pyramid(LevelRef { width, height, texels: &texels });
        let lod_bias = 0.5 * (width as f64 * height as f64).log2() as f32;
        let (wrap_u, wrap_v) = (WrapMode::Repeat, WrapMode::Repeat);
        Some(Texture { name: name.into(), width, height, texels, mips, lod_bias, wrap_u, wrap_v })
    }

    /// An opaque texture from linear RGB colours (alpha 1).
    pub fn new(name: impl Into<String>, width: usize, height: usize, texels: Vec<Color>) -> Option<Self> {
        let texels = texels.into_iter().map(|c| Vec4::new(c.r, c.g, c.b, 1.0)).collect();
        Texture::from_texels(name, width, height, Texels::Float(texels))
    }

    /// How the texels of level 0 are stored (the levels below are stored alike).
    pub fn texels(&self) -> &Texels {
        &self.texels
    }

    #[inline(always)]
    fn level(&self, level: usize) -> LevelRef<'_> {
        match level.checked_sub(1) {
            None => LevelRef { width: self.width, height: self.height, texels: &self.texels },
            Some(i) => {
                let l = &self.mips[i];
                LevelRef { width: l.width, height: l.height, texels: &l.texels }
            }
        }
    }

    /// The texel at `(x, y)` (0 ≤ x < width, 0 ≤ y < height), linear RGBA.
    #[inline]
    pub fn texel(&self, x: usize, y: usize) -> Vec4 {
        self.texels.decode(y * self.width + x)
    }

    /// Bilinear sample at `uv` (texel centres at half-integers), wrapping per the wrap modes,
    /// linear RGBA. Non-finite coordinates give transparent black.
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Vec4 {
        if !uv.is_finite() {
            return Vec4::ZERO;
        }
        self.level(0).bilinear(self.wrap_u, self.wrap_v, uv)
    }

    /// Trilinear sample at `uv` and level of detail `lod` (Williams 1983): bilinear on levels
    /// `⌊lod⌋` and `⌊lod⌋ + 1`, blended by the fraction of `lod`. `lod` ≤ 0 (and NaN) is level 0,
    /// bit for bit [`Self::sample`]; `lod` beyond the last level is the last level (the mean).
    /// `lod` is in octaves of level 0's texels: a footprint of `2^lod` texels of level 0 reads
    /// level `lod`. For a ray hit, `lod = self.lod_bias() + ray_cone_lod(…)` (see
    /// [`ray_cone_lod`]). Non-finite coordinates give transparent black.
    #[inline]
    pub fn sample_lod(&self, uv: Vec2, lod: f32) -> Vec4 {
        if !uv.is_finite() {
            return Vec4::ZERO;
        }
        // Written so that NaN takes the level-0 branch.
        if !(lod > 0.0) || self.mips.is_empty() {
            return self.level(0).bilinear(self.wrap_u, self.wrap_v, uv);
        }
        let lod = lod.min(self.mips.len() as f32);
        let l0 = lod.floor();
        let f = lod - l0;
        let l0 = l0 as usize;
        let a = self.level(l0).bilinear(self.wrap_u, self.wrap_v, uv);
        if f == 0.0 {
            return a;
        }
        let b = self.level(l0 + 1).bilinear(self.wrap_u, self.wrap_v, uv);
        lerp(a, b, f)
    }

    /// The RGB of [`Self::sample`]; non-finite coordinates give black.
    #[inline]
    pub fn sample_rgb(&self, uv: Vec2) -> Color {
        let s = self.sample(uv);
        Color::new(s.x, s.y, s.z)
    }

    /// The level-of-detail offset of this texture in the ray-cone formula (Akenine-Möller et al.
    /// 2019, §20.3.4): `½·log2(width·height)`, the octaves from one uv unit to one
    /// texel (the geometric mean of the two axes for a non-square texture). Add
    /// [`ray_cone_lod`] to get the `lod` of [`Self::sample_lod`].
    #[inline]
    pub fn lod_bias(&self) -> f32 {
        self.lod_bias
    }

    /// The number of levels, level 0 included: `⌊log2 max(width, height)⌋ + 1`.
    pub fn mip_levels(&self) -> usize {
        self.mips.len() + 1
    }

    /// The size of `level` (`None` past the last).
    pub fn level_size(&self, level: usize) -> Option<(usize, usize)> {
        (level < self.mip_levels()).then(|| {
            let l = self.level(level);
            (l.width, l.height)
        })
    }

    /// Texel `(x, y)` of `level` (within [`Self::level_size`]), linear RGBA.
    pub fn level_texel(&self, level: usize, x: usize, y: usize) -> Vec4 {
        self.level(level).texel(x, y)
    }

    /// Bilinear sample of one `level` (clamped to the last) at `uv`, wrapping per the wrap modes
    /// on that level's size; non-finite coordinates give transparent black. Level 0 is
    /// [`Self::sample`].
    pub fn sample_level(&self, uv: Vec2, level: usize) -> Vec4 {
        if !uv.is_finite() {
            return Vec4::ZERO;
        }
        self.level(level.min(self.mips.len())).bilinear(self.wrap_u, self.wrap_v, uv)
    }

    /// Bytes held by the texels of level 0 alone.
    pub fn level0_bytes(&self) -> usize {
        self.texels.bytes()
    }

    /// Bytes held by the texels of every level.
    pub fn memory_bytes(&self) -> usize {
        self.texels.bytes() + self.mips.iter().map(|l| l.texels.bytes()).sum::<usize>()
    }

    /// The mean texel, linear RGBA.
    pub fn mean(&self) -> Vec4 {
        let mut sum = [0f64; 4];
        for y in 0..self.height {
            for x in 0..self.width {
                let t = self.texel(x, y);
                for (s, v) in sum.iter_mut().zip(t.to_array()) {
                    *s += v as f64;
                }
            }
        }
        let n = (self.width * self.height) as f64;
        Vec4::from_array(sum.map(|s| (s / n) as f32))
    }
}

/// The texture-independent part of a ray cone's texture level of detail at a triangle hit
/// (Akenine-Möller, Nilsson, Andersson, Barré-Brisebois, Toth, Karras 2019, "Texture Level of
/// Detail Strategies for Real-Time Ray Tracing", Ray Tracing Gems ch. 20, §20.3.4
/// with the texture's term split off):
///
/// ```text
/// ray_cone_lod = ½·log2(A_uv / A_world) + log2 W − log2 |cos θ|
/// lod          = texture.lod_bias() + ray_cone_lod        (lod_bias = ½·log2(w·h))
/// ```
///
/// - `cone_width_at_hit` `W`: the cone's width where it meets the surface, in world units
///   ([`crate::ray::RayCone`]).
/// - `uv_per_world_area` `A_uv / A_world`: the hit triangle's area in uv space (uvs in [0, 1]
///   spanning the texture once) over its area in world space, a per-triangle constant.
/// - `cos_incidence` `cos θ`: the cosine between the ray direction and the surface normal (sign
///   ignored).
///
/// Derivation. The cone meets the surface in an ellipse whose long axis is `W / |cos θ|`; the
/// chapter takes that length (the blurrier, alias-free choice) as the footprint's size. The
/// triangle maps `A_world` of surface onto `A_uv · w · h` texels, so a world length `s` spans
/// `s · √(w·h·A_uv / A_world)` texels if the mapping scales alike in every direction. The
/// footprint then covers `F = √(w·h·A_uv / A_world) · W / |cos θ|` texels of level 0, and
/// level `log2 F` has texels of that size: `log2 F` is the formula above, whose only
/// texture-dependent term is `½·log2(w·h)`. It is evaluated as one logarithm,
/// `log2(W·√(A_uv / A_world) / |cos θ|)`.
///
/// Degenerate inputs give the levels one would want: a zero cone width (no cone: bilinear
/// filtering) or a uv mapping of zero area gives −∞ (level 0); grazing incidence gives +∞ (the
/// last level); NaN (0/0) gives NaN, which [`Texture::sample_lod`] reads as level 0.
#[inline]
pub fn ray_cone_lod(cone_width_at_hit: f32, uv_per_world_area: f32, cos_incidence: f32) -> f32 {
    (cone_width_at_hit.abs() * uv_per_world_area.abs().sqrt() / cos_incidence.abs()).log2()
}

/// Texels of a level below which it is filtered on the calling thread: a 256 × 256 level takes
/// well under a millisecond, less than sending it to the pool is worth.
const PARALLEL_TEXELS: usize = 1 << 16;

/// Levels 1, 2, … of the pyramid under `level0`, down to 1 × 1.
fn build_pyramid(level0: LevelRef) -> Vec<Level> {
    let mut mips: Vec<Level> = Vec::new();
    loop {
        let src = mips.last().map_or(level0, |l| LevelRef { width: l.width, height: l.height, texels: &l.texels });
        if src.width == 1 && src.height == 1 {
            return mips;
        }
        let next = downsample(src);
        mips.push(next);
    }
}

/// The source texels and weights of one texel of the next level along an axis: the box filter
/// of the module doc (2 taps for an even side, Guthe and Heckbert's 3 for an odd one, 1 for a
/// side that is already 1).
#[derive(Clone, Copy)]
struct Taps {
    first: usize,
    weights: [f32; 3],
    count: usize,
}

impl Taps {
    /// Texel `i` of the level below an axis of `n` texels.
    fn new(n: usize, i: usize) -> Taps {
        if n == 1 {
            Taps { first: 0, weights: [1.0, 0.0, 0.0], count: 1 }
        } else if n % 2 == 0 {
            Taps { first: 2 * i, weights: [0.5, 0.5, 0.0], count: 2 }
        } else {
            let (m, nf) = ((n / 2) as f32, n as f32);
            let i_f = i as f32;
            Taps { first: 2 * i, weights: [(m - i_f) / nf, m / nf, (i_f + 1.0) / nf], count: 3 }
        }
    }

    fn iter(self) -> impl Iterator<Item = (usize, f32)> {
        (0..self.count).map(move |k| (self.first + k, self.weights[k]))
    }
}

/// The next level of `src`, stored as `src` is.
fn downsample(src: LevelRef) -> Level {
    let (width, height) = ((src.width / 2).max(1), (src.height / 2).max(1));
    let texels = match src.texels {
        Texels::Srgb8(_) => {
            let enc = srgb_encoder();
            Texels::Srgb8(filter(src, width, height, |v| {
                [enc.encode(v.x), enc.encode(v.y), enc.encode(v.z), unorm8(v.w)]
            }))
        }
        Texels::Linear8(_) => Texels::Linear8(filter(src, width, height, |v| v.to_array().map(unorm8))),
        Texels::Float(_) => Texels::Float(filter(src, width, height, |v| v)),
    };
    Level { width, height, texels }
}

/// The `width × height` level below `src`, box-filtered in linear RGBA (vertically into a row
/// of sums, then horizontally) and stored by `encode`; rows in parallel when the level is large.
fn filter<T: Copy + Send>(src: LevelRef, width: usize, height: usize, encode: impl Fn(Vec4) -> T + Sync) -> Vec<T> {
    let x_taps: Vec<Taps> = (0..width).map(|x| Taps::new(src.width, x)).collect();
    let row = |y: usize, acc: &mut Vec<Vec4>, out: &mut [T]| {
        acc.clear();
        acc.resize(src.width, Vec4::ZERO);
        for (sy, wy) in Taps::new(src.height, y).iter() {
            src.accumulate_row(sy, wy, acc);
        }
        for (o, taps) in out.iter_mut().zip(&x_taps) {
            let mut v = Vec4::ZERO;
            for (sx, wx) in taps.iter() {
                v += acc[sx] * wx;
            }
            *o = encode(v);
        }
    };
    let mut out = vec![encode(Vec4::ZERO); width * height];
    if width * height >= PARALLEL_TEXELS {
        out.par_chunks_mut(width).enumerate().for_each_init(Vec::new, |acc, (y, o)| row(y, acc, o));
    } else {
        let mut acc = Vec::new();
        for (y, o) in out.chunks_mut(width).enumerate() {
            row(y, &mut acc, o);
        }
    }
    out
}

/// A linear value in [0, 1] (clamped; NaN → 0) as the nearest 8-bit code.
#[inline]
fn unorm8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    (v * 255.0 + 0.5) as u8
}

/// Linear → 8-bit sRGB code by table, for re-encoding the levels of an sRGB texture: the code
/// whose encoded value is nearest to the exact encoding (IEC 61966-2-1), found by comparing the
/// linear value with the decoded midpoints between codes. A bucket table over [0, 1] gives the
/// first candidate and at most one step finds the code, where [`linear_to_srgb`] would cost a
/// `powf` a channel.
struct SrgbEncoder {
    /// `up[k]`: the linear value from which code `k + 1` is nearer than `k` (∞ for 255).
    up: [f32; 256],
    /// The code of the start of each bucket of [0, 1].
    start: [u8; SRGB_BUCKETS],
}

/// Buckets of the encoder's first guess: as fine as the steepest part of the curve (slope 12.92
/// at 0), so a bucket holds at most one step between codes.
const SRGB_BUCKETS: usize = 4096;

impl SrgbEncoder {
    fn new() -> Self {
        let up: [f32; 256] =
            std::array::from_fn(|k| if k == 255 { f32::INFINITY } else { srgb_to_linear((k as f32 + 0.5) / 255.0) });
        let code = |v: f32| up.iter().position(|&u| v < u).unwrap_or(255) as u8;
        let start = std::array::from_fn(|b| code(b as f32 / SRGB_BUCKETS as f32));
        SrgbEncoder { up, start }
    }

    #[inline]
    fn encode(&self, v: f32) -> u8 {
        let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        let mut k = self.start[((v * SRGB_BUCKETS as f32) as usize).min(SRGB_BUCKETS - 1)] as usize;
        while v >= self.up[k] {
            k += 1;
        }
        k as u8
    }
}

fn srgb_encoder() -> &'static SrgbEncoder {
    static ENCODER: OnceLock<SrgbEncoder> = OnceLock::new();
    ENCODER.get_or_init(SrgbEncoder::new)
}

/// `a·(1 − t) + b·t` per channel (the blend [`Color::lerp`] makes, so RGB samples are those of a
/// colour-only texture bit for bit).
#[inline(always)]
fn lerp(a: Vec4, b: Vec4, t: f32) -> Vec4 {
    a * (1.0 - t) + b * t
}

/// The sRGB transfer function inverted: an 8-bit-style encoded value in [0, 1] to linear
/// (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear to sRGB-encoded in [0, 1] (clamped), IEC 61966-2-1.
#[inline]
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    if c <= 0.0031308 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Texture {
        // 2x2: top row red, green; bottom row blue, white.
        let t = vec![Color::new(1.0, 0.0, 0.0), Color::new(0.0, 1.0, 0.0), Color::new(0.0, 0.0, 1.0), Color::WHITE];
        Texture::new("c", 2, 2, t).unwrap()
    }

    #[test]
    fn texel_centres_and_v_up() {
        let t = checker();
        assert_eq!(t.sample_rgb(Vec2::new(0.25, 0.75)), Color::new(1.0, 0.0, 0.0), "top-left is red");
        assert_eq!(t.sample_rgb(Vec2::new(0.25, 0.25)), Color::new(0.0, 0.0, 1.0), "bottom-left is blue");
        assert_eq!(t.sample_rgb(Vec2::new(0.5, 0.75)), Color::new(0.5, 0.5, 0.0), "halfway blends");
        assert_eq!(t.sample(Vec2::new(0.5, 0.75)).w, 1.0, "opaque");
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(WrapMode::Repeat.apply(-1, 4), 3);
        assert_eq!(WrapMode::ClampToEdge.apply(-1, 4), 0);
        assert_eq!(WrapMode::MirroredRepeat.apply(4, 4), 3);
        assert_eq!(WrapMode::MirroredRepeat.apply(-1, 4), 0);
        let mut t = checker();
        assert_eq!(t.sample_rgb(Vec2::new(1.25, 0.75)), Color::new(1.0, 0.0, 0.0));
        t.wrap_u = WrapMode::ClampToEdge;
        assert_eq!(t.sample_rgb(Vec2::new(1.25, 0.75)), Color::new(0.0, 1.0, 0.0));
        assert_eq!(t.sample_rgb(Vec2::NAN), Color::BLACK);
    }

    #[test]
    fn eight_bit_storage_decodes_rgb_as_srgb_or_linear_and_alpha_linearly() {
        let s = Texture::from_texels("s", 1, 1, Texels::Srgb8(vec![[128, 0, 255, 128]])).unwrap();
        let l = Texture::from_texels("l", 1, 1, Texels::Linear8(vec![[128, 0, 255, 128]])).unwrap();
        let (a, b) = (s.texel(0, 0), l.texel(0, 0));
        assert!((a.x - srgb_to_linear(128.0 / 255.0)).abs() < 1e-7 && a.z == 1.0, "{a}");
        assert!((b.x - 128.0 / 255.0).abs() < 1e-7, "{b}");
        assert_eq!(a.w, 128.0 / 255.0);
        assert_eq!(b.w, 128.0 / 255.0);
        assert!(Texture::from_texels("bad", 2, 1, Texels::Linear8(vec![[0; 4]])).is_none());
    }

    #[test]
    fn mean_is_the_average_texel() {
        assert_eq!(checker().mean(), Vec4::new(0.5, 0.5, 0.5, 1.0));
    }

    #[test]
    fn srgb_round_trip() {
        for c in [0.0f32, 0.002, 0.04, 0.2, 0.5, 1.0] {
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
        assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
    }

    /// A 4 × 4 float texture whose texel `(x, y)` holds `x + 4y` in every colour channel.
    fn ramp4() -> Texture {
        let t = (0..16).map(|i| Vec4::new(i as f32, i as f32, i as f32, 1.0)).collect();
        Texture::from_texels("ramp", 4, 4, Texels::Float(t)).unwrap()
    }

    /// The bilinear sample as the renderer has always computed it, written out from `texel` and
    /// the wrap modes alone: level 0 of the pyramid must stay exactly this.
    fn reference_bilinear(t: &Texture, uv: Vec2) -> Vec4 {
        let x = uv.x * t.width as f32 - 0.5;
        let y = (1.0 - uv.y) * t.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let at = |x: i64, y: i64| t.texel(t.wrap_u.apply(x, t.width), t.wrap_v.apply(y, t.height));
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
        let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    #[test]
    fn level_one_holds_the_two_by_two_means() {
        // Ramp: the 2 × 2 block (bx, by) holds 2bx + 8by + {0, 1, 4, 5}, mean 2bx + 8by + 2.5.
        let t = ramp4();
        assert_eq!(t.mip_levels(), 3);
        assert_eq!(t.level_size(1), Some((2, 2)));
        assert_eq!(t.level_size(2), Some((1, 1)));
        assert_eq!(t.level_size(3), None);
        for (x, y, want) in [(0, 0, 2.5), (1, 0, 4.5), (0, 1, 10.5), (1, 1, 12.5)] {
            assert_eq!(t.level_texel(1, x, y).x, want, "level 1 ({x}, {y})");
        }
        assert_eq!(t.level_texel(2, 0, 0).x, 7.5, "level 2: the mean of 0..15");
        // An 8-bit sRGB checker of codes 0 and 200 (linear 0 and 0.57758): each 2 × 2 block's
        // linear mean is 0.28879, whose nearest sRGB code is 146 (146.31), decoding to 0.28744 —
        // not the 0.127 of averaging the codes (100), nor the 0.392 of averaging the codes as if
        // they were linear.
        let checker: Vec<[u8; 4]> =
            (0..16).map(|i| if (i % 4 + i / 4) % 2 == 0 { [0, 0, 0, 255] } else { [200, 200, 200, 255] }).collect();
        let c = Texture::from_texels("checker", 4, 4, Texels::Srgb8(checker)).unwrap();
        for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let v = c.level_texel(1, x, y);
            assert!((v.x - 0.28879).abs() < 0.002 && v.w == 1.0, "({x}, {y}): {v}");
        }
        match &c.mips[0].texels {
            Texels::Srgb8(t) => assert_eq!(t[0], [146, 146, 146, 255], "re-encoded as sRGB"),
            _ => panic!("the levels of an sRGB texture are stored as sRGB"),
        }
    }

    #[test]
    fn odd_sides_use_the_polyphase_box() {
        // 5 × 1 holding 0..4: m = 2, texel 0 = (2·0 + 2·1 + 1·2)/5 = 0.8,
        // texel 1 = (1·2 + 2·3 + 2·4)/5 = 3.2 (Guthe & Heckbert's weights); then 2 → 1: 2.0.
        let t =
            Texture::from_texels("odd", 5, 1, Texels::Float((0..5).map(|i| Vec4::splat(i as f32)).collect())).unwrap();
        assert_eq!(t.level_size(1), Some((2, 1)));
        assert!((t.level_texel(1, 0, 0).x - 0.8).abs() < 1e-6);
        assert!((t.level_texel(1, 1, 0).x - 3.2).abs() < 1e-6);
        assert!((t.level_texel(2, 0, 0).x - 2.0).abs() < 1e-6);
        // 3 × 1 → 1 × 1: each texel a third.
        let t =
            Texture::from_texels("three", 3, 1, Texels::Float(vec![Vec4::ZERO, Vec4::ONE, Vec4::splat(5.0)])).unwrap();
        assert_eq!((t.mip_levels(), t.level_size(1)), (2, Some((1, 1))));
        assert!((t.level_texel(1, 0, 0).x - 2.0).abs() < 1e-6);
        // 13 × 6 → 6 × 3 → 3 × 1 → 1 × 1.
        let t = Texture::from_texels("r", 13, 6, Texels::Linear8(vec![[9; 4]; 78])).unwrap();
        let sizes: Vec<_> = (0..t.mip_levels()).map(|l| t.level_size(l).unwrap()).collect();
        assert_eq!(sizes, [(13, 6), (6, 3), (3, 1), (1, 1)]);
        assert_eq!(t.level_texel(3, 0, 0), Vec4::splat(9.0 / 255.0), "a constant stays constant");
    }

    #[test]
    fn lod_zero_and_below_is_the_bilinear_sample_bit_for_bit() {
        let mut rng = crate::Rng::new(7);
        let (w, h) = (13usize, 6usize);
        let mut byte = || (rng.next_u64() & 255) as u8;
        let bytes: Vec<[u8; 4]> = (0..w * h).map(|_| [byte(), byte(), byte(), byte()]).collect();
        let floats = bytes.iter().map(|b| Vec4::from_array(b.map(|c| c as f32 / 7.0))).collect();
        let mut rng = crate::Rng::new(8);
        for texels in [Texels::Srgb8(bytes.clone()), Texels::Linear8(bytes.clone()), Texels::Float(floats)] {
            let mut t = Texture::from_texels("t", w, h, texels).unwrap();
            for (wu, wv) in [
                (WrapMode::Repeat, WrapMode::MirroredRepeat),
                (WrapMode::MirroredRepeat, WrapMode::ClampToEdge),
                (WrapMode::ClampToEdge, WrapMode::Repeat),
            ] {
                (t.wrap_u, t.wrap_v) = (wu, wv);
                for _ in 0..2000 {
                    let uv = Vec2::new(rng.range(-3.0, 4.0), rng.range(-3.0, 4.0));
                    let want = reference_bilinear(&t, uv).to_array().map(f32::to_bits);
                    assert_eq!(t.sample(uv).to_array().map(f32::to_bits), want, "{uv}");
                    for lod in [0.0, -0.0, -1.5, f32::NEG_INFINITY, f32::NAN] {
                        assert_eq!(t.sample_lod(uv, lod).to_array().map(f32::to_bits), want, "{uv} lod {lod}");
                    }
                    assert_eq!(t.sample_level(uv, 0).to_array().map(f32::to_bits), want);
                }
            }
        }
    }

    #[test]
    fn lod_between_levels_is_the_lerp() {
        let mut t = ramp4();
        (t.wrap_u, t.wrap_v) = (WrapMode::ClampToEdge, WrapMode::ClampToEdge);
        // uv (0.125, 0.875) is the centre of level-0 texel (0, 0) = 0; on level 1 it is a quarter
        // texel up and left of texel (0, 0) = 2.5, clamped: 2.5; level 2 is 7.5.
        let uv = Vec2::new(0.125, 0.875);
        assert_eq!(t.sample_lod(uv, 0.25).x, 0.75 * 0.0 + 0.25 * 2.5);
        assert_eq!(t.sample_lod(uv, 1.0).x, 2.5);
        assert_eq!(t.sample_lod(uv, 1.5).x, 0.5 * 2.5 + 0.5 * 7.5);
        assert_eq!(t.sample_lod(uv, 2.0).x, 7.5);
        assert_eq!(t.sample_lod(uv, 40.0).x, 7.5, "past the last level: the last");
        assert_eq!(t.sample_lod(uv, f32::INFINITY).x, 7.5);
        // Off the lattice the blend is still the lerp of the two levels' bilinear samples.
        let uv = Vec2::new(0.3, 0.6);
        let (a, b) = (t.sample_level(uv, 0), t.sample_level(uv, 1));
        assert!((t.sample_lod(uv, 0.7) - (a * 0.3 + b * 0.7)).abs().max_element() < 1e-5);
    }

    #[test]
    fn wrap_modes_at_every_level() {
        // Level 1 of the ramp is [[2.5, 4.5], [10.5, 12.5]] (top row first). At v = 0.75 (top
        // row's centres) u = 1.75 lands on x = 3 and u = −0.25 on x = −1, in texels of level 1.
        let mut t = ramp4();
        let top = |t: &Texture, u: f32| t.sample_level(Vec2::new(u, 0.75), 1).x;
        assert_eq!((top(&t, 1.75), top(&t, -0.25)), (4.5, 4.5), "repeat: x 3 → 1, −1 → 1");
        t.wrap_u = WrapMode::ClampToEdge;
        assert_eq!((top(&t, 1.75), top(&t, -0.25)), (4.5, 2.5), "clamp: 3 → 1, −1 → 0");
        t.wrap_u = WrapMode::MirroredRepeat;
        assert_eq!((top(&t, 1.75), top(&t, -0.25)), (2.5, 2.5), "mirror: 3 → 0, −1 → 0");
        // And through sample_lod (lod 1 reads level 1 alone).
        assert_eq!(t.sample_lod(Vec2::new(1.75, 0.75), 1.0).x, 2.5);
    }

    #[test]
    fn pyramid_memory() {
        // 4 × 4 float: 16 + 4 + 1 texels of 16 bytes; 3 × 1 bytes: 3 + 1 texels of 4 bytes.
        assert_eq!(ramp4().memory_bytes(), 21 * 16);
        let t = Texture::from_texels("s", 3, 1, Texels::Srgb8(vec![[0; 4]; 3])).unwrap();
        assert_eq!(t.memory_bytes(), 4 * 4);
        let one = Texture::from_texels("1", 1, 1, Texels::Srgb8(vec![[0; 4]])).unwrap();
        assert_eq!((one.mip_levels(), one.memory_bytes()), (1, 4));
    }

    #[test]
    fn srgb_encoder_picks_the_nearest_code() {
        // Against the closed-form curve rounded to the nearest code, on a grid fine enough to
        // hit every code several times (away from exact ties, where either code is right).
        let enc = srgb_encoder();
        for i in 0..=100_000 {
            let v = i as f32 / 100_000.0;
            let exact = linear_to_srgb(v) * 255.0;
            if (exact.fract() - 0.5).abs() < 1e-3 {
                continue;
            }
            assert_eq!(enc.encode(v), exact.round() as u8, "linear {v}");
        }
        assert_eq!((enc.encode(-1.0), enc.encode(2.0), enc.encode(f32::NAN)), (0, 255, 0));
    }

    #[test]
    fn ray_cone_lod_on_paper() {
        // A unit square carrying a 64 × 64 texture once (uv area 1, world area 1): a footprint of
        // 1/64 seen head-on is one texel (lod 0); twice as wide, two texels (lod 1); at 60° from
        // the normal the long axis doubles (1/cos 60° = 2): lod 1.
        let t = Texture::from_texels("t", 64, 64, Texels::Linear8(vec![[0; 4]; 64 * 64])).unwrap();
        assert_eq!(t.lod_bias(), 6.0);
        assert!((t.lod_bias() + ray_cone_lod(1.0 / 64.0, 1.0, 1.0)).abs() < 1e-6);
        assert!((t.lod_bias() + ray_cone_lod(2.0 / 64.0, 1.0, -1.0) - 1.0).abs() < 1e-6);
        assert!((t.lod_bias() + ray_cone_lod(1.0 / 64.0, 1.0, 0.5) - 1.0).abs() < 1e-6);
        // The uv mapping tiles the texture 4 × 4 over the square (uv area 16): 4 texels, lod 2;
        // a world square of side 2 (area 4) under one copy: half a texel, lod −1.
        assert!((t.lod_bias() + ray_cone_lod(1.0 / 64.0, 16.0, 1.0) - 2.0).abs() < 1e-6);
        assert!((t.lod_bias() + ray_cone_lod(1.0 / 64.0, 0.25, 1.0) + 1.0).abs() < 1e-6);
        assert_eq!(ray_cone_lod(0.0, 1.0, 1.0), f32::NEG_INFINITY);
        assert_eq!(ray_cone_lod(1.0, 1.0, 0.0), f32::INFINITY);
    }
}
