//! The environment: radiance arriving from infinitely far away in every direction a ray leaves the
//! scene by, constant or from an equirectangular (latitude-longitude) image.
//!
//! **Mapping** (Mitsuba 3's `envmap` emitter, `src/emitters/envmap.cpp`, so that a scene rendered by
//! Mitsuba with the same image needs no rotation): +Y is up; a unit direction `d` has
//! `u = atan2(d.x, −d.z) / 2π` (wrapped into [0, 1)) and `v = acos(d.y) / π`, and conversely
//! `d = (sin φ·sin θ, cos θ, −cos φ·sin θ)` with `φ = 2π·u`, `θ = π·v`. So `v = 0` (the top row)
//! is straight up, `v = 1` (the bottom row) straight down; `u = 0` (the left edge) looks along −Z,
//! `u = 1/4` along +X, `u = 1/2` along +Z, `u = 3/4` along −X. Radiance between texels is
//! interpolated bilinearly as Mitsuba does: column `i` of a `W`-wide image is centred at
//! `u = (i + ½)/W` and wraps around; row `j` of an `H`-high image lies at `v = j/(H − 1)`
//! (the first and last rows on the poles), clamped at the poles.
//!
//! **Sampling**: the map is importance-sampled by a piecewise-constant 2-D distribution over the
//! `W × (H − 1)` cells between texel centres ([`Distribution2D`]), each weighted by its corners'
//! mean luminance times its share of the sphere (`cos θ_j − cos θ_{j+1}`, the integral of sin θ
//! over the row), so the density of a direction is `p(u, v) / (2π²·sin θ)` (pbrt-v4 §12.5.2). A
//! constant environment is sampled cosine-weighted about the shading normal, which makes the
//! estimate of a Lambertian point under it exact: each sample gives `albedo·L`.

use crate::color::Color;
use crate::numerics::orthonormal_basis;
use crate::sampling::{cosine_hemisphere, Distribution2D};
use glam::{Vec2, Vec3A};
use std::f32::consts::{FRAC_1_PI, PI, TAU};
use std::fmt;
use std::path::{Path, PathBuf};

/// What `--env` asks for: a constant radiance, or an image file scaled by a factor.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvSpec {
    /// Constant radiance, W·m⁻²·sr⁻¹ per channel.
    Constant(Color),
    /// An equirectangular `.hdr` or `.exr` image times `scale`.
    File {
        /// The image.
        path: PathBuf,
        /// Factor on every texel.
        scale: f32,
    },
}

impl EnvSpec {
    /// Parses `R,G,B` (or one value for grey) as a constant, else `FILE` or `FILE:SCALE`.
    pub fn parse(s: &str) -> std::result::Result<EnvSpec, String> {
        let numbers: Vec<Option<f32>> = s.split(',').map(|p| p.trim().parse::<f32>().ok()).collect();
        if numbers.iter().all(Option::is_some) && (numbers.len() == 1 || numbers.len() == 3) {
            let v: Vec<f32> = numbers.into_iter().flatten().collect();
            let c = if v.len() == 1 { Color::splat(v[0]) } else { Color::new(v[0], v[1], v[2]) };
            if !c.is_finite() || c.r < 0.0 || c.g < 0.0 || c.b < 0.0 {
                return Err(format!("--env {s}: radiance must be finite and ≥ 0"));
            }
            return Ok(EnvSpec::Constant(c));
        }
        if s.contains(',') {
            return Err(format!("--env {s}: expected R,G,B (three numbers) or an .hdr/.exr file"));
        }
        let (path, scale) = match s.rsplit_once(':') {
            Some((p, k)) if !p.is_empty() && k.parse::<f32>().is_ok() => (p, k.parse::<f32>().unwrap_or(1.0)),
            _ => (s, 1.0),
        };
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(format!("--env {s}: the scale {scale} must be finite and ≥ 0"));
        }
        let ext = Path::new(path).extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("hdr") | Some("exr")) {
            return Err(format!("--env {s}: expected R,G,B or an equirectangular .hdr or .exr image"));
        }
        Ok(EnvSpec::File { path: PathBuf::from(path), scale })
    }
}

/// The environment of a scene.
#[derive(Clone, Debug)]
pub enum Environment {
    /// The same radiance from every direction.
    Constant(Color),
    /// An equirectangular image.
    Map(EnvMap),
}

/// An equirectangular radiance map with its sampling distribution.
#[derive(Clone, Debug)]
pub struct EnvMap {
    name: String,
    width: usize,
    height: usize,
    /// Linear radiance × scale, row-major, row 0 at the top (straight up).
    texels: Vec<Color>,
    /// Over the `width × (height − 1)` cells between texel centres, the first starting at column
    /// 0's centre.
    dist: Distribution2D,
}

/// A direction towards the environment from a shading point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    /// Unit direction.
    pub wi: Vec3A,
    /// Radiance arriving from it.
    pub radiance: Color,
    /// Solid-angle density it was drawn with.
    pub pdf: f32,
}

/// The (u, v) of a unit direction in Mitsuba 3's convention (see the module): `u` in [0, 1),
/// `v = acos(d.y)/π` in [0, 1].
#[inline]
pub fn direction_to_uv(d: Vec3A) -> Vec2 {
    let mut u = d.x.atan2(-d.z) * (0.5 * FRAC_1_PI);
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u = 0.0;
    }
    // θ = acos(d.y), by atan2 for full precision near the poles (where acos of a float close to ±1
    // loses most of its digits).
    let rho = (d.x * d.x + d.z * d.z).sqrt();
    Vec2::new(u, rho.atan2(d.y) * FRAC_1_PI)
}

/// The unit direction of `uv` in Mitsuba 3's convention: `(sin φ·sin θ, cos θ, −cos φ·sin θ)`.
#[inline]
pub fn uv_to_direction(uv: Vec2) -> Vec3A {
    let (sin_t, cos_t) = (uv.y * PI).sin_cos();
    let (sin_p, cos_p) = (uv.x * TAU).sin_cos();
    Vec3A::new(sin_p * sin_t, cos_t, -cos_p * sin_t)
}

impl Environment {
    /// The radiance arriving from direction `d` (unit length).
    #[inline]
    pub fn eval(&self, d: Vec3A) -> Color {
        match self {
            Environment::Constant(c) => *c,
            Environment::Map(m) => m.eval(d),
        }
    }

    /// True when the environment is black everywhere: it lights nothing.
    pub fn is_black(&self) -> bool {
        match self {
            Environment::Constant(c) => c.is_black(),
            Environment::Map(m) => m.dist.integral() == 0.0,
        }
    }

    /// A direction to sample light from at a point with unit shading normal `n`, for `u` in
    /// [0, 1)²: cosine-weighted about `n` for a constant environment, by the map's distribution
    /// otherwise. `None` where the map's density vanishes (at the poles).
    #[inline]
    pub fn sample(&self, n: Vec3A, u: Vec2) -> Option<EnvSample> {
        match self {
            Environment::Constant(c) => {
                let l = cosine_hemisphere(u);
                if !(l.z > 0.0) {
                    return None;
                }
                let (t, b) = orthonormal_basis(n);
                let wi = t * l.x + b * l.y + n * l.z;
                Some(EnvSample { wi, radiance: *c, pdf: l.z * FRAC_1_PI })
            }
            Environment::Map(m) => m.sample(u),
        }
    }

    /// The solid-angle density [`Self::sample`] draws `wi` with, at a point of normal `n`.
    pub fn pdf(&self, n: Vec3A, wi: Vec3A) -> f32 {
        match self {
            Environment::Constant(_) => n.dot(wi).max(0.0) * FRAC_1_PI,
            Environment::Map(m) => m.pdf(wi),
        }
    }
}

impl fmt::Display for Environment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Environment::Constant(c) => write!(f, "constant environment {c} W·m⁻²·sr⁻¹"),
            Environment::Map(m) => write!(f, "environment map {} ({}×{})", m.name, m.width, m.height),
        }
    }
}

impl EnvMap {
    /// A map of `width × height` linear texels (row 0 at the top); at least 1 × 2.
    pub fn new(name: String, width: usize, height: usize, texels: Vec<Color>) -> std::result::Result<Self, String> {
        if width < 1 || height < 2 || texels.len() != width * height {
            return Err(format!("an environment map needs at least 1 × 2 texels (this one is {width} × {height})"));
        }
        let (w, h) = (width, height);
        let lum = |x: usize, y: usize| texels[y * w + x % w].luminance().max(0.0);
        let mut f = Vec::with_capacity(w * (h - 1));
        for j in 0..h - 1 {
            let (t0, t1) = (PI * j as f32 / (h - 1) as f32, PI * (j + 1) as f32 / (h - 1) as f32);
            let band = (t0.cos() - t1.cos()).max(0.0);
            for k in 0..w {
                let corners = lum(k, j) + lum(k + 1, j) + lum(k, j + 1) + lum(k + 1, j + 1);
                f.push(0.25 * corners * band);
            }
        }
        let dist = Distribution2D::new(&f, w, h - 1);
        Ok(EnvMap { name, width, height, texels, dist })
    }

    /// Width and height in texels.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The bilinearly interpolated radiance at `uv` (Mitsuba 3's `eval_spectrum`).
    #[inline]
    pub fn eval_uv(&self, uv: Vec2) -> Color {
        let (w, h) = (self.width, self.height);
        let mut s = uv.x - 0.5 / w as f32;
        s -= s.floor();
        let x = s * w as f32;
        let ix = (x as usize).min(w - 1);
        let fx = x - ix as f32;
        let y = uv.y.clamp(0.0, 1.0) * (h - 1) as f32;
        let iy = (y as usize).min(h - 2);
        let fy = y - iy as f32;
        let ix1 = if ix + 1 == w { 0 } else { ix + 1 };
        let t = |x: usize, y: usize| self.texels[y * w + x];
        let top = t(ix, iy) * (1.0 - fx) + t(ix1, iy) * fx;
        let bottom = t(ix, iy + 1) * (1.0 - fx) + t(ix1, iy + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The radiance from direction `d`.
    #[inline]
    pub fn eval(&self, d: Vec3A) -> Color {
        self.eval_uv(direction_to_uv(d))
    }

    /// A direction by the map's distribution from `u` in [0, 1)².
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        let (p, pdf_uv) = self.dist.sample(u);
        // The cells start at column 0's centre.
        let mut x = p.x + 0.5 / self.width as f32;
        if x >= 1.0 {
            x -= 1.0;
        }
        let uv = Vec2::new(x, p.y);
        let sin_t = (uv.y * PI).sin();
        if !(sin_t > 0.0 && pdf_uv > 0.0) {
            return None;
        }
        let pdf = pdf_uv / (2.0 * PI * PI * sin_t);
        Some(EnvSample { wi: uv_to_direction(uv), radiance: self.eval_uv(uv), pdf })
    }

    /// The solid-angle density of [`Self::sample`] at direction `d`.
    pub fn pdf(&self, d: Vec3A) -> f32 {
        let uv = direction_to_uv(d);
        let mut x = uv.x - 0.5 / self.width as f32;
        x -= x.floor();
        let sin_t = (d.x * d.x + d.z * d.z).sqrt();
        if !(sin_t > 0.0) {
            return 0.0;
        }
        self.dist.pdf(Vec2::new(x, uv.y)) / (2.0 * PI * PI * sin_t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3A, b: Vec3A) -> bool {
        (a - b).length() < 1e-5
    }

    /// Mitsuba's convention by hand: u = 0 along −Z, 1/4 along +X, 1/2 along +Z, 3/4 along −X;
    /// v = 0 up, 1/2 on the horizon, 1 down.
    #[test]
    fn the_mapping_by_hand() {
        assert!(close(uv_to_direction(Vec2::new(0.0, 0.5)), -Vec3A::Z));
        assert!(close(uv_to_direction(Vec2::new(0.25, 0.5)), Vec3A::X));
        assert!(close(uv_to_direction(Vec2::new(0.5, 0.5)), Vec3A::Z));
        assert!(close(uv_to_direction(Vec2::new(0.75, 0.5)), -Vec3A::X));
        assert!(close(uv_to_direction(Vec2::new(0.3, 0.0)), Vec3A::Y));
        assert!(close(uv_to_direction(Vec2::new(0.3, 1.0)), -Vec3A::Y));
        for (d, uv) in [
            (-Vec3A::Z, Vec2::new(0.0, 0.5)),
            (Vec3A::X, Vec2::new(0.25, 0.5)),
            (Vec3A::Z, Vec2::new(0.5, 0.5)),
            (-Vec3A::X, Vec2::new(0.75, 0.5)),
            (Vec3A::new(0.0, 1.0, -1.0).normalize(), Vec2::new(0.0, 0.25)),
        ] {
            assert!((direction_to_uv(d) - uv).length() < 1e-6, "{d}: {} vs {uv}", direction_to_uv(d));
        }
    }

    /// A 4 × 3 map: column i centred at u = (i + ½)/4, rows at v = 0, ½, 1. At u = 1/8 (column 0's
    /// centre), v = 1/2 the middle row's first texel; halfway between columns 3 and 0 (u = 0, the
    /// wrap) their mean; a quarter of the way from row 0 to row 1 (v = 1/8) 3/4·row 0 + 1/4·row 1.
    #[test]
    fn bilinear_lookup_by_hand() {
        let mut texels = vec![Color::BLACK; 12];
        texels[4] = Color::splat(8.0); // row 1, column 0
        texels[7] = Color::splat(4.0); // row 1, column 3
        texels[0] = Color::splat(2.0); // row 0, column 0
        let m = EnvMap::new("t".into(), 4, 3, texels).unwrap();
        assert_eq!(m.eval_uv(Vec2::new(0.125, 0.5)), Color::splat(8.0));
        assert_eq!(m.eval_uv(Vec2::new(0.0, 0.5)), Color::splat(6.0));
        assert_eq!(m.eval_uv(Vec2::new(0.999_999_9, 0.5)).r.round(), 6.0);
        let c = m.eval_uv(Vec2::new(0.125, 0.125)).r;
        assert!((c - (0.75 * 2.0 + 0.25 * 8.0)).abs() < 1e-5, "{c}");
        // Direction −Z on the horizon is u = 0, v = 1/2.
        assert_eq!(m.eval(-Vec3A::Z), Color::splat(6.0));
    }

    /// The sampled density is the map's: over many stratified samples the mean of L/pdf is the
    /// integral of L over the sphere, 4π for a map that is 1 everywhere; and the density
    /// [`EnvMap::pdf`] gives for a sampled direction is the one it was sampled with.
    #[test]
    fn sampling_integrates_the_sphere() {
        let m = EnvMap::new("one".into(), 8, 5, vec![Color::WHITE; 40]).unwrap();
        // Jittered strata: stratum centres would be biased where a stratum straddles two cells.
        let n = 256;
        let (mut sum, mut differ) = (0f64, 0);
        crate::sampling::stratified_2d(n, &mut crate::rng::Rng::new(5), |u| {
            if let Some(s) = m.sample(u) {
                sum += (s.radiance.r / s.pdf) as f64;
                // Rounding may carry a direction on a cell's edge into the next cell.
                differ += ((s.pdf - m.pdf(s.wi)).abs() > 1e-3 * s.pdf) as u32;
            }
        });
        assert!(differ < n * n / 1000, "{differ} densities differ");
        let got = sum / (n * n) as f64;
        assert!((got - 4.0 * std::f64::consts::PI).abs() < 2e-3 * 4.0 * std::f64::consts::PI, "{got}");
    }

    /// A constant environment sampled cosine-weighted: L/pdf·cos θ = π·L for every sample.
    #[test]
    fn constant_sampling_is_exact_for_lambert() {
        let env = Environment::Constant(Color::splat(2.0));
        let n = Vec3A::new(0.3, 0.9, -0.2).normalize();
        for k in 0..50 {
            // Inside the square: its edge maps to the horizon, where the density vanishes.
            let u = Vec2::new(0.01 + 0.98 * (k as f32 * 0.618).fract(), 0.01 + 0.98 * (k as f32 * 0.377 + 0.1).fract());
            let s = env.sample(n, u).unwrap();
            let e = s.radiance.r / s.pdf * n.dot(s.wi);
            assert!((e - 2.0 * PI).abs() < 1e-4, "{e}");
            assert!((env.pdf(n, s.wi) - s.pdf).abs() < 1e-5);
        }
    }

    #[test]
    fn parsing_the_flag() {
        assert_eq!(EnvSpec::parse("1,0.5,2"), Ok(EnvSpec::Constant(Color::new(1.0, 0.5, 2.0))));
        assert_eq!(EnvSpec::parse("0.25"), Ok(EnvSpec::Constant(Color::splat(0.25))));
        assert_eq!(EnvSpec::parse("sky.hdr"), Ok(EnvSpec::File { path: "sky.hdr".into(), scale: 1.0 }));
        assert_eq!(EnvSpec::parse("a/b.EXR:2.5"), Ok(EnvSpec::File { path: "a/b.EXR".into(), scale: 2.5 }));
        assert!(EnvSpec::parse("1,2").unwrap_err().contains("R,G,B"));
        assert!(EnvSpec::parse("-1,0,0").unwrap_err().contains("≥ 0"));
        assert!(EnvSpec::parse("sky.png").unwrap_err().contains(".hdr or .exr"));
        assert!(EnvSpec::parse("sky.hdr:-2").unwrap_err().contains("scale"));
    }
}
