//! The Cook-Torrance microfacet BRDF with Beckmann or GGX facets, Schlick's Fresnel and the
//! V-cavity or Smith masking-shadowing term, parametrised like glTF 2.0's metallic-roughness PBR.

use super::spec::{choice, number, Key, Params};
use super::{above, half_vector, schlick_fresnel, schlick_weight, write_keys, Bxdf, MIN_COS};
use crate::color::Color;
use crate::material::ext::{charlie_brdf, coat_weight, sheen_albedo, ExtSample};
use crate::numerics::orthonormal_basis;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};
use std::fmt;

/// The microfacet normal distribution `D(h)`, normalized so that `∫ D(h)·(n·h) dω_h = 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetDistribution {
    /// Beckmann 1963 (Cook & Torrance 1982's choice):
    /// `D = exp(−tan²θ_h/α²) / (π α² cos⁴θ_h)` (Walter et al. 2007, eq. 25).
    Beckmann,
    /// Trowbridge & Reitz 1975, "GGX" in Walter et al. 2007 (eq. 33):
    /// `D = α² / (π (1 + (α² − 1) cos²θ_h)²)`. Longer tails; glTF's choice.
    Ggx,
}

/// The masking-shadowing (geometric attenuation) term `G(wo, wi)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Masking {
    /// The course slides' / Cook & Torrance 1982's (after Torrance & Sparrow 1967 and Blinn
    /// 1977) V-cavity term `G = min(1, 2(n·h)(n·wo)/(wo·h), 2(n·h)(n·wi)/(wo·h))`. It does not
    /// depend on the roughness; Heitz 2014, "Understanding the Masking-Shadowing Function in
    /// Microfacet-Based BRDFs" (JCGT 3(2)), shows it is a valid masking function (of a V-groove
    /// microsurface).
    VCavity,
    /// Smith's height-correlated masking-shadowing (Heitz 2014):
    /// `G = 1/(1 + Λ(wo) + Λ(wi))`, with GGX's exact `Λ = (√(1 + α² tan²θ) − 1)/2` (Heitz 2014)
    /// and, for Beckmann, `Λ = 1/G₁ − 1` from Walter et al. 2007's rational fit of `G₁`
    /// (eq. 27). glTF's choice (with GGX).
    Smith,
}

/// Cook & Torrance 1982, "A Reflectance Model for Computer Graphics" (ACM TOG 1(1)), in the
/// normalization of Walter, Marschner, Li, Torrance 2007 ("Microfacet Models for Refraction
/// through Rough Surfaces", eq. 20):
///
/// `f_r = (1 − F)·(1 − metallic)·base/π + F·D(h)·G(wo, wi) / (4 (n·wo)(n·wi))`,
/// `F = F₀ + (1 − F₀)(1 − wo·h)⁵` (Schlick 1994), `F₀ = mix(f0, base, metallic)`.
///
/// (Cook & Torrance wrote `π` where a normalized `D` needs 4; with their unnormalized Beckmann
/// `D` the two agree up to that constant.) The parameters are glTF 2.0's metallic-roughness
/// material (glTF 2.0 specification, Appendix B): `α = roughness²`, dielectric `F₀ = 0.04`
/// (η = 1.5), metals take `F₀` from the base colour and have no diffuse part, and the diffuse part
/// is weighted by `1 − F` — so a glTF material maps onto this model one to one (with `ggx` and
/// `smith`). `α` is kept ≥ 10⁻³: a perfect mirror is the material's `reflectivity`, not a BRDF.
///
/// Reciprocal (`wo·h = wi·h`; `D`, `G` symmetric). Energy: the specular part alone conserves
/// energy — single scattering loses some at high roughness (no multiple-scattering compensation)
/// and never gains any — so metals do (tested with base colour 1). The dielectric combination does
/// not quite: `1 − F` is taken at each pair's half vector, not from the energy the specular lobe
/// actually reflects, so with a bright base colour the directional albedo exceeds 1 at grazing
/// view angles (measured 1.15 at 89° for GGX-Smith, roughness ½, white; up to 1.65 for Beckmann
/// V-cavity, roughness 0.3). That is glTF's own approximation, kept as the default so glTF assets
/// look as their authors saw them; at normal incidence it is ≤ 1. [`DiffuseMix::Coupled`]
/// (`diffuse=coupled`) uses Ashikhmin & Shirley's coupled diffuse term instead, which conserves
/// energy (measured ≤ 0.971 with a white base colour, both distributions, both masking terms).
///
/// Keys (`--brdf cook-torrance:roughness=0.4,metallic=0,d=ggx,g=v-cavity`): `roughness`
/// (perceptual, 0..=1, α = roughness², default 0.4), `metallic` (0..=1, default 0), `f0`
/// dielectric reflectance at normal incidence (0..=1, default 0.04), `d` = `ggx` | `beckmann`
/// (default ggx), `g` = `v-cavity` | `smith` (default v-cavity, the slides' term), `diffuse` =
/// `gltf` | `coupled` (default gltf).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CookTorrance {
    /// Perceptual roughness; `α = roughness²`.
    pub roughness: f32,
    /// Metalness: 0 dielectric, 1 metal (blends F₀ and the diffuse part).
    pub metallic: f32,
    /// Dielectric reflectance at normal incidence.
    pub f0: f32,
    /// Facet distribution.
    pub distribution: MicrofacetDistribution,
    /// Masking-shadowing term.
    pub masking: Masking,
    /// How the diffuse part shares the light with the specular one.
    pub diffuse: DiffuseMix,
}

/// How [`CookTorrance`]'s diffuse part is weighted against the specular part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffuseMix {
    /// glTF 2.0 (Appendix B): `(1 − F(wo·h))·(1 − metallic)·base/π`.
    Gltf,
    /// Ashikhmin & Shirley 2000's coupled diffuse term (after Shirley et al. 1997):
    /// `28/(23π)·(1 − F₀)(1 − (1 − n·wi/2)⁵)(1 − (1 − n·wo/2)⁵)·(1 − metallic)·base` — the diffuse
    /// substrate receives what the specular interface does not reflect, as a function of the
    /// two directions' own angles.
    Coupled,
}

impl Default for CookTorrance {
    fn default() -> Self {
        CookTorrance {
            roughness: 0.4,
            metallic: 0.0,
            f0: 0.04,
            distribution: MicrofacetDistribution::Ggx,
            masking: Masking::VCavity,
            diffuse: DiffuseMix::Gltf,
        }
    }
}

/// Smallest `α` (a mirror is not a BRDF).
const MIN_ALPHA: f32 = 1e-3;

impl CookTorrance {
    /// `α = roughness²`, at least 10⁻³.
    #[inline]
    pub fn alpha(&self) -> f32 {
        (self.roughness * self.roughness).max(MIN_ALPHA)
    }

    /// The facet distribution `D(h)` for a unit half vector with `h_z > 0`.
    ///
    /// `sin²θ_h` is taken as `h_x² + h_y²`, not `1 − cos²θ_h`: near the peak of a sharp lobe the
    /// latter cancels catastrophically in `f32` (a 1 % error in GGX's `1 + (α² − 1)cos²θ_h` at
    /// `α = 0.0025`).
    #[inline]
    pub fn d(&self, h: Vec3A) -> f32 {
        let a2 = self.alpha() * self.alpha();
        let (c2, s2) = (h.z * h.z, h.x * h.x + h.y * h.y);
        match self.distribution {
            MicrofacetDistribution::Beckmann => {
                let e = (-s2 / (c2 * a2)).exp();
                // e underflows to 0 long before c2² does (no 0/0 at grazing h).
                if e == 0.0 {
                    0.0
                } else {
                    e / (PI * a2 * c2 * c2)
                }
            }
            MicrofacetDistribution::Ggx => {
                let q = s2 + a2 * c2;
                a2 / (PI * q * q)
            }
        }
    }

    /// Smith's `Λ` for the unit direction `w` (`w_z` clamped to [`MIN_COS`]).
    #[inline]
    fn lambda(&self, w: Vec3A) -> f32 {
        let a = self.alpha();
        let c = w.z.max(MIN_COS);
        let tan2 = (w.x * w.x + w.y * w.y) / (c * c);
        match self.distribution {
            MicrofacetDistribution::Ggx => 0.5 * ((1.0 + a * a * tan2).sqrt() - 1.0),
            MicrofacetDistribution::Beckmann => {
                // Walter et al. 2007, eq. 27: with x = 1/(α tanθ), G₁ ≈ (3.535x + 2.181x²) /
                // (1 + 2.276x + 2.577x²) for x < 1.6, else 1.
                let x = 1.0 / (a * tan2.sqrt());
                if x >= 1.6 {
                    0.0
                } else {
                    let g1 = (3.535 * x + 2.181 * x * x) / (1.0 + 2.276 * x + 2.577 * x * x);
                    1.0 / g1 - 1.0
                }
            }
        }
    }

    /// The masking-shadowing term for the unit half vector `h`, the two directions and
    /// `wo·h = wi·h`.
    #[inline]
    pub fn g(&self, h: Vec3A, wo: Vec3A, wi: Vec3A, vh: f32) -> f32 {
        match self.masking {
            Masking::VCavity => {
                let (nv, nl) = (wo.z.max(MIN_COS), wi.z.max(MIN_COS));
                (2.0 * h.z * nv / vh).min(2.0 * h.z * nl / vh).min(1.0)
            }
            Masking::Smith => 1.0 / (1.0 + self.lambda(wo) + self.lambda(wi)),
        }
    }
}

impl Bxdf for CookTorrance {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let Some((h, vh)) = half_vector(wo, wi) else { return Color::BLACK };
        let (nv, nl) = (wo.z.max(MIN_COS), wi.z.max(MIN_COS));
        let f0 = Color::splat(self.f0).lerp(base_color, self.metallic);
        let f = schlick_fresnel(f0, vh);
        let diffuse = match self.diffuse {
            DiffuseMix::Gltf => (Color::WHITE - f) * base_color * ((1.0 - self.metallic) * FRAC_1_PI),
            DiffuseMix::Coupled => {
                let k = |c: f32| {
                    let m = 1.0 - 0.5 * c;
                    1.0 - m * m * m * m * m
                };
                (Color::WHITE - f0) * base_color * (28.0 / (23.0 * PI) * (1.0 - self.metallic) * k(nl) * k(nv))
            }
        };
        if h.z <= 0.0 {
            return diffuse;
        }
        let specular = self.d(h) * self.g(h, wo, wi, vh) / (4.0 * nv * nl);
        diffuse + f * specular
    }
}

impl CookTorrance {
    /// The metallic-roughness BRDF with the glTF material extensions of `e`, the clearcoat's
    /// normal `coat_n` given in the same local frame as `wo` and `wi` (z = the base's shading
    /// normal). Layers, bottom up:
    ///
    /// - the base, with `KHR_materials_specular`'s dielectric Fresnel ("Implementation"):
    ///   `F_d = f0_d + (specular − f0_d)(1 − v·h)⁵`, `f0_d = min(f0·specularColor, 1)·specular`
    ///   (`f0` from `KHR_materials_ior`), the metal's `F_m = base + (1 − base)(1 − v·h)⁵`,
    ///   `F = mix(F_d, F_m, metallic)` on the specular lobe and the diffuse weighted by
    ///   `1 − mix(max(F_d), F_m, metallic)` (the extension's `1 − max_value(dielectric_fresnel)`,
    ///   mixed with the metal part as glTF 2.0 Appendix B's implementation mixes `1 − F`);
    /// - `KHR_materials_sheen` ("Albedo-scaling technique"): `sheenColor·f_sheen + base·
    ///   min(1 − max(sheenColor)·E(n·v), 1 − max(sheenColor)·E(n·l))`, Charlie lobe and `E` from
    ///   [`sheen_albedo`];
    /// - `KHR_materials_clearcoat` ("Layering"): `mix(material, f_coat, clearcoat·Fc)`,
    ///   `Fc = 0.04 + 0.96(1 − |v·n_c|)⁵`, `f_coat = D·G/(4|v·n_c||l·n_c|)` with this model's `D`
    ///   and `G` at `α = clearcoatRoughness²` about `n_c`.
    ///
    /// With neutral values (specular 1 and white, no sheen, no coat) this is [`Bxdf::eval`] up to
    /// rounding; sheen colour black and clearcoat 0 leave the base bit for bit.
    #[inline(never)]
    pub fn eval_layered(&self, wo: Vec3A, wi: Vec3A, base_color: Color, e: &ExtSample, coat_n: Vec3A) -> Color {
        let mut f = self.eval_base(wo, wi, base_color, e);
        let sheen_max = e.sheen_color.max_component();
        if sheen_max > 0.0 && above(wo, wi) {
            if let Some((h, _)) = half_vector(wo, wi) {
                let (nv, nl) = (wo.z.max(MIN_COS), wi.z.max(MIN_COS));
                let r = e.sheen_roughness.clamp(0.0, 1.0);
                let sheen = charlie_brdf(r * r, nv, nl, h.z.max(0.0));
                let scale = (1.0 - sheen_max * sheen_albedo(nv, r)).min(1.0 - sheen_max * sheen_albedo(nl, r));
                f = e.sheen_color * sheen + f * scale;
            }
        }
        if e.clearcoat > 0.0 {
            let (cv, cl) = (wo.dot(coat_n), wi.dot(coat_n));
            let fc = coat_weight(e.clearcoat, cv);
            let coat = if cv > 0.0 && cl > 0.0 { self.coat_lobe(wo, wi, e.clearcoat_roughness, coat_n) } else { 0.0 };
            f = f * (1.0 - fc) + Color::splat(coat * fc);
        }
        f
    }

    /// The base layer of [`Self::eval_layered`].
    #[inline]
    fn eval_base(&self, wo: Vec3A, wi: Vec3A, base_color: Color, e: &ExtSample) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let Some((h, vh)) = half_vector(wo, wi) else { return Color::BLACK };
        let (nv, nl) = (wo.z.max(MIN_COS), wi.z.max(MIN_COS));
        let w = schlick_weight(vh);
        let m = self.metallic;
        let f0_d = (e.specular_color * self.f0).map(|c| c.min(1.0)) * e.specular;
        let f_d = f0_d + (Color::splat(e.specular) - f0_d) * w;
        let f_m = base_color + (Color::WHITE - base_color) * w;
        let f = f_d.lerp(f_m, m);
        let diffuse = match self.diffuse {
            DiffuseMix::Gltf => {
                (Color::WHITE - Color::splat(f_d.max_component()).lerp(f_m, m)) * base_color * ((1.0 - m) * FRAC_1_PI)
            }
            DiffuseMix::Coupled => {
                let k = |c: f32| {
                    let q = 1.0 - 0.5 * c;
                    1.0 - q * q * q * q * q
                };
                let f0 = Color::splat(f0_d.max_component()).lerp(base_color, m);
                (Color::WHITE - f0) * base_color * (28.0 / (23.0 * PI) * (1.0 - m) * k(nl) * k(nv))
            }
        };
        if h.z <= 0.0 {
            return diffuse;
        }
        diffuse + f * (self.d(h) * self.g(h, wo, wi, vh) / (4.0 * nv * nl))
    }

    /// `D·G/(4 (n_c·v)(n_c·l))` of this model at perceptual roughness `roughness` about the unit
    /// normal `n` (both directions above it).
    fn coat_lobe(&self, wo: Vec3A, wi: Vec3A, roughness: f32, n: Vec3A) -> f32 {
        let coat = CookTorrance { roughness, ..*self };
        // Into a frame with z = n: D and G are isotropic, so the azimuth of the frame is free.
        let (wo, wi) = if n == Vec3A::Z {
            (wo, wi)
        } else {
            let (t, b) = orthonormal_basis(n);
            let local = |w: Vec3A| Vec3A::new(w.dot(t), w.dot(b), w.dot(n));
            (local(wo), local(wi))
        };
        let Some((h, vh)) = half_vector(wo, wi) else { return 0.0 };
        if h.z <= 0.0 {
            return 0.0;
        }
        let (nv, nl) = (wo.z.max(MIN_COS), wi.z.max(MIN_COS));
        coat.d(h) * coat.g(h, wo, wi, vh) / (4.0 * nv * nl)
    }
}

impl Params for CookTorrance {
    const NAME: &'static str = "cook-torrance";
    const KEYS: &'static [Key] = &[
        Key { key: "roughness", doc: "perceptual roughness (glTF), α = roughness², 0..=1, default 0.4" },
        Key { key: "metallic", doc: "metalness (glTF): F₀ = mix(f0, base, metallic), diffuse × (1 − metallic), 0..=1, default 0" },
        Key { key: "f0", doc: "dielectric reflectance at normal incidence, 0..=1, default 0.04 (η = 1.5)" },
        Key { key: "d", doc: "facet distribution: ggx or beckmann, default ggx" },
        Key { key: "g", doc: "masking-shadowing: v-cavity (min(1, G_in, G_out), the slides') or smith (height-correlated), default v-cavity" },
        Key { key: "diffuse", doc: "diffuse weighting: gltf ((1 − F)·base/π) or coupled (Ashikhmin-Shirley's, energy-conserving), default gltf" },
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        match key {
            "roughness" => self.roughness = number(value, 0.0, 1.0)?,
            "metallic" => self.metallic = number(value, 0.0, 1.0)?,
            "f0" => self.f0 = number(value, 0.0, 1.0)?,
            "d" => {
                self.distribution = [MicrofacetDistribution::Ggx, MicrofacetDistribution::Beckmann]
                    [choice(value, &["ggx", "beckmann"])?]
            }
            "g" => self.masking = [Masking::VCavity, Masking::Smith][choice(value, &["v-cavity", "smith"])?],
            "diffuse" => self.diffuse = [DiffuseMix::Gltf, DiffuseMix::Coupled][choice(value, &["gltf", "coupled"])?],
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = match self.distribution {
            MicrofacetDistribution::Ggx => "ggx",
            MicrofacetDistribution::Beckmann => "beckmann",
        };
        let g = match self.masking {
            Masking::VCavity => "v-cavity",
            Masking::Smith => "smith",
        };
        write_keys(
            f,
            &[
                ("roughness", &self.roughness),
                ("metallic", &self.metallic),
                ("f0", &self.f0),
                ("d", &d),
                ("g", &g),
                ("diffuse", &if self.diffuse == DiffuseMix::Gltf { "gltf" } else { "coupled" }),
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, rel: f32) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-6)
    }

    #[test]
    fn normal_incidence_metal() {
        // wi = wo = n: h = n, n·h = v·h = 1. D(1) = α²/(π(1 + α² − 1)²) = 1/(π α²) for GGX and
        // exp(0)/(π α² · 1) = 1/(π α²) for Beckmann. G = min(1, 2, 2) = 1. F = F₀ = base
        // (metallic = 1, (1 − 1)⁵ = 0). roughness ½ → α = ¼ → f = base/(4π·(1/16)) = 4·base/π.
        let base = Color::new(1.0, 0.5, 0.25);
        for d in [MicrofacetDistribution::Ggx, MicrofacetDistribution::Beckmann] {
            let ct = CookTorrance { roughness: 0.5, metallic: 1.0, distribution: d, ..Default::default() };
            let f = ct.eval(Vec3A::Z, Vec3A::Z, base);
            for c in 0..3 {
                assert!(close(f[c], 4.0 * base[c] / PI, 1e-5), "{d:?}: {f}");
            }
        }
    }

    #[test]
    fn coupled_diffuse_at_normal_incidence() {
        // wi = wo = n, metallic 0, base 1: diffuse = 28/(23π)·(1 − 0.04)·(1 − (1 − ½)⁵)²
        // = 28/(23π)·0.96·(31/32)²; specular = F₀·D·G/(4·1·1) = 0.04·(1/(π α²))/4, α = ¼.
        let ct = CookTorrance { roughness: 0.5, diffuse: DiffuseMix::Coupled, ..Default::default() };
        let expected = 28.0 / (23.0 * PI) * 0.96 * (31.0f32 / 32.0).powi(2) + 0.04 * 16.0 / PI / 4.0;
        let f = ct.eval(Vec3A::Z, Vec3A::Z, Color::WHITE);
        assert!(close(f.r, expected, 1e-5), "{f} vs {expected}");
        // Metals have no diffuse part in either mix.
        let metal = CookTorrance { metallic: 1.0, ..ct };
        let gltf = CookTorrance { diffuse: DiffuseMix::Gltf, ..metal };
        assert_eq!(metal.eval(Vec3A::Z, Vec3A::Z, Color::WHITE), gltf.eval(Vec3A::Z, Vec3A::Z, Color::WHITE));
    }

    #[test]
    fn beckmann_off_peak_dielectric() {
        // wo = n, h at 30° in the x-z plane → wi = 2(n·h)h − n = (2·cos30·sin30, 0, 2cos²30 − 1)
        // = (0.8660254, 0, 0.5). n·h = v·h = cos 30°, n·wi = ½.
        // V-cavity: 2·cos30·1/cos30 = 2, 2·cos30·½/cos30 = 1 → G = 1.
        // Beckmann, α = ½: tan²30° = ⅓, cos⁴30° = 9/16: D = e^(−4/3)/(π·¼·9/16).
        // F = 0.04 + 0.96(1 − cos30°)⁵; base black → no diffuse; f = F·D/(4·1·½).
        let ct = CookTorrance {
            roughness: 0.5f32.sqrt(),
            distribution: MicrofacetDistribution::Beckmann,
            ..Default::default()
        };
        let cos30 = 3f64.sqrt() / 2.0;
        let d = (-4.0f64 / 3.0).exp() / (std::f64::consts::PI * 0.25 * 9.0 / 16.0);
        let fr = 0.04 + 0.96 * (1.0 - cos30).powi(5);
        let expected = (fr * d / 2.0) as f32;
        let f = ct.eval(Vec3A::Z, Vec3A::new(0.8660254, 0.0, 0.5), Color::BLACK);
        assert!(close(f.r, expected, 1e-4), "{f} vs {expected}");
        // The dielectric diffuse part: (1 − F)·base/π at the same point, base = 1.
        let fd = ct.eval(Vec3A::Z, Vec3A::new(0.8660254, 0.0, 0.5), Color::WHITE);
        let expected = expected + ((1.0 - fr) / std::f64::consts::PI) as f32;
        assert!(close(fd.r, expected, 1e-4), "{fd} vs {expected}");
    }

    #[test]
    fn ggx_smith_against_hand_values() {
        // wo = wi at 60° from n on opposite azimuths: h = n, D = 1/(π α²).
        // GGX Λ(60°) = (√(1 + α² tan²60°) − 1)/2 = (√(1 + 3α²) − 1)/2; α = ½ → (√1.75 − 1)/2.
        // G = 1/(1 + 2Λ) = 1/√1.75. F: v·h = ½ → 0.04 + 0.96/32 = 0.07.
        // f = 0.07·(1/(π/4))·(1/√1.75)/(4·½·½).
        let ct = CookTorrance { roughness: 0.5f32.sqrt(), masking: Masking::Smith, ..Default::default() };
        let s = 0.75f32.sqrt();
        let f = ct.eval(Vec3A::new(s, 0.0, 0.5), Vec3A::new(-s, 0.0, 0.5), Color::BLACK);
        let expected = 0.07 * (4.0 / PI) / 1.75f32.sqrt();
        assert!(close(f.g, expected, 1e-4), "{f} vs {expected}");
        // The V-cavity at the same point: 2·1·½/½ = 2 → G = 1.
        let vc = CookTorrance { masking: Masking::VCavity, ..ct };
        let f = vc.eval(Vec3A::new(s, 0.0, 0.5), Vec3A::new(-s, 0.0, 0.5), Color::BLACK);
        assert!(close(f.g, 0.07 * 4.0 / PI, 1e-4), "{f}");
    }

    fn ggx_smith(roughness: f32) -> CookTorrance {
        CookTorrance { roughness, masking: Masking::Smith, ..Default::default() }
    }

    /// wo = n and wi at 60° from n in the x-z plane.
    fn sixty() -> (Vec3A, Vec3A) {
        (Vec3A::Z, Vec3A::new(0.75f32.sqrt(), 0.0, 0.5))
    }

    #[test]
    fn clearcoat_zero_and_sheen_black_leave_the_base_bit_for_bit() {
        let ct = ggx_smith(0.6);
        let base = Color::new(0.8, 0.4, 0.2);
        let neutral = ExtSample::default();
        let tilted = Vec3A::new(0.3, 0.0, 0.9).normalize();
        let (wo, wi) = sixty();
        let f = ct.eval_layered(wo, wi, base, &neutral, Vec3A::Z);
        // Clearcoat 0 with a roughness and a tilted coat normal; sheen black with a roughness.
        let coat0 = ExtSample { clearcoat: 0.0, clearcoat_roughness: 0.3, coat_normal: Some(tilted), ..neutral };
        assert_eq!(ct.eval_layered(wo, wi, base, &coat0, tilted), f);
        let sheen0 = ExtSample { sheen_color: Color::BLACK, sheen_roughness: 0.5, ..neutral };
        assert_eq!(ct.eval_layered(wo, wi, base, &sheen0, Vec3A::Z), f);
        // The neutral layered model is the core one up to rounding.
        let core = ct.eval(wo, wi, base);
        for c in 0..3 {
            assert!(close(f[c], core[c], 1e-6), "{f} vs {core}");
        }
    }

    #[test]
    fn a_full_clearcoat_at_normal_incidence() {
        // wo = wi = n, base roughness 1 (α = 1), coat roughness ½ (α_c = ¼), black base colour,
        // metallic 0. Base: diffuse 0, specular F₀·D·G/4 = 0.04·(1/π)·1/4 = 0.01/π (GGX D(n) =
        // 1/(πα²), Smith Λ(n) = 0). Coat: Fc = 0.04 (|v·n| = 1), lobe D·G/4 = (16/π)/4 = 4/π.
        // f = base·(1 − 0.04) + 0.04·4/π = (0.0096 + 0.16)/π.
        let ct = ggx_smith(1.0);
        let e = ExtSample { clearcoat: 1.0, clearcoat_roughness: 0.5, ..Default::default() };
        let f = ct.eval_layered(Vec3A::Z, Vec3A::Z, Color::BLACK, &e, Vec3A::Z);
        assert!(close(f.r, 0.1696 / PI, 1e-5) && f.r == f.g && f.g == f.b, "{f}");
        // Without the base's specular (KHR_materials_specular 0) only the coat's GGX lobe with
        // F₀ = 0.04 is left: 0.16/π.
        let bare = ExtSample { specular: 0.0, has_specular: true, ..e };
        let f = ct.eval_layered(Vec3A::Z, Vec3A::Z, Color::BLACK, &bare, Vec3A::Z);
        assert!(close(f.r, 0.16 / PI, 1e-5), "{f}");
        // A coat normal facing away from the light has no lobe: only the base, weighted by 1 − Fc.
        let away = Vec3A::new(0.0, -1.0, -0.1).normalize();
        let f = ct.eval_layered(Vec3A::Z, Vec3A::Z, Color::BLACK, &e, away);
        assert!(f.r < 0.01 / PI, "{f}");
    }

    #[test]
    fn specular_factor_and_colour() {
        // specular 0: the dielectric has no specular lobe and a full diffuse weight: base/π at
        // any pair of directions.
        let ct = ggx_smith(0.5);
        let base = Color::new(0.8, 0.4, 0.2);
        let (wo, wi) = sixty();
        let none = ExtSample { specular: 0.0, has_specular: true, ..Default::default() };
        assert_eq!(ct.eval_layered(wo, wi, base, &none, Vec3A::Z), base * FRAC_1_PI);
        // A metal keeps its lobe: the specular extension changes the dielectric only.
        let metal = CookTorrance { metallic: 1.0, ..ct };
        let m = metal.eval_layered(wo, wi, base, &none, Vec3A::Z);
        let core = metal.eval(wo, wi, base);
        for c in 0..3 {
            assert!(close(m[c], core[c], 1e-6), "{m} vs {core}");
        }
        // specularColor (2, 1, 0) at normal incidence, white base, α = ¼: F_d = 0.04·(2, 1, 0)
        // = (0.08, 0.04, 0), the lobe D·G/4 = 4/π, the diffuse weight 1 − max(F_d) = 0.92:
        // f = (0.32, 0.16, 0)/π + 0.92/π.
        let tint = ExtSample { specular_color: Color::new(2.0, 1.0, 0.0), has_specular: true, ..Default::default() };
        let f = ct.eval_layered(Vec3A::Z, Vec3A::Z, Color::WHITE, &tint, Vec3A::Z);
        let want = [1.24 / PI, 1.08 / PI, 0.92 / PI];
        for c in 0..3 {
            assert!(close(f[c], want[c], 1e-5), "{f} vs {want:?}");
        }
    }

    #[test]
    fn sheen_over_a_black_base() {
        // Base black and specular 0: only the sheen: sheenColor·f_sheen, with sheen roughness 1
        // at wo = n, n·l = ½: f_sheen = 0.0698031 (ext.rs, charlie_lobe_against_hand_values).
        let ct = ggx_smith(0.5);
        let e = ExtSample {
            specular: 0.0,
            has_specular: true,
            sheen_color: Color::new(1.0, 0.5, 0.25),
            sheen_roughness: 1.0,
            ..Default::default()
        };
        let (wo, wi) = sixty();
        let f = ct.eval_layered(wo, wi, Color::BLACK, &e, Vec3A::Z);
        for (c, k) in [1.0, 0.5, 0.25].into_iter().enumerate() {
            assert!(close(f[c], 0.0698031 * k, 1e-5), "{f}");
        }
        // Over a white diffuse base the base is scaled down by 1 − max(sheenColor)·E(·) < 1.
        let d = ExtSample { specular: 0.0, has_specular: true, sheen_color: Color::WHITE, sheen_roughness: 1.0, ..e };
        let f = ct.eval_layered(wo, wi, Color::WHITE, &d, Vec3A::Z);
        assert!(f.r > 0.0698031 && f.r < 0.0698031 + FRAC_1_PI, "{f}");
    }

    #[test]
    fn smaller_roughness_sharpens_the_lobe() {
        // Peak (h = n) grows and the half-maximum angle of h shrinks as roughness → 0, for both
        // distributions. The lobe is the reflected radiance f·cosθ_i for wo = n; its half-width
        // is found by scanning θ_h (wi = wo mirrored about h).
        for d in [MicrofacetDistribution::Ggx, MicrofacetDistribution::Beckmann] {
            let mut last_peak = 0.0;
            let mut last_width = f32::INFINITY;
            for roughness in [0.8f32, 0.5, 0.3, 0.15, 0.05] {
                let ct = CookTorrance { roughness, distribution: d, ..Default::default() };
                let f_at = |th: f32| {
                    let h = Vec3A::new(th.sin(), 0.0, th.cos());
                    let wi = h * (2.0 * h.z) - Vec3A::Z;
                    ct.eval(Vec3A::Z, wi, Color::BLACK).r * wi.z.max(0.0)
                };
                let peak = f_at(0.0);
                let width = (1..10_000).map(|i| i as f32 * 0.785e-4).find(|&th| f_at(th) < 0.5 * peak).unwrap();
                assert!(peak > last_peak * 1.5, "{d:?} r {roughness}: peak {peak} after {last_peak}");
                assert!(width < last_width * 0.8, "{d:?} r {roughness}: width {width} after {last_width}");
                last_peak = peak;
                last_width = width;
            }
        }
    }
}
