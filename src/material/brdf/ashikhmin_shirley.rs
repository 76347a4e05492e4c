//! The Ashikhmin-Shirley anisotropic Phong BRDF.

use super::spec::{number, Key, Params};
use super::{above, half_vector, schlick_weight, write_keys, Bxdf, MIN_COS};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::PI;
use std::fmt;

/// Ashikhmin & Shirley 2000, "An Anisotropic Phong BRDF Model" (Journal of Graphics Tools 5(2)):
///
/// specular: `ρ_s = √((n_u + 1)(n_v + 1)) / (8π) · (n·h)^e / ((h·k)·max(n·k₁, n·k₂)) · F(h·k)`,
/// `e = (n_u (h·u)² + n_v (h·v)²) / (1 − (n·h)²)`, `F = R_s + (1 − R_s)(1 − h·k)⁵`;
///
/// diffuse: `ρ_d = 28 R_d/(23π) · (1 − R_s) · (1 − (1 − n·k₁/2)⁵) · (1 − (1 − n·k₂/2)⁵)`,
///
/// with `u` the tangent (local x), `v` the bitangent, `k₁ = wi`, `k₂ = wo`, `h·k = h·wi = h·wo`;
/// `n_u > n_v` makes the highlight narrower along the tangent, i.e. stretched across it, as on
/// brushed metal. `R_d` is the base colour. The diffuse term is the paper's energy coupling: what
/// the (Fresnel-weighted) specular layer does not reflect is what reaches the diffuse substrate.
/// Reciprocal (every factor is symmetric in the directions). Energy-conserving by design (the
/// lobe's normalization is approximate; the tests in `brdf/tests.rs` measure a directional albedo
/// of at most 0.97 with `R_d = 1`, over exponents 1 to 1000, isotropic and not). At `h = n`,
/// `(n·h)^e = 1` whatever `e`.
///
/// Keys (`--brdf ashikhmin-shirley:rs=0.05,nu=100,nv=100`): `rs` specular reflectance at normal
/// incidence R_s (grey, 0..=1, default 0.05), `n` sets `nu` and `nv`, `nu` and `nv` exponents along
/// the tangent and bitangent (0..=100000, default 100).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AshikhminShirley {
    /// Specular reflectance at normal incidence `R_s`.
    pub specular: f32,
    /// Exponent along the tangent.
    pub nu: f32,
    /// Exponent along the bitangent.
    pub nv: f32,
}

impl Default for AshikhminShirley {
    fn default() -> Self {
        AshikhminShirley { specular: 0.05, nu: 100.0, nv: 100.0 }
    }
}

impl Bxdf for AshikhminShirley {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let rs = self.specular;
        let diffuse_scale =
            28.0 / (23.0 * PI) * (1.0 - rs) * (1.0 - schlick_weight_half(wi.z)) * (1.0 - schlick_weight_half(wo.z));
        let diffuse = base_color * diffuse_scale;
        let Some((h, hk)) = half_vector(wo, wi) else { return diffuse };
        let hxy2 = h.x * h.x + h.y * h.y;
        // (n·h)^e with e = (n_u h_x² + n_v h_y²)/(1 − h_z²); 1 − h_z² = h_x² + h_y² for unit h.
        let lobe = if hxy2 > 1e-12 {
            let e = (self.nu * h.x * h.x + self.nv * h.y * h.y) / hxy2;
            h.z.max(0.0).powf(e)
        } else {
            1.0
        };
        let norm = ((self.nu + 1.0) * (self.nv + 1.0)).sqrt() / (8.0 * PI);
        let fresnel = rs + (1.0 - rs) * schlick_weight(hk);
        let specular = norm * lobe / (hk * wi.z.max(wo.z).max(MIN_COS)) * fresnel;
        diffuse + Color::splat(specular)
    }
}

/// `(1 − c/2)⁵`, the diffuse term's factor.
#[inline]
fn schlick_weight_half(c: f32) -> f32 {
    let m = 1.0 - 0.5 * c;
    let m2 = m * m;
    m2 * m2 * m
}

impl Params for AshikhminShirley {
    const NAME: &'static str = "ashikhmin-shirley";
    const KEYS: &'static [Key] = &[
        Key {
            key: "rs",
            doc: "specular reflectance at normal incidence R_s (grey), 0..=1, default 0.05 (R_d is the base colour)",
        },
        Key { key: "n", doc: "sets nu and nv (isotropic)" },
        Key { key: "nu", doc: "exponent along the tangent, 0..=100000, default 100" },
        Key { key: "nv", doc: "exponent along the bitangent, 0..=100000, default 100" },
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        match key {
            "rs" => self.specular = number(value, 0.0, 1.0)?,
            "n" => {
                self.nu = number(value, 0.0, 100_000.0)?;
                self.nv = self.nu;
            }
            "nu" => self.nu = number(value, 0.0, 100_000.0)?,
            "nv" => self.nv = number(value, 0.0, 100_000.0)?,
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_keys(f, &[("rs", &self.specular), ("nu", &self.nu), ("nv", &self.nv)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_incidence_value() {
        // wi = wo = n: h = n, h·k = 1, (n·h)^e = 1, F(1) = R_s.
        // specular = √(11·11)/(8π)·1/(1·1)·R_s = 11 R_s/(8π);
        // diffuse = 28 R_d/(23π)(1 − R_s)(1 − (½)⁵)² = 28 R_d/(23π)(1 − R_s)(31/32)².
        let a = AshikhminShirley { specular: 0.1, nu: 10.0, nv: 10.0 };
        let f = a.eval(Vec3A::Z, Vec3A::Z, Color::splat(0.5));
        let expected = 11.0 * 0.1 / (8.0 * PI) + 28.0 * 0.5 / (23.0 * PI) * 0.9 * (31.0f32 / 32.0).powi(2);
        assert!((f.r - expected).abs() < 1e-5, "{f} vs {expected}");
    }

    #[test]
    fn anisotropic_off_peak_values() {
        // wo = n, h at 30° towards +x → wi = 2(n·h)h − n = (0.8660254, 0, 0.5). h·u = sin 30° = ½,
        // h·v = 0 → e = n_u·¼/(1 − ¾) = n_u. h·k = cos 30°, max(n·k) = 1.
        // specular = √((n_u+1)(n_v+1))/(8π) · cos30^n_u / cos30 · (R_s + (1 − R_s)(1 − cos30)⁵).
        let a = AshikhminShirley { specular: 0.2, nu: 20.0, nv: 5.0 };
        let c30 = 3f64.sqrt() / 2.0;
        let spec = (21.0f64 * 6.0).sqrt() / (8.0 * std::f64::consts::PI) * c30.powf(20.0) / c30
            * (0.2 + 0.8 * (1.0 - c30).powi(5));
        let f = a.eval(Vec3A::Z, Vec3A::new(0.8660254, 0.0, 0.5), Color::BLACK);
        assert!((f.r as f64 - spec).abs() < 1e-4 * spec, "{f} vs {spec}");
        // Tilted towards +y instead: e = n_v = 5 → cos30^5.
        let spec_y = spec / c30.powf(20.0) * c30.powf(5.0);
        let f = a.eval(Vec3A::Z, Vec3A::new(0.0, 0.8660254, 0.5), Color::BLACK);
        assert!((f.r as f64 - spec_y).abs() < 1e-4 * spec_y, "{f} vs {spec_y}");
    }
}
