//! The glTF material extensions that layer on the metallic-roughness BRDF or change what a
//! refracted ray sees: `KHR_materials_specular`, `KHR_materials_clearcoat`, `KHR_materials_sheen`
//! and `KHR_materials_volume`. A material without them holds `None` ([`Material::ext`]) and pays
//! one branch per hit (the extension paths are kept out of line, so that they do not bloat the
//! common path they branch off).
//!
//! [`Material::ext`]: super::Material::ext

use super::fresnel::fresnel_schlick_f0;
use super::point::SurfacePoint;
use super::slot::{NormalMap, ScalarMap, TextureSlot};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::PI;
use std::sync::OnceLock;

/// The glTF property of the clearcoat normal map.
pub const CLEARCOAT_NORMAL: &str = "clearcoatNormalTexture";

/// The extension parameters of one material; each `None` when the file does not use it.
#[derive(Clone, Debug, Default)]
pub struct Extensions {
    /// `KHR_materials_specular`.
    pub specular: Option<Specular>,
    /// `KHR_materials_clearcoat`.
    pub clearcoat: Option<Clearcoat>,
    /// `KHR_materials_sheen`.
    pub sheen: Option<Sheen>,
    /// `KHR_materials_volume`.
    pub volume: Option<Volume>,
}

/// `KHR_materials_specular` ("Extending Materials"): `specular = specularFactor ×
/// specularTexture.a` scales the dielectric Fresnel, `specularColor = specularColorFactor ×
/// specularColorTexture.rgb` (sRGB) tints its F0: `dielectric_f0 = min(f0(ior)·specularColor, 1)
/// · specular`, `dielectric_f90 = specular` ("Implementation").
#[derive(Clone, Debug)]
pub struct Specular {
    /// `specularFactor` (default 1).
    pub factor: f32,
    /// `specularTexture`, alpha channel.
    pub texture: Option<ScalarMap>,
    /// `specularColorFactor` (default white; may exceed 1).
    pub color: Color,
    /// `specularColorTexture` (RGB, sRGB-encoded).
    pub color_texture: Option<TextureSlot>,
}

impl Default for Specular {
    fn default() -> Self {
        Specular { factor: 1.0, texture: None, color: Color::WHITE, color_texture: None }
    }
}

/// `KHR_materials_clearcoat`: a GGX layer of index 1.5 over the whole material, `clearcoat =
/// clearcoatFactor × clearcoatTexture.r`, `clearcoatRoughness = clearcoatRoughnessFactor ×
/// clearcoatRoughnessTexture.g`, with its own normal map (without one the coat takes the
/// interpolated normal, not the base normal map: "Clearcoat").
#[derive(Clone, Debug, Default)]
pub struct Clearcoat {
    /// `clearcoatFactor` (default 0: no coat).
    pub factor: f32,
    /// `clearcoatTexture`, red channel.
    pub texture: Option<ScalarMap>,
    /// `clearcoatRoughnessFactor` (default 0).
    pub roughness: f32,
    /// `clearcoatRoughnessTexture`, green channel.
    pub roughness_texture: Option<ScalarMap>,
    /// `clearcoatNormalTexture` with its `scale`.
    pub normal: Option<NormalMap>,
}

/// `KHR_materials_sheen`: the Charlie sheen lobe of colour `sheenColorFactor ×
/// sheenColorTexture.rgb` (sRGB) and roughness `sheenRoughnessFactor × sheenRoughnessTexture.a`
/// under the material, which it scales by the albedo-scaling term ("Sheen layering").
#[derive(Clone, Debug, Default)]
pub struct Sheen {
    /// `sheenColorFactor` (default black: no sheen).
    pub color: Color,
    /// `sheenColorTexture` (RGB).
    pub color_texture: Option<TextureSlot>,
    /// `sheenRoughnessFactor` (default 0).
    pub roughness: f32,
    /// `sheenRoughnessTexture`, alpha channel.
    pub roughness_texture: Option<ScalarMap>,
}

/// `KHR_materials_volume`: the inside of a closed transmissive surface is a homogeneous
/// absorbing medium; a ray that travels a distance `d` inside is attenuated by
/// `attenuationColor^(d / attenuationDistance)` (Beer–Lambert with `σ = −ln(c)/distance`,
/// "Properties"). `thicknessFactor = 0` means thin-walled: no medium.
#[derive(Clone, Debug)]
pub struct Volume {
    /// `thicknessFactor` (default 0 = thin-walled). A ray tracer measures the path length itself;
    /// the thickness only decides thin-walled or not.
    pub thickness: f32,
    /// `thicknessTexture` (G): a rasteriser's stand-in for the path length, not needed here.
    pub thickness_texture: Option<ScalarMap>,
    /// `attenuationDistance` (default +∞: no absorption).
    pub attenuation_distance: f32,
    /// `attenuationColor` (default white).
    pub attenuation_color: Color,
}

impl Default for Volume {
    fn default() -> Self {
        Volume {
            thickness: 0.0,
            thickness_texture: None,
            attenuation_distance: f32::INFINITY,
            attenuation_color: Color::WHITE,
        }
    }
}

impl Volume {
    /// The absorption coefficient `σ = −ln(attenuationColor)/attenuationDistance` per channel, or
    /// `None` when the material is thin-walled or does not absorb (then a refracted ray sees no
    /// medium).
    pub fn absorption(&self) -> Option<Color> {
        let d = self.attenuation_distance;
        if self.thickness <= 0.0 || !(d > 0.0) || d.is_infinite() || self.attenuation_color == Color::WHITE {
            return None;
        }
        Some(self.attenuation_color.map(|c| -c.max(0.0).ln() / d))
    }
}

/// The transmittance `exp(−σ·d)` of a path of length `d` in a medium of absorption `sigma`
/// (Beer–Lambert); a channel with `σ = ∞` (attenuation colour 0) is 0 for `d > 0`.
#[inline]
pub fn transmittance(sigma: Color, d: f32) -> Color {
    sigma.map(|s| if s == 0.0 { 1.0 } else { (-s * d).exp() })
}

/// The per-hit values of the extensions ([`super::SurfaceSample::ext`]), with each extension's
/// neutral value where the material lacks it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtSample {
    /// `specular` (1 = no change).
    pub specular: f32,
    /// `specularColor` (white = no change).
    pub specular_color: Color,
    /// True when the material has `KHR_materials_specular` (else the two above are neutral).
    pub has_specular: bool,
    /// `clearcoat` (0 = no coat).
    pub clearcoat: f32,
    /// `clearcoatRoughness`.
    pub clearcoat_roughness: f32,
    /// The clearcoat normal map's scaled tangent-space normal, `None` without one.
    pub clearcoat_normal_map: Option<Vec3A>,
    /// The coat's unit world-space normal where it differs from the shading normal (set by the
    /// intersection: the clearcoat normal map, or the interpolated normal under a base normal map).
    pub coat_normal: Option<Vec3A>,
    /// `sheenColor` (black = no sheen).
    pub sheen_color: Color,
    /// `sheenRoughness`.
    pub sheen_roughness: f32,
}

impl Default for ExtSample {
    fn default() -> Self {
        ExtSample {
            specular: 1.0,
            specular_color: Color::WHITE,
            has_specular: false,
            clearcoat: 0.0,
            clearcoat_roughness: 0.0,
            clearcoat_normal_map: None,
            coat_normal: None,
            sheen_color: Color::BLACK,
            sheen_roughness: 0.0,
        }
    }
}

impl Extensions {
    /// The extensions' inputs at `p`: only the textures the material has are sampled.
    #[inline(never)]
    pub fn evaluate(&self, p: &SurfacePoint) -> ExtSample {
        let mut e = ExtSample::default();
        if let Some(s) = &self.specular {
            e.has_specular = true;
            e.specular = s.factor * s.texture.as_ref().map_or(1.0, |t| t.sample(p));
            e.specular_color = s.color;
            if let Some(t) = &s.color_texture {
                let c = t.sample(p);
                e.specular_color *= Color::new(c.x, c.y, c.z);
            }
        }
        if let Some(c) = &self.clearcoat {
            e.clearcoat = c.factor * c.texture.as_ref().map_or(1.0, |t| t.sample(p));
            e.clearcoat_roughness = c.roughness * c.roughness_texture.as_ref().map_or(1.0, |t| t.sample(p));
            e.clearcoat_normal_map = c.normal.as_ref().map(|n| n.sample(p));
        }
        if let Some(s) = &self.sheen {
            e.sheen_color = s.color;
            if let Some(t) = &s.color_texture {
                let c = t.sample(p);
                e.sheen_color *= Color::new(c.x, c.y, c.z);
            }
            e.sheen_roughness = s.roughness * s.roughness_texture.as_ref().map_or(1.0, |t| t.sample(p));
        }
        e
    }

    /// How many texture lookups [`Extensions::evaluate`] makes.
    #[inline(never)]
    pub fn lookups(&self) -> u32 {
        let mut n = 0;
        if let Some(s) = &self.specular {
            n += s.texture.is_some() as u32 + s.color_texture.is_some() as u32;
        }
        if let Some(c) = &self.clearcoat {
            n += c.texture.is_some() as u32 + c.roughness_texture.is_some() as u32 + c.normal.is_some() as u32;
        }
        if let Some(s) = &self.sheen {
            n += s.color_texture.is_some() as u32 + s.roughness_texture.is_some() as u32;
        }
        n
    }

    /// Checks that the factors are in their ranges (the extensions' schemas); returns what is
    /// wrong.
    pub fn validate(&self) -> Result<(), String> {
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        let colour = |c: Color| c.is_finite() && c.r >= 0.0 && c.g >= 0.0 && c.b >= 0.0;
        if let Some(s) = &self.specular {
            if !(s.factor.is_finite() && s.factor >= 0.0 && colour(s.color)) {
                return Err(format!(
                    "KHR_materials_specular: specular {} and colour {} must be finite and ≥ 0",
                    s.factor, s.color
                ));
            }
        }
        if let Some(c) = &self.clearcoat {
            if !unit(c.factor) || !unit(c.roughness) {
                return Err(format!(
                    "KHR_materials_clearcoat: clearcoat {} and roughness {} must be in [0, 1]",
                    c.factor, c.roughness
                ));
            }
            if c.normal.as_ref().is_some_and(|n| !n.scale.is_finite()) {
                return Err("KHR_materials_clearcoat: the normal map scale must be finite".into());
            }
        }
        if let Some(s) = &self.sheen {
            if !colour(s.color) || !unit(s.roughness) {
                return Err(format!(
                    "KHR_materials_sheen: colour {} must be ≥ 0 and roughness {} in [0, 1]",
                    s.color, s.roughness
                ));
            }
        }
        if let Some(v) = &self.volume {
            let c = v.attenuation_color;
            let ok = v.thickness.is_finite() && v.thickness >= 0.0 && v.attenuation_distance > 0.0;
            if !(ok && unit(c.r) && unit(c.g) && unit(c.b)) {
                return Err(format!(
                    "KHR_materials_volume: thickness {} must be ≥ 0, attenuation distance {} > 0 and colour {c} in [0, 1]",
                    v.thickness, v.attenuation_distance
                ));
            }
        }
        Ok(())
    }

    /// The absorption of the medium inside (see [`Volume::absorption`]).
    #[inline]
    pub fn absorption(&self) -> Option<Color> {
        self.volume.as_ref().and_then(Volume::absorption)
    }

    /// Removes the texture slots for which `drop(property, slot)` holds (their factors stay);
    /// returns each removed slot's glTF property and texture name. A mesh without the uv set or
    /// the tangent frame a slot needs gets the material without it.
    pub fn drop_slots(&mut self, drop: &dyn Fn(&'static str, &TextureSlot) -> bool) -> Vec<(&'static str, String)> {
        fn check<T>(
            o: &mut Option<T>,
            property: &'static str,
            slot: fn(&T) -> &TextureSlot,
            drop: &dyn Fn(&'static str, &TextureSlot) -> bool,
            out: &mut Vec<(&'static str, String)>,
        ) {
            if o.as_ref().is_some_and(|t| drop(property, slot(t))) {
                if let Some(t) = o.take() {
                    out.push((property, slot(&t).texture.name.clone()));
                }
            }
        }
        let mut out = Vec::new();
        if let Some(s) = &mut self.specular {
            check(&mut s.texture, "specularTexture", |m| &m.slot, drop, &mut out);
            check(&mut s.color_texture, "specularColorTexture", |s| s, drop, &mut out);
        }
        if let Some(c) = &mut self.clearcoat {
            check(&mut c.texture, "clearcoatTexture", |m| &m.slot, drop, &mut out);
            check(&mut c.roughness_texture, "clearcoatRoughnessTexture", |m| &m.slot, drop, &mut out);
            check(&mut c.normal, CLEARCOAT_NORMAL, |m| &m.slot, drop, &mut out);
        }
        if let Some(s) = &mut self.sheen {
            check(&mut s.color_texture, "sheenColorTexture", |s| s, drop, &mut out);
            check(&mut s.roughness_texture, "sheenRoughnessTexture", |m| &m.slot, drop, &mut out);
        }
        if let Some(v) = &mut self.volume {
            check(&mut v.thickness_texture, "thicknessTexture", |m| &m.slot, drop, &mut out);
        }
        out
    }

    /// The names of the extensions the material has.
    pub fn names(&self) -> Vec<&'static str> {
        let has = [self.clearcoat.is_some(), self.sheen.is_some(), self.specular.is_some(), self.volume.is_some()];
        let names =
            ["KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_specular", "KHR_materials_volume"];
        names.iter().zip(has).filter(|(_, h)| *h).map(|(n, _)| *n).collect()
    }

    /// The clearcoat's normal map, if any.
    pub fn clearcoat_normal(&self) -> Option<&NormalMap> {
        self.clearcoat.as_ref().and_then(|c| c.normal.as_ref())
    }
}

/// The clearcoat layer's Fresnel weight `clearcoat·(0.04 + 0.96·(1 − |v·n_c|)⁵)`
/// (KHR_materials_clearcoat, "Layering": Schlick at normal incidence of index 1.5, taken with the
/// coat normal, not the half vector).
#[inline]
pub fn coat_weight(clearcoat: f32, cos_v: f32) -> f32 {
    let m = (1.0 - cos_v.abs()).clamp(0.0, 1.0);
    let m2 = m * m;
    clearcoat * (0.04 + 0.96 * m2 * m2 * m)
}

/// The dielectric Fresnel reflectance of a transmissive surface under KHR_materials_specular
/// ("Interaction with other extensions": the ratio of reflection and transmission follows
/// `dielectric_f0`, `dielectric_f90`), per channel: `specular·F(f0 = min(f0(η)·specularColor, 1))`,
/// with Schlick's approximation taken at the angle [`fresnel_schlick_f0`] takes.
#[inline]
pub fn specular_fresnel(cos_i: f32, eta: f32, specular: f32, color: Color) -> Color {
    let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
    (color * f0).map(|c| specular * fresnel_schlick_f0(cos_i, eta, c.min(1.0)))
}

/// Smallest sheen `α = sheenRoughness²`: the Charlie exponent `1/α` stays finite.
const MIN_SHEEN_ALPHA: f32 = 1e-3;

/// The Charlie sheen distribution (Estevez & Kulla 2017, "Production Friendly Microfacet Sheen
/// BRDF", eq. 2; KHR_materials_sheen "Sheen distribution"): `D = (2 + 1/α)·sin^(1/α)θ_h / (2π)`
/// for `α = sheenRoughness²` and `sin²θ_h = 1 − cos²θ_h`.
#[inline]
pub fn charlie_d(alpha: f32, cos_h: f32) -> f32 {
    let inv_r = 1.0 / alpha.max(MIN_SHEEN_ALPHA);
    let sin2 = (1.0 - cos_h * cos_h).max(0.0);
    (2.0 + inv_r) * sin2.powf(0.5 * inv_r) / (2.0 * PI)
}

/// Estevez & Kulla 2017's fit `L(x)` of the Charlie masking exponent (their Table 1, the two
/// rows interpolated by `(1 − α)²`), as KHR_materials_sheen "Sheen visibility" writes it.
#[inline]
fn charlie_l(x: f32, alpha: f32) -> f32 {
    let t = (1.0 - alpha) * (1.0 - alpha);
    let mix = |a: f32, b: f32| a + (b - a) * t;
    let (a, b, c) = (mix(21.5473, 25.3245), mix(3.82987, 3.32435), mix(0.19823, 0.16801));
    let (d, e) = (mix(-1.97760, -1.27393), mix(-4.32054, -4.85967));
    a / (1.0 + b * x.powf(c)) + d * x + e
}

/// The Charlie `Λ(cosθ)` (Estevez & Kulla 2017, eq. 3 with the mirrored fit above 60°).
#[inline]
fn charlie_lambda(cos: f32, alpha: f32) -> f32 {
    let c = cos.abs();
    if c < 0.5 {
        charlie_l(c, alpha).exp()
    } else {
        (2.0 * charlie_l(0.5, alpha) - charlie_l(1.0 - c, alpha)).exp()
    }
}

/// The Charlie sheen BRDF `D·G/(4 (n·v)(n·l))` with the height-correlated masking
/// `G = 1/(1 + Λ(v) + Λ(l))`, for cosines `nv`, `nl` > 0 and `cos_h = n·h`.
#[inline]
pub fn charlie_brdf(alpha: f32, nv: f32, nl: f32, cos_h: f32) -> f32 {
    let alpha = alpha.max(MIN_SHEEN_ALPHA);
    let g = 1.0 / (1.0 + charlie_lambda(nv, alpha) + charlie_lambda(nl, alpha));
    charlie_d(alpha, cos_h) * g / (4.0 * nv * nl)
}

/// Cosines and roughnesses of the directional-albedo table.
const E_COS: usize = 32;
const E_ROUGH: usize = 16;

/// The directional albedo `E(cosθ, sheenRoughness) = ∫ f_sheen·cosθ_i dω_i` of the Charlie lobe
/// (the `E` of KHR_materials_sheen's albedo scaling), interpolated bilinearly from a table of
/// 32 cosines × 16 roughnesses (both uniform on [0, 1]) that is integrated numerically (midpoint
/// rule, 64 θ × 64 φ over the hemisphere) the first time a sheen is shaded. It stands for the
/// tabulated `E` of the Enterprise PBR Shading Model §6.2.3 that the extension points to, computed
/// from the same lobe rather than copied.
pub fn sheen_albedo(cos: f32, roughness: f32) -> f32 {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = Vec::with_capacity(E_COS * E_ROUGH);
        for ri in 0..E_ROUGH {
            let r = ri as f32 / (E_ROUGH - 1) as f32;
            for ci in 0..E_COS {
                let c = (ci as f32 / (E_COS - 1) as f32).max(1e-3);
                t.push(integrate_albedo(c, r * r));
            }
        }
        t
    });
    let x = cos.clamp(0.0, 1.0) * (E_COS - 1) as f32;
    let y = roughness.clamp(0.0, 1.0) * (E_ROUGH - 1) as f32;
    let (x0, y0) = ((x as usize).min(E_COS - 2), (y as usize).min(E_ROUGH - 2));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |i: usize, j: usize| table[j * E_COS + i];
    let top = at(x0, y0) + (at(x0 + 1, y0) - at(x0, y0)) * fx;
    let bottom = at(x0, y0 + 1) + (at(x0 + 1, y0 + 1) - at(x0, y0 + 1)) * fx;
    top + (bottom - top) * fy
}

/// `∫ f_sheen(v, l)·(n·l) dω_l` for a view at cosine `nv`, by the midpoint rule.
fn integrate_albedo(nv: f32, alpha: f32) -> f32 {
    const N: usize = 64;
    let v = Vec3A::new((1.0 - nv * nv).max(0.0).sqrt(), 0.0, nv);
    let (dt, dp) = (0.5 * PI / N as f32, 2.0 * PI / N as f32);
    let mut sum = 0.0f64;
    for i in 0..N {
        let theta = (i as f32 + 0.5) * dt;
        let (st, ct) = theta.sin_cos();
        for j in 0..N {
            let phi = (j as f32 + 0.5) * dp;
            let l = Vec3A::new(st * phi.cos(), st * phi.sin(), ct);
            let h = (v + l).normalize_or_zero();
            if h == Vec3A::ZERO {
                continue;
            }
            let f = charlie_brdf(alpha, nv, ct, h.z);
            sum += (f * ct * st * dt * dp) as f64;
        }
    }
    sum as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beer_lambert_through_a_slab() {
        // attenuationColor (0.5, 0.25, 1) at attenuationDistance 2; a slab 3 thick crossed at
        // normal incidence: T = c^(3/2) = (0.5^1.5, 0.25^1.5, 1) = (0.35355339, 0.125, 1).
        let v = Volume {
            thickness: 1.0,
            attenuation_distance: 2.0,
            attenuation_color: Color::new(0.5, 0.25, 1.0),
            ..Default::default()
        };
        let t = transmittance(v.absorption().unwrap(), 3.0);
        assert!((t.r - 0.35355339).abs() < 1e-6 && (t.g - 0.125).abs() < 1e-6 && t.b == 1.0, "{t}");
        // Thin-walled (thickness 0), no distance, or a white colour: no medium.
        assert!(Volume { thickness: 0.0, ..v.clone() }.absorption().is_none());
        assert!(Volume { attenuation_distance: f32::INFINITY, ..v.clone() }.absorption().is_none());
        assert!(Volume { attenuation_color: Color::WHITE, ..v }.absorption().is_none());
    }

    #[test]
    fn charlie_lobe_against_hand_values() {
        // sheenRoughness 1 (α = 1, 1/α = 1): v = n, l at 60° (n·l = ½): h at 30°, sin θ_h = ½.
        // D = 3·½/(2π) = 3/(4π) = 0.2387324. With (1 − α)² = 0 the fit's row is
        // a = 21.5473, b = 3.82987, c = 0.19823, d = −1.97760, e = −4.32054:
        // L(0.5) = 21.5473/(1 + 3.82987·0.5^0.19823) − 0.98880 − 4.32054 = −0.342484,
        // L(0) = 21.5473 − 4.32054 = 17.22676; Λ(1) = exp(2L(0.5) − L(0)) = 1.67e-8,
        // Λ(½) = exp(2L(0.5) − L(0.5)) = exp(−0.342484) = 0.710036;
        // f = D / ((1 + Λ(1) + Λ(½))·4·1·½) = 0.2387324/3.420072 = 0.0698031.
        let f = charlie_brdf(1.0, 1.0, 0.5, 3f32.sqrt() / 2.0);
        assert!((f - 0.0698031).abs() < 2e-6, "{f}");
    }

    #[test]
    fn sheen_albedo_is_a_fraction_and_the_integral_at_table_nodes() {
        for r in [0.1f32, 0.5, 1.0] {
            for c in [0.2f32, 0.6, 1.0] {
                let e = sheen_albedo(c, r);
                assert!((0.0..1.0).contains(&e), "E({c}, {r}) = {e}");
            }
        }
        // At a table node the value is the integral itself (cos 1, roughness 1).
        let direct = integrate_albedo(1.0, 1.0);
        assert!((sheen_albedo(1.0, 1.0) - direct).abs() < 1e-6);
    }

    #[test]
    fn coat_weight_at_normal_and_grazing_incidence() {
        assert!((coat_weight(1.0, 1.0) - 0.04).abs() < 1e-7);
        assert!((coat_weight(0.5, 0.0) - 0.5).abs() < 1e-7);
        assert_eq!(coat_weight(0.0, 0.3), 0.0);
    }
}
