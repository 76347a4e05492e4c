//! The Blinn-Phong BRDF: a Lambertian base plus a glossy lobe around the half vector.

use super::spec::{boolean, number, Key, Params};
use super::{above, half_vector, write_keys, Bxdf};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};
use std::fmt;

/// The largest directional albedo of the normalized lobe with `k_s = 1` over all exponents and
/// directions (1.0753 ± 0.0002 at `n = 8`, normal incidence), rounded up.
pub const BLINN_PHONG_MAX_LOBE_ALBEDO: f32 = 1.076;

/// Blinn 1977, "Models of Light Reflection for Computer Synthesized Pictures" (SIGGRAPH 77),
/// the course slides' form: `f_r = k_d/π + k_s · N(n) · (h·n)^n` with `h = normalize(wi + wo)`.
///
/// `N(n) = (n + 8)/(8π)` when `normalized` (the energy-normalized lobe: Akenine-Möller, Haines,
/// Hoffman, *Real-Time Rendering* 3rd ed., eq. 7.49), so the lobe reflects about `k_s` of the
/// incident light whatever the exponent; or `N = 1` for the slides' unnormalized form
/// `p_s·(h·n)^n` (bright, wide lobes at low `n`, dim highlights at high `n`; not
/// energy-conserving: at `n = 0` the lobe alone has albedo `π·k_s`).
/// `k_d` is the material's base colour. Reciprocal (h is symmetric in wi, wo).
///
/// `(n+8)/(8π)` is an approximation: the directional albedo of the normalized lobe with
/// `k_s = 1` is 1 at `n = 0`, 1 again as `n → ∞`, and peaks at [`BLINN_PHONG_MAX_LOBE_ALBEDO`] = 1.076 at
/// normal incidence near `n = 8` (measured by the energy test in `brdf/tests.rs`), so
/// `k_d + 1.076·k_s ≤ 1` keeps the whole BRDF energy-conserving.
///
/// Keys (`--brdf blinn-phong:ks=0.04,n=64,normalized=true`): `ks` specular colour (grey,
/// 0..=1, default 0.04), `n` exponent (0..=100000, default 64), `normalized` (default true).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlinnPhong {
    /// Specular colour `k_s`.
    pub specular: Color,
    /// Exponent `n` (≥ 0): higher is sharper.
    pub shininess: f32,
    /// Use the normalized lobe `(n+8)/(8π)`.
    pub normalized: bool,
}

impl Default for BlinnPhong {
    fn default() -> Self {
        BlinnPhong { specular: Color::splat(0.04), shininess: 64.0, normalized: true }
    }
}

impl Bxdf for BlinnPhong {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let diffuse = base_color * FRAC_1_PI;
        let Some((h, _)) = half_vector(wo, wi) else { return diffuse };
        let cos_h = h.z.max(0.0);
        let norm = if self.normalized { (self.shininess + 8.0) / (8.0 * PI) } else { 1.0 };
        diffuse + self.specular * (norm * cos_h.powf(self.shininess))
    }
}

impl Params for BlinnPhong {
    const NAME: &'static str = "blinn-phong";
    const KEYS: &'static [Key] = &[
        Key { key: "ks", doc: "specular colour k_s (grey), 0..=1, default 0.04" },
        Key { key: "n", doc: "exponent n, 0..=100000, default 64" },
        Key {
            key: "normalized",
            doc: "normalized lobe (n+8)/(8π) (true) or the slides' unnormalized one, default true",
        },
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        match key {
            "ks" => self.specular = Color::splat(number(value, 0.0, 1.0)?),
            "n" => self.shininess = number(value, 0.0, 100_000.0)?,
            "normalized" => self.normalized = boolean(value)?,
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_keys(f, &[("ks", &self.specular.g), ("n", &self.shininess), ("normalized", &self.normalized)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_value_at_the_mirror_direction() {
        // wi = wo = n: h = n, (h·n)^n = 1; f = kd/π + ks·(n+8)/(8π).
        let b = BlinnPhong { specular: Color::splat(0.5), shininess: 32.0, normalized: true };
        let f = b.eval(Vec3A::Z, Vec3A::Z, Color::BLACK);
        assert!((f.r - 0.5 * 40.0 / (8.0 * PI)).abs() < 1e-6);
        let u = BlinnPhong { normalized: false, ..b };
        assert!((u.eval(Vec3A::Z, Vec3A::Z, Color::BLACK).r - 0.5).abs() < 1e-6);
    }

    #[test]
    fn half_angle_falloff() {
        // wo at 60° from n, wi = n: h at 30°, (cos 30°)^2 = 0.75 for n = 2 (unnormalized).
        let b = BlinnPhong { specular: Color::WHITE, shininess: 2.0, normalized: false };
        let wo = Vec3A::new((60f32).to_radians().sin(), 0.0, (60f32).to_radians().cos());
        let f = b.eval(wo, Vec3A::Z, Color::BLACK);
        assert!((f.g - 0.75).abs() < 1e-5, "{f}");
        // With the diffuse part: + kd/π; kd = 0.3 → 0.75 + 0.3/π.
        let f = b.eval(wo, Vec3A::Z, Color::splat(0.3));
        assert!((f.b - (0.75 + 0.3 / PI)).abs() < 1e-5, "{f}");
    }
}
