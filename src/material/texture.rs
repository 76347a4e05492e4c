//! Image textures, sampled bilinearly.

use crate::color::Color;
use glam::Vec2;

/// How texture coordinates outside [0, 1] are folded back (glTF sampler wrap modes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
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

/// A linear-RGB texture. Row 0 is the top of the image; `v = 0` is the bottom (OBJ's convention:
/// glTF loaders flip `v` when they read it).
#[derive(Clone, Debug)]
pub struct Texture {
    /// Where it came from (file name or glTF image index), for summaries.
    pub name: String,
    /// Width in texels (> 0).
    pub width: usize,
    /// Height in texels (> 0).
    pub height: usize,
    /// Texels, row-major from the top row, linear RGB.
    pub texels: Vec<Color>,
    /// Wrap mode along u.
    pub wrap_u: WrapMode,
    /// Wrap mode along v.
    pub wrap_v: WrapMode,
}

impl Texture {
    /// A texture from linear texels; `None` when the size does not match or is zero.
    pub fn new(name: impl Into<String>, width: usize, height: usize, texels: Vec<Color>) -> Option<Self> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return None;
        }
        Some(Texture { name: name.into(), width, height, texels, wrap_u: WrapMode::Repeat, wrap_v: WrapMode::Repeat })
    }

    #[inline]
    fn texel(&self, x: i64, y: i64) -> Color {
        let x = self.wrap_u.apply(x, self.width);
        let y = self.wrap_v.apply(y, self.height);
        self.texels[y * self.width + x]
    }

    /// Bilinear sample at `uv` (texel centres at half-integers), wrapping per the wrap modes.
    /// Non-finite coordinates give black.
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Color {
        if !uv.is_finite() {
            return Color::BLACK;
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = (1.0 - uv.y) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), fx);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), fx);
        top.lerp(bottom, fy)
    }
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
        assert_eq!(t.sample(Vec2::new(0.25, 0.75)), Color::new(1.0, 0.0, 0.0), "top-left is red");
        assert_eq!(t.sample(Vec2::new(0.25, 0.25)), Color::new(0.0, 0.0, 1.0), "bottom-left is blue");
        assert_eq!(t.sample(Vec2::new(0.5, 0.75)), Color::new(0.5, 0.5, 0.0), "halfway blends");
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(WrapMode::Repeat.apply(-1, 4), 3);
        assert_eq!(WrapMode::ClampToEdge.apply(-1, 4), 0);
        assert_eq!(WrapMode::MirroredRepeat.apply(4, 4), 3);
        assert_eq!(WrapMode::MirroredRepeat.apply(-1, 4), 0);
        let mut t = checker();
        assert_eq!(t.sample(Vec2::new(1.25, 0.75)), Color::new(1.0, 0.0, 0.0));
        t.wrap_u = WrapMode::ClampToEdge;
        assert_eq!(t.sample(Vec2::new(1.25, 0.75)), Color::new(0.0, 1.0, 0.0));
        assert_eq!(t.sample(Vec2::NAN), Color::BLACK);
    }

    #[test]
    fn srgb_round_trip() {
        for c in [0.0f32, 0.002, 0.04, 0.2, 0.5, 1.0] {
            assert!((linear_to_srgb(srgb_to_linear(c)) - c).abs() < 1e-5);
        }
        assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
    }
}
