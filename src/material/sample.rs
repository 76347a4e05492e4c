//! The evaluated material of one surface point: every input after its texture.

use super::{ExtSample, Material, SurfacePoint};
use crate::color::Color;
use glam::Vec3A;

/// What [`Material::evaluate`] gives for one surface point: each input of the material after its
/// factor, texture and (for the base colour and alpha) vertex colour. The BRDF reads the base
/// colour and its own parameters from it ([`Brdf::eval_sample`](super::Brdf::eval_sample)), the
/// tracer the weights, the emission and the normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// Base colour: factor × texture RGB × vertex colour RGB, linear.
    pub base_color: Color,
    /// Alpha: factor × (alpha map, else base colour texture α) × vertex colour α.
    pub alpha: f32,
    /// Metallic of a metallic-roughness BRDF (factor × map); 0 for other models.
    pub metallic: f32,
    /// Perceptual roughness of a metallic-roughness BRDF (factor × map); 1 for other models.
    pub roughness: f32,
    /// Blinn-Phong specular colour (factor × map); black for other models.
    pub specular: Color,
    /// Blinn-Phong exponent (factor × map); 0 for other models.
    pub shininess: f32,
    /// Emitted radiance: factor × strength × texture RGB (plus the colour of unlit materials).
    pub emission: Color,
    /// Weight of the dielectric part (transparency × transmission map).
    pub transmission: f32,
    /// Weight of perfect mirror reflection.
    pub reflectivity: f32,
    /// Ambient occlusion, 1 = open (for environment light).
    pub occlusion: f32,
    /// The normal map's scaled tangent-space normal (not normalized), `None` without a normal map.
    pub normal: Option<Vec3A>,
    /// The material extensions' inputs (specular, clearcoat, sheen), `None` without extensions.
    pub ext: Option<ExtSample>,
}

impl Material {
    /// Every input of the material at `p`. Only the textures the material has are sampled:
    /// without maps this is the factors (times the vertex colour), bit for bit.
    pub fn evaluate(&self, p: &SurfacePoint) -> SurfaceSample {
        let m = &self.maps;
        let mut base_color = self.base_color;
        let mut alpha = self.alpha;
        if let Some(t) = &self.base_color_texture {
            let s = t.sample(p);
            base_color *= Color::new(s.x, s.y, s.z);
            if m.alpha.is_none() {
                alpha *= s.w;
            }
        }
        if let Some(a) = &m.alpha {
            alpha *= a.sample(p);
        }
        base_color *= Color::new(p.color.x, p.color.y, p.color.z);
        alpha *= p.color.w;

        let (mut metallic, mut roughness) = self.brdf.metallic_roughness();
        match (&m.metallic, &m.roughness) {
            (Some(a), Some(b)) if a.slot.same_lookup(&b.slot) => {
                let t = a.slot.sample(p);
                metallic *= a.channel.of(t);
                roughness *= b.channel.of(t);
            }
            (a, b) => {
                if let Some(a) = a {
                    metallic *= a.sample(p);
                }
                if let Some(b) = b {
                    roughness *= b.sample(p);
                }
            }
        }
        let mut reflectivity = self.reflectivity;
        if m.metal_mirror && (m.metallic.is_some() || m.roughness.is_some()) {
            reflectivity = (metallic * (1.0 - roughness).powi(2)).clamp(0.0, 1.0);
        }

        let (mut specular, mut shininess) = self.brdf.phong();
        if let Some(t) = &m.specular {
            let s = t.sample(p);
            specular *= Color::new(s.x, s.y, s.z);
        }
        if let Some(t) = &m.shininess {
            shininess *= t.sample(p);
        }

        let mut emission = self.emission;
        if let Some(t) = &m.emission {
            let s = t.sample(p);
            emission *= Color::new(s.x, s.y, s.z);
        }
        if self.unlit {
            emission += base_color;
        }
        let mut transmission = self.transparency;
        if let Some(t) = &m.transmission {
            transmission *= t.sample(p);
        }
        let occlusion = match &m.occlusion {
            Some(o) => 1.0 + o.strength * (o.slot.sample(p).x - 1.0),
            None => 1.0,
        };
        SurfaceSample {
            base_color,
            alpha,
            metallic,
            roughness,
            specular,
            shininess,
            emission,
            transmission,
            reflectivity,
            occlusion,
            normal: m.normal.as_ref().map(|n| n.sample(p)),
            ext: self.ext.as_ref().map(|e| e.evaluate(p)),
        }
    }

    /// The weight of the BRDF (direct light) part at an evaluated point: `(1 − τ)(1 − r)`; 0 when
    /// unlit.
    #[inline]
    pub fn direct_weight(&self, s: &SurfaceSample) -> f32 {
        if self.unlit {
            return 0.0;
        }
        (1.0 - s.transmission) * (1.0 - s.reflectivity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::brdf::CookTorrance;
    use crate::material::{Brdf, Channel, MaterialMaps, NormalMap, OcclusionMap, ScalarMap, TextureSlot, UvTransform};
    use crate::texture::{Texels, Texture};
    use glam::{Vec2, Vec4};
    use std::sync::Arc;

    /// A 2×2 data texture with the given RGBA bytes, row 0 at the top (v = 1).
    fn data(texels: [[u8; 4]; 4]) -> Arc<Texture> {
        Arc::new(Texture::from_texels("d", 2, 2, Texels::Linear8(texels.to_vec())).unwrap())
    }

    /// Texel centres: (x, y) with y = 0 the top row.
    fn centre(x: usize, y: usize) -> Vec2 {
        Vec2::new(0.25 + 0.5 * x as f32, 0.75 - 0.5 * y as f32)
    }

    fn pbr(metallic: f32, roughness: f32) -> Material {
        let ct = CookTorrance { metallic, roughness, ..Default::default() };
        Material { brdf: Brdf::CookTorrance(ct), ..Material::diffuse("m", Color::WHITE) }
    }

    #[test]
    fn without_maps_the_sample_is_the_factors() {
        let m = pbr(0.25, 0.5);
        let s = m.evaluate(&SurfacePoint::default());
        assert_eq!((s.base_color, s.alpha, s.metallic, s.roughness), (Color::WHITE, 1.0, 0.25, 0.5));
        assert_eq!((s.emission, s.transmission, s.reflectivity, s.occlusion), (Color::BLACK, 0.0, 0.0, 1.0));
        assert_eq!(s.normal, None);
        assert_eq!(m.lookups_per_hit(), 0);
    }

    #[test]
    fn metallic_from_b_and_roughness_from_g_at_texel_centres() {
        // glTF metallicRoughnessTexture: B metallic, G roughness (glTF 2.0 §3.9.2). Texel bytes
        // (R, G, B): top left (0, 51, 255), top right (0, 255, 0), bottom left (0, 102, 153),
        // bottom right (0, 204, 51). Factors 0.5 (metallic) and 0.8 (roughness).
        let t = data([[0, 51, 255, 255], [0, 255, 0, 255], [0, 102, 153, 255], [0, 204, 51, 255]]);
        let slot = TextureSlot::new(t);
        let mut m = pbr(0.5, 0.8);
        m.maps.metallic = Some(ScalarMap { slot: slot.clone(), channel: Channel::B });
        m.maps.roughness = Some(ScalarMap { slot, channel: Channel::G });
        m.maps.metal_mirror = true;
        assert_eq!(m.lookups_per_hit(), 1, "one lookup serves both");
        let expect = [((0, 0), 1.0, 0.2), ((1, 0), 0.0, 1.0), ((0, 1), 0.6, 0.4), ((1, 1), 0.2, 0.8)];
        for ((x, y), metal, rough) in expect {
            let s = m.evaluate(&SurfacePoint::at_uv(centre(x, y)));
            assert!((s.metallic - 0.5 * metal).abs() < 1e-6, "texel ({x}, {y}): metallic {}", s.metallic);
            assert!((s.roughness - 0.8 * rough).abs() < 1e-6, "texel ({x}, {y}): roughness {}", s.roughness);
            // The mirror weight follows texel by texel: metallic·(1 − roughness)².
            let r = 0.5 * metal * (1.0 - 0.8 * rough) * (1.0 - 0.8 * rough);
            assert!((s.reflectivity - r).abs() < 1e-6, "texel ({x}, {y}): mirror {}", s.reflectivity);
        }
        // `--brdf` drops them: the model's own parameters hold everywhere.
        m.override_brdf(Brdf::CookTorrance(CookTorrance { metallic: 0.3, roughness: 0.6, ..Default::default() }));
        let s = m.evaluate(&SurfacePoint::at_uv(centre(0, 0)));
        assert_eq!((s.metallic, s.roughness, s.reflectivity), (0.3, 0.6, 0.0));
    }

    #[test]
    fn vertex_colour_times_factor_times_texture() {
        // Base colour factor (0.5, 1, 0.25), alpha 0.8; the texture's bottom-right texel
        // (linear 8-bit) is (204, 102, 255, 128)/255; the vertex colour (0.5, 0.5, 1, 0.5).
        let t = data([[0; 4], [0; 4], [0; 4], [204, 102, 255, 128]]);
        let m = Material {
            base_color: Color::new(0.5, 1.0, 0.25),
            alpha: 0.8,
            base_color_texture: Some(TextureSlot::new(t)),
            ..Material::default()
        };
        let p = SurfacePoint {
            uv: [centre(1, 1), Vec2::ZERO],
            color: Vec4::new(0.5, 0.5, 1.0, 0.5),
            ..SurfacePoint::default()
        };
        let s = m.evaluate(&p);
        let want = Color::new(0.5 * 0.8 * 0.5, 1.0 * 0.4 * 0.5, 0.25 * 1.0 * 1.0);
        assert!((s.base_color.r - want.r).abs() < 1e-6, "{} vs {want}", s.base_color);
        assert!((s.base_color.g - want.g).abs() < 1e-6 && (s.base_color.b - want.b).abs() < 1e-6);
        let alpha = 0.8 * (128.0 / 255.0) * 0.5;
        assert!((s.alpha - alpha).abs() < 1e-6 && (m.alpha_at(&p) - alpha).abs() < 1e-6, "{}", s.alpha);
        assert_eq!(m.base_color_at(&p), s.base_color);
    }

    #[test]
    fn tex_coord_1_and_a_transform_select_the_texel() {
        // Emission from the top-left texel (255, 0, 0) of set 1 shifted by the glTF offset
        // (0.5, 0): set 1 at the top-right centre (0.75, 0.75) → 1.25 wraps to 0.25, top left.
        // Set 0 points at the bottom-right texel (0, 0, 255) and must not be read.
        let t = data([[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 0, 255], [0, 0, 255, 255]]);
        let slot = TextureSlot {
            texture: t,
            tex_coord: 1,
            transform: Some(UvTransform::gltf(Vec2::new(0.5, 0.0), 0.0, Vec2::ONE)),
        };
        let m = Material {
            emission: Color::splat(3.0),
            maps: MaterialMaps { emission: Some(slot), ..Default::default() },
            ..Material::default()
        };
        let p = SurfacePoint { uv: [centre(1, 1), centre(1, 0)], color: Vec4::ONE, ..SurfacePoint::default() };
        let s = m.evaluate(&p);
        assert!(
            (s.emission.r - 3.0).abs() < 1e-5 && s.emission.g.abs() < 1e-5 && s.emission.b.abs() < 1e-5,
            "{}",
            s.emission
        );
    }

    #[test]
    fn emissive_strength_occlusion_transmission_and_normal() {
        // Emission: factor (0.1, 0.5, 0.9) × KHR_materials_emissive_strength 4 (the loader folds
        // the strength into the factor) × a white texel = (0.4, 2, 3.6).
        let white = data([[255; 4]; 4]);
        let grey = data([[51, 51, 51, 255]; 4]);
        let n = data([[191, 64, 255, 255]; 4]);
        let m = Material {
            emission: Color::new(0.1, 0.5, 0.9) * 4.0,
            transparency: 0.5,
            maps: MaterialMaps {
                emission: Some(TextureSlot::new(white)),
                transmission: Some(ScalarMap { slot: TextureSlot::new(grey.clone()), channel: Channel::R }),
                occlusion: Some(OcclusionMap { slot: TextureSlot::new(grey), strength: 0.5 }),
                normal: Some(NormalMap { slot: TextureSlot::new(n), scale: 2.0 }),
                ..Default::default()
            },
            ..Material::default()
        };
        let s = m.evaluate(&SurfacePoint::at_uv(centre(0, 0)));
        let e = Color::new(0.4, 2.0, 3.6);
        assert!(
            (s.emission.r - e.r).abs() < 1e-5 && (s.emission.g - e.g).abs() < 1e-5 && (s.emission.b - e.b).abs() < 1e-5
        );
        assert!((s.transmission - 0.5 * 0.2).abs() < 1e-6, "{}", s.transmission);
        // Occlusion 1 + 0.5·(0.2 − 1) = 0.6.
        assert!((s.occlusion - 0.6).abs() < 1e-6, "{}", s.occlusion);
        // Normal: (2·191/255 − 1)·2, (2·64/255 − 1)·2, 2·255/255 − 1.
        let nt = s.normal.unwrap();
        let want = Vec3A::new((2.0 * 191.0 / 255.0 - 1.0) * 2.0, (2.0 * 64.0 / 255.0 - 1.0) * 2.0, 1.0);
        assert!((nt - want).length() < 1e-5, "{nt} vs {want}");
        assert_eq!(m.lookups_per_hit(), 4);
    }
}
