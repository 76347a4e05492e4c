//! `prtracer bench`: accelerator build time and ray throughput on fixed ray sets.
//!
//! The ray sets follow the Embree reference tool's conventions (../shared/tools/embree_ref/README.md)
//! so the figures can be set side by side: primary rays through every pixel centre in row order;
//! one shadow ray per primary hit (origin `p + 1e-4·t·n` on the light's side of the geometric
//! normal, towards a point light, `t_max` = the distance to it); incoherent rays from splitmix64
//! (origins uniform in the scene's bounding box, directions uniform on the sphere, seed 1). Only the
//! accelerator queries are timed (`closest_hit` for primary and incoherent rays, `occluded` for
//! shadow rays), over whole passes repeated until `--min-time`, after one untimed warm-up pass.

use super::BenchArgs;
use anyhow::{Context, Result};
use glam::Vec3A;
use prtracer::accel::raysets::{incoherent_rays, primary_rays, shadow_rays};
use prtracer::{AccelConfig, Accelerator, Ray, RayAccelerator};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Rays per work unit handed to a thread (embree_ref uses the same chunk size).
const CHUNK: usize = 4096;

/// One pass over `rays`; returns the number of hits (closest) or occluded rays (any-hit).
fn pass(accel: &Accelerator, rays: &[Ray], any_hit: bool) -> usize {
    rays.par_chunks(CHUNK)
        .map(|c| {
            if any_hit {
                c.iter().filter(|r| accel.occluded(r)).count()
            } else {
                c.iter().filter(|r| accel.closest_hit(r).is_some()).count()
            }
        })
        .sum()
}

/// Measured throughput of one ray set.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RayFigure {
    /// `primary`, `shadow` or `incoherent`.
    pub rays: &'static str,
    /// Rays per pass.
    pub rays_per_pass: usize,
    /// Hits (closest-hit sets) or occluded rays (shadow) per pass: a checksum.
    pub hits: usize,
    /// Timed passes.
    pub passes: usize,
    /// Timed seconds.
    pub seconds: f64,
    /// Millions of rays per second.
    pub mrays_per_s: f64,
}

fn time_set(accel: &Accelerator, name: &'static str, rays: &[Ray], any_hit: bool, min_time: f64) -> RayFigure {
    let hits = pass(accel, rays, any_hit);
    let start = Instant::now();
    let mut passes = 0;
    while passes == 0 || start.elapsed().as_secs_f64() < min_time {
        std::hint::black_box(pass(accel, rays, any_hit));
        passes += 1;
    }
    let seconds = start.elapsed().as_secs_f64();
    let mrays_per_s = (passes * rays.len()) as f64 / seconds.max(1e-12) / 1e6;
    RayFigure { rays: name, rays_per_pass: rays.len(), hits, passes, seconds, mrays_per_s }
}

/// Every `len / limit`-th ray, so that a subset still spans the whole set.
fn subset(rays: Vec<Ray>, limit: Option<usize>) -> Vec<Ray> {
    match limit {
        Some(l) if l < rays.len() => {
            let stride = rays.len().div_ceil(l.max(1));
            rays.into_iter().step_by(stride).collect()
        }
        _ => rays,
    }
}

/// Runs `bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    pool.install(|| bench(args, threads))
}

fn bench(args: &BenchArgs, threads: usize) -> Result<()> {
    let scene = super::render::load(&args.scene, args.json)?;
    let camera = super::render::camera(&scene, &args.view)?;
    let name = scene.name.clone();
    let config = AccelConfig { kind: args.accel, intersector: args.intersector, bvh: args.bvh.options() };
    let light = match args.view.lights.first() {
        Some(&(p, _)) => Vec3A::from(p),
        None => match scene.default_light() {
            Some(prtracer::Light::Point(l)) => l.position,
            _ => Vec3A::ZERO,
        },
    };
    let prepared = scene.prepare(&config)?;
    // Build time: the median of `--build-repeats` fresh builds (the first is the scene's own).
    let mut builds = vec![prepared.build_time];
    for _ in 1..args.build_repeats.max(1) {
        let start = Instant::now();
        std::hint::black_box(Accelerator::build(&prepared.geometry, &config));
        builds.push(start.elapsed());
    }
    builds.sort();
    let build: Duration = builds[builds.len() / 2];
    let (w, h) = args.size;
    let primary = primary_rays(&camera, w, h);
    let shadow = shadow_rays(&prepared.geometry, &prepared.accel, &primary, light);
    let incoherent = incoherent_rays(&prepared.geometry, args.incoherent, args.seed);
    let accel = &prepared.accel;
    let mut figures = Vec::new();
    for kind in &args.rays {
        let f = match kind.as_str() {
            "primary" => time_set(accel, "primary", &subset(primary.clone(), args.ray_limit), false, args.min_time),
            "shadow" => time_set(accel, "shadow", &subset(shadow.clone(), args.ray_limit), true, args.min_time),
            "incoherent" => {
                time_set(accel, "incoherent", &subset(incoherent.clone(), args.ray_limit), false, args.min_time)
            }
            other => anyhow::bail!("--rays: unknown ray set '{other}' (expected primary, shadow or incoherent)"),
        };
        figures.push(f);
    }
    let c = prepared.counts;
    let (layout, quality) = match accel.bvh_info() {
        Some((o, _)) => (o.layout.name(), o.quality.name()),
        None => ("-", "-"),
    };
    let build_ms = build.as_secs_f64() * 1e3;
    if args.json {
        for f in &figures {
            let line = serde_json::json!({
                "scene": name,
                "accel": accel.kind().name(),
                "layout": layout,
                "quality": quality,
                "intersector": accel.intersector().name(),
                "rays": f.rays,
                "threads": threads,
                "triangles": c.triangles,
                "spheres": c.spheres,
                "build_ms": build_ms,
                "mrays_per_s": f.mrays_per_s,
                "rays_per_pass": f.rays_per_pass,
                "hits": f.hits,
                "passes": f.passes,
                "seconds": f.seconds,
                "width": w,
                "height": h,
            });
            println!("{line}");
        }
    } else {
        println!(
            "{name}: {} triangles, {} spheres; {} / {}, {threads} threads; build {build_ms:.1} ms (median of {})",
            c.triangles,
            c.spheres,
            accel.describe(),
            accel.intersector().name(),
            builds.len()
        );
        if let Some((_, s)) = accel.bvh_info() {
            println!("  tree: {} nodes, {} primitive slots, depth {}", s.nodes, s.slots, s.depth);
        }
        println!(
            "  {:<11} {:>10} {:>10} {:>7} {:>8} {:>10}",
            "rays", "per pass", "hits", "passes", "seconds", "Mrays/s"
        );
        for f in &figures {
            println!(
                "  {:<11} {:>10} {:>10} {:>7} {:>8.2} {:>10.3}",
                f.rays, f.rays_per_pass, f.hits, f.passes, f.seconds, f.mrays_per_s
            );
        }
    }
    Ok(())
}
