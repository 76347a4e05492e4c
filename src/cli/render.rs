//! `prtracer render`.

use super::{RenderArgs, SceneArgs, ViewArgs};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prtracer::load::{load_scene, LoadOptions};
use prtracer::output::{write_aov, write_film, ImageFormat};
use prtracer::{builtin_scene, AccelConfig, Aov, Camera, Light, RenderSettings, RenderStats, Scene, WhittedTracer};
use std::io::IsTerminal;
use std::time::Instant;

/// Loads the scene the arguments name (or the built-in one).
pub fn load(args: &SceneArgs) -> Result<Scene> {
    match &args.scene {
        None => Ok(builtin_scene()),
        Some(path) => {
            let opts = LoadOptions { scene_index: args.scene_index };
            Ok(load_scene(path, &opts)?)
        }
    }
}

/// Adds the command line's lights; adds the default light when the scene has none at all.
pub fn apply_lights(scene: &mut Scene, view: &ViewArgs) {
    for &(p, c) in &view.lights {
        scene.lights.push(Light::point(p, c));
    }
    if scene.lights.is_empty() {
        if let Some(l) = scene.default_light() {
            eprintln!("note: the scene has no lights; added {l}");
            scene.lights.push(l);
        }
    }
}

/// The camera: the scene's (or `--camera-index`'s), else one framed from the bounds, with the
/// command line's `--eye/--target/--up/--fov` overriding its parts.
pub fn camera(scene: &Scene, view: &ViewArgs) -> Result<Camera> {
    let base = match view.camera_index {
        Some(i) => *scene
            .cameras
            .get(i)
            .with_context(|| format!("--camera-index {i}: the scene has {} camera(s)", scene.cameras.len()))?,
        None => match scene.cameras.first() {
            Some(c) => *c,
            None => scene.framing_camera().context("the scene is empty: nothing to frame")?,
        },
    };
    if view.eye.is_none() && view.target.is_none() && view.up.is_none() && view.fov.is_none() {
        return Ok(base);
    }
    let eye = view.eye.unwrap_or(base.eye.into());
    let target = view.target.unwrap_or((base.eye + base.forward).into());
    let up = view.up.unwrap_or(base.up.into());
    let fov = match (view.fov, base.projection) {
        (Some(f), _) => f,
        (None, prtracer::Projection::Perspective { vertical_fov_deg }) => vertical_fov_deg,
        (None, prtracer::Projection::Orthographic { .. }) => 45.0,
    };
    match Camera::look_at(eye, target, up, fov) {
        Some(c) => Ok(c),
        None => {
            bail!("degenerate camera: eye {eye}, target {target}, up {up} (eye == target or up parallel to the view)")
        }
    }
}

/// Runs `render`.
pub fn run(args: &RenderArgs) -> Result<()> {
    ImageFormat::from_path(&args.output)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    pool.install(|| render(args, threads))
}

fn render(args: &RenderArgs, threads: usize) -> Result<()> {
    let mut scene = load(&args.scene)?;
    apply_lights(&mut scene, &args.view);
    let camera = camera(&scene, &args.view)?;
    let config = AccelConfig { kind: args.accel, intersector: args.intersector, bvh: args.bvh.options() };
    let prepared = scene.prepare(&config)?;
    let c = prepared.counts;
    if !args.quiet {
        eprintln!(
            "{}: {} triangles, {} spheres, {} meshes, {} materials, {} lights; bounds {}",
            prepared.scene.name,
            c.triangles,
            c.spheres,
            c.meshes,
            c.materials,
            c.lights,
            prepared.geometry.bounds()
        );
    }
    let (width, height) = args.size;
    let start = Instant::now();
    let (samples, rays) = if args.aov != Aov::Color {
        let img = prtracer::render_aov(&prepared, &camera, width, height, args.aov);
        write_aov(&img, &args.output)?;
        let n = (width * height) as u64;
        (1, prtracer::RayCounts { camera: n, ..Default::default() })
    } else {
        let settings = RenderSettings {
            width,
            height,
            samples: args.samples,
            jitter: !args.no_jitter,
            max_depth: args.max_depth,
            seed: args.seed,
            ..Default::default()
        };
        let bar = progress_bar(height as u64, args.quiet);
        let tick = || bar.inc(1);
        let (film, rays) = WhittedTracer::new(&prepared, camera, settings).compute_image(Some(&tick));
        bar.finish_and_clear();
        write_film(&film, &args.output)?;
        (args.samples * args.samples, rays)
    };
    let seconds = start.elapsed().as_secs_f64();
    let stats = RenderStats {
        width,
        height,
        samples,
        seconds,
        rays,
        mrays_per_s: rays.total() as f64 / seconds.max(1e-9) / 1e6,
        accel: prepared.accel.kind().name().to_string(),
        intersector: prepared.accel.intersector().name().to_string(),
        build_ms: prepared.build_time.as_secs_f64() * 1e3,
        triangles: c.triangles,
        threads,
    };
    if !args.quiet {
        println!("{}: {stats}", args.output.display());
    }
    if let Some(path) = &args.stats {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n").with_context(|| format!("{}: cannot write the stats", path.display()))?;
    }
    Ok(())
}

fn progress_bar(rows: u64, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} rows, {elapsed} (eta {eta})").expect("valid template"),
    );
    bar
}
