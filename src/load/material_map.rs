//! The one place where material data from files (MTL statements, glTF materials) becomes the
//! renderer's [`Material`] and [`Brdf`]: [`Mesh::create_material`]. README.md ("Loading models")
//! has the same mapping as a table.
//!
//! The mapping goes through a format-neutral [`Surface`] (base colour, specular colour, roughness,
//! metallic, mirror and dielectric weights, emission, alpha, and every texture as a
//! [`TextureSlot`] in [`MaterialMaps`]) so that both formats share one choice of BRDF, made in
//! [`Surface::brdf`].
//!
//! A material is mapped for a mesh: a texture slot reads a texture-coordinate set, a normal map
//! needs tangents, and a mesh without them gets a variant of the material without the slots that
//! cannot apply ([`MissingAttributes`]). Tangents a normal map needs are generated (MikkTSpace,
//! [`Mesh::generate_tangents`]) when the mesh has normals and the map's uv set but no tangents,
//! as glTF 2.0 (§3.7.2.1) requires. [`SceneMaterials`] keeps one scene material per (file
//! material, variant) for the loaders and reports each problem once.
//!
//! Shininess and roughness are related by Walter, Marschner, Li & Torrance 2007 ("Microfacet
//! Models for Refraction through Rough Surfaces", §5.2): a Phong/Blinn exponent `Ns` behaves like
//! a Beckmann lobe of width `α = sqrt(2 / (Ns + 2))`, i.e. `Ns = 2/α² − 2`. glTF's and the MTL PBR
//! extension's *perceptual* roughness `r` has `α = r²` (glTF 2.0 spec, Appendix B), so
//! `r = (2 / (Ns + 2))^(1/4)`.

use super::report::LoadReport;
use crate::color::Color;
use crate::geometry::Mesh;
use crate::material::brdf::{CookTorrance, DiffuseMix, Masking, MicrofacetDistribution};
use crate::material::ext::CLEARCOAT_NORMAL;
use crate::material::{
    AlphaMode, BlinnPhong, Brdf, Channel, Extensions, Lambert, Material, MaterialMaps, NormalMap, OcclusionMap,
    ScalarMap, TextureSlot,
};
use crate::scene::Scene;
use std::collections::HashMap;
use std::hash::Hash;

/// Material data read from a file, before mapping.
#[derive(Clone, Debug)]
pub struct MaterialParams {
    /// The material's name in the file.
    pub name: String,
    /// The format-specific fields.
    pub source: MaterialSource,
}

/// The format a material came from, with its fields.
#[derive(Clone, Debug)]
pub enum MaterialSource {
    /// An MTL `newmtl` block.
    Mtl(MtlMaterial),
    /// A glTF `materials[i]`.
    Gltf(GltfMaterial),
}

/// The MTL statements the mapping reads (None: the statement is absent). Colours are as written
/// (MTL colours are conventionally linear reflectances). Texture maps are loaded, with their
/// `-o`/`-s` transform, `-clamp` wrap mode, `-imfchan` channel and `-bm` multiplier.
#[derive(Clone, Debug, Default)]
pub struct MtlMaterial {
    /// `Kd`: diffuse reflectance.
    pub kd: Option<Color>,
    /// `Ks`: specular reflectance.
    pub ks: Option<Color>,
    /// `Ka`: ambient reflectance (the renderer has no ambient light; reported only).
    pub ka: Option<Color>,
    /// `Ke`: emitted radiance.
    pub ke: Option<Color>,
    /// `Tf`: transmission filter.
    pub tf: Option<Color>,
    /// `Ns`: specular exponent.
    pub ns: Option<f32>,
    /// `Ni`: index of refraction.
    pub ni: Option<f32>,
    /// `d`: dissolve, the coverage (1 = opaque).
    pub d: Option<f32>,
    /// `Tr`: transparency (= 1 − d), used when `d` is absent.
    pub tr: Option<f32>,
    /// `illum`: the illumination model 0–10.
    pub illum: Option<u8>,
    /// `map_Kd` (sRGB colour): multiplies `Kd`.
    pub map_kd: Option<TextureSlot>,
    /// `map_Ks` (sRGB colour): multiplies `Ks`.
    pub map_ks: Option<TextureSlot>,
    /// `map_Ke` (sRGB colour): multiplies `Ke`.
    pub map_ke: Option<TextureSlot>,
    /// `map_Ns` (scalar, linear): multiplies `Ns`.
    pub map_ns: Option<ScalarMap>,
    /// `map_d` (scalar, linear): multiplies `d`.
    pub map_d: Option<ScalarMap>,
    /// True when `map_d`'s channel holds only 0 and 1 (a cut-out): see [`Surface::from_mtl`].
    pub map_d_binary: bool,
    /// `map_Pr` (scalar, linear): multiplies `Pr`.
    pub map_pr: Option<ScalarMap>,
    /// `map_Pm` (scalar, linear): multiplies `Pm`.
    pub map_pm: Option<ScalarMap>,
    /// `bump`, `map_Bump` or `norm`, read as a tangent-space normal map (linear), `-bm` as its
    /// scale.
    pub normal_map: Option<NormalMap>,
    /// `Pr`: PBR roughness (perceptual, α = Pr²).
    pub pr: Option<f32>,
    /// `Pm`: PBR metallic.
    pub pm: Option<f32>,
    /// `Ps`: sheen (parsed; no sheen lobe yet).
    pub ps: Option<f32>,
    /// `Pc`: clearcoat thickness (parsed; no clearcoat lobe yet).
    pub pc: Option<f32>,
    /// `Pcr`: clearcoat roughness (parsed).
    pub pcr: Option<f32>,
    /// `aniso`: anisotropy in [0, 1] (parsed; for an anisotropic BRDF).
    pub aniso: Option<f32>,
    /// `anisor`: anisotropy rotation (parsed).
    pub anisor: Option<f32>,
}

/// The glTF material fields the mapping reads; each texture is a [`TextureSlot`] with its own
/// `texCoord` and KHR_texture_transform.
#[derive(Clone, Debug)]
pub struct GltfMaterial {
    /// `pbrMetallicRoughness.baseColorFactor` RGB (linear).
    pub base_color: Color,
    /// `baseColorFactor` α.
    pub alpha: f32,
    /// `baseColorTexture` (sRGB): RGB multiplies the base colour, A the alpha.
    pub base_color_texture: Option<TextureSlot>,
    /// `metallicFactor`.
    pub metallic: f32,
    /// `roughnessFactor`.
    pub roughness: f32,
    /// `metallicRoughnessTexture` (linear): B multiplies metallic, G roughness.
    pub metallic_roughness_texture: Option<TextureSlot>,
    /// `emissiveFactor` × `KHR_materials_emissive_strength.emissiveStrength`.
    pub emissive: Color,
    /// `emissiveTexture` (sRGB): multiplies the emission.
    pub emissive_texture: Option<TextureSlot>,
    /// `KHR_materials_transmission.transmissionFactor`.
    pub transmission: f32,
    /// Its `transmissionTexture` (linear): R multiplies the factor.
    pub transmission_texture: Option<TextureSlot>,
    /// `occlusionTexture` (linear, R) with its `strength`.
    pub occlusion: Option<OcclusionMap>,
    /// `normalTexture` (linear) with its `scale`.
    pub normal: Option<NormalMap>,
    /// `KHR_materials_ior.ior` (1.5 when absent).
    pub ior: f32,
    /// `KHR_materials_unlit`.
    pub unlit: bool,
    /// `KHR_materials_pbrSpecularGlossiness`.
    pub specular_glossiness: Option<SpecularGlossiness>,
    /// `alphaMode` with `alphaCutoff`.
    pub alpha_mode: AlphaMode,
    /// `doubleSided` (glTF's default is false: the back face is not rendered).
    pub double_sided: bool,
    /// KHR_materials_specular, clearcoat, sheen and volume (`None`: none of them).
    pub ext: Option<Box<Extensions>>,
}

/// `KHR_materials_pbrSpecularGlossiness`.
#[derive(Clone, Debug)]
pub struct SpecularGlossiness {
    /// `diffuseFactor` RGB (its α is [`GltfMaterial::alpha`]).
    pub diffuse: Color,
    /// `specularFactor`.
    pub specular: Color,
    /// `glossinessFactor`.
    pub glossiness: f32,
    /// `diffuseTexture` (sRGB): replaces the base colour texture.
    pub diffuse_texture: Option<TextureSlot>,
    /// `specularGlossinessTexture` (RGB sRGB specular, A linear glossiness).
    pub specular_glossiness_texture: Option<TextureSlot>,
}

impl Default for GltfMaterial {
    /// The glTF 2.0 default values of every field.
    fn default() -> Self {
        GltfMaterial {
            base_color: Color::WHITE,
            alpha: 1.0,
            base_color_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            emissive: Color::BLACK,
            emissive_texture: None,
            transmission: 0.0,
            transmission_texture: None,
            occlusion: None,
            normal: None,
            ior: 1.5,
            unlit: false,
            specular_glossiness: None,
            alpha_mode: AlphaMode::Opaque,
            double_sided: false,
            ext: None,
        }
    }
}

/// Which kind of lobe a surface asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceLobe {
    /// Lambertian only.
    Diffuse,
    /// A Phong-style specular colour and exponent (MTL Ks/Ns, glTF specular-glossiness).
    Phong,
    /// Metallic-roughness (glTF core, MTL Pr/Pm).
    Pbr,
    /// No lighting: the base colour is emitted (MTL illum 0, KHR_materials_unlit).
    Unlit,
}

/// A format-neutral description of a surface, between the file's fields and the renderer's
/// [`Material`].
#[derive(Clone, Debug)]
pub struct Surface {
    /// Name.
    pub name: String,
    /// Base (diffuse, or metal) colour, linear.
    pub base_color: Color,
    /// Base colour texture.
    pub texture: Option<TextureSlot>,
    /// Which lobe.
    pub lobe: SurfaceLobe,
    /// Specular colour (Phong lobes).
    pub specular: Color,
    /// Phong/Blinn exponent.
    pub shininess: f32,
    /// Perceptual roughness in [0, 1] (α = roughness²), for every lobe.
    pub roughness: f32,
    /// Metallic in [0, 1].
    pub metallic: f32,
    /// Anisotropy in [0, 1] (MTL `aniso`), for anisotropic BRDFs.
    pub anisotropy: f32,
    /// Weight of perfect mirror reflection.
    pub reflectivity: f32,
    /// Weight of the dielectric part.
    pub transparency: f32,
    /// Index of refraction.
    pub ior: f32,
    /// Emitted radiance.
    pub emission: Color,
    /// The texture inputs besides the base colour texture.
    pub maps: MaterialMaps,
    /// Alpha (coverage) factor.
    pub alpha: f32,
    /// How alpha is used.
    pub alpha_mode: AlphaMode,
    /// False when back faces are not rendered.
    pub double_sided: bool,
    /// The glTF material extensions layered on the metallic-roughness lobe.
    pub ext: Option<Box<Extensions>>,
}

/// Phong exponent of a perceptual roughness: `Ns = 2/α² − 2`, `α = r²` (Walter et al. 2007).
pub fn shininess_from_roughness(roughness: f32) -> f32 {
    let alpha = roughness.clamp(0.0, 1.0).powi(2).max(1e-3);
    (2.0 / (alpha * alpha) - 2.0).clamp(0.0, 1.0e6)
}

/// Perceptual roughness of a Phong exponent: `r = sqrt(α)`, `α = sqrt(2/(Ns + 2))` (Walter et al. 2007).
pub fn roughness_from_shininess(ns: f32) -> f32 {
    (2.0 / (ns.max(0.0) + 2.0)).sqrt().sqrt()
}

fn mean(c: Color) -> f32 {
    (c.r + c.g + c.b) / 3.0
}

/// Schlick's normal-incidence reflectance of a dielectric of index `ior` in air: `((η−1)/(η+1))²`.
fn f0_of_ior(ior: f32) -> f32 {
    ((ior - 1.0) / (ior + 1.0)).powi(2)
}

/// Sanitizes a file colour: non-finite → `fallback` (noted), negative components → 0, and above
/// 1 → 1 for reflectances (`max` = 1) (noted).
fn colour(c: Option<Color>, fallback: Color, max: f32, what: &str, notes: &mut Vec<String>) -> Color {
    let Some(c) = c else { return fallback };
    if !c.is_finite() {
        notes.push(format!("{what} {c} is not finite; {fallback} used"));
        return fallback;
    }
    let clamped = Color::new(c.r.clamp(0.0, max), c.g.clamp(0.0, max), c.b.clamp(0.0, max));
    if clamped != c {
        notes.push(format!("{what} {c} clamped to {clamped}"));
    }
    clamped
}

fn unit(x: Option<f32>, fallback: f32, what: &str, notes: &mut Vec<String>) -> f32 {
    match x {
        None => fallback,
        Some(v) if !v.is_finite() => {
            notes.push(format!("{what} {v} is not finite; {fallback} used"));
            fallback
        }
        Some(v) => {
            let c = v.clamp(0.0, 1.0);
            if c != v {
                notes.push(format!("{what} {v} clamped to {c}"));
            }
            c
        }
    }
}

fn index_of_refraction(x: Option<f32>, fallback: f32, what: &str, notes: &mut Vec<String>) -> f32 {
    match x {
        None => fallback,
        Some(v) if v.is_finite() && v > 0.0 && v <= 10.0 => v,
        Some(v) => {
            notes.push(format!("{what} {v} is outside (0, 10]; {fallback} used"));
            fallback
        }
    }
}

/// The MTL illumination models that are glass (a dielectric: refraction with Fresnel reflection).
fn is_glass_model(illum: Option<u8>) -> bool {
    matches!(illum, Some(4) | Some(6) | Some(7) | Some(9))
}

/// A texture input of a material, for naming it in notes in the file's own terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SlotKind {
    BaseColor,
    Metallic,
    Roughness,
    Specular,
    Shininess,
    Emission,
    Transmission,
    Alpha,
    Normal,
    Occlusion,
    /// A texture of a glTF material extension, by its property name.
    Extension(&'static str),
}

/// Removes every slot for which `drop` is true from a base colour texture and its maps; returns
/// what was removed with the texture's name. A metallic-roughness mirror without its maps falls
/// back to the factors' constant mirror weight.
fn drop_slots(
    base: &mut Option<TextureSlot>,
    maps: &mut MaterialMaps,
    drop: &dyn Fn(SlotKind, &TextureSlot) -> bool,
) -> Vec<(SlotKind, String)> {
    fn check<T>(
        o: &mut Option<T>,
        kind: SlotKind,
        slot: fn(&T) -> &TextureSlot,
        drop: &dyn Fn(SlotKind, &TextureSlot) -> bool,
        out: &mut Vec<(SlotKind, String)>,
    ) {
        if o.as_ref().is_some_and(|t| drop(kind, slot(t))) {
            if let Some(t) = o.take() {
                out.push((kind, slot(&t).texture.name.clone()));
            }
        }
    }
    let mut out = Vec::new();
    check(base, SlotKind::BaseColor, |s| s, drop, &mut out);
    check(&mut maps.metallic, SlotKind::Metallic, |s| &s.slot, drop, &mut out);
    check(&mut maps.roughness, SlotKind::Roughness, |s| &s.slot, drop, &mut out);
    check(&mut maps.specular, SlotKind::Specular, |s| s, drop, &mut out);
    check(&mut maps.shininess, SlotKind::Shininess, |s| &s.slot, drop, &mut out);
    check(&mut maps.emission, SlotKind::Emission, |s| s, drop, &mut out);
    check(&mut maps.transmission, SlotKind::Transmission, |s| &s.slot, drop, &mut out);
    check(&mut maps.alpha, SlotKind::Alpha, |s| &s.slot, drop, &mut out);
    check(&mut maps.normal, SlotKind::Normal, |s| &s.slot, drop, &mut out);
    check(&mut maps.occlusion, SlotKind::Occlusion, |s| &s.slot, drop, &mut out);
    if maps.metallic.is_none() && maps.roughness.is_none() {
        maps.metal_mirror = false;
    }
    out
}

impl Surface {
    /// Maps an MTL material (table in README.md).
    ///
    /// Alpha (coverage, MTL `d`, or `1 − Tr`, times `map_d`) outside the glass models: `d = 1`
    /// without `map_d` is opaque; a `map_d` whose channel is binary (only 0 and 1: a cut-out) with
    /// `d = 1` is a mask at 0.5; any other `d < 1` or `map_d` blends. The glass models (illum 4,
    /// 6, 7, 9) are see-through by their dielectric part (weight mean(`Tf`), else `1 − d` if
    /// d < 1, else 1; index `Ni`), so there `d` is not also a coverage and `map_d` is ignored.
    pub fn from_mtl(name: &str, m: &MtlMaterial, notes: &mut Vec<String>) -> Surface {
        // A map without its factor multiplies 1 (the MTL spec's factors default to black or 0,
        // which would make the map pointless).
        let or_white = |c: Option<Color>, map: bool| c.or(map.then_some(Color::WHITE));
        let kd = colour(m.kd, Color::splat(0.8), 1.0, "Kd", notes);
        let ks = colour(or_white(m.ks, m.map_ks.is_some()), Color::BLACK, 1.0, "Ks", notes);
        let ks_file = colour(m.ks, Color::BLACK, 1.0, "Ks", &mut Vec::new());
        let ke = colour(or_white(m.ke, m.map_ke.is_some()), Color::BLACK, f32::MAX, "Ke", notes);
        let ns = match m.ns {
            Some(n) if n.is_finite() && n >= 0.0 => n.min(1.0e6),
            Some(n) => {
                notes.push(format!("Ns {n} is not a non-negative number; 32 used"));
                32.0
            }
            None => 32.0,
        };
        let dissolve = match (m.d, m.tr) {
            (Some(d), _) => unit(Some(d), 1.0, "d", notes),
            (None, Some(tr)) => 1.0 - unit(Some(tr), 0.0, "Tr", notes),
            (None, None) => 1.0,
        };
        let has_pbr = m.pr.is_some() || m.pm.is_some() || m.map_pr.is_some() || m.map_pm.is_some();
        let roughness = match (m.pr, &m.map_pr) {
            (Some(_), _) => unit(m.pr, 1.0, "Pr", notes),
            (None, Some(_)) => 1.0,
            (None, None) => roughness_from_shininess(ns),
        };
        let metallic = match m.pm {
            Some(_) => unit(m.pm, 0.0, "Pm", notes),
            None if m.map_pm.is_some() => 1.0,
            None => 0.0,
        };
        let glossy_lobe = if has_pbr {
            SurfaceLobe::Pbr
        } else if ks.max_component() > 0.0 {
            SurfaceLobe::Phong
        } else {
            SurfaceLobe::Diffuse
        };
        let mut s = Surface {
            name: name.to_string(),
            base_color: kd,
            texture: m.map_kd.clone(),
            lobe: glossy_lobe,
            specular: ks,
            shininess: ns,
            roughness,
            metallic,
            anisotropy: unit(m.aniso, 0.0, "aniso", notes),
            reflectivity: 0.0,
            transparency: 0.0,
            ior: 1.5,
            emission: ke,
            maps: MaterialMaps::default(),
            alpha: 1.0,
            alpha_mode: AlphaMode::Opaque,
            // OBJ has no notion of sides.
            double_sided: true,
            ext: None,
        };
        if has_pbr {
            // The PBR extension's dielectric reflectance comes from Ni, not Ks, and its lobe width
            // from Pr (or Ns through Walter's relation when Pr is absent).
            s.specular = Color::splat(f0_of_ior(m.ni.filter(|n| n.is_finite() && *n > 0.0).unwrap_or(1.5)));
            s.shininess = shininess_from_roughness(roughness);
        }
        match m.illum {
            None | Some(2) => {}
            Some(0) => s.lobe = SurfaceLobe::Unlit,
            Some(1) => {
                if !has_pbr {
                    s.lobe = SurfaceLobe::Diffuse;
                }
            }
            // 3: reflection + ray trace; 5: Fresnel reflection (the mirror weight is constant:
            // Material's mirror part has no Fresnel); 8: reflection without ray tracing.
            Some(3) | Some(5) | Some(8) => s.reflectivity = ks_file.max_component(),
            // 4: glass; 6: refraction; 7: refraction + Fresnel; 9: glass without ray tracing.
            Some(4) | Some(6) | Some(7) | Some(9) => {
                s.transparency = match m.tf {
                    Some(_) => mean(colour(m.tf, Color::WHITE, 1.0, "Tf", notes)),
                    None if dissolve < 1.0 => 1.0 - dissolve,
                    None => 1.0,
                };
                s.ior = index_of_refraction(m.ni, 1.5, "Ni", notes);
            }
            Some(10) => {
                notes.push("illum 10 (shadow matte) is not supported; rendered diffuse".into());
                s.lobe = SurfaceLobe::Diffuse;
            }
            Some(n) => {
                notes.push(format!("illum {n} is not an MTL illumination model (0–10); rendered as illum 2"));
            }
        }
        if is_glass_model(m.illum) {
            if let Some(map) = &m.map_d {
                notes.push(format!(
                    "map_d '{}' ignored: illum {} is a glass model, see-through by its dielectric part",
                    map.slot.texture.name,
                    m.illum.unwrap_or_default()
                ));
            }
        } else {
            s.alpha = dissolve;
            s.maps.alpha = m.map_d.clone();
            s.alpha_mode = match &m.map_d {
                Some(_) if m.map_d_binary && dissolve == 1.0 => AlphaMode::Mask { cutoff: 0.5 },
                Some(_) => AlphaMode::Blend,
                None if dissolve < 1.0 => AlphaMode::Blend,
                None => AlphaMode::Opaque,
            };
        }
        if !s.emission.is_black() {
            s.maps.emission = m.map_ke.clone();
        }
        s.maps.normal = m.normal_map.clone();
        let mut ignored = Vec::new();
        match s.lobe {
            SurfaceLobe::Phong => {
                s.maps.specular = m.map_ks.clone();
                s.maps.shininess = m.map_ns.clone();
            }
            SurfaceLobe::Pbr => {
                s.maps.metallic = m.map_pm.clone();
                s.maps.roughness = m.map_pr.clone();
                s.maps.metal_mirror = m.map_pm.is_some() || m.map_pr.is_some();
                if m.map_ns.is_some() && m.pr.is_none() && m.map_pr.is_none() {
                    ignored.push("map_Ns");
                }
            }
            SurfaceLobe::Diffuse | SurfaceLobe::Unlit => {}
        }
        if s.lobe != SurfaceLobe::Phong {
            if m.map_ks.is_some() {
                ignored.push("map_Ks");
            }
            if m.map_ns.is_some() && s.lobe != SurfaceLobe::Pbr {
                ignored.push("map_Ns");
            }
        }
        if !has_pbr && (m.map_pr.is_some() || m.map_pm.is_some()) {
            ignored.push("map_Pr/map_Pm");
        }
        if !ignored.is_empty() {
            notes.push(format!(
                "{} ignored: the material's lobe ({:?}) has no such parameter",
                ignored.join(", "),
                s.lobe
            ));
        }
        if m.ps.is_some() || m.pc.is_some() {
            notes.push("Ps (sheen) and Pc (clearcoat) are parsed but not rendered".into());
        }
        if s.lobe == SurfaceLobe::Unlit {
            s.keep_unlit_inputs(notes, "illum 0", &|k| mtl_slot_name(k));
        }
        s
    }

    /// Maps a glTF material (table in README.md).
    pub fn from_gltf(name: &str, g: &GltfMaterial, notes: &mut Vec<String>) -> Surface {
        let base = colour(Some(g.base_color), Color::WHITE, 1.0, "baseColorFactor", notes);
        let ior = index_of_refraction(Some(g.ior), 1.5, "ior", notes);
        let mut s = Surface {
            name: name.to_string(),
            base_color: base,
            texture: g.base_color_texture.clone(),
            lobe: SurfaceLobe::Pbr,
            specular: Color::splat(f0_of_ior(ior)),
            shininess: 0.0,
            roughness: unit(Some(g.roughness), 1.0, "roughnessFactor", notes),
            metallic: unit(Some(g.metallic), 1.0, "metallicFactor", notes),
            anisotropy: 0.0,
            reflectivity: 0.0,
            transparency: unit(Some(g.transmission), 0.0, "transmissionFactor", notes),
            ior,
            emission: colour(Some(g.emissive), Color::BLACK, f32::MAX, "emissive", notes),
            maps: MaterialMaps::default(),
            alpha: unit(Some(g.alpha), 1.0, "baseColorFactor alpha", notes),
            alpha_mode: g.alpha_mode,
            double_sided: g.double_sided,
            ext: g.ext.clone(),
        };
        s.shininess = shininess_from_roughness(s.roughness);
        let mr = g.metallic_roughness_texture.as_ref();
        s.maps.metallic = mr.map(|slot| ScalarMap { slot: slot.clone(), channel: Channel::B });
        s.maps.roughness = mr.map(|slot| ScalarMap { slot: slot.clone(), channel: Channel::G });
        s.maps.metal_mirror = mr.is_some();
        // A texture times a zero factor is zero: not sampled.
        if !s.emission.is_black() {
            s.maps.emission = g.emissive_texture.clone();
        }
        if s.transparency > 0.0 {
            s.maps.transmission = g.transmission_texture.clone().map(|slot| ScalarMap { slot, channel: Channel::R });
        }
        s.maps.occlusion = g.occlusion.clone();
        s.maps.normal = g.normal.clone();
        if let Some(sg) = &g.specular_glossiness {
            s.lobe = SurfaceLobe::Phong;
            s.base_color = colour(Some(sg.diffuse), Color::WHITE, 1.0, "diffuseFactor", notes);
            s.texture = sg.diffuse_texture.clone();
            s.specular = colour(Some(sg.specular), Color::WHITE, 1.0, "specularFactor", notes);
            s.roughness = 1.0 - unit(Some(sg.glossiness), 1.0, "glossinessFactor", notes);
            s.shininess = shininess_from_roughness(s.roughness);
            s.metallic = 0.0;
            (s.maps.metallic, s.maps.roughness, s.maps.metal_mirror) = (None, None, false);
            s.maps.specular = sg.specular_glossiness_texture.clone();
            if let Some(t) = &sg.specular_glossiness_texture {
                notes.push(format!(
                    "specularGlossinessTexture '{}': its glossiness (A) is not applied per texel (the exponent \
                     is not factor × texture); glossinessFactor alone sets it, the RGB specular is applied",
                    t.texture.name
                ));
            }
        }
        if s.lobe != SurfaceLobe::Pbr || g.unlit {
            if let Some(e) = s.ext.take() {
                let which = if g.unlit { "KHR_materials_unlit" } else { "KHR_materials_pbrSpecularGlossiness" };
                notes.push(format!(
                    "{} ignored: they layer on metallic-roughness, and the material uses {which}",
                    e.names().join(", ")
                ));
            }
        }
        if g.unlit {
            s.lobe = SurfaceLobe::Unlit;
            // KHR_materials_unlit: the base colour is the output; emission is not part of it.
            s.emission = Color::BLACK;
            s.maps.emission = None;
            s.keep_unlit_inputs(notes, "KHR_materials_unlit", &|k| gltf_slot_name(k, false));
        }
        if s.lobe == SurfaceLobe::Pbr {
            // A Whitted tracer shows smooth metal only through the mirror ray: the mirror takes
            // over as the lobe narrows. Heuristic weight metallic·(1 − r)², 0 for dielectrics;
            // with a metallicRoughness texture it follows the texels (`metal_mirror`).
            s.reflectivity = s.metallic * (1.0 - s.roughness).powi(2);
        }
        s
    }

    /// An unlit surface uses its base colour (factor × texture × vertex colour), alpha and
    /// emission only: the other texture inputs are dropped with a note naming them.
    fn keep_unlit_inputs(&mut self, notes: &mut Vec<String>, why: &str, name: &dyn Fn(SlotKind) -> &'static str) {
        let keep = [SlotKind::BaseColor, SlotKind::Alpha, SlotKind::Emission];
        let dropped = drop_slots(&mut self.texture, &mut self.maps, &|k, _| !keep.contains(&k));
        if !dropped.is_empty() {
            notes.push(format!("{} ignored: {why} is not lit", describe_slots(&dropped, name)));
        }
    }

    /// The BRDF and the base colour it is evaluated with — the single choice of model for both
    /// formats.
    pub fn brdf(&self) -> (Brdf, Color) {
        match self.lobe {
            SurfaceLobe::Diffuse | SurfaceLobe::Unlit => (Brdf::Lambert(Lambert), self.base_color),
            SurfaceLobe::Phong => (
                Brdf::BlinnPhong(BlinnPhong { specular: self.specular, shininess: self.shininess, normalized: true }),
                self.base_color,
            ),
            SurfaceLobe::Pbr => self.metallic_roughness_brdf(),
        }
    }

    /// Metallic-roughness on the microfacet BRDF glTF 2.0 itself specifies (Appendix B): Cook-Torrance
    /// with the GGX distribution and Smith's height-correlated masking, `α = roughness²`,
    /// `F0 = lerp(F0_dielectric, base, metallic)` and the diffuse part `(1 − F)(1 − metallic)·base/π`
    /// ([`DiffuseMix::Gltf`]); the base colour is passed through unchanged.
    fn metallic_roughness_brdf(&self) -> (Brdf, Color) {
        let ct = CookTorrance {
            roughness: self.roughness,
            metallic: self.metallic,
            f0: self.specular.g,
            distribution: MicrofacetDistribution::Ggx,
            masking: Masking::Smith,
            diffuse: DiffuseMix::Gltf,
        };
        (Brdf::CookTorrance(ct), self.base_color)
    }

    /// The renderer's material. An unlit surface keeps its base colour and texture: the material
    /// emits them ([`Material::unlit`]) and is not lit.
    pub fn to_material(&self) -> Material {
        let (brdf, base_color) = self.brdf();
        Material {
            name: self.name.clone(),
            base_color,
            base_color_texture: self.texture.clone(),
            brdf,
            reflectivity: self.reflectivity.clamp(0.0, 1.0),
            transparency: self.transparency.clamp(0.0, 1.0),
            ior: self.ior,
            emission: self.emission,
            maps: self.maps.clone(),
            alpha: self.alpha,
            alpha_mode: self.alpha_mode,
            double_sided: self.double_sided,
            unlit: self.lobe == SurfaceLobe::Unlit,
            ext: if self.lobe == SurfaceLobe::Pbr { self.ext.clone() } else { None },
        }
    }
}

/// The glTF property a slot comes from (`specular_glossiness`: the material uses
/// KHR_materials_pbrSpecularGlossiness, whose diffuse texture is the base colour's).
fn gltf_slot_name(kind: SlotKind, specular_glossiness: bool) -> &'static str {
    match kind {
        SlotKind::BaseColor if specular_glossiness => "diffuseTexture",
        SlotKind::BaseColor => "baseColorTexture",
        SlotKind::Metallic | SlotKind::Roughness => "metallicRoughnessTexture",
        SlotKind::Specular => "specularGlossinessTexture",
        SlotKind::Emission => "emissiveTexture",
        SlotKind::Transmission => "transmissionTexture",
        SlotKind::Normal => "normalTexture",
        SlotKind::Occlusion => "occlusionTexture",
        SlotKind::Shininess | SlotKind::Alpha => "texture",
        SlotKind::Extension(property) => property,
    }
}

/// The MTL statement a slot comes from.
fn mtl_slot_name(kind: SlotKind) -> &'static str {
    match kind {
        SlotKind::BaseColor => "map_Kd",
        SlotKind::Metallic => "map_Pm",
        SlotKind::Roughness => "map_Pr",
        SlotKind::Specular => "map_Ks",
        SlotKind::Shininess => "map_Ns",
        SlotKind::Emission => "map_Ke",
        SlotKind::Alpha => "map_d",
        SlotKind::Normal => "bump map",
        SlotKind::Transmission | SlotKind::Occlusion | SlotKind::Extension(_) => "texture",
    }
}

/// [`Extensions::drop_slots`] on the material's extensions (nothing without them).
fn drop_ext_slots(
    material: &mut Material,
    drop: &dyn Fn(&'static str, &TextureSlot) -> bool,
) -> Vec<(&'static str, String)> {
    material.ext.as_mut().map_or_else(Vec::new, |e| e.drop_slots(drop))
}

/// "baseColorTexture 'a' and normalTexture 'b'": each file property once.
fn describe_slots(slots: &[(SlotKind, String)], name: &dyn Fn(SlotKind) -> &'static str) -> String {
    let mut parts: Vec<String> = Vec::new();
    for (kind, texture) in slots {
        let p = format!("{} '{texture}'", name(*kind));
        if !parts.contains(&p) {
            parts.push(p);
        }
    }
    match parts.len() {
        0 | 1 => parts.concat(),
        n => format!("{} and {}", parts[..n - 1].join(", "), parts[n - 1]),
    }
}

impl MaterialParams {
    /// The surface the file's fields describe, with notes on values out of range or not
    /// supported (they depend on the material alone, not on the mesh).
    fn surface(&self, notes: &mut Vec<String>) -> Surface {
        match &self.source {
            MaterialSource::Mtl(m) => Surface::from_mtl(&self.name, m, notes),
            MaterialSource::Gltf(g) => Surface::from_gltf(&self.name, g, notes),
        }
    }

    /// The material as the file describes it, before any mesh's attributes are considered.
    pub(crate) fn mapped(&self) -> Material {
        self.surface(&mut Vec::new()).to_material()
    }

    /// The file's name for a slot.
    fn slot_name(&self, kind: SlotKind) -> &'static str {
        match &self.source {
            MaterialSource::Mtl(_) => mtl_slot_name(kind),
            MaterialSource::Gltf(g) => gltf_slot_name(kind, g.specular_glossiness.is_some()),
        }
    }

    /// What the format calls uv set `set`.
    fn uv_name(&self, set: u8) -> String {
        match &self.source {
            MaterialSource::Mtl(_) => "texture coordinates (vt)".into(),
            MaterialSource::Gltf(_) => format!("TEXCOORD_{set}"),
        }
    }

    /// What the format calls vertex normals and tangents (None: the format has no tangents).
    fn frame_names(&self) -> (&'static str, Option<&'static str>) {
        match &self.source {
            MaterialSource::Mtl(_) => ("normals (vn)", None),
            MaterialSource::Gltf(_) => ("NORMAL", Some("TANGENT")),
        }
    }
}

/// What a material uses that a mesh lacks the vertex attributes for. With the file's material
/// it is the key under which [`SceneMaterials`] shares scene materials: meshes that lack the
/// same things share one, and every mesh that lacks nothing the material uses shares the
/// material as the file describes it (the default: nothing missing).
///
/// Only what the material uses counts: for a material without textures a mesh without uvs lacks
/// nothing, and an unlit material uses no normal map. Vertex colours are used where a mesh has
/// them and need no variant (a mesh without them has colour 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(crate) struct MissingAttributes {
    /// `uvs[k]`: a slot of the material reads uv set `k` and the mesh has no such set: the slots
    /// reading it are dropped (they would be sampled at uv (0, 0), one arbitrary texel).
    pub(crate) uvs: [bool; 2],
    /// The material has a normal map, the mesh has its uv set but neither tangents nor the
    /// normals that tangents are generated from (MikkTSpace): the normal map is dropped.
    pub(crate) normal_map_frame: bool,
}

impl MissingAttributes {
    /// True when the mesh has everything the material uses.
    #[cfg(test)]
    pub(crate) fn is_none(&self) -> bool {
        *self == MissingAttributes::default()
    }
}

/// A file material mapped for one mesh.
struct Variant {
    material: Material,
    missing: MissingAttributes,
    /// Notes on the file's values (the same for every mesh).
    mapping_notes: Vec<String>,
    /// One note per missing attribute, in the field order of [`MissingAttributes`] (`uvs[0]`,
    /// `uvs[1]`, `normal_map_frame`), naming the mesh.
    attribute_notes: Vec<String>,
    /// For `info`: what the variant leaves out ("" when nothing).
    description: String,
}

impl Mesh {
    /// True when the mesh has uv set `set` (0 or 1).
    fn has_uv_set(&self, set: u8) -> bool {
        if set == 0 {
            !self.uvs.is_empty()
        } else {
            !self.uvs1.is_empty()
        }
    }

    /// What `params`, as mapped, uses that this mesh lacks the vertex attributes for.
    #[cfg(test)]
    pub(crate) fn missing_attributes(&self, params: &MaterialParams) -> MissingAttributes {
        self.variant(params).missing
    }

    fn variant(&self, params: &MaterialParams) -> Variant {
        let mut mapping_notes = Vec::new();
        let mut material = params.surface(&mut mapping_notes).to_material();
        let mut missing = MissingAttributes::default();
        let mut attribute_notes = Vec::new();
        let mut parts = Vec::new();
        let name = |k: SlotKind| params.slot_name(k);
        for set in 0..2u8 {
            if self.has_uv_set(set) {
                continue;
            }
            let mut dropped =
                drop_slots(&mut material.base_color_texture, &mut material.maps, &|_, s| s.tex_coord == set);
            let ext_dropped = drop_ext_slots(&mut material, &|_, s| s.tex_coord == set);
            dropped.extend(ext_dropped.iter().map(|(p, t)| (SlotKind::Extension(p), t.clone())));
            if dropped.is_empty() {
                continue;
            }
            missing.uvs[set as usize] = true;
            let uvs = params.uv_name(set);
            let list = describe_slots(&dropped, &name);
            let (it, factor) = if dropped.len() == 1 { ("it", "its factor") } else { ("they", "their factors") };
            attribute_notes.push(format!(
                "{list} dropped on mesh '{}': it has no {uvs}, which {it} read{}; {factor} alone {} used",
                self.name,
                if dropped.len() == 1 { "s" } else { "" },
                if dropped.len() == 1 { "is" } else { "are" }
            ));
            let mut names: Vec<&str> = Vec::new();
            for (k, _) in &dropped {
                if !names.contains(&name(*k)) {
                    names.push(name(*k));
                }
            }
            parts.push(format!("without {uvs}: {} dropped", names.join(", ")));
        }
        if material.uses_normal_frame() && self.tangents.is_empty() {
            let mut dropped =
                drop_slots(&mut material.base_color_texture, &mut material.maps, &|k, _| k == SlotKind::Normal);
            let ext_dropped = drop_ext_slots(&mut material, &|p, _| p == CLEARCOAT_NORMAL);
            dropped.extend(ext_dropped.iter().map(|(p, t)| (SlotKind::Extension(p), t.clone())));
            missing.normal_map_frame = true;
            let (normals, tangents) = params.frame_names();
            let list = describe_slots(&dropped, &name);
            let tangent_clause = tangents.map(|t| format!("{t}, and no ")).unwrap_or_default();
            attribute_notes.push(format!(
                "{list} dropped on mesh '{}': it has no {tangent_clause}{normals} to generate MikkTSpace tangents from",
                self.name
            ));
            let frame = match tangents {
                Some(t) => format!("{t} or {normals}"),
                None => normals.to_string(),
            };
            parts.push(format!("without {frame}: {} dropped", name(SlotKind::Normal)));
        }
        let description =
            if parts.is_empty() { String::new() } else { format!("; variant for meshes {}", parts.join(", and ")) };
        Variant { material, missing, mapping_notes, attribute_notes, description }
    }

    /// Turns a file's material data into the renderer's [`Material`] for this mesh (the mapping
    /// tabulated in README.md, "Loading models"), from the source material and the vertex
    /// attributes the mesh has: a texture slot reading a uv set the mesh does not have is dropped
    /// (its factor stays), and so is a normal map on a mesh without tangents (a loader generates
    /// them first where it can: [`SceneMaterials::get`]).
    ///
    /// Returns the material and notes: first those on values out of range or not supported
    /// (the same for every mesh), then one per field of [`MissingAttributes`] this mesh lacks,
    /// in field order, naming the mesh and the attribute.
    pub fn create_material(&self, params: &MaterialParams) -> (Material, Vec<String>) {
        let v = self.variant(params);
        let mut notes = v.mapping_notes;
        notes.extend(v.attribute_notes);
        (v.material, notes)
    }

    /// Generates MikkTSpace tangents when `params`, as mapped, has a normal map and the mesh has
    /// no tangents but has normals and the map's uv set (glTF 2.0 §3.7.2.1). Returns a note when
    /// generation left corners without a tangent.
    pub(crate) fn prepare_for(&mut self, params: &MaterialParams) -> Option<String> {
        let material = params.mapped();
        let map = material.maps.normal.as_ref().or_else(|| material.ext.as_ref()?.clearcoat_normal())?;
        let slot = &map.slot;
        if !self.tangents.is_empty() || self.normals.is_empty() || !self.has_uv_set(slot.tex_coord) {
            return None;
        }
        // From the coordinates the map is read at (after its transform): glTF 2.0 §3.7.2.1 asks
        // for the normal texture's coordinates.
        let report = match &slot.transform {
            Some(t) => self.generate_tangents_mapped(slot.tex_coord, &|uv| t.apply(uv)),
            None => self.generate_tangents(slot.tex_coord),
        }
        .ok()?;
        self.tangents_generated = true;
        (report.without_tangent > 0).then(|| {
            format!(
                "mesh '{}': MikkTSpace gave {} corners (of degenerate triangles) no tangent; the normal map does \
                 not bend the normal there",
                self.name, report.without_tangent
            )
        })
    }
}

/// A file's material, prepared by a loader for [`SceneMaterials`].
#[derive(Clone, Debug)]
pub(crate) struct FileMaterial {
    /// The material data.
    pub(crate) params: MaterialParams,
    /// How warnings name it ("material 3 'wood'").
    pub(crate) what: String,
    /// Its line for `prtracer info` (where it came from, what the file says).
    pub(crate) source: String,
}

/// The scene materials a loader makes from one file's materials: one per (file material `K`,
/// [`MissingAttributes`]), so that meshes with what the material uses share the material as the
/// file describes it and a mesh lacking, say, uvs gets its own variant without the slots that
/// read them. Each note becomes a warning once per file material: the mapping's own notes with
/// its first variant, a missing attribute's with the first mesh that lacks it.
#[derive(Debug)]
pub(crate) struct SceneMaterials<K> {
    variants: HashMap<(K, MissingAttributes), u32>,
    reported: HashMap<K, MissingAttributes>,
}

impl<K> Default for SceneMaterials<K> {
    fn default() -> Self {
        SceneMaterials { variants: HashMap::new(), reported: HashMap::new() }
    }
}

impl<K: Clone + Eq + Hash> SceneMaterials<K> {
    /// The scene material for `mesh` drawn with the file's material `key`, made on first use
    /// (with its warnings and its `info` line in `report`). Generates the mesh's tangents first
    /// when the material's normal map needs them ([`Mesh::prepare_for`]).
    pub(crate) fn get(
        &mut self,
        key: K,
        file: &FileMaterial,
        mesh: &mut Mesh,
        scene: &mut Scene,
        report: &mut LoadReport,
    ) -> u32 {
        if let Some(note) = mesh.prepare_for(&file.params) {
            report.warnings.push(format!("{}: {note}", file.what));
        }
        let v = mesh.variant(&file.params);
        if let Some(&i) = self.variants.get(&(key.clone(), v.missing)) {
            return i;
        }
        let first_variant = !self.reported.contains_key(&key);
        let reported = self.reported.entry(key.clone()).or_default();
        if first_variant {
            report.warnings.extend(v.mapping_notes.iter().map(|n| format!("{}: {n}", file.what)));
        }
        let mut notes = v.attribute_notes.iter();
        let lacks = [v.missing.uvs[0], v.missing.uvs[1], v.missing.normal_map_frame];
        let mut was_reported = [reported.uvs[0], reported.uvs[1], reported.normal_map_frame];
        for (k, lacks) in lacks.into_iter().enumerate() {
            if !lacks {
                continue;
            }
            if let Some(n) = notes.next().filter(|_| !was_reported[k]) {
                report.warnings.push(format!("{}: {n}", file.what));
            }
            was_reported[k] = true;
        }
        [reported.uvs[0], reported.uvs[1], reported.normal_map_frame] = was_reported;
        report.material_sources.push(format!("{}{}", file.source, v.description));
        let i = scene.add_material(v.material);
        self.variants.insert((key, v.missing), i);
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Texture;
    use glam::{Vec2, Vec3, Vec4};
    use std::sync::Arc;

    /// A one-triangle mesh named `name` with the attributes asked for.
    fn triangle(name: &str, uvs: bool, normals: bool, tangents: bool) -> Mesh {
        let mut m = Mesh::new(name, 0);
        m.push_triangle(Vec3::ZERO, Vec3::X, Vec3::Y);
        if uvs {
            m.uvs = vec![Vec2::ZERO, Vec2::X, Vec2::Y];
        }
        if normals {
            m.normals = vec![Vec3::Z; 3];
        }
        if tangents {
            m.tangents = vec![Vec4::new(1.0, 0.0, 0.0, 1.0); 3];
        }
        m
    }

    /// A mesh with every attribute a material can use.
    fn complete() -> Mesh {
        let mut m = triangle("complete", true, true, true);
        m.uvs1 = m.uvs.clone();
        m
    }

    fn mtl_params(m: MtlMaterial) -> MaterialParams {
        MaterialParams { name: "m".into(), source: MaterialSource::Mtl(m) }
    }

    fn gltf_params(g: GltfMaterial) -> MaterialParams {
        MaterialParams { name: "g".into(), source: MaterialSource::Gltf(g) }
    }

    fn mtl(m: MtlMaterial) -> (Material, Vec<String>) {
        complete().create_material(&mtl_params(m))
    }

    fn gltf(g: GltfMaterial) -> (Material, Vec<String>) {
        complete().create_material(&gltf_params(g))
    }

    fn texture(name: &str) -> Arc<Texture> {
        Arc::new(Texture::new(name, 1, 2, vec![Color::new(1.0, 0.0, 0.0), Color::new(0.0, 0.0, 1.0)]).unwrap())
    }

    fn slot(name: &str, set: u8) -> TextureSlot {
        TextureSlot { tex_coord: set, ..TextureSlot::new(texture(name)) }
    }

    fn scalar(name: &str, channel: Channel) -> ScalarMap {
        ScalarMap { slot: slot(name, 0), channel }
    }

    #[test]
    fn walter_shininess_roughness_round_trip() {
        // Ns = 2/α² − 2 with α = r²: r = 0.5 → α = 0.25 → Ns = 30.
        assert!((shininess_from_roughness(0.5) - 30.0).abs() < 1e-4);
        assert!((roughness_from_shininess(30.0) - 0.5).abs() < 1e-6);
        assert_eq!(shininess_from_roughness(1.0), 0.0);
        assert!(shininess_from_roughness(0.0) > 1e5);
    }

    #[test]
    fn mtl_illumination_models() {
        let kd = Some(Color::new(0.5, 0.25, 0.125));
        let ks = Some(Color::splat(0.5));
        let (m, _) = mtl(MtlMaterial { kd, ks, illum: Some(1), ..Default::default() });
        assert_eq!((m.brdf.name(), m.base_color), ("lambert", Color::new(0.5, 0.25, 0.125)));
        let (m, _) = mtl(MtlMaterial { kd, ks, ns: Some(96.0), illum: Some(2), ..Default::default() });
        assert_eq!(
            m.brdf,
            Brdf::BlinnPhong(BlinnPhong { specular: Color::splat(0.5), shininess: 96.0, normalized: true })
        );
        let (m, _) = mtl(MtlMaterial { kd, ks: Some(Color::new(0.9, 0.7, 0.8)), illum: Some(3), ..Default::default() });
        assert_eq!(m.reflectivity, 0.9);
        let (m, _) = mtl(MtlMaterial { ni: Some(1.33), illum: Some(7), ..Default::default() });
        assert_eq!((m.transparency, m.ior), (1.0, 1.33));
        // A glass model's d is its dielectric weight, not a coverage.
        let (m, _) = mtl(MtlMaterial { d: Some(0.25), ni: Some(1.5), illum: Some(4), ..Default::default() });
        assert_eq!((m.transparency, m.alpha, m.alpha_mode), (0.75, 1.0, AlphaMode::Opaque));
        // illum 0: the base colour stays and is emitted (Material::unlit), Ke on top.
        let (m, _) = mtl(MtlMaterial { kd, ke: Some(Color::splat(0.5)), illum: Some(0), ..Default::default() });
        assert_eq!((m.base_color, m.emission, m.unlit), (Color::new(0.5, 0.25, 0.125), Color::splat(0.5), true));
        let s = m.evaluate(&crate::material::SurfacePoint::default());
        assert_eq!(s.emission, Color::new(1.0, 0.75, 0.625));
        assert_eq!(m.direct_weight(&s), 0.0);
        let (m, notes) = mtl(MtlMaterial { illum: Some(10), ..Default::default() });
        assert_eq!(m.brdf.name(), "lambert");
        assert!(notes[0].contains("illum 10"));
        let (m, _) = mtl(MtlMaterial { ke: Some(Color::splat(4.0)), ..Default::default() });
        assert_eq!((m.emission, m.base_color), (Color::splat(4.0), Color::splat(0.8)));
        // OBJ has no sides.
        assert!(m.double_sided);
    }

    #[test]
    fn mtl_dissolve_is_coverage_by_the_documented_rule() {
        let grey = || Some(scalar("d.png", Channel::R));
        let mode = |m: MtlMaterial| {
            let (m, _) = mtl(m);
            (m.alpha, m.alpha_mode, m.transparency, m.maps.alpha.is_some())
        };
        // d = 1 (or absent) without map_d: opaque.
        assert_eq!(mode(MtlMaterial { d: Some(1.0), ..Default::default() }), (1.0, AlphaMode::Opaque, 0.0, false));
        assert_eq!(mode(MtlMaterial::default()), (1.0, AlphaMode::Opaque, 0.0, false));
        // d < 1 without map_d: a uniform partial coverage blends; the dielectric is not involved.
        assert_eq!(mode(MtlMaterial { d: Some(0.25), ..Default::default() }), (0.25, AlphaMode::Blend, 0.0, false));
        // Tr = 1 − d, used when d is absent.
        let (a, m, t, _) = mode(MtlMaterial { tr: Some(0.4), ..Default::default() });
        assert!((a - 0.6).abs() < 1e-6 && m == AlphaMode::Blend && t == 0.0, "{a} {m:?} {t}");
        // map_d with a binary channel and d = 1: a cut-out, masked at 0.5.
        let binary = MtlMaterial { map_d: grey(), map_d_binary: true, ..Default::default() };
        assert_eq!(mode(binary.clone()), (1.0, AlphaMode::Mask { cutoff: 0.5 }, 0.0, true));
        // ... but with d < 1 it blends (d · map would be cut out entirely below 0.5).
        assert_eq!(mode(MtlMaterial { d: Some(0.5), ..binary }), (0.5, AlphaMode::Blend, 0.0, true));
        // map_d with partial values: blend.
        assert_eq!(mode(MtlMaterial { map_d: grey(), ..Default::default() }), (1.0, AlphaMode::Blend, 0.0, true));
        // A glass model ignores map_d, with a note.
        let (m, notes) = mtl(MtlMaterial { map_d: grey(), illum: Some(7), ..Default::default() });
        assert!(m.maps.alpha.is_none() && m.alpha_mode == AlphaMode::Opaque);
        assert!(notes.iter().any(|n| n.contains("map_d 'd.png' ignored")), "{notes:?}");
    }

    #[test]
    fn mtl_maps_become_slots_of_their_inputs() {
        let (m, notes) = mtl(MtlMaterial {
            ks: Some(Color::splat(0.5)),
            map_kd: Some(slot("kd.png", 0)),
            map_ks: Some(slot("ks.png", 0)),
            map_ns: Some(scalar("ns.png", Channel::R)),
            map_ke: Some(slot("ke.png", 0)),
            normal_map: Some(NormalMap { slot: slot("n.png", 0), scale: 0.5 }),
            ..Default::default()
        });
        assert!(notes.is_empty(), "{notes:?}");
        let names: Vec<(&str, String)> =
            m.texture_slots().iter().map(|(k, s, _)| (*k, s.texture.name.clone())).collect();
        let want = [
            ("baseColor", "kd.png"),
            ("specular", "ks.png"),
            ("shininess", "ns.png"),
            ("emissive", "ke.png"),
            ("normal", "n.png"),
        ];
        assert_eq!(names, want.map(|(k, n)| (k, n.to_string())));
        // map_Ke without Ke multiplies 1; map_Ks without Ks likewise (a Blinn-Phong lobe).
        assert_eq!(m.emission, Color::WHITE);
        assert_eq!(m.maps.normal.as_ref().map(|n| n.scale), Some(0.5));
        let (m, _) = mtl(MtlMaterial { map_ks: Some(slot("ks.png", 0)), ..Default::default() });
        assert_eq!(m.brdf.phong().0, Color::WHITE);
        // PBR: map_Pr, map_Pm multiply Pr, Pm (1 when absent); the mirror follows them.
        let (m, _) = mtl(MtlMaterial {
            pr: Some(0.5),
            map_pr: Some(scalar("pr.png", Channel::R)),
            map_pm: Some(scalar("pm.png", Channel::G)),
            ..Default::default()
        });
        assert_eq!(m.brdf.metallic_roughness(), (1.0, 0.5));
        assert_eq!((m.maps.metallic.as_ref().map(|s| s.channel), m.maps.metal_mirror), (Some(Channel::G), true));
        // A map the lobe has no parameter for is named.
        let (m, notes) = mtl(MtlMaterial { map_ks: Some(slot("ks.png", 0)), illum: Some(1), ..Default::default() });
        assert!(m.maps.specular.is_none() && notes.iter().any(|n| n.contains("map_Ks ignored")), "{notes:?}");
    }

    #[test]
    fn mtl_pbr_extension_and_bad_values() {
        let (m, _) = mtl(MtlMaterial { kd: Some(Color::WHITE), pr: Some(0.5), pm: Some(0.0), ..Default::default() });
        // Dielectric PBR: Cook-Torrance with F0 = 0.04 for index 1.5 and the roughness as written.
        match m.brdf {
            Brdf::CookTorrance(b) => {
                assert_eq!((b.roughness, b.metallic), (0.5, 0.0));
                assert!((b.f0 - 0.04).abs() < 1e-6);
            }
            other => panic!("{other:?}"),
        }
        let (m, notes) = mtl(MtlMaterial {
            kd: Some(Color::new(f32::NAN, 0.0, 0.0)),
            ni: Some(-1.0),
            illum: Some(7),
            ..Default::default()
        });
        assert_eq!((m.base_color, m.ior), (Color::splat(0.8), 1.5));
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(m.validate().is_ok());
    }

    #[test]
    fn gltf_metallic_roughness_transmission_unlit() {
        let red = Color::new(1.0, 0.0, 0.0);
        let (m, _) = gltf(GltfMaterial { base_color: red, metallic: 1.0, roughness: 0.0, ..Default::default() });
        // Smooth metal: all mirror; the lobe is glTF's GGX/Smith Cook-Torrance on the base colour.
        assert_eq!((m.base_color, m.reflectivity), (red, 1.0));
        match m.brdf {
            Brdf::CookTorrance(b) => {
                assert_eq!((b.metallic, b.distribution, b.masking), (1.0, MicrofacetDistribution::Ggx, Masking::Smith))
            }
            other => panic!("{other:?}"),
        }
        let (m, _) =
            gltf(GltfMaterial { metallic: 0.0, roughness: 0.5, transmission: 1.0, ior: 1.33, ..Default::default() });
        assert_eq!((m.transparency, m.ior, m.reflectivity), (1.0, 1.33, 0.0));
        // Unlit: the base colour and its texture stay and are emitted; a normal map is not used.
        let (m, notes) = gltf(GltfMaterial {
            base_color: red,
            base_color_texture: Some(slot("image 0", 0)),
            emissive: Color::splat(2.0),
            normal: Some(NormalMap { slot: slot("image 1", 0), scale: 1.0 }),
            unlit: true,
            ..Default::default()
        });
        assert_eq!((m.unlit, m.base_color, m.emission), (true, red, Color::BLACK));
        assert!(m.base_color_texture.is_some() && m.maps.normal.is_none());
        assert!(notes.iter().any(|n| n.contains("normalTexture 'image 1' ignored: KHR_materials_unlit")), "{notes:?}");
        let (m, _) = gltf(GltfMaterial { emissive: Color::splat(3.0), ..Default::default() });
        assert_eq!(m.emission, Color::splat(3.0));
        // glTF's defaults: single-sided, opaque.
        assert_eq!((m.double_sided, m.alpha_mode, m.alpha), (false, AlphaMode::Opaque, 1.0));
    }

    #[test]
    fn gltf_textures_become_slots_with_their_channels() {
        let (m, notes) = gltf(GltfMaterial {
            alpha: 0.25,
            alpha_mode: AlphaMode::Mask { cutoff: 0.3 },
            double_sided: true,
            base_color_texture: Some(slot("base", 0)),
            metallic_roughness_texture: Some(slot("mr", 1)),
            emissive: Color::splat(2.0),
            emissive_texture: Some(slot("e", 0)),
            transmission: 0.5,
            transmission_texture: Some(slot("t", 1)),
            occlusion: Some(OcclusionMap { slot: slot("o", 1), strength: 0.5 }),
            normal: Some(NormalMap { slot: slot("n", 0), scale: 2.0 }),
            ..Default::default()
        });
        assert!(notes.is_empty(), "{notes:?}");
        assert_eq!((m.alpha, m.alpha_mode, m.double_sided), (0.25, AlphaMode::Mask { cutoff: 0.3 }, true));
        let mm = &m.maps;
        let (metal, rough) = (mm.metallic.as_ref().unwrap(), mm.roughness.as_ref().unwrap());
        // glTF 2.0 §3.9.2: B metallic, G roughness, one texture (and one lookup).
        assert_eq!((metal.channel, rough.channel, metal.slot.tex_coord), (Channel::B, Channel::G, 1));
        assert!(metal.slot.same_lookup(&rough.slot) && mm.metal_mirror);
        assert_eq!(mm.transmission.as_ref().map(|t| (t.channel, t.slot.tex_coord)), Some((Channel::R, 1)));
        assert_eq!(mm.occlusion.as_ref().map(|o| o.strength), Some(0.5));
        assert_eq!(mm.normal.as_ref().map(|n| n.scale), Some(2.0));
        assert_eq!(m.lookups_per_hit(), 6);
        // A texture times a zero factor is not sampled.
        let (m, _) = gltf(GltfMaterial { emissive_texture: Some(slot("e", 0)), ..Default::default() });
        assert!(m.maps.emission.is_none() && m.maps.transmission.is_none());
    }

    #[test]
    fn specular_glossiness_uses_its_textures() {
        let (m, notes) = gltf(GltfMaterial {
            base_color_texture: Some(slot("core base", 0)),
            metallic_roughness_texture: Some(slot("core mr", 0)),
            specular_glossiness: Some(SpecularGlossiness {
                diffuse: Color::splat(0.5),
                specular: Color::splat(0.25),
                glossiness: 0.5,
                diffuse_texture: Some(slot("diffuse", 0)),
                specular_glossiness_texture: Some(slot("sg", 0)),
            }),
            ..Default::default()
        });
        assert_eq!(m.base_color_texture.as_ref().map(|t| t.texture.name.as_str()), Some("diffuse"));
        assert_eq!(m.maps.specular.as_ref().map(|t| t.texture.name.as_str()), Some("sg"));
        assert!(m.maps.metallic.is_none() && m.maps.roughness.is_none());
        assert_eq!(m.brdf.phong().0, Color::splat(0.25));
        assert!(notes.iter().any(|n| n.contains("glossiness (A) is not applied per texel")), "{notes:?}");
    }

    #[test]
    fn a_slot_needs_its_uv_set() {
        let grey = Color::splat(0.5);
        let mtl = mtl_params(MtlMaterial { kd: Some(grey), map_kd: Some(slot("wood.png", 0)), ..Default::default() });
        let gltf = gltf_params(GltfMaterial {
            base_color: grey,
            base_color_texture: Some(slot("image 0", 1)),
            ..Default::default()
        });
        for (params, set) in [(&mtl, 0), (&gltf, 1)] {
            // With the set (and without normals or tangents, which a base colour texture does not use).
            let mut with_uvs = triangle("with uvs", true, false, false);
            with_uvs.uvs1 = with_uvs.uvs.clone();
            assert!(with_uvs.missing_attributes(params).is_none());
            let (m, notes) = with_uvs.create_material(params);
            assert!(m.base_color_texture.is_some() && notes.is_empty(), "{notes:?}");
            assert_eq!(m.base_color, grey);
            // Without: the texture is dropped, the factor stays, one note.
            let bare = triangle("bare", set == 1, true, true);
            let mut uvs = [false; 2];
            uvs[set] = true;
            assert_eq!(bare.missing_attributes(params), MissingAttributes { uvs, normal_map_frame: false });
            let (m, notes) = bare.create_material(params);
            assert!(m.base_color_texture.is_none());
            assert_eq!((m.base_color, m.name.as_str()), (grey, params.name.as_str()));
            assert_eq!(notes.len(), 1, "{notes:?}");
            assert!(notes[0].contains("mesh 'bare'"), "{}", notes[0]);
        }
        let (_, notes) = triangle("bare", false, true, true).create_material(&mtl);
        assert!(notes[0].contains("map_Kd 'wood.png'") && notes[0].contains("(vt)"), "{}", notes[0]);
        let (_, notes) = triangle("bare", true, true, true).create_material(&gltf);
        assert!(notes[0].starts_with("baseColorTexture 'image 0' dropped") && notes[0].contains("no TEXCOORD_1"));
        // Without a texture uvs are not needed.
        let plain = mtl_params(MtlMaterial { kd: Some(grey), ..Default::default() });
        let bare = triangle("bare", false, false, false);
        assert!(bare.missing_attributes(&plain).is_none());
        assert!(bare.create_material(&plain).1.is_empty());
    }

    #[test]
    fn slots_on_a_missing_set_are_dropped_together_and_others_kept() {
        let params = gltf_params(GltfMaterial {
            base_color_texture: Some(slot("a", 0)),
            metallic_roughness_texture: Some(slot("mr", 1)),
            occlusion: Some(OcclusionMap { slot: slot("o", 1), strength: 1.0 }),
            ..Default::default()
        });
        let (m, notes) = triangle("uv0 only", true, true, false).create_material(&params);
        assert!(m.base_color_texture.is_some() && m.maps.metallic.is_none() && m.maps.occlusion.is_none());
        assert!(!m.maps.metal_mirror, "the mirror falls back to the factors");
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(
            notes[0].starts_with("metallicRoughnessTexture 'mr' and occlusionTexture 'o' dropped on mesh 'uv0 only'"),
            "{}",
            notes[0]
        );
    }

    #[test]
    fn a_normal_map_gets_tangents_generated_or_is_dropped() {
        let bump = mtl_params(MtlMaterial {
            normal_map: Some(NormalMap { slot: slot("bricks.png", 0), scale: 1.0 }),
            ..Default::default()
        });
        let normal_texture = gltf_params(GltfMaterial {
            normal: Some(NormalMap { slot: slot("image 0", 0), scale: 1.0 }),
            ..Default::default()
        });
        for params in [&bump, &normal_texture] {
            // Tangents from the file: nothing to do or say.
            let mut t = triangle("t", true, false, true);
            assert_eq!(t.prepare_for(params), None);
            assert!(!t.tangents_generated && t.create_material(params).0.maps.normal.is_some());
            // Normals and uvs: MikkTSpace tangents are generated (u along +x: t = +x, w = +1).
            let mut nu = triangle("nu", true, true, false);
            assert_eq!(nu.prepare_for(params), None);
            assert!(nu.tangents_generated && nu.missing_attributes(params).is_none());
            assert!((nu.tangents[0] - Vec4::new(1.0, 0.0, 0.0, 1.0)).length() < 1e-6, "{}", nu.tangents[0]);
            // No normals: nothing to generate from; the normal map is dropped with a note.
            let mut u = triangle("u", true, false, false);
            assert_eq!(u.prepare_for(params), None);
            assert!(u.tangents.is_empty());
            assert_eq!(u.missing_attributes(params), MissingAttributes { uvs: [false; 2], normal_map_frame: true });
            let (m, notes) = u.create_material(params);
            assert!(m.maps.normal.is_none());
            assert_eq!(notes.len(), 1, "{notes:?}");
            assert!(notes[0].contains("dropped on mesh 'u'"), "{}", notes[0]);
            // No uvs: the map reads a set the mesh lacks, dropped as such.
            let n = triangle("n", false, true, false);
            assert_eq!(n.missing_attributes(params), MissingAttributes { uvs: [true, false], normal_map_frame: false });
        }
        let (_, notes) = triangle("u", true, false, false).create_material(&normal_texture);
        assert!(notes[0].ends_with("it has no TANGENT, and no NORMAL to generate MikkTSpace tangents from"));
        let (_, notes) = triangle("u", true, false, false).create_material(&bump);
        assert!(notes[0].starts_with("bump map 'bricks.png' dropped") && notes[0].contains("no normals (vn)"));
    }

    #[test]
    fn scene_materials_share_by_what_meshes_lack_and_warn_once() {
        let params = gltf_params(GltfMaterial {
            base_color: Color::new(2.0, 0.5, 0.5),
            base_color_texture: Some(slot("image 0", 0)),
            normal: Some(NormalMap { slot: slot("image 1", 0), scale: 1.0 }),
            ..Default::default()
        });
        let file = FileMaterial { params, what: "material 0 'g'".into(), source: "glTF material 0 'g'".into() };
        let mut scene = Scene::new("test");
        let mut report = LoadReport::default();
        let mut materials = SceneMaterials::default();
        let mut get = |mut mesh: Mesh| (materials.get(0usize, &file, &mut mesh, &mut scene, &mut report), mesh);
        let (full, a) = get(triangle("a", true, true, false));
        assert!(a.tangents_generated);
        assert_eq!(get(triangle("b", true, false, true)).0, full, "both have what the material uses");
        let (no_normals, _) = get(triangle("c", true, false, false));
        let (bare, _) = get(triangle("d", false, false, false));
        assert_eq!(get(triangle("e", false, true, false)).0, bare);
        assert_eq!([full, no_normals, bare], [0, 1, 2]);
        let m = |i: u32| &scene.materials[i as usize];
        assert!(m(full).base_color_texture.is_some() && m(full).maps.normal.is_some());
        assert!(m(no_normals).base_color_texture.is_some() && m(no_normals).maps.normal.is_none());
        assert!(m(bare).base_color_texture.is_none() && m(bare).maps.normal.is_none());
        // The clamped factor once, the normal map once (mesh c), both slots on set 0 once (mesh d).
        let w = &report.warnings;
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w.iter().all(|w| w.starts_with("material 0 'g': ")), "{w:?}");
        assert!(w[0].contains("clamped"), "{}", w[0]);
        assert!(w[1].contains("normalTexture 'image 1' dropped on mesh 'c'"), "{}", w[1]);
        assert!(
            w[2].contains("baseColorTexture 'image 0' and normalTexture 'image 1' dropped on mesh 'd'"),
            "{}",
            w[2]
        );
        // One info line per scene material, saying what each variant leaves out.
        let s = &report.material_sources;
        assert_eq!(s.len(), 3, "{s:?}");
        assert_eq!(s[0], "glTF material 0 'g'");
        assert_eq!(s[1], "glTF material 0 'g'; variant for meshes without TANGENT or NORMAL: normalTexture dropped");
        assert_eq!(
            s[2],
            "glTF material 0 'g'; variant for meshes without TEXCOORD_0: baseColorTexture, normalTexture dropped"
        );
    }
}
