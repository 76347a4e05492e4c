//! Reading the environment `--env` names: a constant, or an equirectangular `.hdr`/`.exr` image
//! decoded under the texture caps of [`LoadLimits`] (the mapping and sampling: [`crate::light::env`]).

use super::limits::LoadLimits;
use crate::color::Color;
use crate::error::{Error, Result};
use crate::light::env::{EnvMap, EnvSpec, Environment};

/// The environment `spec` asks for. Errors name the file: unreadable, not an image, too small (at
/// least 1 × 2 texels), or too large for the texture limits. Negative or non-finite channels read
/// as 0, with one warning naming the file and how many texels had them.
pub fn load_environment(spec: &EnvSpec) -> Result<Environment> {
    match spec {
        EnvSpec::Constant(c) => Ok(Environment::Constant(*c)),
        EnvSpec::File { path, scale } => {
            let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
            let img = LoadLimits::default().decode_image(&bytes).map_err(|m| Error::load(path, m))?;
            let (w, h) = (img.width() as usize, img.height() as usize);
            let rgb = img.into_rgb32f();
            let mut bad = 0usize;
            let texels: Vec<Color> = rgb
                .pixels()
                .map(|p| {
                    let c = Color::new(p[0], p[1], p[2]);
                    if c.is_finite() && c.r >= 0.0 && c.g >= 0.0 && c.b >= 0.0 {
                        c * *scale
                    } else {
                        bad += 1;
                        c.map(|v| if v.is_finite() { v.max(0.0) * *scale } else { 0.0 })
                    }
                })
                .collect();
            if bad > 0 {
                crate::diag!(
                    "warning: {}: {bad} texels with negative or non-finite values (those channels read as 0)",
                    path.display()
                );
            }
            let name = path.display().to_string();
            EnvMap::new(name, w, h, texels).map(Environment::Map).map_err(|m| Error::load(path, m))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn load_errors_name_the_file() {
        let e = load_environment(&EnvSpec::File { path: "no/such/sky.hdr".into(), scale: 1.0 }).unwrap_err();
        assert!(e.to_string().contains("no/such/sky.hdr"), "{e}");
        let dir = std::env::temp_dir().join(format!("prt-env-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let junk = dir.join("junk.exr");
        std::fs::write(&junk, b"not an image").unwrap();
        let e = load_environment(&EnvSpec::File { path: junk.clone(), scale: 1.0 }).unwrap_err();
        assert!(e.to_string().contains("junk.exr"), "{e}");
        // A 2 × 1 image is too small (two rows are needed for the poles).
        let tiny = dir.join("tiny.exr");
        image::Rgb32FImage::from_raw(2, 1, vec![1.0; 6]).unwrap().save(&tiny).unwrap();
        let e = load_environment(&EnvSpec::File { path: tiny.clone(), scale: 1.0 }).unwrap_err();
        assert!(e.to_string().contains("tiny.exr") && e.to_string().contains("1 × 2"), "{e}");
        // A good one, scaled.
        let ok = dir.join("ok.exr");
        image::Rgb32FImage::from_raw(2, 2, vec![0.5; 12]).unwrap().save(&ok).unwrap();
        let env = load_environment(&EnvSpec::File { path: ok, scale: 4.0 }).unwrap();
        assert_eq!(env.eval(Vec3A::Y), Color::splat(2.0));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
