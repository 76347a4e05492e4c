//! Schlick's inexpensive BRDF: rational approximations of Fresnel, microfacet distribution and
//! masking, with a continuous diffuse ↔ glossy ↔ specular roughness, anisotropy, and one or two
//! layers.

use super::spec::{boolean, choice, number, Key, Params};
use super::{above, half_vector, schlick_fresnel, write_keys, Bxdf};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::{FRAC_1_PI, PI};
use std::fmt;

/// One layer of [`Schlick`]'s model: its spectral factor `S` and directional factor `D`.
///
/// Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering" (Computer Graphics
/// Forum 13(3)), with `t = n·h`, `u = h·wo` (= `h·wi`), `v = n·wo`, `v' = n·wi` and `w` the cosine
/// of the azimuth of `h` from the anisotropy direction (the tangent, local x):
///
/// - spectral factor (Fresnel approximation): `S(u) = C + (1 − C)(1 − u)⁵`, or `S = C` when
///   `fresnel` is off (the slides: "use either `S = C` or …");
/// - zenith factor `Z(t) = r / (1 + r·t² − t²)²`, roughness `r ∈ [0, 1]`: `Z/π` is a normalized
///   microfacet distribution (`∫ Z/π · t dω_h = 1`; it is Trowbridge-Reitz/GGX with `α² = r`);
/// - azimuth factor `A(w) = √(p / (p² − p²w² + w²))`, isotropy `p ∈ (0, 1]`: 1 at `p = 1`; as
///   `p → 0` the facet normals gather in the plane perpendicular to the tangent (grooves along
///   it), stretching the highlight across the tangent. A's mean over the azimuth is
///   `√p / AGM(1, p)` (an elliptic integral: 0.971 at `p = ½`, 0.744 at `p = 0.1`), below 1: the
///   approximation loses, never gains, energy. At `h = n` the azimuth is undefined; `A = 1` there.
/// - Smith masking approximation `G(v) = v / (r − r·v + v)`;
/// - the glossy directional factor (single scattering off the facets)
///   `B = G(v)G(v')·Z(t)A(w) / (4π·v·v')`; with `reemit`, plus `(1 − G(v)G(v'))/π`: the light
///   the facets shadow, re-emitted diffusely (Schlick's account of multiple scattering as we read
///   it). That term is off by default because it gains energy: the directional albedo reaches
///   1.44 at r = ½ and θ = 89° (measured; `brdf/tests.rs`), as `G(v) → 0` at grazing angles
///   makes it a full Lambertian term on top of the single scattering;
/// - the diffuse ↔ specular continuum: `D = a/π + b·B + c·δ/v'` with `b = 4r(1 − r)`,
///   `a = 1 − b, c = 0` for `r ≥ ½` and `a = 0, c = 1 − b` for `r < ½`: `r = 1` is exactly
///   Lambertian, `r = 0` a perfect mirror.
///
/// `S`, `Z` and `A` are the course slides' formulas; `G`, the `a/b/c` continuum and the re-emission
/// term follow the paper's directional factor as it is commonly implemented (the paper itself was
/// not at hand to check its equation numbers, so none are cited here).
///
/// The mirror (Dirac) part `c·δ` has zero measure, so point lights never see it and [`eval`]
/// leaves it out: a layer with `r < ½` reflects only `b` of its light through `eval`. (The
/// tracer's perfect mirror is the material's `reflectivity`, a separate weight.)
///
/// [`eval`]: Bxdf::eval
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SchlickLayer {
    /// Reflection factor `C` (grey); `None`: the material's base colour.
    pub reflectance: Option<f32>,
    /// Roughness `r ∈ [0, 1]`: 0 a mirror, 1 Lambertian.
    pub roughness: f32,
    /// Isotropy `p ∈ (0, 1]`: 1 isotropic, towards 0 anisotropic along the tangent.
    pub isotropy: f32,
    /// `S(u) = C + (1 − C)(1 − u)⁵` when true, `S = C` when false.
    pub fresnel: bool,
    /// Add the re-emission term `(1 − G(v)G(v'))/π` to `B` (not energy-conserving).
    pub reemit: bool,
}

impl SchlickLayer {
    /// The spectral factor `S(u)`.
    #[inline]
    pub fn spectral(&self, base_color: Color, u: f32) -> Color {
        let c = self.reflectance.map_or(base_color, Color::splat);
        if self.fresnel {
            schlick_fresnel(c, u)
        } else {
            c
        }
    }

    /// The directional factor `D(t, v, v', w)` in 1/sr without its Dirac part, for the unit half
    /// vector `h` (local frame: `t = h_z`, `w² = h_x²/(h_x² + h_y²)`) and `v = n·wo`, `v' = n·wi`
    /// (both > 0). At `h = n` the azimuth is undefined and `A = 1`.
    #[inline]
    pub fn directional(&self, h: Vec3A, v: f32, v_prime: f32) -> f32 {
        let r = self.roughness;
        let b = 4.0 * r * (1.0 - r);
        let a = if r < 0.5 { 0.0 } else { 1.0 - b };
        let mut d = a * FRAC_1_PI;
        if b > 0.0 {
            let t2 = h.z * h.z;
            // 1 + r·t² − t² = (1 − t²) + r·t², with 1 − t² = h_x² + h_y² exactly: no
            // cancellation when both are small (sharp lobes near their peak).
            let sin2 = h.x * h.x + h.y * h.y;
            let zq = sin2 + r * t2;
            let z = r / (zq * zq);
            let w2 = (sin2 > 1e-12).then(|| h.x * h.x / sin2);
            let p = self.isotropy;
            let az = match w2 {
                Some(w2) if p < 1.0 => (p / (p * p - p * p * w2 + w2)).sqrt(),
                _ => 1.0,
            };
            // G(v)G(v')/(v·v') = 1/((r − r·v + v)(r − r·v' + v')): no division by a grazing v.
            let gv = r - r * v + v;
            let gl = r - r * v_prime + v_prime;
            let reemitted = if self.reemit { (1.0 - (v / gv) * (v_prime / gl)) * FRAC_1_PI } else { 0.0 };
            d += b * (z * az / (4.0 * PI * gv * gl) + reemitted);
        }
        d
    }
}

/// The largest directional albedo of the two-layer form with a white bottom layer (measured;
/// see [`Schlick`]).
pub const SCHLICK_TWO_LAYER_MAX_ALBEDO: f32 = 1.025;

/// Schlick 1994's BRDF, one or two layers (the course slides' form):
///
/// - one layer: `f_r = S(u)·D(t, v, v', w)`;
/// - two layers: `f_r = S₁·D₁ + (1 − S₁)·S₂·D₂` — a top layer (a varnish: `C₁` grey, Fresnel on)
///   over a bottom one (`C₂` the base colour, `S₂ = C₂`); the top reflects `S₁` and lets
///   `1 − S₁` through, which depends on the angle of incidence.
///
/// See [`SchlickLayer`] for the factors. Reciprocal (every factor is symmetric in wi, wo).
///
/// Energy (measured by the tests in `brdf/tests.rs`, `C = 1`): one layer conserves it, and
/// loses much — its directional albedo is at most 0.45–0.56 for `0.1 ≤ r ≤ 0.75`, because the
/// Dirac part `c` is not in `eval`, there is no re-emission, and `G(v) = v/(r − rv + v)` masks
/// more than Smith's function of the GGX distribution `Z` stands for; `r = 1` is exactly
/// Lambertian (albedo `C`). Two layers over a white bottom layer slightly exceed 1 at grazing view
/// angles (up to 1.02, [`SCHLICK_TWO_LAYER_MAX_ALBEDO`]): `1 − S₁` is taken at the pair's
/// half-vector angle, not from what the top layer actually reflects. In the anisotropic case the
/// lobe has a bow-tie structure at its peak: `A` depends on h's azimuth only, so right at
/// `h = n` the BRDF jumps between `Z·√p` (along the tangent) and `Z/√p` (across it).
///
/// Keys (`--brdf schlick:layers=1,r=0.25,p=1`): `layers` 1 or 2 (default 1); the (top) layer's
/// `r` roughness (0..=1, default 0.25), `p` isotropy (0.001..=1, default 1), `c` reflection factor
/// (grey 0..=1; default: the base colour for one layer, 0.04 for the top of two), `fresnel`
/// (default true), `reemit` (default false); with two layers the bottom's `r2` (default 1:
/// Lambertian) and `p2` (default 1); its `C₂` is the base colour, without Fresnel. `layers` is
/// applied first wherever it appears in the list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schlick {
    /// The only layer, or the top one.
    pub top: SchlickLayer,
    /// The bottom layer of the two-layer form.
    pub bottom: Option<SchlickLayer>,
}

impl Default for Schlick {
    fn default() -> Self {
        Schlick::single(0.25, 1.0)
    }
}

impl Schlick {
    /// One layer of the base colour with Fresnel, roughness `r` and isotropy `p`.
    pub fn single(r: f32, p: f32) -> Self {
        Schlick {
            top: SchlickLayer { reflectance: None, roughness: r, isotropy: p, fresnel: true, reemit: false },
            bottom: None,
        }
    }

    /// Two layers: a grey varnish (`C₁ = 0.04`, Fresnel) of roughness `r`, isotropy `p` over a
    /// Lambertian (`r₂ = 1`) layer of the base colour.
    pub fn layered(r: f32, p: f32) -> Self {
        Schlick {
            top: SchlickLayer { reflectance: Some(0.04), roughness: r, isotropy: p, fresnel: true, reemit: false },
            bottom: Some(SchlickLayer {
                reflectance: None,
                roughness: 1.0,
                isotropy: 1.0,
                fresnel: false,
                reemit: false,
            }),
        }
    }
}

impl Bxdf for Schlick {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        let Some((h, u)) = half_vector(wo, wi) else { return Color::BLACK };
        let d = |l: &SchlickLayer| l.directional(h, wo.z, wi.z);
        let s1 = self.top.spectral(base_color, u);
        let top = s1 * d(&self.top);
        match &self.bottom {
            None => top,
            Some(bottom) => top + (Color::WHITE - s1) * bottom.spectral(base_color, u) * d(bottom),
        }
    }
}

impl Params for Schlick {
    const NAME: &'static str = "schlick";
    const FIRST: &'static [&'static str] = &["layers"];
    const KEYS: &'static [Key] = &[
        Key { key: "layers", doc: "1 (S·D) or 2 (S₁D₁ + (1−S₁)S₂D₂: varnish over the base colour), default 1" },
        Key { key: "r", doc: "roughness of the (top) layer, 0 mirror ..= 1 Lambertian, default 0.25" },
        Key { key: "p", doc: "isotropy of the (top) layer, 0.001..=1 (1 isotropic), default 1" },
        Key { key: "c", doc: "reflection factor C of the (top) layer (grey), 0..=1; default base colour (1 layer) or 0.04 (2 layers)" },
        Key { key: "fresnel", doc: "S(u) = C + (1−C)(1−u)⁵ (true) or S = C for the (top) layer, default true" },
        Key { key: "reemit", doc: "add Schlick's re-emission term (1 − G·G)/π to the (top) layer; gains energy at grazing angles, default false" },
        Key { key: "r2", doc: "roughness of the bottom layer (2 layers), 0..=1, default 1" },
        Key { key: "p2", doc: "isotropy of the bottom layer (2 layers), 0.001..=1, default 1" },
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<bool, String> {
        match key {
            "layers" => {
                let top = self.top;
                *self = match choice(value, &["1", "2"])? {
                    0 => Schlick { top: SchlickLayer { reflectance: None, ..top }, bottom: None },
                    _ => {
                        let mut s = Schlick::layered(top.roughness, top.isotropy);
                        s.top.fresnel = top.fresnel;
                        s.top.reemit = top.reemit;
                        s.bottom = self.bottom.or(s.bottom);
                        s
                    }
                };
            }
            "r" => self.top.roughness = number(value, 0.0, 1.0)?,
            "p" => self.top.isotropy = number(value, 0.001, 1.0)?,
            "c" => self.top.reflectance = Some(number(value, 0.0, 1.0)?),
            "fresnel" => self.top.fresnel = boolean(value)?,
            "reemit" => self.top.reemit = boolean(value)?,
            "r2" | "p2" => {
                let Some(bottom) = &mut self.bottom else {
                    return Err("the bottom layer needs layers=2".to_string());
                };
                if key == "r2" {
                    bottom.roughness = number(value, 0.0, 1.0)?;
                } else {
                    bottom.isotropy = number(value, 0.001, 1.0)?;
                }
            }
            _ => return Ok(false),
        }
        Ok(true)
    }
    fn write_params(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.top;
        let layers = if self.bottom.is_some() { 2 } else { 1 };
        write_keys(
            f,
            &[
                ("layers", &layers),
                ("r", &t.roughness),
                ("p", &t.isotropy),
                ("fresnel", &t.fresnel),
                ("reemit", &t.reemit),
            ],
        )?;
        if let Some(c) = t.reflectance {
            write!(f, ",c={c}")?;
        }
        if let Some(b) = &self.bottom {
            write!(f, ",r2={},p2={}", b.roughness, b.isotropy)?;
        }
        Ok(())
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
    fn normal_incidence_value() {
        // wi = wo = n: t = u = v = v' = 1. r = ½: b = 4·½·½ = 1, a = c = 0.
        // Z(1) = r/(1 + r − 1)² = 1/r = 2; G(1) = 1/(r − r + 1) = 1; A = 1.
        // B = 1·2·1/(4π·1·1) (+ (1 − 1)/π = 0 with re-emission) = 1/(2π); S(1) = C = 0.5
        // → f = 0.5/(2π) = 1/(4π).
        let top = SchlickLayer { reflectance: Some(0.5), roughness: 0.5, isotropy: 1.0, fresnel: true, reemit: false };
        let s = Schlick { top, bottom: None };
        let f = s.eval(Vec3A::Z, Vec3A::Z, Color::BLACK);
        assert!((f.r - 1.0 / (4.0 * PI)).abs() < 1e-6, "{f}");
        let s = Schlick { top: SchlickLayer { reemit: true, ..top }, bottom: None };
        assert!((s.eval(Vec3A::Z, Vec3A::Z, Color::BLACK).r - 1.0 / (4.0 * PI)).abs() < 1e-6);
    }

    #[test]
    fn oblique_value_with_diffuse_share() {
        // wo, wi at 60° on either side of n in the x-z plane: h = n, t = 1, v = v' = ½, u = ½.
        // r = ¾: b = 4·¾·¼ = ¾, a = 1 − b = ¼. Z(1) = 1/r = 4/3; G(½) = ½/(¾ − ⅜ + ½) = 4/7.
        // B = (16/49)(4/3)/(4π·¼) = (64/147)/π; with re-emission + (1 − 16/49)/π, giving
        // (64/147 + 33/49)/π = (163/147)/π. D = ¼/π + ¾·B. C = 1 without Fresnel → f = D.
        let top =
            SchlickLayer { reflectance: Some(1.0), roughness: 0.75, isotropy: 1.0, fresnel: false, reemit: false };
        let s = Schlick { top, bottom: None };
        let f = s.eval(at_deg(60.0, 0.0), at_deg(60.0, 180.0), Color::BLACK);
        let expected = (0.25 + 0.75 * (64.0 / 147.0)) / PI;
        assert!((f.g - expected).abs() < 1e-5, "{f} vs {expected}");
        let with = Schlick { top: SchlickLayer { reemit: true, ..top }, bottom: None };
        let f = with.eval(at_deg(60.0, 0.0), at_deg(60.0, 180.0), Color::BLACK);
        let expected_reemit = (0.25 + 0.75 * (163.0 / 147.0)) / PI;
        assert!((f.g - expected_reemit).abs() < 1e-5, "{f} vs {expected_reemit}");
        // With Fresnel, C = 0.2: S(½) = 0.2 + 0.8·(½)⁵ = 0.225.
        let s = Schlick { top: SchlickLayer { reflectance: Some(0.2), fresnel: true, ..s.top }, bottom: None };
        let f = s.eval(at_deg(60.0, 0.0), at_deg(60.0, 180.0), Color::BLACK);
        assert!((f.g - 0.225 * expected).abs() < 1e-5, "{f}");
    }

    #[test]
    fn azimuth_factor_values_across_and_along_the_tangent() {
        // p = ¼: A(w=1) = √(p/(p² − p² + 1)) = √¼ = ½ (h's azimuth along the tangent);
        // A(w=0) = √(p/p²) = 2 (across it). Same t, v, v' on both sides → the ratio of the
        // single-scattering parts is 4; r = ½ so a = 0 and only B contributes.
        let l = SchlickLayer { reflectance: Some(1.0), roughness: 0.5, isotropy: 0.25, fresnel: false, reemit: false };
        let (t, v, vp) = (0.9f32, 0.7f32, 0.6f32);
        let s = (1.0 - t * t).sqrt();
        let along = l.directional(Vec3A::new(s, 0.0, t), v, vp);
        let across = l.directional(Vec3A::new(0.0, s, t), v, vp);
        assert!((across / along - 4.0).abs() < 1e-4, "{across} / {along}");
    }

    #[test]
    fn two_layers_combine_as_in_the_slides() {
        // f = S₁D₁ + (1 − S₁)S₂D₂ with r₂ = 1 (D₂ = 1/π) and S₂ = C₂ = base colour.
        let s = Schlick::layered(0.3, 1.0);
        let (wo, wi) = (at_deg(40.0, 10.0), at_deg(20.0, 200.0));
        let base = Color::new(0.6, 0.3, 0.1);
        let one = Schlick { top: s.top, bottom: None }.eval(wo, wi, base);
        let h = (wo + wi).normalize();
        let s1 = 0.04 + 0.96 * (1.0 - h.dot(wo)).powi(5);
        let expected = one + base * ((1.0 - s1) / PI);
        let f = s.eval(wo, wi, base);
        for c in 0..3 {
            assert!((f[c] - expected[c]).abs() < 1e-6, "{f} vs {expected}");
        }
    }
}
