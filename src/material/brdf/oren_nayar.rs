//! The Oren-Nayar BRDF: rough diffuse surfaces made of Lambertian V-cavities.

use super::spec::{number, Key, Params};
use super::{above, write_keys, Bxdf};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2};
use std::fmt;

/// Oren & Nayar 1994, "Generalization of Lambert's Reflectance Model" (SIGGRAPH 94), the
/// qualitative model (the course slides' form):
///
/// `f_r = ρ/π · (A + B · max(0, cos(φ_i − φ_o)) · sin α · tan β)`,
/// `A = 1 − 0.5·σ²/(σ² + 0.33)`, `B = 0.45·σ²/(σ² + 0.09)`, `α = max(θ_i, θ_o)`,
/// `β = min(θ_i, θ_o)`,
///
/// with `σ` the standard deviation of the facet slope angle in radians and `ρ` the base colour.
/// At `σ = 0`, `A = 1` and `B = 0`: exactly Lambert. Because `cos(φ_i − φ_o)·sinθ_i·sinθ_o` is
/// the dot product of the two directions' tangent-plane parts and `sin α·sin β = sinθ_i·sinθ_o`,
/// the angular term is evaluated as `max(0, wi_xy·wo_xy) / max(cosθ_i, cosθ_o)` — no
/// trigonometry and no division by a vanishing `cos β`, since `cos β = max(cosθ_i, cosθ_o)`.
/// Reciprocal (symmetric in the two directions). It brightens the rim towards the light (back
/// scattering) and flattens the shading of the lit side, like the Moon.
///
/// Energy: the qualitative model drops the paper's interreflection term and is not exactly
/// normalized. With ρ = 1 its directional albedo rises slightly above 1 at grazing view angles for
/// small σ (measured up to 1.015 at σ = 0.2; the test in `brdf/tests.rs` bounds it by 1.02) and
/// falls below 1 for large σ (0.56 at normal incidence for σ = π/2).
///
/// Keys (`--brdf oren-nayar:sigma=0.3`): `sigma` facet slope deviation σ in radians (0..=π/2,
/// default 0.3 ≈ 17°).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrenNayar {
    /// Standard deviation `σ` of the facet slope angle, in radians.
    pub sigma: f32,
}

impl Default for OrenNayar {
    fn default() -> Self {
        OrenNayar { sigma: 0.3 }
    }
}

impl OrenNayar {
    /// The coefficients `(A, B)` of the qualitative model for this `σ`.
    #[inline]
    pub fn coefficients(&self) -> (f32, f32) {
        let s2 = self.sigma * self.sigma;
        (1.0 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09))
    }
}

impl Bxdf for OrenNayar {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let (a, b) = self.coefficients();
        let cos_dphi_sin_sin = (wi.x * wo.x + wi.y * wo.y).max(0.0);
        let term = cos_dphi_sin_sin / wi.z.max(wo.z);
        base_color * (FRAC_1_PI * (a + b * term))
    }
}

impl Params for OrenNayar {
    const NAME: &'static str = "oren-nayar";
    const KEYS: &'static [Key] =
        &[Key { key: "sigma", doc: "facet slope standard deviation σ in radians, 0 (Lambert) ..= π/2, default 0.3" }];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        match key {
            "sigma" => self.sigma = number(value, 0.0, FRAC_PI_2)?,
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_keys(f, &[("sigma", &self.sigma)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_deg(theta: f32, phi: f32) -> Vec3A {
        let (t, p) = (theta.to_radians(), phi.to_radians());
        Vec3A::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
    }

    #[test]
    fn hand_computed_values() {
        // σ = 0.5: σ² = 0.25, A = 1 − 0.5·0.25/0.58, B = 0.45·0.25/0.34.
        let (a, b) = (1.0 - 0.5 * 0.25 / 0.58, 0.45 * 0.25 / 0.34);
        let on = OrenNayar { sigma: 0.5 };
        // θ_i = 60°, θ_o = 30°, same azimuth: α = 60°, β = 30°, sin 60°·tan 30° = ½ exactly.
        let f = on.eval(at_deg(30.0, 45.0), at_deg(60.0, 45.0), Color::WHITE);
        let expected = (a + b * 0.5) / std::f32::consts::PI;
        assert!((f.r - expected).abs() < 1e-6, "{f} vs {expected}");
        // Opposite azimuths: cos(Δφ) = −1 → max(0, ·) = 0 → A/π.
        let f = on.eval(at_deg(30.0, 45.0), at_deg(60.0, 225.0), Color::WHITE);
        assert!((f.r - a / std::f32::consts::PI).abs() < 1e-6, "{f}");
        // Azimuths 60° apart: cos = ½ → (A + B·½·½)/π.
        let f = on.eval(at_deg(30.0, 0.0), at_deg(60.0, 60.0), Color::WHITE);
        assert!((f.r - (a + b * 0.25) / std::f32::consts::PI).abs() < 1e-6, "{f}");
    }
}
