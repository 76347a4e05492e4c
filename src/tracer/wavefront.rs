//! Wavefront shading: the camera samples of a tile go through the Whitted recursion in stages
//! over arrays instead of one sample after the other (Laine, Karras, Aila 2013, "Megakernels
//! Considered Harmful: Wavefront Path Tracing on GPUs"; pbrt-v4's `WavefrontPathIntegrator`).
//!
//! One *wave* is the rays of one bounce depth of every sample of the batch:
//! 1. their closest hits, together ([`PreparedScene::closest_hits`]: the packet path for camera
//!    rays, the interleaved walk for reflection and refraction rays);
//! 2. shading of every hit: emission, the shadow rays of the point lights and of the area-light
//!    and environment samples (`direct.rs`) *queued*, the reflected and refracted rays of the next
//!    wave;
//! 3. the queued shadow rays through the any-hit batch path ([`PreparedScene::occluded_many`],
//!    [`PACKET`] at a time): point light by point light (neighbouring rays towards one point),
//!    then the area-light samples, then the environment's;
//! 4. each hit's direct light completed.
//!
//! When no wave is left, the *path tree* of every sample — one node per ray, children after their
//! parent — is folded from its leaves up: a node's radiance plus its refracted and then its
//! reflected child's, each times its weight, times the transmittance of the medium the ray
//! crossed. Every sum and product is the recursive [`WhittedTracer::trace`]'s, in the same order,
//! so the colours and the ray counts are bitwise the recursive tracer's (tests/wavefront.rs);
//! the recursion stays the readable reference. Two cases are handed to the recursion whole, as
//! the reference computes them: a hit on an alpha-blended surface (its layers are traced one
//! after another), and, in a scene with blended materials, each shadow ray (its visibility is a
//! product over the layers in its way).

use super::sampler::StratifiedSampler;
use super::stats::RayCounts;
use super::whitted::{reflected, Path, WhittedTracer};
use crate::accel::PACKET;
use crate::color::Color;
use crate::material::ext::transmittance;
use crate::material::AlphaMode;
use crate::ray::{Hit, Ray};
use crate::rng::Rng;
#[cfg(doc)]
use crate::scene::PreparedScene;

/// One ray of a sample's path tree and what its shading left for the fold.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// The camera sample (index into the batch) whose tree this is.
    root: u32,
    /// Which light terms the surface takes ([`DIRECT`], [`AREA`], [`ENV`]).
    terms: u8,
    /// The node's own radiance: a miss's or a blended surface's final value; else the emission,
    /// to which [`Wavefront::finish`] adds the light terms and the fold the children.
    radiance: Color,
    /// The weight of the light terms (the BRDF part of the material).
    w_direct: f32,
    /// The material's ambient occlusion (it scales the environment's term).
    occlusion: f32,
    /// The unoccluded point lights' `E·f_r·cosθ`, summed light by light by the shadow stage.
    direct: Color,
    /// The unoccluded area-light samples' `E·f_r·cosθ/pdf`, summed in sample order.
    area: Color,
    /// The unoccluded environment samples' likewise.
    env: Color,
    /// The refracted child and its weight.
    refract: Option<(u32, f32)>,
    /// The reflected child, its weight and the Fresnel tint (KHR_materials_specular).
    reflect: Option<(u32, f32, Option<Color>)>,
    /// The transmittance of the medium the ray crossed to reach this node's surface.
    transmittance: Option<Color>,
}

/// [`Node::terms`]: the point lights, the area lights, the environment.
const DIRECT: u8 = 1;
const AREA: u8 = 2;
const ENV: u8 = 4;

impl Node {
    fn new(root: u32) -> Self {
        Node {
            root,
            terms: 0,
            radiance: Color::BLACK,
            w_direct: 0.0,
            occlusion: 1.0,
            direct: Color::BLACK,
            area: Color::BLACK,
            env: Color::BLACK,
            refract: None,
            reflect: None,
            transmittance: None,
        }
    }
}

/// A ray of the next wave: its node and path state.
#[derive(Clone, Copy, Debug)]
struct Pending {
    node: u32,
    path: Path,
}

/// A queued point-light shadow ray: the node it lights and `E·f_r` and `cosθ` of the reference's
/// `E·f_r·(cosθ·V)`.
#[derive(Clone, Copy, Debug)]
struct ShadowRequest {
    node: u32,
    ray: Ray,
    irradiance_brdf: Color,
    cos: f32,
}

/// A queued area-light or environment shadow ray: the node it lights and its unoccluded radiance.
#[derive(Clone, Copy, Debug)]
struct SampleRequest {
    node: u32,
    ray: Ray,
    radiance: Color,
}

/// The reused arrays of [`WhittedTracer::shade_wavefront`] (one per worker task: no allocation
/// per ray once they have grown).
#[derive(Default)]
pub(super) struct Wavefront {
    nodes: Vec<Node>,
    wave: Vec<Pending>,
    rays: Vec<Ray>,
    hits: Vec<Option<Hit>>,
    next: Vec<Pending>,
    next_rays: Vec<Ray>,
    /// The nodes shaded in the current wave (their light terms are completed after the shadow stage).
    shaded: Vec<u32>,
    /// Queued shadow rays, one list per point light.
    shadow: Vec<Vec<ShadowRequest>>,
    /// Queued shadow rays of the area-light samples and of the environment samples.
    area: Vec<SampleRequest>,
    env: Vec<SampleRequest>,
    shadow_rays: Vec<Ray>,
    occluded: Vec<bool>,
}

impl Wavefront {
    /// Adds each shaded node's light terms to its radiance in the reference's order and form:
    /// emission, then point lights `Σ·w`, area lights `(Σ/N²)·w`, environment `(Σ·(ao/N²))·w`.
    fn finish(&mut self, area_n2: f32, env_n2: f32) {
        for &k in &self.shaded {
            let n = &mut self.nodes[k as usize];
            if n.terms & DIRECT != 0 {
                n.radiance += n.direct * n.w_direct;
            }
            if n.terms & AREA != 0 {
                n.radiance += n.area / area_n2 * n.w_direct;
            }
            if n.terms & ENV != 0 {
                n.radiance += n.env * (n.occlusion / env_n2) * n.w_direct;
            }
        }
        self.shaded.clear();
    }

    /// Folds every path tree from its leaves up (children have higher indices than their parent).
    fn fold(&mut self) {
        for k in (0..self.nodes.len()).rev() {
            let n = self.nodes[k];
            let mut radiance = n.radiance;
            if let Some((c, w)) = n.refract {
                radiance += self.nodes[c as usize].radiance * w;
            }
            if let Some((c, w, tint)) = n.reflect {
                radiance += reflected(self.nodes[c as usize].radiance, w, tint);
            }
            if let Some(t) = n.transmittance {
                radiance *= t;
            }
            self.nodes[k].radiance = radiance;
        }
    }
}

/// One camera sample for [`WhittedTracer::trace_samples`]: the pixel, the offset in it (in
/// `[0, 1)²`) and which counters its rays go to.
#[derive(Clone, Copy, Debug)]
pub(super) struct CameraSample {
    pub x: u32,
    pub y: u32,
    pub sx: f32,
    pub sy: f32,
    pub slot: u8,
}

/// Reused buffers of [`WhittedTracer::trace_samples`] (one per worker task: no allocation per ray).
#[derive(Default)]
pub(super) struct PacketScratch {
    rays: Vec<Ray>,
    hits: Vec<Option<Hit>>,
    wavefront: Wavefront,
    radiance: Vec<Color>,
}

impl WhittedTracer<'_> {
    /// [`Self::trace_band`] for the columns `x0..x1` only, tiles starting at `x0`.
    pub(super) fn trace_band_columns(
        &self,
        bx0: u32,
        bx1: u32,
        y0: u32,
        y1: u32,
        counts: &mut RayCounts,
    ) -> Vec<Color> {
        let s = &self.settings;
        let sampler = StratifiedSampler { n: s.samples.max(1), jitter: s.jitter };
        let per_pixel = (sampler.n * sampler.n) as usize;
        let (tile_w, _) = self.tile();
        let mut rays: Vec<Ray> = Vec::with_capacity(PACKET.max(per_pixel));
        let mut hits: Vec<Option<Hit>> = Vec::with_capacity(PACKET.max(per_pixel));
        let (mut wavefront, mut radiance) = (Wavefront::default(), Vec::with_capacity(PACKET.max(per_pixel)));
        let w = (bx1 - bx0) as usize;
        let mut band = vec![Color::BLACK; w * (y1 - y0) as usize];
        for x0 in (bx0..bx1).step_by(tile_w as usize) {
            let x1 = (x0 + tile_w).min(bx1);
            rays.clear();
            for y in y0..y1 {
                for x in x0..x1 {
                    let mut rng = Rng::for_pixel(s.seed, x, y);
                    sampler.for_each_sample(&mut rng, |sx, sy| {
                        rays.push(self.camera.generate_ray(x, y, sx, sy, s.width, s.height).culling_back_faces());
                    });
                }
            }
            hits.clear();
            hits.resize(rays.len(), None);
            self.scene.closest_hits(&rays, &mut hits);
            counts.camera += rays.len() as u64;
            if self.wavefront {
                self.shade_wavefront(&rays, &hits, |_| 0, std::slice::from_mut(counts), &mut wavefront, &mut radiance);
            } else {
                radiance.clear();
                radiance.extend(
                    rays.iter().zip(&hits).map(|(r, h)| self.shade(r, h.as_ref(), 0, 1.0, self.camera_cone, counts)),
                );
            }
            let pixels = (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y)));
            for ((x, y), l_px) in pixels.zip(radiance.chunks(per_pixel)) {
                let mut sum = Color::BLACK;
                for &l in l_px {
                    sum += l;
                }
                band[(y - y0) as usize * w + (x - bx0) as usize] = sum / per_pixel as f32;
            }
        }
        band
    }

    /// The radiance of the camera rays through `samples` (pixel and offset in it), their closest
    /// hits found together ([`PreparedScene::closest_hits`], the packet path, [`PACKET`] rays at a
    /// time): `out[i]` for `samples[i]`, bitwise as [`Self::trace_sample`] gives it. The rays of
    /// sample `i` are counted in `counts[samples[i].slot]`.
    pub(super) fn trace_samples(
        &self,
        samples: &[CameraSample],
        scratch: &mut PacketScratch,
        out: &mut Vec<Color>,
        counts: &mut [RayCounts],
    ) {
        let s = &self.settings;
        out.clear();
        for chunk in samples.chunks(PACKET) {
            scratch.rays.clear();
            scratch.rays.extend(
                chunk
                    .iter()
                    .map(|c| self.camera.generate_ray(c.x, c.y, c.sx, c.sy, s.width, s.height).culling_back_faces()),
            );
            scratch.hits.clear();
            scratch.hits.resize(chunk.len(), None);
            self.scene.closest_hits(&scratch.rays, &mut scratch.hits);
            for c in chunk {
                counts[c.slot as usize].camera += 1;
            }
            if self.wavefront {
                let slot = |i: usize| chunk[i].slot as usize;
                self.shade_wavefront(
                    &scratch.rays,
                    &scratch.hits,
                    slot,
                    counts,
                    &mut scratch.wavefront,
                    &mut scratch.radiance,
                );
                out.extend_from_slice(&scratch.radiance);
            } else {
                for ((c, r), hit) in chunk.iter().zip(&scratch.rays).zip(&scratch.hits) {
                    let counts = &mut counts[c.slot as usize];
                    out.push(self.shade(r, hit.as_ref(), 0, 1.0, self.camera_cone, counts));
                }
            }
        }
    }
}

impl WhittedTracer<'_> {
    /// The radiance of the camera rays `rays` with their closest hits `hits` (`None`: a miss):
    /// `out[i]` bitwise [`Self::shade`]`(&rays[i], hits[i], 0, 1.0, camera cone)`, traced in waves
    /// (the module's doc). The rays of `rays[i]`'s path are counted in `counts[slot(i)]`.
    pub(super) fn shade_wavefront(
        &self,
        rays: &[Ray],
        hits: &[Option<Hit>],
        slot: impl Fn(usize) -> usize,
        counts: &mut [RayCounts],
        wf: &mut Wavefront,
        out: &mut Vec<Color>,
    ) {
        debug_assert_eq!(rays.len(), hits.len());
        wf.nodes.clear();
        wf.wave.clear();
        let camera = Path { depth: 0, throughput: 1.0, cone: self.camera_cone(), medium: None };
        for i in 0..rays.len() {
            wf.nodes.push(Node::new(i as u32));
            wf.wave.push(Pending { node: i as u32, path: camera });
        }
        let lights = self.scene.scene.lights.len();
        if wf.shadow.len() < lights {
            wf.shadow.resize_with(lights, Vec::new);
        }
        self.run_wave(rays, hits, &slot, counts, wf);
        while !wf.next.is_empty() {
            std::mem::swap(&mut wf.wave, &mut wf.next);
            std::mem::swap(&mut wf.rays, &mut wf.next_rays);
            // This wave's arrays, taken out of `wf` while the wave fills the next one's.
            let (wave_rays, mut wave_hits) = (std::mem::take(&mut wf.rays), std::mem::take(&mut wf.hits));
            wave_hits.clear();
            wave_hits.resize(wave_rays.len(), None);
            self.scene.closest_hits(&wave_rays, &mut wave_hits);
            self.run_wave(&wave_rays, &wave_hits, &slot, counts, wf);
            (wf.rays, wf.hits) = (wave_rays, wave_hits);
        }
        wf.fold();
        out.clear();
        out.extend(wf.nodes[..rays.len()].iter().map(|n| n.radiance));
    }

    /// One wave: every ray of `wf.wave` (with `rays`, `hits`) shaded, its shadow rays traced and
    /// its light terms completed; the rays of the next wave in `wf.next` and `wf.next_rays`.
    fn run_wave(
        &self,
        rays: &[Ray],
        hits: &[Option<Hit>],
        slot: &impl Fn(usize) -> usize,
        counts: &mut [RayCounts],
        wf: &mut Wavefront,
    ) {
        wf.next.clear();
        wf.next_rays.clear();
        for (k, (ray, hit)) in rays.iter().zip(hits).enumerate() {
            let p = wf.wave[k];
            let c = &mut counts[slot(wf.nodes[p.node as usize].root as usize)];
            self.shade_node(ray, hit.as_ref(), p, c, wf);
        }
        self.trace_shadows(slot, counts, wf);
        self.trace_light_samples(slot, counts, wf);
        let (a, e) = (self.settings.light_samples.max(1), self.settings.env_samples.max(1));
        wf.finish((a * a) as f32, (e * e) as f32);
    }

    /// Stage 2 for one ray: [`Self::shade_path`] and [`Self::shade_surface`]'s work up to the
    /// rays they would trace — the point lights' shadow rays go to `wf.shadow`, the reflected and
    /// refracted rays to the next wave.
    fn shade_node(&self, ray: &Ray, hit: Option<&Hit>, p: Pending, counts: &mut RayCounts, wf: &mut Wavefront) {
        let Pending { node, path } = p;
        let Path { cone, medium, .. } = path;
        let Some(h) = hit else {
            let escaped = self.escaped(ray.dir);
            wf.nodes[node as usize].radiance = match medium {
                None => escaped,
                Some(m) => escaped * transmittance(m.sigma, f32::INFINITY),
            };
            return;
        };
        let mut is = self.scene.intersection(ray, h);
        if self.scene.features.blend && is.material.alpha_mode == AlphaMode::Blend {
            // Layers of blended surfaces: the reference's loop, whole.
            wf.nodes[node as usize].radiance = self.shade_path(ray, hit, path, counts);
            return;
        }
        is.cone_width = cone.width_at(is.t);
        let next_cone = cone.continued(is.t, 0.0);
        let s = is.evaluate();
        counts.texture_lookups += is.material.lookups_per_hit() as u64;
        let m = is.material;
        let mut n = Node::new(wf.nodes[node as usize].root);
        n.radiance = s.emission;
        n.transmittance = medium.map(|md| transmittance(md.sigma, (is.position - md.entry).length()));
        let w_direct = m.direct_weight(&s);
        n.w_direct = w_direct;
        if w_direct > 0.0 && self.scene.features.lights {
            n.terms |= DIRECT;
            for (light, queue) in self.scene.scene.lights.iter().zip(&mut wf.shadow) {
                if let Some((ray, irradiance_brdf, cos)) = self.point_light_sample(&is, &s, light, counts) {
                    queue.push(ShadowRequest { node, ray, irradiance_brdf, cos });
                }
            }
        }
        if w_direct > 0.0 && self.area_lights.is_some() {
            n.terms |= AREA;
            let queue = &mut wf.area;
            counts.area_skipped +=
                self.area_samples(&is, &s, |ray, radiance| queue.push(SampleRequest { node, ray, radiance }));
        }
        if w_direct > 0.0 && self.env_light.is_some() {
            n.terms |= ENV;
            n.occlusion = s.occlusion;
            let queue = &mut wf.env;
            counts.env_skipped +=
                self.env_samples(&is, &s, |ray, radiance| queue.push(SampleRequest { node, ray, radiance }));
        }
        let b = self.bounces(&is, &s, Path { cone: next_cone, ..path }, counts);
        if let Some(r) = b.refract {
            n.refract = Some((wf.push_child(n.root, r.ray, r.path), r.weight));
        }
        if let Some(r) = b.reflect {
            n.reflect = Some((wf.push_child(n.root, r.ray, r.path), r.weight, b.tint));
        }
        wf.nodes[node as usize] = n;
        wf.shaded.push(node);
    }

    /// `occluded[i]` for the i-th of `rays` (copied into `buffer`) through the any-hit batch
    /// path; all false in a scene with blended materials, whose shadow rays the caller traces
    /// through [`Self::visibility`].
    fn any_hits(&self, rays: impl Iterator<Item = Ray>, buffer: &mut Vec<Ray>, occluded: &mut Vec<bool>) {
        buffer.clear();
        buffer.extend(rays);
        occluded.clear();
        occluded.resize(buffer.len(), false);
        if !self.scene.features.blend {
            self.scene.occluded_many(buffer, occluded);
        }
    }

    /// Stage 3: the queued point-light shadow rays, light by light (so that each node sums its
    /// lights in the reference's order), [`PACKET`] at a time through the any-hit batch path —
    /// or, in a scene with blended materials, each through [`Self::visibility`].
    fn trace_shadows(&self, slot: &impl Fn(usize) -> usize, counts: &mut [RayCounts], wf: &mut Wavefront) {
        let blend = self.scene.features.blend;
        for queue in &mut wf.shadow {
            for batch in queue.chunks(PACKET) {
                self.any_hits(batch.iter().map(|q| q.ray), &mut wf.shadow_rays, &mut wf.occluded);
                for (q, &blocked) in batch.iter().zip(&wf.occluded) {
                    let n = &mut wf.nodes[q.node as usize];
                    let c = &mut counts[slot(n.root as usize)];
                    c.shadow += 1;
                    let visibility = if blend {
                        self.visibility(&q.ray, c)
                    } else if blocked {
                        0.0
                    } else {
                        1.0
                    };
                    if visibility == 0.0 {
                        c.shadow_occluded += 1;
                        continue;
                    }
                    n.direct += q.irradiance_brdf * (q.cos * visibility);
                }
            }
            queue.clear();
        }
    }

    /// Stage 3 for the area-light and environment samples: their shadow rays, [`PACKET`] at a
    /// time, each node summing its samples in order — the reference's per-point batches
    /// (`direct.rs`), over the whole wave.
    fn trace_light_samples(&self, slot: &impl Fn(usize) -> usize, counts: &mut [RayCounts], wf: &mut Wavefront) {
        let blend = self.scene.features.blend;
        for env in [false, true] {
            let queue = if env { &mut wf.env } else { &mut wf.area };
            for batch in queue.chunks(PACKET) {
                self.any_hits(batch.iter().map(|q| q.ray), &mut wf.shadow_rays, &mut wf.occluded);
                for (q, &blocked) in batch.iter().zip(&wf.occluded) {
                    let n = &mut wf.nodes[q.node as usize];
                    let c = &mut counts[slot(n.root as usize)];
                    *(if env { &mut c.env_shadow } else { &mut c.area_shadow }) += 1;
                    let v = match (blend, blocked) {
                        (true, _) => self.visibility(&q.ray, c),
                        (false, true) => 0.0,
                        (false, false) => 1.0,
                    };
                    if v == 0.0 {
                        *(if env { &mut c.env_occluded } else { &mut c.area_occluded }) += 1;
                        continue;
                    }
                    // The reference adds an unblended sample's radiance as it is.
                    let radiance = if blend { q.radiance * v } else { q.radiance };
                    *(if env { &mut n.env } else { &mut n.area }) += radiance;
                }
            }
            queue.clear();
        }
    }
}

impl Wavefront {
    /// A new node of sample `root` for a ray of the next wave.
    fn push_child(&mut self, root: u32, ray: Ray, path: Path) -> u32 {
        let k = self.nodes.len() as u32;
        self.nodes.push(Node::new(root));
        self.next.push(Pending { node: k, path });
        self.next_rays.push(ray);
        k
    }
}
