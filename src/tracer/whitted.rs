//! Whitted-style recursive ray tracing (Whitted 1980, "An Improved Illumination Model for Shaded
//! Display"): direct light from point lights with shadow rays — and, by stratified sampling, from
//! area lights and the environment (`direct.rs`) — perfect mirror reflection and refraction,
//! recursively up to a maximum depth.

use super::film::Film;
use super::sampler::StratifiedSampler;
use super::settings::RenderSettings;
use super::stats::RayCounts;
use super::tiling::Rect;
use crate::accel::PACKET;
use crate::camera::Camera;
use crate::color::Color;
use crate::intersection::Intersection;
use crate::light::{AreaLights, Environment, Light};
use crate::material::ext::{specular_fresnel, transmittance};
use crate::material::{fresnel_schlick, AlphaMode, SurfaceSample};
use crate::ray::{Hit, Ray, RayCone};
use crate::rng::Rng;
use crate::scene::PreparedScene;
use crate::texture::TextureFilter;
use glam::Vec3A;
use rayon::prelude::*;

/// The most alpha-blended surfaces a camera, secondary or shadow ray passes through.
pub const MAX_BLEND_LAYERS: u32 = 64;

/// The absorbing medium a ray travels in (KHR_materials_volume): its absorption coefficient and
/// the surface point where the ray's segment inside began.
#[derive(Clone, Copy, Debug)]
pub(super) struct Medium {
    pub sigma: Color,
    pub entry: Vec3A,
}

/// Where a ray of a path stands: its bounce depth, the path's weight so far, the ray cone at its
/// origin and the medium it travels in.
#[derive(Clone, Copy, Debug)]
pub(super) struct Path {
    pub depth: u32,
    pub throughput: f32,
    pub cone: RayCone,
    pub medium: Option<Medium>,
}

/// A mirror or refraction ray leaving a surface, its path state and its weight.
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounce {
    pub ray: Ray,
    pub path: Path,
    pub weight: f32,
}

/// What [`WhittedTracer::bounces`] gives: the refracted and the reflected ray, and the tint of the
/// Fresnel reflection (KHR_materials_specular) for [`reflected`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounces {
    pub refract: Option<Bounce>,
    pub reflect: Option<Bounce>,
    pub tint: Option<Color>,
}

/// The weighted radiance `l` of the reflected ray of weight `w`: the untinted rest (mirror part,
/// total internal reflection) plus the tinted Fresnel part, where a `tint` applies.
#[inline]
pub(super) fn reflected(l: Color, w: f32, tint: Option<Color>) -> Color {
    match tint {
        None => l * w,
        Some(fc) => l * (Color::splat(w - fc.max_component()) + fc),
    }
}

/// The Whitted tracer over a prepared scene: `compute_image → trace_pixel → trace`.
pub struct WhittedTracer<'s> {
    pub(super) scene: &'s PreparedScene,
    pub(super) camera: Camera,
    pub(super) settings: RenderSettings,
    /// The cone of every camera ray ([`RayCone::NONE`] for bilinear filtering or a scene
    /// without textures).
    pub(super) camera_cone: RayCone,
    /// The area lights to sample (`None`: no emissive triangle, or `--no-area-lights`).
    pub(super) area_lights: Option<&'s AreaLights>,
    /// The environment to sample as a light (`None`: none, or black).
    pub(super) env_light: Option<&'s Environment>,
    /// What rays that leave the scene see: the environment, else the background colour.
    env_seen: Option<&'s Environment>,
    background: Color,
    /// Shade batches in waves ([`super::wavefront`]); `PRT_NO_WAVEFRONT=1` (for benchmarking)
    /// shades each sample by the recursion instead. Both give the same image, bitwise.
    pub(super) wavefront: bool,
}

impl<'s> WhittedTracer<'s> {
    /// A tracer for `scene` seen through `camera`.
    ///
    /// Texture filtering ([`TextureFilter::Trilinear`], in a scene with textures): every camera
    /// ray carries the cone of one sample's share of its pixel ([`Camera::ray_cone`]: with N × N
    /// samples per pixel the footprint is N times narrower; adaptive sampling uses its base
    /// grid's, so refined samples filter as wide as the coarse ones), and the cone goes on
    /// through mirror reflections and refractions ([`Self::shade`]).
    pub fn new(scene: &'s PreparedScene, camera: Camera, settings: RenderSettings) -> Self {
        let n = settings.adaptive.map_or(settings.samples, |a| a.base);
        let camera_cone = if settings.texture_filter == TextureFilter::Trilinear && scene.features.textures {
            camera.ray_cone(settings.height, n)
        } else {
            RayCone::NONE
        };
        let area_lights = scene.area_lights.as_ref();
        let env_light = scene.scene.environment.as_deref().filter(|_| scene.features.environment);
        let (env_seen, background) = (scene.scene.environment.as_deref(), scene.scene.background);
        static RECURSIVE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        let wavefront = !*RECURSIVE.get_or_init(|| std::env::var_os("PRT_NO_WAVEFRONT").is_some());
        WhittedTracer { scene, camera, settings, camera_cone, area_lights, env_light, env_seen, background, wavefront }
    }

    /// The tracer shading batches of camera samples in waves (`true`, the default unless
    /// `PRT_NO_WAVEFRONT` is set) or each sample by the recursion (`false`): the same image and
    /// ray counts, bitwise (tests/wavefront.rs); for tests and benchmarks.
    pub fn in_waves(self, wavefront: bool) -> Self {
        WhittedTracer { wavefront, ..self }
    }

    /// The cone camera rays start with.
    pub fn camera_cone(&self) -> RayCone {
        self.camera_cone
    }

    /// The settings in use.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Renders the whole image on the current rayon pool, bands of rows in parallel
    /// ([`Self::trace_band`]). `on_row` is called once per finished row (for progress bars). The
    /// result does not depend on the thread count: each pixel's samples come from its own random
    /// stream.
    pub fn compute_image(&self, on_row: Option<&(dyn Fn() + Sync)>) -> (Film, RayCounts) {
        let (w, h) = (self.settings.width, self.settings.height);
        let (pixels, counts) = self.compute_region(Rect::full(w, h), on_row);
        (Film { width: w, height: h, pixels }, counts)
    }

    /// Renders the pixels of `rect` (inside the image) as [`Self::compute_image`] renders them,
    /// bitwise — same camera, same per-pixel random streams — row-major, with the ray counts of
    /// exactly these pixels: counts of crops that tile the image sum to the whole image's.
    /// Adaptive sampling looks one pixel beyond `rect` ([`Self::compute_region_adaptive`]).
    pub fn compute_region(&self, rect: Rect, on_row: Option<&(dyn Fn() + Sync)>) -> (Vec<Color>, RayCounts) {
        if let Some(a) = &self.settings.adaptive {
            let (pixels, counts, _) = self.compute_region_adaptive(a, rect, on_row);
            return (pixels, counts);
        }
        let (_, tile_h) = self.tile();
        let bands: Vec<(Vec<Color>, RayCounts)> = (0..rect.height().div_ceil(tile_h))
            .into_par_iter()
            .map(|b| {
                let mut counts = RayCounts::default();
                let (y0, y1) = (rect.y0 + b * tile_h, (rect.y0 + (b + 1) * tile_h).min(rect.y1));
                let band = self.trace_band_columns(rect.x0, rect.x1, y0, y1, &mut counts);
                if let Some(f) = on_row {
                    (y0..y1).for_each(|_| f());
                }
                (band, counts)
            })
            .collect();
        let mut pixels = Vec::with_capacity(rect.area() as usize);
        let mut counts = RayCounts::default();
        for (band, c) in bands {
            pixels.extend(band);
            counts += c;
        }
        (pixels, counts)
    }

    /// Pixels (width, height) of the tiles whose camera rays [`Self::trace_band`] traces together:
    /// at most [`PACKET`] rays, as square as the count allows (1 sample per pixel: 8×8; 4: 4×4;
    /// 9: 3×2; 16: 2×2; ≥ 64: 1×1). Why square: the packet's interval test is tighter for a square
    /// of neighbouring directions than for a strip (BENCHMARKS.md, "Tuned constants").
    pub(super) fn tile(&self) -> (u32, u32) {
        let n = self.settings.samples.max(1);
        let pixels = (PACKET as u32 / (n * n)).max(1);
        let tile_h = pixels.isqrt();
        (pixels / tile_h, tile_h)
    }

    /// Rows `y0..y1` (at most one tile high), row-major: every pixel's [`Self::trace_pixel`], with
    /// the camera rays of each tile of neighbouring pixels traced together
    /// ([`PreparedScene::closest_hits`], up to [`PACKET`] rays: the wide BVH's packet path).
    /// Bitwise the same colours as pixel by pixel: each pixel's samples come from its own random
    /// stream in the same order, the hits are the one-by-one hits, and each pixel's sum runs over
    /// its samples in the same order.
    pub fn trace_band(&self, y0: u32, y1: u32, counts: &mut RayCounts) -> Vec<Color> {
        self.trace_band_columns(0, self.settings.width, y0, y1, counts)
    }

    /// The box-filtered average of the pixel's N×N stratified samples.
    pub fn trace_pixel(&self, x: u32, y: u32, counts: &mut RayCounts) -> Color {
        let s = &self.settings;
        let sampler = StratifiedSampler { n: s.samples.max(1), jitter: s.jitter };
        let mut rng = Rng::for_pixel(s.seed, x, y);
        let mut sum = Color::BLACK;
        sampler.for_each_sample(&mut rng, |sx, sy| sum += self.trace_sample(x, y, sx, sy, counts));
        sum / (sampler.n * sampler.n) as f32
    }

    /// The radiance of the camera ray through `(x + sx, y + sy)`.
    #[inline]
    pub fn trace_sample(&self, x: u32, y: u32, sx: f32, sy: f32, counts: &mut RayCounts) -> Color {
        let s = &self.settings;
        let ray = self.camera.generate_ray(x, y, sx, sy, s.width, s.height).culling_back_faces();
        counts.camera += 1;
        self.trace(&ray, 0, 1.0, self.camera_cone, counts)
    }

    /// Radiance arriving along `ray` at recursion `depth`, for a path of weight `throughput`
    /// and footprint `cone` (at the ray's origin).
    ///
    /// Work the surface does not need is skipped and counted (see [`RayCounts`]): the Fresnel
    /// term and refraction only for transmissive materials of a scene that has any, reflection only
    /// for a non-zero mirror or Fresnel weight, secondary rays only while the path weight stays
    /// above `min_throughput` and the depth below `max_depth`.
    pub fn trace(&self, ray: &Ray, depth: u32, throughput: f32, cone: RayCone, counts: &mut RayCounts) -> Color {
        self.trace_path(ray, Path { depth, throughput, cone, medium: None }, counts)
    }

    /// [`Self::trace`] for a ray of the path state `path`.
    fn trace_path(&self, ray: &Ray, path: Path, counts: &mut RayCounts) -> Color {
        self.shade_path(ray, self.scene.closest_hit(ray).as_ref(), path, counts)
    }

    /// [`Self::trace`] for a ray whose closest hit is already known (`None`: a miss).
    ///
    /// An alpha-blended surface (glTF `BLEND`) covers the fraction α of the ray: its shading
    /// counts α, and the ray goes on straight through it for the rest, `α·L_surface + (1 − α)·L_behind`
    /// (front-to-back "over" compositing, Porter & Duff 1984), through at most
    /// [`MAX_BLEND_LAYERS`] surfaces and while the path weight stays above `min_throughput`.
    /// Passing through is no bounce: the depth does not grow. A surface of α = 0 is not shaded.
    ///
    /// The ray cone (Akenine-Möller et al. 2019, Ray Tracing Gems ch. 20, §20.3.4) sets the
    /// texture footprint at each hit, `cone.width_at(t)`, and goes on from that width with the
    /// rays leaving it: through blended surfaces, by mirror reflection and by refraction. Mirror
    /// reflection adds the surface spread angle `β = 0`: the chapter's value for a planar
    /// surface, here taken for every surface (curvature-free; a curved mirror's reflection is
    /// filtered as if the mirror were flat, so too sharply behind a convex one). Refraction and
    /// passing through keep the width and the spread angle likewise.
    pub fn shade(
        &self,
        ray: &Ray,
        hit: Option<&Hit>,
        depth: u32,
        throughput: f32,
        cone: RayCone,
        counts: &mut RayCounts,
    ) -> Color {
        self.shade_path(ray, hit, Path { depth, throughput, cone, medium: None }, counts)
    }

    /// [`Self::shade`] for a ray inside a medium: what arrives from a surface is attenuated by the
    /// Beer–Lambert transmittance `exp(−σ·d)` of the distance `d` from where the ray's segment
    /// inside began (the surface point it left) to that surface (KHR_materials_volume,
    /// "Properties": `attenuationColor^(d / attenuationDistance)`); a ray that leaves a medium
    /// without hitting anything (an open surface) has crossed an infinite distance of it.
    ///
    /// Which medium a ray is in follows the path: a refracted ray entering a volume material
    /// (front face) is inside its medium, one leaving it (back face) is outside every medium, a
    /// reflected ray stays where it was. Media are not nested: leaving an object inside another
    /// one leads to no medium.
    pub(super) fn shade_path(&self, ray: &Ray, hit: Option<&Hit>, path: Path, counts: &mut RayCounts) -> Color {
        let Path { throughput, cone, medium, .. } = path;
        let attenuated = |c: Color, at: Option<Vec3A>| match medium {
            None => c,
            Some(m) => c * transmittance(m.sigma, at.map_or(f32::INFINITY, |p| (p - m.entry).length())),
        };
        let Some(mut is) = hit.map(|h| self.scene.intersection(ray, h)) else {
            return attenuated(self.escaped(ray.dir), None);
        };
        is.cone_width = cone.width_at(is.t);
        // The cone of the rays leaving this hit.
        let mut cone = cone.continued(is.t, 0.0);
        // Every input of the material at this point, and the shading normal bent by its normal map.
        let s = is.evaluate();
        counts.texture_lookups += is.material.lookups_per_hit() as u64;
        if !self.scene.features.blend || is.material.alpha_mode != AlphaMode::Blend {
            return attenuated(self.shade_surface(&is, &s, Path { cone, ..path }, counts), Some(is.position));
        }
        let (mut sum, mut weight) = (Color::BLACK, 1.0f32);
        let (mut ray, mut is, mut s) = (*ray, is, s);
        for _ in 0..MAX_BLEND_LAYERS {
            let coverage = if is.material.alpha_mode == AlphaMode::Blend { s.alpha.clamp(0.0, 1.0) } else { 1.0 };
            if coverage > 0.0 {
                let layer = Path { throughput: throughput * weight * coverage, cone, ..path };
                let l = self.shade_surface(&is, &s, layer, counts);
                sum += attenuated(l, Some(is.position)) * (weight * coverage);
            }
            weight *= 1.0 - coverage;
            if throughput * weight < self.settings.min_throughput {
                counts.cut_throughput += (weight > 0.0) as u64;
                return sum;
            }
            counts.blend_continued += 1;
            ray = Ray { origin: is.spawn_origin(ray.dir), ..ray };
            let Some(hit) = self.scene.closest_hit(&ray) else {
                return sum + attenuated(self.escaped(ray.dir), None) * weight;
            };
            is = self.scene.intersection(&ray, &hit);
            is.cone_width = cone.width_at(is.t);
            cone = cone.continued(is.t, 0.0);
            s = is.evaluate();
            counts.texture_lookups += is.material.lookups_per_hit() as u64;
        }
        counts.cut_depth += 1;
        sum
    }

    /// The radiance leaving the surface at `is` (evaluated as `s`) towards the viewer: emission,
    /// direct light and the mirror and refraction paths, whose rays start with `path.cone`.
    fn shade_surface(&self, is: &Intersection<'_>, s: &SurfaceSample, path: Path, counts: &mut RayCounts) -> Color {
        let m = is.material;
        let mut radiance = s.emission;
        let w_direct = m.direct_weight(s);
        if w_direct > 0.0 && self.scene.features.lights {
            radiance += self.direct_light(is, s, counts) * w_direct;
        }
        if w_direct > 0.0 && self.area_lights.is_some() {
            radiance += self.area_light(is, s, counts) * w_direct;
        }
        if w_direct > 0.0 && self.env_light.is_some() {
            radiance += self.environment_light(is, s, counts) * w_direct;
        }
        let b = self.bounces(is, s, path, counts);
        if let Some(r) = b.refract {
            radiance += self.trace_path(&r.ray, r.path, counts) * r.weight;
        }
        if let Some(r) = b.reflect {
            radiance += reflected(self.trace_path(&r.ray, r.path, counts), r.weight, b.tint);
        }
        radiance
    }

    /// The mirror and refraction rays leaving the surface at `is` (evaluated as `s`) for a path in
    /// state `path` (its cone already the one leaving the hit), with their weights: none at the
    /// maximum depth, and none whose path weight falls below `min_throughput` (counted as cut).
    /// Schlick's Fresnel (or KHR_materials_specular's tinted one) splits the dielectric part.
    pub(super) fn bounces(
        &self,
        is: &Intersection<'_>,
        s: &SurfaceSample,
        path: Path,
        counts: &mut RayCounts,
    ) -> Bounces {
        let Path { depth, throughput, cone: next_cone, medium } = path;
        let m = is.material;
        let mut out = Bounces { refract: None, reflect: None, tint: None };
        let features = &self.scene.features;
        let opaque = 1.0 - s.transmission;
        let w_mirror = opaque * s.reflectivity;
        let transmits = features.refraction && s.transmission > 0.0;
        if depth >= self.settings.max_depth {
            counts.cut_depth += (w_mirror > 0.0 || transmits) as u64;
            return out;
        }
        let mut w_reflect = w_mirror;
        let mut w_refract = 0.0;
        if transmits {
            let cos_i = is.view.dot(is.shading_normal);
            let f = match s.ext.filter(|e| e.has_specular) {
                None => fresnel_schlick(cos_i, is.eta()),
                Some(e) => {
                    let fc = specular_fresnel(cos_i, is.eta(), e.specular, e.specular_color);
                    let f = fc.max_component();
                    if f > 0.0 {
                        out.tint = Some(fc * s.transmission);
                    }
                    f
                }
            };
            w_reflect += s.transmission * f;
            w_refract = s.transmission * (1.0 - f);
        }
        let min = self.settings.min_throughput;
        if w_refract > 0.0 {
            if throughput * w_refract < min {
                counts.cut_throughput += 1;
            } else {
                match is.refracted_dir() {
                    Some(dir) => {
                        counts.refraction += 1;
                        let ray = Ray::new(is.spawn_origin(dir), dir);
                        let inside = match m.absorption() {
                            Some(sigma) if is.front_face => Some(Medium { sigma, entry: is.position }),
                            _ => None,
                        };
                        let path = Path {
                            depth: depth + 1,
                            throughput: throughput * w_refract,
                            cone: next_cone,
                            medium: inside,
                        };
                        out.refract = Some(Bounce { ray, path, weight: w_refract });
                    }
                    // Schlick's F and Snell's law agree on the critical angle; should rounding ever
                    // differ, total internal reflection sends the weight to the reflected ray.
                    None => w_reflect += w_refract,
                }
            }
        }
        if w_reflect > 0.0 {
            if throughput * w_reflect < min {
                counts.cut_throughput += 1;
            } else {
                counts.reflection += 1;
                // A mirror ray sees what the camera would: single-sided back faces are culled.
                let ray = is.reflected_ray().culling_back_faces();
                // A reflected segment inside a medium starts here.
                let inside = medium.map(|md| Medium { entry: is.position, ..md });
                let path =
                    Path { depth: depth + 1, throughput: throughput * w_reflect, cone: next_cone, medium: inside };
                out.reflect = Some(Bounce { ray, path, weight: w_reflect });
            }
        }
        out
    }

    /// The shadow ray of `light` at `is` (evaluated as `sample`) with `E·f_r` and `cosθ`, or `None`
    /// (counted as skipped where a light reaches the point) where the light is below the shading or
    /// the geometric surface (a light below the geometric surface gives nothing however a normal
    /// map bends the shading normal) or the BRDF is black.
    #[inline]
    pub(super) fn point_light_sample(
        &self,
        is: &Intersection<'_>,
        sample: &SurfaceSample,
        light: &Light,
        counts: &mut RayCounts,
    ) -> Option<(Ray, Color, f32)> {
        let s = light.illuminate(is.position)?;
        let cos = is.shading_normal.dot(s.wi);
        if cos <= 0.0 || is.geometric_normal.dot(s.wi) <= 0.0 {
            counts.shadow_skipped += 1;
            return None;
        }
        let f = is.eval_brdf(sample, s.wi);
        if f.is_black() {
            counts.shadow_skipped += 1;
            return None;
        }
        Some((is.shadow_ray_towards(&s), s.irradiance * f, cos))
    }

    /// `Σ_lights E · f_r · cosθ · visibility` for the evaluated surface `sample`. No shadow ray
    /// where the light is below the shading or the geometric surface (a light below the geometric
    /// surface gives nothing however a normal map bends the shading normal), or where the BRDF is
    /// black.
    fn direct_light(&self, is: &Intersection<'_>, sample: &SurfaceSample, counts: &mut RayCounts) -> Color {
        let mut sum = Color::BLACK;
        for light in &self.scene.scene.lights {
            let Some((ray, irradiance_brdf, cos)) = self.point_light_sample(is, sample, light, counts) else {
                continue;
            };
            counts.shadow += 1;
            let visibility = self.visibility(&ray, counts);
            if visibility == 0.0 {
                counts.shadow_occluded += 1;
                continue;
            }
            sum += irradiance_brdf * (cos * visibility);
        }
        sum
    }

    /// The radiance of a ray leaving the scene along `dir`: the environment's, else the background
    /// colour (the environment's lookup out of line, so that a scene without one pays one branch).
    #[inline(always)]
    pub(super) fn escaped(&self, dir: Vec3A) -> Color {
        #[inline(never)]
        fn lookup(env: &Environment, dir: Vec3A) -> Color {
            env.eval(dir)
        }
        match self.env_seen {
            None => self.background,
            Some(env) => lookup(env, dir),
        }
    }

    /// The fraction of light that passes along the shadow ray `ray`: 0 or 1 from the any-hit
    /// query, or — in a scene with alpha-blended materials — the product of `1 − α` of the
    /// blended surfaces in the way (0 at the first opaque one), found by closest hits one after
    /// the other, through at most [`MAX_BLEND_LAYERS`] surfaces. Shadow rays never cull back
    /// faces: a single-sided surface casts its shadow both ways, so that light does not leak
    /// into a room modelled with walls that face inwards.
    #[inline(always)]
    pub(super) fn visibility(&self, ray: &Ray, counts: &mut RayCounts) -> f32 {
        if !self.scene.features.blend {
            // Any-hit query: the accelerator stops at the first blocker it finds.
            return if self.scene.occluded(ray) { 0.0 } else { 1.0 };
        }
        let mut ray = *ray;
        let mut transmittance = 1.0f32;
        for _ in 0..MAX_BLEND_LAYERS {
            let Some(hit) = self.scene.closest_hit(&ray) else { return transmittance };
            let is = self.scene.intersection(&ray, &hit);
            if is.material.alpha_mode != AlphaMode::Blend {
                return 0.0;
            }
            transmittance *= 1.0 - is.material.alpha_at(&is.point()).clamp(0.0, 1.0);
            if transmittance <= 0.0 {
                return 0.0;
            }
            counts.shadow_blend_continued += 1;
            // Go on behind the surface, keeping the end of the segment where it was.
            let origin = is.spawn_origin(ray.dir);
            let t_max = ray.t_max - (origin - ray.origin).dot(ray.dir);
            if t_max <= 0.0 {
                return transmittance;
            }
            ray = Ray { origin, t_max, ..ray };
        }
        0.0
    }
}
