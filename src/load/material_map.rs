//! The one place where material data from files (MTL statements, glTF materials) becomes the
//! renderer's [`Material`] and [`Brdf`]: [`Mesh::create_material`]. README.md ("Loading models")
//! has the same mapping as a table.
//!
//! The mapping goes through a format-neutral [`Surface`] (base colour, specular colour, roughness,
//! metallic, mirror and dielectric weights, emission) so that both formats share one choice of
//! BRDF, made in [`Surface::brdf`].
//!
//! Shininess and roughness are related by Walter, Marschner, Li & Torrance 2007 ("Microfacet
//! Models for Refraction through Rough Surfaces", §5.2): a Phong/Blinn exponent `Ns` behaves like
//! a Beckmann lobe of width `α = sqrt(2 / (Ns + 2))`, i.e. `Ns = 2/α² − 2`. glTF's and the MTL PBR
//! extension's *perceptual* roughness `r` has `α = r²` (glTF 2.0 spec, Appendix B), so
//! `r = (2 / (Ns + 2))^(1/4)`.

use crate::color::Color;
use crate::geometry::Mesh;
use crate::material::{BlinnPhong, Brdf, Lambert, Material, Texture};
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
}

impl Default for GltfMaterial {
    /// The glTF 2.0 default values of every field.
    fn default() -> Self {
        GltfMaterial {
            base_color: Color::WHITE,
            base_color_texture: None,
            base_color_texture_mean: None,
            metallic: 1.0,
            roughness: 1.0,
            emissive: Color::BLACK,
            transmission: 0.0,
            ior: 1.5,
            unlit: false,
            specular_glossiness: None,
            double_sided: false,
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

    /// Metallic-roughness as the available BRDFs express it: a normalized Blinn-Phong lobe of
    /// exponent `2/α² − 2` and specular colour `F0 = lerp(F0_dielectric, base, metallic)` over a
    /// diffuse base `base·(1 − metallic)` (glTF 2.0 Appendix B's mix, with Blinn-Phong standing in
    /// for the GGX lobe). A microfacet BRDF takes `roughness`, `metallic` and the plain base
    /// colour instead: returning it here switches glTF PBR and MTL Pr/Pm materials to it — with
    /// the BRDF library's `CookTorrance`, the body becomes
    /// `(Brdf::CookTorrance(CookTorrance { roughness: self.roughness, metallic: self.metallic,
    /// f0: self.specular.g, ..Default::default() }), self.base_color)`.
    fn metallic_roughness_brdf(&self) -> (Brdf, Color) {
        let f0 = self.specular * (1.0 - self.metallic) + self.base_color * self.metallic;
        let lobe = BlinnPhong { specular: f0, shininess: self.shininess, normalized: true };
        (Brdf::BlinnPhong(lobe), self.base_color * (1.0 - self.metallic))
    }

    /// The renderer's material.
    pub fn to_material(&self) -> Material {
        let (brdf, base_color) = self.brdf();
        let unlit = self.lobe == SurfaceLobe::Unlit;
        Material {
            name: self.name.clone(),
            base_color: if unlit { Color::BLACK } else { base_color },
            base_color_texture: if unlit { None } else { self.texture.clone() },
            brdf,
            reflectivity: self.reflectivity.clamp(0.0, 1.0),
            transparency: self.transparency.clamp(0.0, 1.0),
            ior: self.ior,
            emission: self.emission,
        }
    }
}

impl Mesh {
    /// Turns a file's material data into the renderer's [`Material`] (the mapping tabulated in
    /// README.md, "Loading models"). Returns the material and notes on values that were out of
    /// range or not supported.
    pub fn create_material(params: &MaterialParams) -> (Material, Vec<String>) {
        let mut notes = Vec::new();
        let surface = match &params.source {
            MaterialSource::Mtl(m) => Surface::from_mtl(&params.name, m, &mut notes),
            MaterialSource::Gltf(g) => Surface::from_gltf(&params.name, g, &mut notes),
        };
        (surface.to_material(), notes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mtl(m: MtlMaterial) -> (Material, Vec<String>) {
        Mesh::create_material(&MaterialParams { name: "m".into(), source: MaterialSource::Mtl(m) })
    }

    fn gltf(g: GltfMaterial) -> (Material, Vec<String>) {
        Mesh::create_material(&MaterialParams { name: "g".into(), source: MaterialSource::Gltf(g) })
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
        // Dielectric PBR: F0 = 0.04 for index 1.5, exponent 30 for r = 0.5.
        match m.brdf {
            Brdf::BlinnPhong(b) => {
                assert!((b.shininess - 30.0).abs() < 1e-4);
                assert!((b.specular.g - 0.04).abs() < 1e-6);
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
        // Smooth metal: no diffuse, specular = base colour, all mirror.
        assert_eq!((m.base_color, m.reflectivity), (Color::BLACK, 1.0));
        match m.brdf {
            Brdf::BlinnPhong(b) => assert_eq!(b.specular, red),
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
}
