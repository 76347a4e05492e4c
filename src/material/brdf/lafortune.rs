//! Lafortune's generalized cosine lobes.

use super::spec::{number, Key, Params};
use super::{above, write_keys, Bxdf};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};
use std::fmt;

/// One generalized cosine lobe `ρ_s · (n + 2)/(2π) · max(0, C_x u_x v_x + C_y u_y v_y + C_z u_z v_z)^n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LafortuneLobe {
    /// `C_x` (tangent).
    pub cx: f32,
    /// `C_y` (bitangent).
    pub cy: f32,
    /// `C_z` (normal).
    pub cz: f32,
    /// Exponent `n`.
    pub n: f32,
    /// Albedo `ρ_s` of the lobe at normal incidence (for `|C_x| = |C_y| = |C_z| = 1`).
    pub rho: f32,
}

impl LafortuneLobe {
    /// The Phong lobe around the mirror direction (`C_x = C_y = −1`, `C_z = 1`).
    pub fn phong(n: f32, rho: f32) -> Self {
        LafortuneLobe { cx: -1.0, cy: -1.0, cz: 1.0, n, rho }
    }

    /// The lobe's value for `u = wi`, `v = wo`.
    #[inline]
    pub fn eval(&self, u: Vec3A, v: Vec3A) -> f32 {
        let dot = self.cx * u.x * v.x + self.cy * u.y * v.y + self.cz * u.z * v.z;
        if dot <= 0.0 {
            return 0.0;
        }
        self.rho * (self.n + 2.0) / (2.0 * PI) * dot.powf(self.n)
    }
}

/// The most lobes a [`Lafortune`] BRDF holds (the paper fits up to three).
pub const MAX_LOBES: usize = 3;

/// Lafortune, Foo, Torrance, Greenberg 1997, "Non-Linear Approximation of Reflectance
/// Functions" (SIGGRAPH 97): a diffuse term plus generalized cosine lobes,
///
/// `f_r = ρ_d/π + Σ_i ρ_s,i · (n_i + 2)/(2π) · max(0, C_x,i u_x v_x + C_y,i u_y v_y + C_z,i u_z v_z)^n_i`,
///
/// `u = wi`, `v = wo` in the local frame. `C_x = C_y = −1, C_z = 1` is the Phong lobe around
/// the mirror direction (`−u_x v_x − u_y v_y + u_z v_z = cos` of the angle between `v` and
/// `u`'s mirror image); `|C_x| < C_z` tilts it towards the horizon (off-specular reflection);
/// `C_x = C_y > 0` reflects back towards the light (retro-reflection); `C_x ≠ C_y` makes it
/// anisotropic along the tangent. The paper folds the lobe's scale into the magnitude of `C`; here
/// the normalization `(n + 2)/(2π)` (Lafortune & Willems 1994, "Using the Modified Phong
/// Reflectance Model for Physically Based Rendering") is explicit, so that `ρ_s` is the
/// lobe's albedo at normal incidence for `|C_x| = |C_y| = |C_z| = 1` and `|C| ≤ 1` keeps it there
/// or below. `ρ_d` is the base colour. Reciprocal (symmetric in `u`, `v`).
///
/// Energy-conserving for `|C_i| ≤ 1` and `ρ_d + Σρ_s ≤ 1`: for a fixed `v` the lobe is
/// `ρ_s (n+2)/(2π) |c|ⁿ max(0, u·ĉ)ⁿ` with `c = (C_x v_x, C_y v_y, C_z v_z)`, `|c| ≤ |v| = 1` —
/// a Phong lobe around `ĉ` scaled by `|c|ⁿ ≤ 1`, whose cosine-weighted integral over the upper
/// hemisphere is largest, `2π/(n+2)`, when `ĉ` is the normal. The energy test measures Phong,
/// retro-reflective, off-specular, scaled and anisotropic lobes at most at `ρ_s`.
///
/// Keys (`--brdf lafortune:cx=-1,cy=-1,cz=1,n=30,rs=0.2`) set one lobe: `cx`, `cy`, `cz`
/// (−1..=1, default −1, −1, 1: Phong), `n` (0..=100000, default 30), `rs` (0..=1, default 0.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lafortune {
    lobes: [LafortuneLobe; MAX_LOBES],
    count: usize,
}

impl Default for Lafortune {
    fn default() -> Self {
        Lafortune::new(&[LafortuneLobe::phong(30.0, 0.2)]).expect("one lobe")
    }
}

impl Lafortune {
    /// A BRDF of up to [`MAX_LOBES`] lobes over the diffuse base colour; `None` for more.
    pub fn new(lobes: &[LafortuneLobe]) -> Option<Self> {
        if lobes.len() > MAX_LOBES {
            return None;
        }
        let mut l = Lafortune { lobes: [LafortuneLobe::phong(1.0, 0.0); MAX_LOBES], count: lobes.len() };
        l.lobes[..lobes.len()].copy_from_slice(lobes);
        Some(l)
    }

    /// The lobes.
    pub fn lobes(&self) -> &[LafortuneLobe] {
        &self.lobes[..self.count]
    }
}

impl Bxdf for Lafortune {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let specular: f32 = self.lobes().iter().map(|l| l.eval(wi, wo)).sum();
        base_color * FRAC_1_PI + Color::splat(specular)
    }
}

impl Params for Lafortune {
    const NAME: &'static str = "lafortune";
    const KEYS: &'static [Key] = &[
        Key { key: "cx", doc: "C_x of the lobe (tangent), -1..=1, default -1" },
        Key { key: "cy", doc: "C_y of the lobe (bitangent), -1..=1, default -1" },
        Key { key: "cz", doc: "C_z of the lobe (normal), -1..=1, default 1" },
        Key { key: "n", doc: "exponent of the lobe, 0..=100000, default 30" },
        Key {
            key: "rs",
            doc: "albedo ρ_s of the lobe at normal incidence, 0..=1, default 0.2 (ρ_d is the base colour)",
        },
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        if self.count == 0 {
            self.count = 1;
        }
        let lobe = &mut self.lobes[0];
        match key {
            "cx" => lobe.cx = number(value, -1.0, 1.0)?,
            "cy" => lobe.cy = number(value, -1.0, 1.0)?,
            "cz" => lobe.cz = number(value, -1.0, 1.0)?,
            "n" => lobe.n = number(value, 0.0, 100_000.0)?,
            "rs" => lobe.rho = number(value, 0.0, 1.0)?,
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn check(&self) -> Result<(), String> {
        if self.count > 1 {
            return Err("the command line sets one lobe; build more in code".to_string());
        }
        Ok(())
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = self.lobes.first().copied().unwrap_or(LafortuneLobe::phong(1.0, 0.0));
        write_keys(f, &[("cx", &l.cx), ("cy", &l.cy), ("cz", &l.cz), ("n", &l.n), ("rs", &l.rho)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phong_lobe_value() {
        // n = 2, wo = n, wi at 60°: dot = C_z u_z v_z = cos 60° = ½ → ½² = ¼;
        // lobe = ρ_s (2 + 2)/(2π) · ¼ = ρ_s/(2π); f = ρ_d/π + ρ_s/(2π).
        let l = Lafortune::new(&[LafortuneLobe::phong(2.0, 0.4)]).unwrap();
        let wi = Vec3A::new(0.75f32.sqrt(), 0.0, 0.5);
        let f = l.eval(Vec3A::Z, wi, Color::splat(0.3));
        assert!((f.r - (0.3 / PI + 0.4 / (2.0 * PI))).abs() < 1e-6, "{f}");
    }

    #[test]
    fn retro_and_anisotropic_lobes() {
        // Retro lobe C = (1, 1, 1), n = 1: dot = u·v. wi = wo at 60°: u·v = 1 → ρ(3/(2π)).
        let retro = LafortuneLobe { cx: 1.0, cy: 1.0, cz: 1.0, n: 1.0, rho: 1.0 };
        let w = Vec3A::new(0.75f32.sqrt(), 0.0, 0.5);
        assert!((retro.eval(w, w) - 3.0 / (2.0 * PI)).abs() < 1e-6);
        // Its mirror configuration: u·v = −¾ + ¼ = −½ < 0 → 0.
        assert_eq!(retro.eval(w, Vec3A::new(-w.x, 0.0, 0.5)), 0.0);
        // Anisotropic C = (−1, −0.5, 1), n = 2, mirror pair tilted 60° along y:
        // dot = −0.5·(√¾)(−√¾) + ¼ = 0.375 + 0.25 = 0.625 → ρ·(4/(2π))·0.625².
        let aniso = LafortuneLobe { cx: -1.0, cy: -0.5, cz: 1.0, n: 2.0, rho: 1.0 };
        let (u, v) = (Vec3A::new(0.0, w.x, 0.5), Vec3A::new(0.0, -w.x, 0.5));
        assert!((aniso.eval(u, v) - 2.0 / PI * 0.625 * 0.625).abs() < 1e-6);
    }
}
