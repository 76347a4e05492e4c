//! Caps on what a file may make the loader allocate, checked *before* allocating.
//!
//! A hostile file can declare a 100 000 × 100 000 texture in a 100-byte PNG header, an accessor of
//! 2³² elements, or a billion triangles. Each such declaration is compared with the file's real size
//! and with these caps, and refused with a clear error instead of an out-of-memory kill.

/// The caps (see README, "Untrusted assets"). All are overridable by library users; the command line
/// exposes `--max-texture-pixels`, `--max-triangles` and `--max-instances`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoadLimits {
    /// Largest texture, in pixels (width × height). Default 64 Mpx (8192 × 8192): decoded to
    /// linear RGB f32 that is 768 MiB.
    pub max_texture_pixels: u64,
    /// Largest total number of triangles. Default 50 M (≈ 5 GiB with the accelerator).
    pub max_triangles: u64,
    /// Largest memory the image decoder may allocate for one image, in bytes. Default 1 GiB.
    pub max_decode_bytes: u64,
    /// Largest number of mesh instances (glTF nodes drawing a mesh, EXT_mesh_gpu_instancing
    /// entries). Default 2²⁴ (≈ 16.8 M): each costs a few hundred bytes with its transforms and
    /// the top-level tree, and a 200 MB buffer of translations declares that many.
    pub max_instances: u64,
}

impl Default for LoadLimits {
    fn default() -> Self {
        LoadLimits {
            max_texture_pixels: 8192 * 8192,
            max_triangles: 50_000_000,
            max_decode_bytes: 1 << 30,
            max_instances: 1 << 24,
        }
    }
}

impl LoadLimits {
    /// No caps beyond what the machine has (for trusted assets).
    pub fn unlimited() -> Self {
        LoadLimits {
            max_texture_pixels: u64::MAX,
            max_triangles: u64::MAX,
            max_decode_bytes: u64::MAX,
            max_instances: u64::MAX,
        }
    }

    /// Checks a texture's declared size.
    pub fn check_texture(&self, width: u32, height: u32) -> Result<(), String> {
        let px = width as u64 * height as u64;
        if px == 0 {
            return Err(format!("image declares a size of {width} × {height} pixels"));
        }
        if px > self.max_texture_pixels {
            return Err(format!(
                "image declares {width} × {height} = {px} pixels, more than the limit of {} (--max-texture-pixels)",
                self.max_texture_pixels
            ));
        }
        Ok(())
    }

    /// Checks a triangle count.
    pub fn check_triangles(&self, triangles: u64) -> Result<(), String> {
        if triangles > self.max_triangles {
            return Err(format!(
                "{triangles} triangles, more than the limit of {} (--max-triangles)",
                self.max_triangles
            ));
        }
        Ok(())
    }

    /// Checks the number of mesh instances declared so far.
    pub fn check_instances(&self, instances: u64) -> Result<(), String> {
        if instances > self.max_instances {
            return Err(format!(
                "{instances} mesh instances, more than the limit of {} (--max-instances)",
                self.max_instances
            ));
        }
        Ok(())
    }

    /// Decodes an encoded image (PNG, JPEG, …) from memory, refusing it from its header alone when
    /// it declares more pixels than allowed, and capping the decoder's allocations (which also
    /// stops decompression bombs whose header is small but whose data inflates without end).
    pub fn decode_image(&self, bytes: &[u8]) -> Result<image::DynamicImage, String> {
        let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot read the image: {e}"))?;
        if reader.format().is_none() {
            return Err("not an image in a known format (PNG, JPEG, TGA, BMP, HDR, EXR)".into());
        }
        let (w, h) = reader.into_dimensions().map_err(|e| format!("cannot read the image header: {e}"))?;
        self.check_texture(w, h)?;
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("cannot read the image: {e}"))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(w);
        limits.max_image_height = Some(h);
        limits.max_alloc = Some(self.max_decode_bytes);
        reader.limits(limits);
        reader.decode().map_err(|e| format!("cannot decode the image: {e}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([10, 20, 30]));
        let mut out = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
        out
    }

    /// CRC-32 (ISO 3309, as PNG chunks use it), bitwise.
    fn crc32(data: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }

    #[test]
    fn small_images_decode() {
        let img = LoadLimits::default().decode_image(&png(4, 3)).unwrap();
        assert_eq!((img.width(), img.height()), (4, 3));
    }

    #[test]
    fn a_header_declaring_too_many_pixels_is_refused_before_decoding() {
        // A valid 1×1 PNG whose IHDR is rewritten (with a correct CRC) to declare 100 000 × 100 000.
        let mut bytes = png(1, 1);
        bytes[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        bytes[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        let crc = crc32(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        let e = LoadLimits::default().decode_image(&bytes).unwrap_err();
        assert!(e.contains("100000 × 100000"), "{e}");
        let strict = LoadLimits { max_texture_pixels: 10, ..Default::default() };
        let e = strict.decode_image(&png(4, 3)).unwrap_err();
        assert!(e.contains("4 × 3 = 12 pixels") && e.contains("limit of 10"), "{e}");
    }

    #[test]
    fn garbage_is_not_an_image() {
        assert!(LoadLimits::default().decode_image(b"definitely not a png").is_err());
        assert!(LoadLimits::default().decode_image(&png(4, 4)[..30]).is_err(), "truncated");
    }

    #[test]
    fn triangle_cap() {
        let l = LoadLimits { max_triangles: 100, ..Default::default() };
        assert!(l.check_triangles(100).is_ok());
        assert!(l.check_triangles(101).unwrap_err().contains("101 triangles"));
    }
}
