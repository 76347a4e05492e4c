//! Materials: a BRDF for light from the point lights, plus the perfect mirror and dielectric
//! (delta) parts that the Whitted tracer follows recursively, with every input either a factor or
//! a factor times a texture ([`TextureSlot`]). [`Material::evaluate`] turns them into the record of
//! one surface point ([`SurfaceSample`]), which the BRDF ([`Brdf::eval_sample`]) and the tracer
//! read.

pub mod brdf;
pub mod ext;
mod fresnel;
mod point;
mod sample;
mod slot;

pub use crate::texture::{linear_to_srgb, srgb_to_linear, Texture, WrapMode};
pub use brdf::{BlinnPhong, Brdf, Bxdf, Lambert};
pub use ext::{Clearcoat, ExtSample, Extensions, Sheen, Specular, Volume};
pub use fresnel::{fresnel_schlick, fresnel_schlick_f0, refract};
pub use point::SurfacePoint;
pub use sample::SurfaceSample;
pub use slot::{Channel, NormalMap, OcclusionMap, ScalarMap, TextureSlot, UvOrigin, UvTransform};

use crate::color::Color;
use glam::Vec3A;
use std::sync::Arc;

/// How a material's alpha (base colour factor α × texture α × vertex colour α, or MTL `d` ×
/// `map_d`) is used (glTF 2.0 §3.9.4, `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum AlphaMode {
    /// Alpha is ignored: the surface is opaque.
    #[default]
    Opaque,
    /// Texels with alpha below `cutoff` are not there (glTF `MASK`, `alphaCutoff`, default 0.5).
    Mask {
        /// The alpha below which a texel is cut out.
        cutoff: f32,
    },
    /// The surface covers a fraction alpha of what lies behind it (glTF `BLEND`).
    Blend,
}

/// The texture inputs of a material beside the base colour texture; each `None` when the file
/// gives none, and then costs nothing per hit.
#[derive(Clone, Debug, Default)]
pub struct MaterialMaps {
    /// Multiplies the metallic factor of a metallic-roughness BRDF (glTF
    /// `metallicRoughnessTexture` B, MTL `map_Pm` R).
    pub metallic: Option<ScalarMap>,
    /// Multiplies the roughness factor (glTF `metallicRoughnessTexture` G, MTL `map_Pr` R).
    pub roughness: Option<ScalarMap>,
    /// Multiplies the Blinn-Phong specular colour (MTL `map_Ks`; specular-glossiness
    /// `specularGlossinessTexture` RGB).
    pub specular: Option<TextureSlot>,
    /// Multiplies the Blinn-Phong exponent (MTL `map_Ns`, R).
    pub shininess: Option<ScalarMap>,
    /// Multiplies the emission (glTF `emissiveTexture`, MTL `map_Ke`; RGB).
    pub emission: Option<TextureSlot>,
    /// Multiplies the dielectric weight (glTF `transmissionTexture`, R).
    pub transmission: Option<ScalarMap>,
    /// Multiplies the alpha factor instead of the base colour texture's alpha (MTL `map_d`).
    pub alpha: Option<ScalarMap>,
    /// Bends the shading normal (glTF `normalTexture`, MTL `norm`/`bump`).
    pub normal: Option<NormalMap>,
    /// Ambient occlusion, for environment light (glTF `occlusionTexture`).
    pub occlusion: Option<OcclusionMap>,
    /// The mirror weight follows the metallic and roughness maps texel by texel, as
    /// `metallic·(1 − roughness)²` (the Whitted stand-in for a smooth metal's specular lobe).
    pub metal_mirror: bool,
}

/// A surface material.
///
/// The outgoing radiance at a hit is, with reflectivity `r`, transparency `τ` and Fresnel
/// reflectance `F` (Schlick 1994):
/// `L = Le + (1−τ)·[(1−r)·L_direct + r·L_mirror] + τ·[F·L_reflect + (1−F)·L_refract]`,
/// where `L_direct = Σ_lights E · f_r · cosθ` uses [`Material::eval_brdf`]. Each of the factors is
/// multiplied by its texture where [`MaterialMaps`] has one ([`Material::evaluate`]).
#[derive(Clone, Debug)]
pub struct Material {
    /// Name from the file, for summaries.
    pub name: String,
    /// Base (diffuse) colour factor, linear RGB. Multiplied by the texture and the vertex colour.
    pub base_color: Color,
    /// Base colour texture (RGB multiplies the base colour, A the alpha).
    pub base_color_texture: Option<TextureSlot>,
    /// The BRDF for direct light, with its parameter factors.
    pub brdf: Brdf,
    /// Weight of perfect mirror reflection, in [0, 1].
    pub reflectivity: f32,
    /// Weight of the dielectric (refraction + Fresnel reflection) part, in [0, 1].
    pub transparency: f32,
    /// Index of refraction of the inside (the side the geometric normal points away from).
    pub ior: f32,
    /// Emitted radiance, W·m⁻²·sr⁻¹ (seen directly and in reflections; on triangles an area light,
    /// `light::area`).
    pub emission: Color,
    /// The other texture inputs.
    pub maps: MaterialMaps,
    /// The alpha factor in [0, 1] (glTF `baseColorFactor` α, MTL `d`).
    pub alpha: f32,
    /// How alpha is used.
    pub alpha_mode: AlphaMode,
    /// False when the back face is not to be rendered (glTF `doubleSided: false`).
    pub double_sided: bool,
    /// The base colour is emitted and nothing is lit (KHR_materials_unlit, MTL `illum 0`).
    pub unlit: bool,
    /// The glTF material extensions (specular, clearcoat, sheen, volume); `None` for a material
    /// without any, which then costs one branch per hit.
    pub ext: Option<Box<Extensions>>,
}

impl Default for Material {
    fn default() -> Self {
        Material::diffuse("default", Color::splat(0.8))
    }
}

impl Material {
    /// A Lambertian material of `albedo`.
    pub fn diffuse(name: impl Into<String>, albedo: Color) -> Self {
        Material {
            name: name.into(),
            base_color: albedo,
            base_color_texture: None,
            brdf: Brdf::Lambert(Lambert),
            reflectivity: 0.0,
            transparency: 0.0,
            ior: 1.5,
            emission: Color::BLACK,
            maps: MaterialMaps::default(),
            alpha: 1.0,
            alpha_mode: AlphaMode::Opaque,
            double_sided: true,
            unlit: false,
            ext: None,
        }
    }

    /// A perfect mirror of reflectivity `r` over a diffuse `albedo` base.
    pub fn mirror(name: impl Into<String>, albedo: Color, r: f32) -> Self {
        Material { reflectivity: r, ..Material::diffuse(name, albedo) }
    }

    /// Clear glass of index `ior` (fully transparent, Fresnel-weighted reflection).
    pub fn glass(name: impl Into<String>, ior: f32) -> Self {
        Material { transparency: 1.0, ior, ..Material::diffuse(name, Color::BLACK) }
    }

    /// The material with `texture` (read through uv set 0, untransformed) multiplying the base
    /// colour.
    pub fn with_texture(self, texture: Arc<Texture>) -> Self {
        Material { base_color_texture: Some(TextureSlot::new(texture)), ..self }
    }

    /// The base colour at `p` (factor × texture × vertex colour).
    #[inline]
    pub fn base_color_at(&self, p: &SurfacePoint) -> Color {
        let mut c = self.base_color;
        if let Some(t) = &self.base_color_texture {
            let s = t.sample(p);
            c *= Color::new(s.x, s.y, s.z);
        }
        c * Color::new(p.color.x, p.color.y, p.color.z)
    }

    /// The alpha at `p`: the factor × the alpha map (MTL `map_d`) or else the base colour
    /// texture's alpha × the vertex colour's alpha. Samples at most one texture.
    #[inline]
    pub fn alpha_at(&self, p: &SurfacePoint) -> f32 {
        let texture = match (&self.maps.alpha, &self.base_color_texture) {
            (Some(m), _) => m.sample(p),
            (None, Some(t)) => t.sample(p).w,
            (None, None) => 1.0,
        };
        self.alpha * texture * p.color.w
    }

    /// Replaces the BRDF model by `brdf` (`render --brdf`): the model's own parameters then hold
    /// everywhere, so the maps of the old model's parameters (metallic, roughness, specular,
    /// exponent) and the mirror weight that followed them are dropped; the base colour and its
    /// texture, emission, normal map, alpha and the dielectric part stay.
    pub fn override_brdf(&mut self, brdf: Brdf) {
        self.brdf = brdf;
        let m = &mut self.maps;
        (m.metallic, m.roughness, m.specular, m.shininess, m.metal_mirror) = (None, None, None, None, false);
    }

    /// The BRDF value `f_r(light_dir → view)` in the shading frame `frame` for the evaluated
    /// surface `s`, *without* the cosine factor. `view` points from the surface towards the
    /// viewer, `light_dir` towards the light (both unit length, world space).
    /// A clearcoat normal that differs from the shading normal (`s.ext.coat_normal`, world space) is
    /// taken into the frame for the coat's lobe.
    #[inline]
    pub fn eval_brdf(&self, frame: &ShadingFrame, view: Vec3A, light_dir: Vec3A, s: &SurfaceSample) -> Color {
        let wo = frame.to_local(view);
        let wi = frame.to_local(light_dir);
        match s.ext.and_then(|e| e.coat_normal) {
            Some(n) => self.brdf.eval_sample_coated(wo, wi, s, frame.to_local(n)),
            None => self.brdf.eval_sample(wo, wi, s),
        }
    }

    /// True when hits on the material need the normal map's tangent frame (a normal map or a
    /// clearcoat normal map).
    #[inline]
    pub fn uses_normal_frame(&self) -> bool {
        self.maps.normal.is_some()
            || self.ext.as_ref().is_some_and(|e| e.clearcoat.as_ref().is_some_and(|c| c.normal.is_some()))
    }

    /// The absorption coefficient of the medium inside (KHR_materials_volume), `None` when a
    /// refracted ray sees none ([`Volume::absorption`]).
    #[inline]
    pub fn absorption(&self) -> Option<Color> {
        self.ext.as_ref().and_then(|e| e.absorption())
    }

    /// True when the material has a mirror part.
    pub fn reflects(&self) -> bool {
        (self.reflectivity > 0.0 && self.transparency < 1.0) || (self.maps.metal_mirror && self.has_metal_maps())
    }

    /// True when the material has a dielectric part.
    pub fn transmits(&self) -> bool {
        self.transparency > 0.0
    }

    /// The weight of the BRDF (direct light) part: `(1 − τ)(1 − r)`; 0 when unlit.
    pub fn diffuse_weight(&self) -> f32 {
        if self.unlit {
            return 0.0;
        }
        (1.0 - self.transparency) * (1.0 - self.reflectivity)
    }

    /// True when a metallic or roughness map varies the BRDF's parameters.
    fn has_metal_maps(&self) -> bool {
        self.maps.metallic.is_some() || self.maps.roughness.is_some()
    }

    /// Every texture input with its name (glTF's where there is one): for `info` and counts.
    pub fn texture_slots(&self) -> Vec<(&'static str, &TextureSlot, String)> {
        let m = &self.maps;
        let mut out = Vec::new();
        if let Some(t) = &self.base_color_texture {
            out.push(("baseColor", t, "RGB × base colour, A × alpha".to_string()));
        }
        fn scalar<'m>(
            out: &mut Vec<(&'static str, &'m TextureSlot, String)>,
            name: &'static str,
            s: &'m Option<ScalarMap>,
            what: &str,
        ) {
            if let Some(s) = s {
                out.push((name, &s.slot, format!("{} × {what}", s.channel)));
            }
        }
        scalar(&mut out, "metallic", &m.metallic, "metallic");
        scalar(&mut out, "roughness", &m.roughness, "roughness");
        if let Some(t) = &m.specular {
            out.push(("specular", t, "RGB × specular colour".to_string()));
        }
        scalar(&mut out, "shininess", &m.shininess, "exponent");
        if let Some(t) = &m.emission {
            out.push(("emissive", t, "RGB × emission".to_string()));
        }
        scalar(&mut out, "transmission", &m.transmission, "transmission");
        scalar(&mut out, "alpha", &m.alpha, "alpha");
        if let Some(n) = &m.normal {
            out.push(("normal", &n.slot, format!("tangent-space normal, scale {}", n.scale)));
        }
        if let Some(o) = &m.occlusion {
            out.push(("occlusion", &o.slot, format!("R, strength {}", o.strength)));
        }
        if let Some(e) = &self.ext {
            if let Some(s) = &e.specular {
                scalar(&mut out, "specular", &s.texture, "KHR_materials_specular specular");
                if let Some(t) = &s.color_texture {
                    out.push(("specularColor", t, "RGB × KHR_materials_specular specular colour".to_string()));
                }
            }
            if let Some(c) = &e.clearcoat {
                scalar(&mut out, "clearcoat", &c.texture, "clearcoat");
                scalar(&mut out, "clearcoatRoughness", &c.roughness_texture, "clearcoat roughness");
                if let Some(n) = &c.normal {
                    out.push(("clearcoatNormal", &n.slot, format!("tangent-space coat normal, scale {}", n.scale)));
                }
            }
            if let Some(s) = &e.sheen {
                if let Some(t) = &s.color_texture {
                    out.push(("sheenColor", t, "RGB × sheen colour".to_string()));
                }
                scalar(&mut out, "sheenRoughness", &s.roughness_texture, "sheen roughness");
            }
            if let Some(v) = &e.volume {
                scalar(&mut out, "thickness", &v.thickness_texture, "thickness (not needed: path lengths are traced)");
            }
        }
        out
    }

    /// The extension parameters in words, for `info` (empty without extensions).
    pub fn describe_extensions(&self) -> Vec<String> {
        let Some(e) = &self.ext else { return Vec::new() };
        let mut out = Vec::new();
        if let Some(s) = &e.specular {
            out.push(format!("KHR_materials_specular: specular {}, specular colour {}", s.factor, s.color));
        }
        if let Some(c) = &e.clearcoat {
            out.push(format!("KHR_materials_clearcoat: clearcoat {}, roughness {}", c.factor, c.roughness));
        }
        if let Some(s) = &e.sheen {
            out.push(format!("KHR_materials_sheen: sheen colour {}, roughness {}", s.color, s.roughness));
        }
        if let Some(v) = &e.volume {
            let medium = match v.absorption() {
                Some(sigma) => format!("absorption σ = {sigma} per unit length"),
                None if v.thickness <= 0.0 => "thin-walled (no medium)".to_string(),
                None => "no absorption".to_string(),
            };
            out.push(format!(
                "KHR_materials_volume: thickness {}, attenuation colour {} at distance {}: {medium}",
                v.thickness, v.attenuation_color, v.attenuation_distance
            ));
        }
        out
    }

    /// How many texture lookups [`Material::evaluate`] makes per hit (metallic and roughness
    /// from one texture are one lookup).
    #[inline]
    pub fn lookups_per_hit(&self) -> u32 {
        let m = &self.maps;
        let shared = match (&m.metallic, &m.roughness) {
            (Some(a), Some(b)) => a.slot.same_lookup(&b.slot) as u32,
            _ => 0,
        };
        let n = [
            self.base_color_texture.is_some(),
            m.metallic.is_some(),
            m.roughness.is_some(),
            m.specular.is_some(),
            m.shininess.is_some(),
            m.emission.is_some(),
            m.transmission.is_some(),
            m.normal.is_some(),
            m.occlusion.is_some(),
        ];
        n.iter().filter(|&&b| b).count() as u32 - shared + self.ext.as_ref().map_or(0, |e| e.lookups())
    }

    /// Checks that the weights and the index are in range; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let unit = |x: f32| (0.0..=1.0).contains(&x);
        if !unit(self.reflectivity) || !unit(self.transparency) {
            return Err(format!(
                "material '{}': reflectivity {} and transparency {} must be in [0, 1]",
                self.name, self.reflectivity, self.transparency
            ));
        }
        if !(self.ior.is_finite() && self.ior > 0.0) {
            return Err(format!("material '{}': index of refraction {} must be positive", self.name, self.ior));
        }
        if !self.base_color.is_finite() || !self.emission.is_finite() {
            return Err(format!("material '{}': colours must be finite", self.name));
        }
        let cutoff = match self.alpha_mode {
            AlphaMode::Mask { cutoff } => cutoff,
            _ => 0.0,
        };
        if !unit(self.alpha) || !cutoff.is_finite() {
            return Err(format!(
                "material '{}': alpha {} must be in [0, 1] and the cutoff {cutoff} finite",
                self.name, self.alpha
            ));
        }
        if let Some(e) = &self.ext {
            e.validate().map_err(|m| format!("material '{}': {m}", self.name))?;
        }
        if let Some(n) = &self.maps.normal {
            if !n.scale.is_finite() {
                return Err(format!("material '{}': normal map scale {} must be finite", self.name, n.scale));
            }
        }
        Ok(())
    }
}

/// An orthonormal shading frame: `n` the shading normal, `t`, `b` the tangent and bitangent.
#[derive(Clone, Copy, Debug)]
pub struct ShadingFrame {
    /// Tangent (local x).
    pub t: Vec3A,
    /// Bitangent (local y).
    pub b: Vec3A,
    /// Normal (local z).
    pub n: Vec3A,
}

impl ShadingFrame {
    /// World → local (z = normal).
    #[inline]
    pub fn to_local(&self, w: Vec3A) -> Vec3A {
        Vec3A::new(w.dot(self.t), w.dot(self.b), w.dot(self.n))
    }
    /// Local → world.
    #[inline]
    pub fn to_world(&self, l: Vec3A) -> Vec3A {
        self.t * l.x + self.b * l.y + self.n * l.z
    }
}
