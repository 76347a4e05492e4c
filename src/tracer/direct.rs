//! Direct light from the area lights (emissive triangles) and the environment, by stratified
//! light sampling: distribution ray tracing (Cook, Porter, Carpenter 1984) for the one bounce of
//! direct light of a Whitted tracer.
//!
//! At a shading point `x` with BRDF `f_r`, each light's reflected radiance
//! `L = ∫ L_e(ω)·f_r(ω → v)·cos θ·V(ω) dω` is estimated from `N × N` jittered strata of the unit
//! square warped to directions by the light's own sampling (`AreaLights::sample`,
//! `Environment::sample`), `L ≈ (1/N²) Σ L_e·f_r·cos θ·V / pdf` — light sampling only, without
//! multiple importance sampling: exact in expectation for every BRDF, and of low variance for
//! diffuse and moderately glossy ones; a sharp glossy lobe under a large light is noisier than
//! BRDF sampling would make it (the perfect mirror part is traced as a reflection ray, which sees
//! the emitters and the environment directly, so nothing is counted twice).
//!
//! The shadow rays of one point go to the accelerator together ([`crate::scene::PreparedScene::occluded_many`]:
//! the wide BVH walks the top of its tree once for 8 or more rays that share an origin, and
//! traces fewer one by one, which measured faster). Samples that cannot
//! contribute take no shadow ray and are counted as skipped: a point facing away from the light,
//! a sampled point of a one-sided emitter seen from behind, directions below the shading or the
//! geometric horizon, a black BRDF. A point that no emitter can light (all below its horizon or
//! facing away, `AreaLights::select_at`) takes no sample at all.
//!
//! **Random numbers.** Each shading point's samples come from a stream seeded by the render seed
//! and the bits of the point and the view direction that reached it: the image does not depend on
//! the thread count, the tiling, or the order in which pixels and samples are drawn (adaptive
//! refinement included).

use super::stats::RayCounts;
use super::whitted::WhittedTracer;
use crate::color::Color;
use crate::intersection::Intersection;
use crate::light::area::Selection;
use crate::light::{AreaLightSample, LightSample};
use crate::material::SurfaceSample;
use crate::ray::Ray;
use crate::rng::{splitmix64, Rng};
use glam::{Vec2, Vec3A};

/// Shadow rays of one shading point traced together (the N×N samples of `--light-samples 4`).
const BATCH: usize = 16;

/// Seed offsets of the two sampling streams of a point.
const AREA_STREAM: u64 = 0xA5EA_11C4_7000_0001;
const ENV_STREAM: u64 = 0xE4B1_2044_0000_0002;

/// Shadow rays waiting to be traced with the radiance each brings if unoccluded.
struct Batch {
    rays: [Ray; BATCH],
    radiance: [Color; BATCH],
    len: usize,
}

/// What a batch found.
#[derive(Default)]
struct Traced {
    radiance: Color,
    rays: u64,
    occluded: u64,
}

impl Batch {
    #[inline]
    fn new() -> Self {
        Batch { rays: [Ray::new(Vec3A::ZERO, Vec3A::Z); BATCH], radiance: [Color::BLACK; BATCH], len: 0 }
    }

    #[inline]
    fn push(&mut self, ray: Ray, radiance: Color) {
        self.rays[self.len] = ray;
        self.radiance[self.len] = radiance;
        self.len += 1;
    }
}

impl WhittedTracer<'_> {
    /// The stream of the samples of light `stream` at the shading point `is`.
    #[inline]
    fn shading_rng(&self, is: &Intersection<'_>, stream: u64) -> Rng {
        let mut h = self.settings.seed ^ stream;
        let (p, v) = (is.position, is.view);
        for bits in [p.x, p.y, p.z, v.x, v.y, v.z].map(f32::to_bits) {
            let mut s = h ^ bits as u64;
            h = splitmix64(&mut s);
        }
        Rng::new(h)
    }

    /// The `(i, j)` stratum's jittered point of an `n × n` grid.
    #[inline]
    fn stratum(i: u32, j: u32, inv: f32, rng: &mut Rng) -> Vec2 {
        let (a, b) = (rng.f32(), rng.f32());
        // min(): (i + ξ)/n can round up to 1.0 for ξ just below 1.
        Vec2::new(
            ((i as f32 + a) * inv).min(1.0 - f32::EPSILON / 2.0),
            ((j as f32 + b) * inv).min(1.0 - f32::EPSILON / 2.0),
        )
    }

    /// Traces the batch's shadow rays; empties it.
    #[inline]
    fn trace_batch(&self, batch: &mut Batch, out: &mut Traced, counts: &mut RayCounts) {
        let n = batch.len;
        if n == 0 {
            return;
        }
        out.rays += n as u64;
        if !self.scene.features.blend {
            let mut occluded = [false; BATCH];
            self.scene.occluded_many(&batch.rays[..n], &mut occluded[..n]);
            for (&blocked, &radiance) in occluded[..n].iter().zip(&batch.radiance[..n]) {
                if blocked {
                    out.occluded += 1;
                } else {
                    out.radiance += radiance;
                }
            }
        } else {
            for k in 0..n {
                let v = self.visibility(&batch.rays[k], counts);
                if v == 0.0 {
                    out.occluded += 1;
                } else {
                    out.radiance += batch.radiance[k] * v;
                }
            }
        }
        batch.len = 0;
    }

    /// The shadow ray and unoccluded radiance `E·f_r·cosθ` of a light sample `s` (its
    /// `irradiance` the estimate `L/pdf`) at `is`, or `None` when it cannot contribute (below the
    /// shading or geometric horizon, black BRDF).
    #[inline]
    fn contribution(is: &Intersection<'_>, sample: &SurfaceSample, s: &LightSample) -> Option<(Ray, Color)> {
        let cos = is.shading_normal.dot(s.wi);
        if cos <= 0.0 || is.geometric_normal.dot(s.wi) <= 0.0 {
            return None;
        }
        let f = is.eval_brdf(sample, s.wi);
        if f.is_black() {
            return None;
        }
        Some((is.shadow_ray_towards(s), s.irradiance * f * cos))
    }

    /// The area-light samples at `is` that need a shadow ray, in order, to `emit(ray, radiance)`:
    /// `--light-samples` N × N stratified samples over the emissive triangles together. Returns
    /// how many samples were skipped (no contribution possible).
    pub(super) fn area_samples(
        &self,
        is: &Intersection<'_>,
        sample: &SurfaceSample,
        mut emit: impl FnMut(Ray, Color),
    ) -> u64 {
        let Some(lights) = self.area_lights else { return 0 };
        let n = self.settings.light_samples.max(1);
        let sel = lights.select_at(is.position, is.geometric_normal, self.settings.light_selection);
        if matches!(sel, Selection::Unreachable) {
            return (n * n) as u64;
        }
        let materials = &self.scene.scene.materials;
        let mut rng = self.shading_rng(is, AREA_STREAM);
        let inv = 1.0 / n as f32;
        let mut skipped = 0;
        for j in 0..n {
            for i in 0..n {
                let u = Self::stratum(i, j, inv, &mut rng);
                let c = match lights.sample(materials, &sel, is.position, u) {
                    AreaLightSample::Light(s) => Self::contribution(is, sample, &s),
                    AreaLightSample::Facing => None,
                };
                match c {
                    Some((ray, radiance)) => emit(ray, radiance),
                    None => skipped += 1,
                }
            }
        }
        skipped
    }

    /// The environment samples at `is` that need a shadow ray, in order, to `emit(ray, radiance)`:
    /// `--env-samples` N × N stratified samples. Returns how many were skipped.
    pub(super) fn env_samples(
        &self,
        is: &Intersection<'_>,
        sample: &SurfaceSample,
        mut emit: impl FnMut(Ray, Color),
    ) -> u64 {
        let Some(env) = self.env_light else { return 0 };
        let n = self.settings.env_samples.max(1);
        let mut rng = self.shading_rng(is, ENV_STREAM);
        let inv = 1.0 / n as f32;
        let mut skipped = 0;
        for j in 0..n {
            for i in 0..n {
                let u = Self::stratum(i, j, inv, &mut rng);
                let c = match env.sample(is.shading_normal, u) {
                    Some(e) if e.pdf > 0.0 && !e.radiance.is_black() => {
                        let s = LightSample { wi: e.wi, distance: f32::INFINITY, irradiance: e.radiance / e.pdf };
                        Self::contribution(is, sample, &s)
                    }
                    _ => None,
                };
                match c {
                    Some((ray, radiance)) => emit(ray, radiance),
                    None => skipped += 1,
                }
            }
        }
        skipped
    }

    /// The reflected radiance at `is` from every area light ([`Self::area_samples`], their shadow
    /// rays traced [`BATCH`] at a time): `(1/N²) Σ E·f_r·cosθ·V`.
    pub(super) fn area_light(&self, is: &Intersection<'_>, sample: &SurfaceSample, counts: &mut RayCounts) -> Color {
        let n = self.settings.light_samples.max(1);
        let (mut batch, mut out) = (Batch::new(), Traced::default());
        counts.area_skipped += self.area_samples(is, sample, |ray, radiance| {
            batch.push(ray, radiance);
            if batch.len == BATCH {
                self.trace_batch(&mut batch, &mut out, counts);
            }
        });
        self.trace_batch(&mut batch, &mut out, counts);
        counts.area_shadow += out.rays;
        counts.area_occluded += out.occluded;
        out.radiance / (n * n) as f32
    }

    /// The reflected radiance at `is` from the environment ([`Self::env_samples`]), times the
    /// material's ambient occlusion (glTF `occlusionTexture`, which scales the environment's
    /// contribution only).
    pub(super) fn environment_light(
        &self,
        is: &Intersection<'_>,
        sample: &SurfaceSample,
        counts: &mut RayCounts,
    ) -> Color {
        let n = self.settings.env_samples.max(1);
        let (mut batch, mut out) = (Batch::new(), Traced::default());
        counts.env_skipped += self.env_samples(is, sample, |ray, radiance| {
            batch.push(ray, radiance);
            if batch.len == BATCH {
                self.trace_batch(&mut batch, &mut out, counts);
            }
        });
        self.trace_batch(&mut batch, &mut out, counts);
        counts.env_shadow += out.rays;
        counts.env_occluded += out.occluded;
        out.radiance * (sample.occlusion / (n * n) as f32)
    }
}
