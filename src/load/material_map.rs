//! The one place where material data from files (MTL statements, glTF materials) becomes the
//! renderer's [`Material`] and [`Brdf`]: [`Mesh::create_material`]. README.md ("Loading models")
//! has the same mapping as a table.
//!
//! The mapping goes through a format-neutral [`Surface`] (base colour, specular colour, roughness,
//! metallic, mirror and dielectric weights, emission) so that both formats share one choice of
//! BRDF, made in [`Surface::brdf`].
//!
//! A material is mapped for a mesh: a texture needs texture coordinates, a normal map tangents
//! (or what generates them), and a mesh without them gets a variant of the material without
//! what cannot apply ([`MissingAttributes`]). [`SceneMaterials`] keeps one scene material per
//! (file material, variant) for the loaders and reports each problem once.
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
use crate::material::{BlinnPhong, Brdf, Lambert, Material, Texture, TextureSlot};
use crate::scene::Scene;
use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;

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
/// (MTL colours are conventionally linear reflectances).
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
    /// `d`: dissolve (1 = opaque).
    pub d: Option<f32>,
    /// `Tr`: transparency (= 1 − d), used when `d` is absent.
    pub tr: Option<f32>,
    /// `illum`: the illumination model 0–10.
    pub illum: Option<u8>,
    /// `map_Kd`, decoded.
    pub map_kd: Option<Arc<Texture>>,
    /// `bump`, `map_Bump` or `norm`: the file it names. Normal maps are not rendered yet; the
    /// statement is kept so that meshes that could not carry one are reported.
    pub normal_map: Option<String>,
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

/// The glTF material fields the mapping reads, with textures that the renderer cannot sample
/// per texel already folded into the factors (see README.md).
#[derive(Clone, Debug)]
pub struct GltfMaterial {
    /// `pbrMetallicRoughness.baseColorFactor` (RGB, linear).
    pub base_color: Color,
    /// `baseColorTexture`, decoded to linear with the sampler's wrap modes.
    pub base_color_texture: Option<Arc<Texture>>,
    /// The `TEXCOORD_n` set the base colour texture reads (0 without a texture): the set the
    /// glTF loader puts in [`Mesh::uvs`].
    pub base_color_tex_coord: u32,
    /// Mean texel of the base colour texture (for unlit materials, whose emission is a colour).
    pub base_color_texture_mean: Option<Color>,
    /// `metallicFactor` × the mean of the metallicRoughness texture's B channel.
    pub metallic: f32,
    /// `roughnessFactor` × the mean of its G channel.
    pub roughness: f32,
    /// `emissiveFactor` × `KHR_materials_emissive_strength` × the emissive texture's mean.
    pub emissive: Color,
    /// `KHR_materials_transmission.transmissionFactor` × the mean of its texture's R channel.
    pub transmission: f32,
    /// `KHR_materials_ior.ior` (1.5 when absent).
    pub ior: f32,
    /// `KHR_materials_unlit`.
    pub unlit: bool,
    /// `KHR_materials_pbrSpecularGlossiness`: (diffuse factor, specular factor, glossiness).
    pub specular_glossiness: Option<(Color, Color, f32)>,
    /// `doubleSided` (the renderer's surfaces are always two-sided; reported only).
    pub double_sided: bool,
    /// `normalTexture`'s `TEXCOORD_n` set, when the material has a normal map (not rendered yet;
    /// kept so that meshes that could not carry one are reported).
    pub normal_texture_tex_coord: Option<u32>,
}

impl Default for GltfMaterial {
    /// The glTF 2.0 default values of every field.
    fn default() -> Self {
        GltfMaterial {
            base_color: Color::WHITE,
            base_color_texture: None,
            base_color_tex_coord: 0,
            base_color_texture_mean: None,
            metallic: 1.0,
            roughness: 1.0,
            emissive: Color::BLACK,
            transmission: 0.0,
            ior: 1.5,
            unlit: false,
            specular_glossiness: None,
            double_sided: false,
            normal_texture_tex_coord: None,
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
    pub texture: Option<Arc<Texture>>,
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

impl Surface {
    /// Maps an MTL material (table in README.md).
    pub fn from_mtl(name: &str, m: &MtlMaterial, notes: &mut Vec<String>) -> Surface {
        let kd = colour(m.kd, Color::splat(0.8), 1.0, "Kd", notes);
        let ks = colour(m.ks, Color::BLACK, 1.0, "Ks", notes);
        let ke = colour(m.ke, Color::BLACK, f32::MAX, "Ke", notes);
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
        let has_pbr = m.pr.is_some() || m.pm.is_some();
        let roughness = match m.pr {
            Some(_) => unit(m.pr, 1.0, "Pr", notes),
            None => roughness_from_shininess(ns),
        };
        let metallic = unit(m.pm, 0.0, "Pm", notes);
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
            // Plain dissolve (not a glass model) is see-through without bending: index 1.
            transparency: 1.0 - dissolve,
            ior: if dissolve < 1.0 { 1.0 } else { 1.5 },
            emission: ke,
        };
        if has_pbr {
            // The PBR extension's dielectric reflectance comes from Ni, not Ks, and its lobe width
            // from Pr (or Ns through Walter's relation when Pr is absent).
            s.specular = Color::splat(f0_of_ior(m.ni.filter(|n| n.is_finite() && *n > 0.0).unwrap_or(1.5)));
            s.shininess = shininess_from_roughness(roughness);
        }
        let glass = |s: &mut Surface, notes: &mut Vec<String>| {
            s.transparency = match m.tf {
                Some(_) => mean(colour(m.tf, Color::WHITE, 1.0, "Tf", notes)),
                None if dissolve < 1.0 => 1.0 - dissolve,
                None => 1.0,
            };
            s.ior = index_of_refraction(m.ni, 1.5, "Ni", notes);
        };
        match m.illum {
            None | Some(2) => {}
            Some(0) => {
                s.lobe = SurfaceLobe::Unlit;
                s.emission += kd;
            }
            Some(1) => {
                if !has_pbr {
                    s.lobe = SurfaceLobe::Diffuse;
                }
            }
            // 3: reflection + ray trace; 5: Fresnel reflection (the mirror weight is constant:
            // Material's mirror part has no Fresnel); 8: reflection without ray tracing.
            Some(3) | Some(5) | Some(8) => s.reflectivity = ks.max_component(),
            // 4: glass; 6: refraction; 7: refraction + Fresnel; 9: glass without ray tracing.
            Some(4) | Some(6) | Some(7) | Some(9) => glass(&mut s, notes),
            Some(10) => {
                notes.push("illum 10 (shadow matte) is not supported; rendered diffuse".into());
                s.lobe = SurfaceLobe::Diffuse;
            }
            Some(n) => {
                notes.push(format!("illum {n} is not an MTL illumination model (0–10); rendered as illum 2"));
            }
        }
        if m.ps.is_some() || m.pc.is_some() {
            notes.push("Ps (sheen) and Pc (clearcoat) are parsed but not rendered".into());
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
        };
        s.shininess = shininess_from_roughness(s.roughness);
        if let Some((diffuse, specular, glossiness)) = g.specular_glossiness {
            s.lobe = SurfaceLobe::Phong;
            s.base_color = colour(Some(diffuse), Color::WHITE, 1.0, "diffuseFactor", notes);
            s.specular = colour(Some(specular), Color::WHITE, 1.0, "specularFactor", notes);
            s.roughness = 1.0 - unit(Some(glossiness), 1.0, "glossinessFactor", notes);
            s.shininess = shininess_from_roughness(s.roughness);
            s.metallic = 0.0;
        }
        if g.unlit {
            s.lobe = SurfaceLobe::Unlit;
            s.emission = s.base_color * g.base_color_texture_mean.unwrap_or(Color::WHITE);
        }
        if s.lobe == SurfaceLobe::Pbr {
            // A Whitted tracer shows smooth metal only through the mirror ray: the mirror takes
            // over as the lobe narrows. Heuristic weight metallic·(1 − r)², 0 for dielectrics.
            s.reflectivity = s.metallic * (1.0 - s.roughness).powi(2);
        }
        s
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

    /// The renderer's material.
    pub fn to_material(&self) -> Material {
        let (brdf, base_color) = self.brdf();
        let unlit = self.lobe == SurfaceLobe::Unlit;
        Material {
            name: self.name.clone(),
            base_color: if unlit { Color::BLACK } else { base_color },
            base_color_texture: if unlit { None } else { self.texture.clone().map(TextureSlot::new) },
            brdf,
            reflectivity: self.reflectivity.clamp(0.0, 1.0),
            transparency: self.transparency.clamp(0.0, 1.0),
            ior: self.ior,
            emission: self.emission,
            ..Material::default()
        }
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

    /// None without a normal map; with one, whether it reads the uv set that [`Mesh::uvs`]
    /// holds. OBJ has one set; the glTF loader reads the base colour texture's set, so a normal
    /// map on another set cannot be checked against the mesh's uvs.
    fn normal_map_reads_mesh_uvs(&self) -> Option<bool> {
        match &self.source {
            MaterialSource::Mtl(m) => m.normal_map.as_ref().map(|_| true),
            MaterialSource::Gltf(g) => g.normal_texture_tex_coord.map(|set| set == g.base_color_tex_coord),
        }
    }

    /// What the format calls the things a material needs of a mesh, for notes and `info`.
    fn attribute_names(&self) -> AttributeNames {
        match &self.source {
            MaterialSource::Mtl(m) => AttributeNames {
                texture: "map_Kd".into(),
                factor: "Kd",
                uvs: "texture coordinates (vt)".into(),
                normals: "normals (vn)",
                tangents: None,
                normal_map: format!("bump map '{}'", m.normal_map.as_deref().unwrap_or_default()),
                normal_map_uvs: "texture coordinates (vt)".into(),
            },
            MaterialSource::Gltf(g) => {
                let set = g.normal_texture_tex_coord.unwrap_or(g.base_color_tex_coord);
                AttributeNames {
                    texture: "base colour texture".into(),
                    factor: "the base colour factor",
                    uvs: format!("TEXCOORD_{}", g.base_color_tex_coord),
                    normals: "NORMAL",
                    tangents: Some("TANGENT"),
                    normal_map: "normalTexture".into(),
                    normal_map_uvs: format!("TEXCOORD_{set}"),
                }
            }
        }
    }
}

/// Names of a material's needs in the terms of its file format.
struct AttributeNames {
    /// The base colour texture.
    texture: String,
    /// The factor the base colour texture multiplies.
    factor: &'static str,
    /// The texture coordinates the base colour texture reads.
    uvs: String,
    /// Vertex normals.
    normals: &'static str,
    /// Vertex tangents (None: the format has none).
    tangents: Option<&'static str>,
    /// The normal map.
    normal_map: String,
    /// The texture coordinates the normal map reads.
    normal_map_uvs: String,
}

/// What a material uses that a mesh lacks the vertex attributes for. With the file's material
/// it is the key under which [`SceneMaterials`] shares scene materials: meshes that lack the
/// same things share one, and every mesh that lacks nothing the material uses shares the
/// material as the file describes it (the default: nothing missing).
///
/// Only what the material uses counts: for a material without a base colour texture a mesh
/// without uvs lacks nothing, and an unlit material uses neither textures nor normal maps.
///
/// Vertex colours (glTF `COLOR_0`, OBJ `v x y z r g b`), which multiply the base colour, are not
/// in [`Mesh`] yet. They are an attribute a material uses when a mesh has it rather than one it
/// needs: once `Mesh` carries them, whether the mesh has them becomes a field here (a mesh with
/// them gets its own material) and [`Mesh::create_material`] multiplies them in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(crate) struct MissingAttributes {
    /// The material samples a base colour texture and the mesh has no texture coordinates for
    /// it: the texture is dropped (it would be sampled at uv (0, 0), one arbitrary texel).
    pub(crate) uvs: bool,
    /// The material has a normal map and the mesh has neither tangents nor the normals and
    /// texture coordinates that tangents are generated from (MikkTSpace).
    pub(crate) normal_map_frame: bool,
}

impl MissingAttributes {
    /// True when the mesh has everything the material uses.
    pub(crate) fn is_none(&self) -> bool {
        *self == MissingAttributes::default()
    }

    /// For `prtracer info`: what a variant of `params` for meshes lacking `self` leaves out
    /// (empty for the material as the file describes it).
    pub(crate) fn describe(&self, params: &MaterialParams) -> String {
        if self.is_none() {
            return String::new();
        }
        let names = params.attribute_names();
        let mut parts = Vec::new();
        if self.uvs {
            parts.push(format!("without {}: {} dropped", names.uvs, names.texture));
        }
        if self.normal_map_frame {
            let frame = match names.tangents {
                Some(t) => format!("{t} or {} and {}", names.normals, names.normal_map_uvs),
                None => format!("{} and {}", names.normals, names.normal_map_uvs),
            };
            parts.push(format!("without {frame}: {} could not apply", names.normal_map));
        }
        format!("; variant for meshes {}", parts.join(", and "))
    }
}

impl Mesh {
    /// What `params`, as mapped, uses that this mesh lacks the vertex attributes for.
    pub(crate) fn missing_attributes(&self, params: &MaterialParams) -> MissingAttributes {
        self.missing_for(params, &params.surface(&mut Vec::new()))
    }

    fn missing_for(&self, params: &MaterialParams, surface: &Surface) -> MissingAttributes {
        let lit = surface.lobe != SurfaceLobe::Unlit;
        // Tangents come from the file or are generated from normals and the normal map's uvs.
        let frame = match params.normal_map_reads_mesh_uvs() {
            None => true,
            Some(_) if !self.tangents.is_empty() => true,
            Some(reads_mesh_uvs) => !self.normals.is_empty() && (!reads_mesh_uvs || !self.uvs.is_empty()),
        };
        MissingAttributes {
            uvs: lit && surface.texture.is_some() && self.uvs.is_empty(),
            normal_map_frame: lit && !frame,
        }
    }

    /// Turns a file's material data into the renderer's [`Material`] for this mesh (the mapping
    /// tabulated in README.md, "Loading models"), from the source material and the vertex
    /// attributes the mesh has: a base colour texture on a mesh without texture coordinates is
    /// dropped (the factor stays), and a normal map (not rendered yet) is noted when the mesh has
    /// neither tangents nor the normals and uvs to generate them from.
    ///
    /// Returns the material and notes: first those on values out of range or not supported
    /// (the same for every mesh), then one per field of [`MissingAttributes`] this mesh lacks,
    /// in field order, naming the mesh and the attribute. [`SceneMaterials`] relies on that order.
    pub fn create_material(&self, params: &MaterialParams) -> (Material, Vec<String>) {
        let mut notes = Vec::new();
        let mut surface = params.surface(&mut notes);
        let missing = self.missing_for(params, &surface);
        let names = params.attribute_names();
        if missing.uvs {
            let texture = surface.texture.take().map(|t| t.name.clone()).unwrap_or_default();
            notes.push(format!(
                "{} '{texture}' dropped on mesh '{}': it has no {}; {} alone is used",
                names.texture, self.name, names.uvs, names.factor
            ));
        }
        if missing.normal_map_frame {
            let mut lacking = Vec::new();
            if self.normals.is_empty() {
                lacking.push(names.normals.to_string());
            }
            if params.normal_map_reads_mesh_uvs() == Some(true) && self.uvs.is_empty() {
                lacking.push(names.normal_map_uvs.clone());
            }
            let tangents = names.tangents.map(|t| format!("{t}, and no ")).unwrap_or_default();
            notes.push(format!(
                "{} could not apply to mesh '{}' even if normal maps were rendered: it has no {tangents}{} to \
                 generate tangents from",
                names.normal_map,
                self.name,
                lacking.join(" and ")
            ));
        }
        // Vertex colours would multiply the base colour here once `Mesh` has them.
        (surface.to_material(), notes)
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
/// file describes it and a mesh lacking, say, uvs gets its own texture-less variant. Each note
/// becomes a warning once per file material: the mapping's own notes with its first variant, a
/// missing attribute's with the first mesh that lacks it.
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
    /// (with its warnings and its `info` line in `report`).
    pub(crate) fn get(
        &mut self,
        key: K,
        file: &FileMaterial,
        mesh: &Mesh,
        scene: &mut Scene,
        report: &mut LoadReport,
    ) -> u32 {
        let missing = mesh.missing_attributes(&file.params);
        if let Some(&i) = self.variants.get(&(key.clone(), missing)) {
            return i;
        }
        let (material, notes) = mesh.create_material(&file.params);
        let first_variant = !self.reported.contains_key(&key);
        let reported = self.reported.entry(key.clone()).or_default();
        let lacking = [missing.uvs, missing.normal_map_frame];
        let (mapping, attributes) = notes.split_at(notes.len().saturating_sub(lacking.iter().filter(|&&l| l).count()));
        if first_variant {
            report.warnings.extend(mapping.iter().map(|n| format!("{}: {n}", file.what)));
        }
        let mut attributes = attributes.iter();
        for (lacks, was_reported) in
            [(missing.uvs, &mut reported.uvs), (missing.normal_map_frame, &mut reported.normal_map_frame)]
        {
            if !lacks {
                continue;
            }
            if let Some(n) = attributes.next().filter(|_| !*was_reported) {
                report.warnings.push(format!("{}: {n}", file.what));
            }
            *was_reported = true;
        }
        report.material_sources.push(format!("{}{}", file.source, missing.describe(&file.params)));
        let i = scene.add_material(material);
        self.variants.insert((key, missing), i);
        i
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use glam::{Vec2, Vec3, Vec4};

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
        triangle("complete", true, true, true)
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
        let (m, _) = mtl(MtlMaterial { d: Some(0.25), ni: Some(1.5), illum: Some(4), ..Default::default() });
        assert_eq!(m.transparency, 0.75);
        let (m, _) = mtl(MtlMaterial { kd, illum: Some(0), ..Default::default() });
        assert_eq!((m.base_color, m.emission), (Color::BLACK, Color::new(0.5, 0.25, 0.125)));
        let (m, notes) = mtl(MtlMaterial { illum: Some(10), ..Default::default() });
        assert_eq!(m.brdf.name(), "lambert");
        assert!(notes[0].contains("illum 10"));
        // Plain dissolve: see-through without refraction.
        let (m, _) = mtl(MtlMaterial { tr: Some(0.4), illum: Some(2), ..Default::default() });
        assert!((m.transparency - 0.4).abs() < 1e-6 && m.ior == 1.0, "{} {}", m.transparency, m.ior);
        let (m, _) = mtl(MtlMaterial { ke: Some(Color::splat(4.0)), ..Default::default() });
        assert_eq!((m.emission, m.base_color), (Color::splat(4.0), Color::splat(0.8)));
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
        let (m, _) = gltf(GltfMaterial {
            base_color: red,
            unlit: true,
            base_color_texture_mean: Some(Color::splat(0.5)),
            ..Default::default()
        });
        assert_eq!((m.emission, m.base_color), (Color::new(0.5, 0.0, 0.0), Color::BLACK));
        let (m, _) = gltf(GltfMaterial { emissive: Color::splat(3.0), ..Default::default() });
        assert_eq!(m.emission, Color::splat(3.0));
    }

    #[test]
    fn a_base_colour_texture_needs_uvs() {
        let grey = Color::splat(0.5);
        let mtl = mtl_params(MtlMaterial { kd: Some(grey), map_kd: Some(texture("wood.png")), ..Default::default() });
        let gltf = gltf_params(GltfMaterial {
            base_color: grey,
            base_color_texture: Some(texture("image 0")),
            base_color_tex_coord: 1,
            ..Default::default()
        });
        for params in [&mtl, &gltf] {
            // With uvs (and without normals or tangents, which a base colour texture does not use).
            let with_uvs = triangle("with uvs", true, false, false);
            assert!(with_uvs.missing_attributes(params).is_none());
            let (m, notes) = with_uvs.create_material(params);
            assert!(m.base_color_texture.is_some() && notes.is_empty(), "{notes:?}");
            assert_eq!(m.base_color, grey);
            // Without: the texture is dropped, the factor stays, one note.
            let bare = triangle("bare", false, true, true);
            assert_eq!(bare.missing_attributes(params), MissingAttributes { uvs: true, normal_map_frame: false });
            let (m, notes) = bare.create_material(params);
            assert!(m.base_color_texture.is_none());
            assert_eq!((m.base_color, m.name.as_str()), (grey, params.name.as_str()));
            assert_eq!(notes.len(), 1, "{notes:?}");
            assert!(notes[0].contains("mesh 'bare'"), "{}", notes[0]);
        }
        let (_, notes) = triangle("bare", false, true, true).create_material(&mtl);
        assert!(notes[0].contains("map_Kd 'wood.png'") && notes[0].contains("(vt)"), "{}", notes[0]);
        let (_, notes) = triangle("bare", false, true, true).create_material(&gltf);
        assert!(notes[0].contains("'image 0'") && notes[0].contains("TEXCOORD_1"), "{}", notes[0]);
        // Without a texture, or unlit (the texture is not sampled), uvs are not needed.
        let plain = mtl_params(MtlMaterial { kd: Some(grey), ..Default::default() });
        let unlit = mtl_params(MtlMaterial { illum: Some(0), map_kd: Some(texture("t")), ..Default::default() });
        for params in [&plain, &unlit] {
            let bare = triangle("bare", false, false, false);
            assert!(bare.missing_attributes(params).is_none());
            assert!(bare.create_material(params).1.is_empty());
        }
    }

    #[test]
    fn a_normal_map_needs_tangents_or_normals_and_uvs() {
        let bump = mtl_params(MtlMaterial { normal_map: Some("bricks.png".into()), ..Default::default() });
        let normal_texture = gltf_params(GltfMaterial { normal_texture_tex_coord: Some(0), ..Default::default() });
        for params in [&bump, &normal_texture] {
            // Tangents from the file, or normals and uvs to generate them from: nothing to say.
            for mesh in [triangle("t", false, false, true), triangle("nu", true, true, false)] {
                assert!(mesh.missing_attributes(params).is_none(), "{}", mesh.name);
                assert!(mesh.create_material(params).1.is_empty(), "{}", mesh.name);
            }
            for mesh in [triangle("u", true, false, false), triangle("n", false, true, false)] {
                let missing = mesh.missing_attributes(params);
                assert_eq!(missing, MissingAttributes { uvs: false, normal_map_frame: true });
                let (m, notes) = mesh.create_material(params);
                assert_eq!(notes.len(), 1, "{notes:?}");
                assert!(notes[0].contains(&format!("mesh '{}'", mesh.name)), "{}", notes[0]);
                // Normal maps are not rendered: the material is the same either way.
                assert_eq!(format!("{m:?}"), format!("{:?}", complete().create_material(params).0));
            }
        }
        let (_, notes) = triangle("n", false, true, false).create_material(&normal_texture);
        assert!(notes[0].contains("no TANGENT, and no TEXCOORD_0"), "{}", notes[0]);
        let (_, notes) = triangle("bare", false, false, false).create_material(&bump);
        assert!(notes[0].contains("bump map 'bricks.png'"), "{}", notes[0]);
        assert!(notes[0].contains("no normals (vn) and texture coordinates (vt)"), "{}", notes[0]);
        // A normal map on another uv set than the mesh's: only the normals can be checked.
        let other_set = gltf_params(GltfMaterial { normal_texture_tex_coord: Some(1), ..Default::default() });
        assert!(triangle("n", false, true, false).missing_attributes(&other_set).is_none());
        assert!(!triangle("u", true, false, false).missing_attributes(&other_set).is_none());
    }

    #[test]
    fn notes_on_values_come_before_notes_on_the_mesh() {
        // SceneMaterials splits the notes by this order.
        let params = gltf_params(GltfMaterial {
            base_color: Color::new(f32::NAN, 0.0, 0.0),
            base_color_texture: Some(texture("image 0")),
            normal_texture_tex_coord: Some(0),
            ..Default::default()
        });
        let (_, notes) = triangle("bare", false, false, false).create_material(&params);
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].contains("baseColorFactor"), "{}", notes[0]);
        assert!(notes[1].contains("base colour texture"), "{}", notes[1]);
        assert!(notes[2].contains("normalTexture"), "{}", notes[2]);
    }

    #[test]
    fn scene_materials_share_by_what_meshes_lack_and_warn_once() {
        let params = gltf_params(GltfMaterial {
            base_color: Color::new(2.0, 0.5, 0.5),
            base_color_texture: Some(texture("image 0")),
            normal_texture_tex_coord: Some(0),
            ..Default::default()
        });
        let file = FileMaterial { params, what: "material 0 'g'".into(), source: "glTF material 0 'g'".into() };
        let mut scene = Scene::new("test");
        let mut report = LoadReport::default();
        let mut materials = SceneMaterials::default();
        let mut get = |mesh: &Mesh| materials.get(0usize, &file, mesh, &mut scene, &mut report);
        let full = get(&triangle("a", true, true, false));
        assert_eq!(get(&triangle("b", true, false, true)), full, "both have what the material uses");
        let no_normals = get(&triangle("c", true, false, false));
        let bare = get(&triangle("d", false, false, false));
        assert_eq!(get(&triangle("e", false, true, false)), bare);
        assert_eq!([full, no_normals, bare], [0, 1, 2]);
        assert!(scene.materials[full as usize].base_color_texture.is_some());
        assert!(scene.materials[no_normals as usize].base_color_texture.is_some());
        assert!(scene.materials[bare as usize].base_color_texture.is_none());
        // The clamped factor once, the dropped texture once (mesh d), the normal map once (mesh c).
        let w = &report.warnings;
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w.iter().all(|w| w.starts_with("material 0 'g': ")), "{w:?}");
        assert!(w[0].contains("clamped"), "{}", w[0]);
        assert!(w[1].contains("normalTexture") && w[1].contains("mesh 'c'"), "{}", w[1]);
        assert!(w[2].contains("base colour texture") && w[2].contains("mesh 'd'"), "{}", w[2]);
        // One info line per scene material, saying what each variant leaves out.
        let s = &report.material_sources;
        assert_eq!(s.len(), 3, "{s:?}");
        assert_eq!(s[0], "glTF material 0 'g'");
        assert_eq!(s[1], "glTF material 0 'g'; variant for meshes without TANGENT or NORMAL and TEXCOORD_0: normalTexture could not apply");
        assert!(s[2].contains("without TEXCOORD_0: base colour texture dropped, and without TANGENT"), "{}", s[2]);
    }
}
