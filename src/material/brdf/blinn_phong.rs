//! The Blinn-Phong BRDF: a Lambertian base plus a glossy lobe around the half vector.

use super::Bxdf;
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};

/// Blinn 1977, "Models of Light Reflection for Computer Synthesized Pictures":
/// `f_r = k_d/π + k_s · N(n) · (h·n)^n` with `h = normalize(wi + wo)`.
///
/// `N(n) = (n + 8)/(8π)` when `normalized` (the energy-normalized lobe: Akenine-Möller, Haines,
/// Hoffman, *Real-Time Rendering* 3rd ed., eq. 7.49) — the lobe then reflects about `k_s` of
/// normally incident light whatever the exponent — or `N = 1` for the course slides' unnormalized
/// form `p_s·(h·n)^n` (bright, wide lobes at low `n`, dim highlights at high `n`).
/// `k_d` is the material's base colour.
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
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Color::BLACK;
        }
        let h = (wo + wi).normalize_or_zero();
        let cos_h = h.z.max(0.0);
        let norm = if self.normalized { (self.shininess + 8.0) / (8.0 * PI) } else { 1.0 };
        base_color * FRAC_1_PI + self.specular * (norm * cos_h.powf(self.shininess))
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
    }
}
