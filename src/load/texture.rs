//! Turning decoded images (PNG, JPEG, TGA, BMP, HDR, EXR; decoded under the caps of
//! [`LoadLimits`](super::limits::LoadLimits)) into [`Texture`]s.
//!
//! The format is recognised from the content, not the file name. Colour textures with integer
//! texels are sRGB-encoded by convention (glTF 2.0 §3.9.2 requires it for baseColor and emissive;
//! MTL files carry no colour-space information and every exporter writes sRGB), so they are
//! converted to linear with the IEC 61966-2-1 curve; float images (HDR, EXR) are already linear.
//! Data textures (glTF metallicRoughness, occlusion, normal, transmission; MTL scalar and bump
//! maps) are read as stored.

use crate::texture::{srgb_to_linear, Texels, Texture};
use glam::Vec4;
use image::DynamicImage;

/// How a decoded image's texels are to be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum TexelSpace {
    /// sRGB-encoded colour (RGB decoded to linear; alpha linear).
    Color,
    /// Linear data, read as stored.
    Data,
}

/// Converts a decoded image into a texture: 8-bit images keep their bytes (decoded when sampled),
/// others become linear float RGBA; images without alpha are opaque.
pub(crate) fn to_texture(name: &str, img: &DynamicImage, space: TexelSpace) -> Texture {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let is_float = matches!(img, DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_));
    let texels = if !is_float && img.color().bytes_per_pixel() / img.color().channel_count() == 1 {
        let bytes = img.to_rgba8().pixels().map(|p| p.0).collect();
        match space {
            TexelSpace::Color => Texels::Srgb8(bytes),
            TexelSpace::Data => Texels::Linear8(bytes),
        }
    } else {
        let decode = |c: f32| if space == TexelSpace::Color && !is_float { srgb_to_linear(c) } else { c };
        Texels::Float(
            img.to_rgba32f().pixels().map(|p| Vec4::new(decode(p[0]), decode(p[1]), decode(p[2]), p[3])).collect(),
        )
    };
    // w, h > 0 and texels.len() == w·h by construction.
    Texture::from_texels(name, w, h, texels).unwrap_or_else(|| unreachable_texture(name))
}

#[cold]
fn unreachable_texture(name: &str) -> Texture {
    // Only reachable if `image` returned a buffer of the wrong size: a 1×1 magenta texture
    // makes that visible instead of panicking.
    Texture::new(name, 1, 1, vec![crate::color::Color::new(1.0, 0.0, 1.0)]).expect("1x1 texture")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn decode_image(bytes: &[u8]) -> Result<DynamicImage, String> {
        crate::load::limits::LoadLimits::default().decode_image(bytes)
    }

    fn png(pixels: &[[u8; 3]], w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_raw(w, h, pixels.iter().flatten().copied().collect()).unwrap();
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
        out
    }

    #[test]
    fn srgb_png_becomes_linear_and_rows_start_at_the_top() {
        let bytes = png(&[[255, 0, 0], [0, 128, 0]], 1, 2);
        let img = decode_image(&bytes).unwrap();
        let t = to_texture("t", &img, TexelSpace::Color);
        assert_eq!((t.width, t.height), (1, 2));
        assert_eq!(t.texel(0, 0), Vec4::new(1.0, 0.0, 0.0, 1.0));
        // sRGB 128/255 = 0.50196 → linear 0.21586 (IEC 61966-2-1).
        assert!((t.texel(0, 1).y - 0.21586).abs() < 1e-4, "{}", t.texel(0, 1));
        let d = to_texture("d", &img, TexelSpace::Data);
        assert!((d.texel(0, 1).y - 128.0 / 255.0).abs() < 1e-6);
    }

    #[test]
    fn garbage_is_refused_with_a_reason() {
        assert!(decode_image(b"not an image at all").unwrap_err().contains("known format"));
        let mut bytes = png(&[[1, 2, 3]; 4], 2, 2);
        bytes.truncate(bytes.len() / 2);
        assert!(decode_image(&bytes).unwrap_err().contains("decode"));
    }
}
