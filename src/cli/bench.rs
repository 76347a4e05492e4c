//! `prtracer bench`: accelerator build time and ray throughput on fixed ray sets.
//!
//! The ray sets follow the Embree reference tool's conventions (../shared/tools/embree_ref/README.md)
//! so the figures can be set side by side: primary rays through every pixel centre (traced in 8×8
//! tiles, 64 rays per `closest_hits` call: the wide BVH's packet path);
//! one shadow ray per primary hit (origin `p + 1e-4·t·n` on the light's side of the geometric
//! normal, towards a point light, `t_max` = the distance to it); incoherent rays from splitmix64
//! (origins uniform in the scene's bounding box, directions uniform on the sphere, seed 1). Only the
//! accelerator queries are timed (`closest_hits` for primary and incoherent rays, `occluded` for
//! shadow rays; `--rays shadow-tiles`: the shadow rays of the camera hits in 8×8-tile order,
//! 64 per `occluded_many` call), over whole passes repeated until `--min-time`, after one untimed warm-up pass.

use super::args::BenchArgs;
use super::output_check::{self, Format};
use anyhow::{Context, Result};
use glam::Vec3A;
use prtracer::accel::PACKET;
use prtracer::accel::{BuildStages, BvhOptions, BvhQuality, LeafCluster};
use prtracer::tools::plot::{write_loglog_png, PlotPanel, PlotPoint, PlotSeries};
use prtracer::tools::raysets::{incoherent_rays_in, primary_rays, shadow_rays_by, tile_order};
use prtracer::{AccelConfig, AccelKind, Accelerator, PreparedScene, Ray, RayAccelerator, Scene};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Rays per work unit handed to a thread (embree_ref uses the same chunk size).
const CHUNK: usize = 4096;

/// How a ray set is traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Query {
    /// `closest_hits`, [`PACKET`] consecutive rays per call.
    Closest,
    /// `occluded`, one ray per call.
    Occluded,
    /// `occluded_many`, [`PACKET`] consecutive rays per call.
    OccludedMany,
}

/// One pass over `rays`; returns the number of hits (closest) or occluded rays (any-hit).
fn pass(accel: &Accelerator, rays: &[Ray], query: Query) -> usize {
    rays.par_chunks(CHUNK)
        .map(|c| {
            if query == Query::Occluded {
                c.iter().filter(|r| accel.occluded(r)).count()
            } else if query == Query::OccludedMany {
                let mut occluded = [false; PACKET];
                c.chunks(PACKET)
                    .map(|p| {
                        accel.occluded_many(p, &mut occluded[..p.len()]);
                        occluded[..p.len()].iter().filter(|&&o| o).count()
                    })
                    .sum()
            } else {
                // Packets of consecutive rays (the accelerator's packet path, where it has one).
                let mut hits = [None; PACKET];
                c.chunks(PACKET)
                    .map(|p| {
                        accel.closest_hits(p, &mut hits[..p.len()]);
                        hits[..p.len()].iter().filter(|h| h.is_some()).count()
                    })
                    .sum()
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

fn time_set(accel: &Accelerator, name: &'static str, rays: &[Ray], query: Query, min_time: f64) -> RayFigure {
    let hits = pass(accel, rays, query);
    let start = Instant::now();
    let mut passes = 0;
    while passes == 0 || start.elapsed().as_secs_f64() < min_time {
        std::hint::black_box(pass(accel, rays, query));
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

/// A named ray set: `(name, rays, how it is traced)`.
type RaySet = (&'static str, Vec<Ray>, Query);

/// Loads and prepares the scene with `config` and makes the `--rays` sets, in the order given
/// (the shadow rays go towards the first `--light`, else the scene's default light).
fn prepare_ray_sets(
    args: &BenchArgs,
    scene: Scene,
    config: &AccelConfig,
) -> Result<(String, PreparedScene, Vec<RaySet>)> {
    let camera = super::render::camera(&scene, &args.view, args.size.0 as f32 / args.size.1.max(1) as f32)?;
    let light = match args.view.lights.first() {
        Some(&(p, _)) => Vec3A::from(p),
        None => match scene.default_light() {
            Some(prtracer::Light::Point(l)) => l.position,
            _ => Vec3A::ZERO,
        },
    };
    let name = scene.name.clone();
    let prepared = scene.prepare(config)?;
    let (w, h) = args.size;
    let primary = primary_rays(&camera, w, h);
    let shadow = shadow_rays_by(&prepared.accel, &primary, light, |h, p| match prepared.triangle_vertices(h.prim) {
        Some([a, b, c]) => (b - a).cross(c - a),
        None => p - prepared.sphere(h.prim).map_or(p, |s| s.center),
    });
    // Camera rays are traced in 8×8-pixel tiles, as a renderer traces them (the wide BVH's packet
    // path takes 64 consecutive rays); the set is embree_ref's, and the shadow rays keep its order.
    let primary = tile_order(&primary, w, h, 8);
    // The shadow rays of the camera hits in tile order, `PACKET` per `occluded_many` call (the
    // hits of one or two neighbouring 8×8 tiles: different origins, one light), as the
    // wavefront tracer hands them over.
    let shadow_tiles = || {
        shadow_rays_by(&prepared.accel, &primary, light, |h, p| match prepared.triangle_vertices(h.prim) {
            Some([a, b, c]) => (b - a).cross(c - a),
            None => p - prepared.sphere(h.prim).map_or(p, |s| s.center),
        })
    };
    let incoherent = incoherent_rays_in(&prepared.bounds(), args.incoherent, args.seed);
    let sets = args
        .rays
        .iter()
        .map(|k| match k.as_str() {
            "primary" => Ok(("primary", subset(primary.clone(), args.ray_limit), Query::Closest)),
            "shadow" => Ok(("shadow", subset(shadow.clone(), args.ray_limit), Query::Occluded)),
            "shadow-tiles" => Ok(("shadow-tiles", subset(shadow_tiles(), args.ray_limit), Query::OccludedMany)),
            "incoherent" => Ok(("incoherent", subset(incoherent.clone(), args.ray_limit), Query::Closest)),
            other => Err(anyhow::anyhow!(
                "--rays: unknown ray set '{other}' (expected primary, shadow, shadow-tiles or incoherent)"
            )),
        })
        .collect::<Result<_>>()?;
    Ok((name, prepared, sets))
}

/// Runs `bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(path) = &args.plot {
        output_check::check("--plot", path, Format::Png)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    pool.install(|| bench(args, threads))
}

fn bench(args: &BenchArgs, threads: usize) -> Result<()> {
    let scene = super::render::load(&args.scene, args.json)?;
    if args.sweep_quality {
        return sweep_quality(args, scene, threads);
    }
    let config =
        AccelConfig { kind: args.accel, intersector: args.intersector, bvh: args.bvh.options_for(args.accel)? };
    if scene.instances.is_empty() || args.instanced_only {
        return bench_scene(args, scene, &config, threads);
    }
    // Instanced, then the same scene flattened (one at a time: the first is dropped before the
    // second is made).
    bench_scene(args, scene.clone(), &config, threads)?;
    let mut flat = scene;
    flat.flatten_instances();
    bench_scene(args, flat, &config, threads)
}

/// Bytes resident now (`VmRSS` of `/proc/self/status`; `None` where it cannot be read).
fn resident_bytes() -> Option<usize> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse::<usize>().ok().map(|kib| kib * 1024)
}

/// Bytes of the prepared primitives: the world triangles and spheres, and the prototypes'
/// object-space triangles and instance records.
fn primitive_bytes(p: &PreparedScene) -> usize {
    use std::mem::size_of_val;
    let mut b = p.geometry.triangles.bytes() + size_of_val(&p.geometry.spheres[..]);
    if let Some((set, _)) = &p.instances {
        b += set.prototypes.iter().map(|g| g.triangles.bytes()).sum::<usize>();
        b += size_of_val(&set.instances[..]);
    }
    b
}

fn bench_scene(args: &BenchArgs, scene: Scene, config: &AccelConfig, threads: usize) -> Result<()> {
    let config = *config;
    let variant = if scene.instances.is_empty() { "flat" } else { "instanced" };
    let (name, prepared, sets) = prepare_ray_sets(args, scene, &config)?;
    // Build time: the median of `--build-repeats` fresh builds (the first is the scene's own), by
    // default as many as embree_ref takes (at least 3, more until 1 s in all, at most 10), so
    // that both medians are over alike samples: on a small mesh the first, slowest build of a
    // process is then not a third of them.
    // Each build's time and its stages (the BVHs' `BuildStages`).
    let stages_of = |a: &Accelerator| a.info().stats.map(|s| s.stages);
    let mut builds = vec![(prepared.build_time, stages_of(&prepared.accel))];
    let enough = |builds: &[(Duration, Option<BuildStages>)]| match args.build_repeats {
        Some(n) => builds.len() >= n as usize,
        None => {
            builds.len() >= 10
                || (builds.len() >= 3 && builds.iter().map(|b| b.0).sum::<Duration>() >= Duration::from_secs(1))
        }
    };
    while !enough(&builds) {
        let start = Instant::now();
        let accel = std::hint::black_box(prepared.build_accelerator(&config));
        builds.push((start.elapsed(), stages_of(&accel)));
    }
    let build_repeats = builds.len();
    builds.sort_by_key(|b| b.0);
    // The median as embree_ref takes it (the mean of the middle two of an even count); the
    // stages are the lower middle build's.
    let build: Duration = (builds[(builds.len() - 1) / 2].0 + builds[builds.len() / 2].0) / 2;
    let stages = builds[(builds.len() - 1) / 2].1;
    let stages_ms = |s: &BuildStages| {
        let ms = |t: Duration| serde_json::Value::from(t.as_secs_f64() * 1e3);
        s.list().into_iter().map(|(name, t)| (name.to_string(), ms(t))).collect::<serde_json::Map<_, _>>()
    };
    let (w, h) = args.size;
    let accel = &prepared.accel;
    let figures: Vec<RayFigure> =
        sets.iter().map(|(set, rays, q)| time_set(accel, set, rays, *q, args.min_time)).collect();
    // After the rays: the huge pages the tree had while they were traced.
    let memory = accel.tree_memory();
    let info = accel.info();
    let c = prepared.counts;
    let resident = resident_bytes();
    let mesh_bytes = c.unique_bytes;
    let prim_bytes = primitive_bytes(&prepared);
    let (layout, quality) = (info.layout.unwrap_or("-"), info.quality.map_or("-", |q| q.name()));
    let build_ms = build.as_secs_f64() * 1e3;
    if args.json {
        for f in &figures {
            let line = serde_json::json!({
                "scene": name,
                "accel": accel.kind().name(),
                "layout": layout,
                "quality": quality,
                "leaf_cluster": info.leaf_cluster,
                "leaf_cluster_option": args.bvh.leaf_cluster.map_or("auto".to_string(), |c| c.to_string()),
                "intersector": accel.intersector().name(),
                "rays": f.rays,
                "threads": threads,
                "triangles": c.triangles,
                "unique_triangles": c.unique_triangles,
                "instances": c.instances,
                "variant": variant,
                "mesh_bytes": mesh_bytes,
                "primitive_bytes": prim_bytes,
                "resident_bytes": resident,
                "spheres": c.spheres,
                "build_ms": build_ms,
                "build_repeats": build_repeats,
                "build_stages_ms": stages.as_ref().map(stages_ms),
                "tree_memory": memory,
                "tree_sah": info.stats.and_then(|s| s.sah),
                "tree_slots": info.stats.map(|s| s.slots),
                "mrays_per_s": f.mrays_per_s,
                "rays_per_pass": f.rays_per_pass,
                "hits": f.hits,
                "passes": f.passes,
                "seconds": f.seconds,
                "width": w,
                "height": h,
            });
            out!("{line}");
        }
    } else {
        out!(
            "{name}: {} triangles, {} spheres; {} / {}, {threads} threads; build {build_ms:.1} ms (median of {})",
            c.triangles,
            c.spheres,
            info.describe(),
            accel.intersector().name(),
            builds.len()
        );
        let mib = |b: usize| b as f64 / f64::from(1 << 20);
        out!(
            "  {variant}: {} triangles drawn, {} stored{}; meshes {:.1} MiB, primitives {:.1} MiB{}",
            c.triangles,
            c.unique_triangles,
            if c.instances > 0 {
                format!(" ({} meshes, {} instances)", c.prototypes, c.instances)
            } else {
                String::new()
            },
            mib(mesh_bytes),
            mib(prim_bytes),
            resident.map_or(String::new(), |r| format!(", process resident {:.1} MiB", mib(r)))
        );
        if let Some(s) = info.stats {
            out!(
                "  tree: {} nodes, {} leaves, {} primitive slots ({:.2} per leaf), depth {}{}",
                s.nodes,
                s.leaves,
                s.slots,
                s.slots as f64 / s.leaves.max(1) as f64,
                s.depth,
                s.sah.map(|v| format!(", SAH {v:.2} (Embree's convention)")).unwrap_or_default()
            );
        }
        if let Some(st) = &stages {
            let parts: Vec<String> = st
                .list()
                .iter()
                .filter(|(_, t)| !t.is_zero())
                .map(|(name, t)| format!("{name} {:.1}", t.as_secs_f64() * 1e3))
                .collect();
            out!("  build stages (ms, the median build): {}", parts.join(", "));
        }
        if let Some(m) = memory {
            out!(
                "  tree memory: nodes {:.1} MiB, leaf blocks {:.1} MiB; {}",
                mib(m.node_bytes),
                mib(m.leaf_bytes),
                m.huge_page_bytes
                    .map_or("huge pages not known here".to_string(), |h| format!("{:.1} MiB on huge pages", mib(h)))
            );
        }
        out!("  {:<11} {:>10} {:>10} {:>7} {:>8} {:>10}", "rays", "per pass", "hits", "passes", "seconds", "Mrays/s");
        for f in &figures {
            out!(
                "  {:<11} {:>10} {:>10} {:>7} {:>8.2} {:>10.3}",
                f.rays,
                f.rays_per_pass,
                f.hits,
                f.passes,
                f.seconds,
                f.mrays_per_s
            );
        }
    }
    Ok(())
}

/// One preset's figures over the rounds of [`sweep_quality`].
struct PresetRuns {
    quality: BvhQuality,
    /// Leaf-cluster size (≤ 1: none).
    leaf_cluster: u32,
    build_ms: Vec<f64>,
    /// Per round: seconds per pass of every ray set, summed.
    trace_ms: Vec<f64>,
    /// Per round and ray set: Mrays/s.
    mrays: Vec<Vec<f64>>,
}

impl PresetRuns {
    /// The preset's name, `+cN` with leaf clusters of N.
    fn label(&self) -> String {
        match self.leaf_cluster {
            c if c > 1 => format!("{}+c{c}", self.quality.name()),
            _ => self.quality.name().to_string(),
        }
    }
}

fn median_min_max(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    (s[s.len() / 2], s[0], s[s.len() - 1])
}

/// `bench --sweep-quality`: every obvhs preset, alternating within each round, on the same rays.
fn sweep_quality(args: &BenchArgs, scene: Scene, threads: usize) -> Result<()> {
    let base = AccelConfig { kind: args.accel, intersector: args.intersector, bvh: args.bvh.options_for(args.accel)? };
    let (scene_name, prepared, sets) = prepare_ray_sets(args, scene, &base)?;
    // Every preset over single primitives; for the wide BVH also obvhs's `fast` over leaf
    // clusters (`--bvh-leaf-cluster`'s N, else 16), the other build-time lever (what `auto`
    // builds for scenes of a million primitives).
    let mut variants: Vec<(BvhQuality, u32)> = BvhQuality::ALL.into_iter().map(|q| (q, 1)).collect();
    if matches!(args.accel, AccelKind::BvhWide | AccelKind::Auto) {
        let cluster = args.bvh.leaf_cluster.filter(|&c| c > 1).unwrap_or(prtracer::accel::AUTO_LEAF_CLUSTER);
        variants.push((BvhQuality::Fast, cluster));
    }
    let mut runs: Vec<PresetRuns> = variants
        .into_iter()
        .map(|(quality, leaf_cluster)| PresetRuns {
            quality,
            leaf_cluster,
            build_ms: vec![],
            trace_ms: vec![],
            mrays: vec![],
        })
        .collect();
    let mut checksums: Vec<Vec<usize>> = Vec::new();
    for _ in 0..args.rounds.max(1) {
        for r in &mut runs {
            let leaf_cluster = LeafCluster::from_size(r.leaf_cluster).map_err(anyhow::Error::msg)?;
            let config = AccelConfig { bvh: BvhOptions { quality: r.quality, leaf_cluster, ..base.bvh }, ..base };
            let mut accel = None;
            for _ in 0..args.build_repeats.unwrap_or(3) {
                drop(accel.take());
                let start = Instant::now();
                accel = Some(prepared.build_accelerator(&config));
                r.build_ms.push(start.elapsed().as_secs_f64() * 1e3);
            }
            let accel = accel.expect("built at least once");
            let figures: Vec<RayFigure> =
                sets.iter().map(|(name, rays, q)| time_set(&accel, name, rays, *q, args.min_time)).collect();
            r.trace_ms.push(figures.iter().map(|f| f.seconds / f.passes as f64 * 1e3).sum());
            r.mrays.push(figures.iter().map(|f| f.mrays_per_s).collect());
            checksums.push(figures.iter().map(|f| f.hits).collect());
        }
    }
    // Every preset must find the same hits (the identical-hits contract): a cheap cross-check.
    if checksums.windows(2).any(|p| p[0] != p[1]) {
        anyhow::bail!("presets disagree on the hit counts {checksums:?}: a bug, please report it");
    }
    let names: Vec<&str> = sets.iter().map(|s| s.0).collect();
    if args.json {
        for r in &runs {
            let (b, b_lo, b_hi) = median_min_max(&r.build_ms);
            let (t, t_lo, t_hi) = median_min_max(&r.trace_ms);
            let mrays: serde_json::Map<String, serde_json::Value> = names
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    let v: Vec<f64> = r.mrays.iter().map(|m| m[i]).collect();
                    (n.to_string(), serde_json::json!(median_min_max(&v).0))
                })
                .collect();
            out!(
                "{}",
                serde_json::json!({
                    "scene": scene_name, "accel": prepared.accel.kind().name(), "quality": r.quality.name(),
                    "leaf_cluster": r.leaf_cluster.max(1),
                    "threads": threads, "triangles": prepared.counts.triangles, "rounds": r.trace_ms.len(),
                    "build_ms": b, "build_ms_min": b_lo, "build_ms_max": b_hi,
                    "trace_ms": t, "trace_ms_min": t_lo, "trace_ms_max": t_hi, "mrays_per_s": mrays,
                })
            );
        }
    } else {
        out!(
            "{}: {} triangles; {} / {}, {threads} threads; {} rounds, median [min, max]; trace = ms per pass of {}",
            scene_name,
            prepared.counts.triangles,
            prepared.accel.kind().name(),
            prepared.accel.intersector().name(),
            args.rounds.max(1),
            names.join(" + ")
        );
        out!("  {:<8} {:>26} {:>26}   Mrays/s ({})", "preset", "build ms", "trace ms", names.join(" / "));
        for r in &runs {
            let (b, b_lo, b_hi) = median_min_max(&r.build_ms);
            let (t, t_lo, t_hi) = median_min_max(&r.trace_ms);
            let m: Vec<String> = (0..names.len())
                .map(|i| format!("{:.2}", median_min_max(&r.mrays.iter().map(|m| m[i]).collect::<Vec<_>>()).0))
                .collect();
            out!(
                "  {:<8} {:>9.1} [{:>6.1}, {:>6.1}] {:>9.1} [{:>6.1}, {:>6.1}]   {}",
                r.label(),
                b,
                b_lo,
                b_hi,
                t,
                t_lo,
                t_hi,
                m.join(" / ")
            );
        }
    }
    if let Some(path) = &args.plot {
        // One line through the presets over single primitives; leaf clusters as a separate series.
        let point = |r: &PresetRuns| {
            let (x, x_lo, x_hi) = median_min_max(&r.build_ms);
            let (y, y_lo, y_hi) = median_min_max(&r.trace_ms);
            PlotPoint { x, x_lo, x_hi, y, y_lo, y_hi, label: r.label() }
        };
        let name = format!("{} {}", prepared.accel.kind().name(), prepared.accel.intersector().name());
        let mut series = vec![PlotSeries {
            name: name.clone(),
            color: (200, 60, 40),
            points: runs.iter().filter(|r| r.leaf_cluster <= 1).map(point).collect(),
        }];
        let clustered: Vec<PlotPoint> = runs.iter().filter(|r| r.leaf_cluster > 1).map(point).collect();
        if !clustered.is_empty() {
            series.push(PlotSeries { name: format!("{name}, leaf clusters"), color: (40, 90, 200), points: clustered });
        }
        let panel = PlotPanel {
            title: format!(
                "{}, {threads} threads",
                std::path::Path::new(&scene_name)
                    .file_stem()
                    .map_or(scene_name.clone(), |f| f.to_string_lossy().into())
            ),
            x_label: "build ms".into(),
            y_label: format!("trace ms per pass ({})", names.join("+")),
            series,
        };
        let caption = vec![
            format!(
                "{} triangles, {} rounds (median, bars min..max); obvhs presets",
                prepared.counts.triangles,
                args.rounds.max(1)
            ),
            "+cN: the preset over leaf clusters of N primitives".to_string(),
        ];
        write_loglog_png(path, &[panel], (640, 420), &caption)?;
    }
    Ok(())
}
