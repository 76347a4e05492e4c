//! What the benches share: the meshes (the 1 M-triangle torus knot of `prtracer::fixtures` and
//! the shared models that are present), the embree_ref framing camera and light, the ray sets of
//! `prtracer::tools::raysets` in the order `prtracer bench` traces them, the query loops the timed
//! closures run and the criterion settings. Everything here is set-up; only the loops at the end
//! are timed.

#![allow(dead_code)]

use criterion::Criterion;
use glam::Vec3A;
use prtracer::accel::PACKET;
use prtracer::tools::raysets::{incoherent_rays, primary_rays, shadow_rays};
use prtracer::{Camera, Geometry, Hit, Ray, RayAccelerator};
use std::time::Duration;

/// Bootstrap resamples of criterion's analysis, a tenth of its default: the HTML report draws the
/// density of every bootstrap estimate, which at the default takes longer than most of the
/// measurements themselves; for the few samples the benches take this many still leaves the
/// intervals' resampling error small.
const RESAMPLES: usize = 10_000;

/// The criterion settings of a bench: `samples` samples of `measurement` after `warm_up`, and
/// [`RESAMPLES`]. Set on the `Criterion` rather than on a benchmark group (whose settings would
/// win), so that the command line's `--sample-size`, `--warm-up-time`, `--measurement-time` and
/// `--nresamples` override them.
pub fn criterion(samples: usize, warm_up: Duration, measurement: Duration) -> Criterion {
    Criterion::default().sample_size(samples).warm_up_time(warm_up).measurement_time(measurement).nresamples(RESAMPLES)
}

/// The benchmarks' 1 M-triangle knot, `fixtures::torus_knot(2000, 250)` (the knot1m.obj of
/// BENCHMARKS.md).
pub fn knot() -> Geometry {
    Geometry { triangles: prtracer::fixtures::torus_knot(2000, 250).into(), spheres: Vec::new(), filter: None }
}

/// The embree_ref `--auto-camera` framing (the scene's framing camera).
pub fn framing_camera(g: &Geometry) -> Camera {
    let b = g.bounds();
    let c = glam::Vec3::from(b.center());
    Camera::look_at(c + glam::Vec3::new(0.6, 0.4, 1.0) * (b.diagonal() * 1.2), c, glam::Vec3::Y, 45.0)
        .expect("non-degenerate bounds")
}

/// embree_ref's `--auto-light` position.
pub fn framing_light(g: &Geometry) -> Vec3A {
    let b = g.bounds();
    b.center() + Vec3A::new(-0.5, 1.5, 0.5) * b.diagonal()
}

/// The shared models the benches use, as (name, path under `../shared/models`).
const SHARED_MODELS: [(&str, &str); 2] =
    [("bunny", "stanford-bunny/stanford-bunny.obj"), ("sponza", "sponza-dabrovic/sponza.obj")];

/// The knot and each shared model that is present (`fixtures::shared_model` notes the absent
/// ones), as (name, world-space geometry).
pub fn meshes() -> Vec<(String, Geometry)> {
    let mut v = vec![("knot1m".to_string(), knot())];
    for (name, rel) in SHARED_MODELS {
        let Some(path) = prtracer::fixtures::shared_model(rel) else { continue };
        // The list is the cheapest structure to prepare: only the flattened geometry is kept.
        let cfg = prtracer::AccelConfig { kind: prtracer::AccelKind::List, ..Default::default() };
        match prtracer::load::load_scene(&path, &Default::default()).and_then(|s| s.prepare(&cfg)) {
            Ok(p) => v.push((name.to_string(), p.geometry)),
            Err(e) => eprintln!("note: {}: {e}; skipping", path.display()),
        }
    }
    v
}

/// The camera image of `prtracer bench` (its default `--size`, embree_ref's).
pub const WIDTH: u32 = 1024;
/// See [`WIDTH`].
pub const HEIGHT: u32 = 768;
/// The side of the pixel tiles camera rays are traced in: `TILE × TILE` = [`PACKET`] rays.
pub const TILE: u32 = 8;
/// Every `SUBSET`-th tile of camera rays, every `SUBSET`-th image row for the shadow rays: a
/// single-threaded pass stays short while covering the whole image.
pub const SUBSET: usize = 16;
/// Incoherent rays per pass: the first of `prtracer bench`'s set (same seed, drawn in order).
pub const INCOHERENT: usize = 65_536;
/// `prtracer bench`'s default `--seed`.
pub const SEED: u64 = 1;

pub use prtracer::tools::raysets::tile_order;

/// Every `k`-th run of `run` consecutive rays (whole tiles or rows, so that neighbours stay
/// neighbours).
pub fn every_run(rays: &[Ray], run: usize, k: usize) -> Vec<Ray> {
    rays.chunks(run).step_by(k.max(1)).flatten().copied().collect()
}

/// `n` rays evenly spread over `rays` (all of them when `n` ≥ their number).
pub fn spread(rays: &[Ray], n: usize) -> Vec<Ray> {
    rays.iter().step_by(rays.len().div_ceil(n.max(1)).max(1)).copied().collect()
}

/// The three ray sets of `prtracer bench`, shortened for one thread.
pub struct RaySets {
    /// Camera rays of every [`SUBSET`]-th 8×8 tile of the 1024×768 framing camera, tile by tile.
    pub primary: Vec<Ray>,
    /// One shadow ray towards the framing light per hit of the camera rays of every
    /// [`SUBSET`]-th image row, in row order (as `prtracer bench` sends them).
    pub shadow: Vec<Ray>,
    /// The first [`INCOHERENT`] incoherent rays of seed [`SEED`].
    pub incoherent: Vec<Ray>,
}

impl RaySets {
    /// The sets for `g`; `accel` (any structure: every one returns the same hits) finds the
    /// camera rays' hits for the shadow rays.
    pub fn new(g: &Geometry, accel: &impl RayAccelerator) -> RaySets {
        let camera = primary_rays(&framing_camera(g), WIDTH, HEIGHT);
        let primary = every_run(&tile_order(&camera, WIDTH, HEIGHT, TILE), PACKET, SUBSET);
        let rows = every_run(&camera, WIDTH as usize, SUBSET);
        RaySets {
            primary,
            shadow: shadow_rays(g, accel, &rows, framing_light(g)),
            incoherent: incoherent_rays(g, INCOHERENT, SEED),
        }
    }
}

/// Closest hits through `closest_hits` in chunks of [`PACKET`] consecutive rays, as
/// `prtracer bench` and the tracer call it: the wide BVH's packet path for a tile of camera
/// rays, its interleaved walks for other rays. Returns the number of hits.
#[inline]
pub fn closest_batched(accel: &impl RayAccelerator, rays: &[Ray]) -> usize {
    let mut hits: [Option<Hit>; PACKET] = [None; PACKET];
    rays.chunks(PACKET)
        .map(|p| {
            let hits = &mut hits[..p.len()];
            accel.closest_hits(p, hits);
            hits.iter().filter(|h| h.is_some()).count()
        })
        .sum()
}

/// Closest hits one ray at a time (`closest_hit`). Returns the number of hits.
#[inline]
pub fn closest_single(accel: &impl RayAccelerator, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| accel.closest_hit(r).is_some()).count()
}

/// Any hits one ray at a time (`occluded`, the only shadow-ray query). Returns the number of
/// occluded rays.
#[inline]
pub fn occluded(accel: &impl RayAccelerator, rays: &[Ray]) -> usize {
    rays.iter().filter(|r| accel.occluded(r)).count()
}
