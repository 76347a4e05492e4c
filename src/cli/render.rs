//! `prtracer render`.

use super::args::{DisplayArgs, LightArgs, RenderArgs, SceneArgs, ViewArgs};
use super::output_check::{self, Format};
use super::settings;
use anyhow::{bail, Context, Result};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use prtracer::display::{auto_exposure, AutoExposure, Display, ToneMap};
use prtracer::load::{LoadOptions, LoadReport};
use prtracer::output::{
    write_aov_crop, write_colors, write_film, write_film_crop, write_image, write_json, CropInfo, ImageFormat,
    ImageShape,
};
use prtracer::{
    builtin_scene, AccelConfig, AdaptiveSettings, Aov, Camera, Light, RenderSettings, RenderStats, Scene, WhittedTracer,
};
use prtracer::{Color, Film, Rect};
use std::io::IsTerminal;
use std::time::Instant;

/// Loads the scene the arguments name (or the built-in one), with the loader's report.
pub fn load_with_report(args: &SceneArgs) -> Result<(Scene, LoadReport)> {
    match &args.scene {
        None => Ok((builtin_scene(), LoadReport::default())),
        Some(path) => {
            let mut limits = prtracer::load::limits::LoadLimits::default();
            if let Some(n) = args.max_texture_pixels {
                limits.max_texture_pixels = n;
            }
            if let Some(n) = args.max_triangles {
                limits.max_triangles = n;
            }
            if let Some(n) = args.max_instances {
                limits.max_instances = n;
            }
            let opts = LoadOptions {
                scene_index: args.scene_index,
                limits,
                allow_external_files: args.allow_external_files,
                flatten_instances: args.flatten_instances,
            };
            let loaded = prtracer::load::load(path, &opts)?;
            Ok((loaded.scene, loaded.report))
        }
    }
}

/// Loads the scene the arguments name (or the built-in one), printing the loader's warnings
/// unless `quiet`.
pub fn load(args: &SceneArgs, quiet: bool) -> Result<Scene> {
    let (scene, report) = load_with_report(args)?;
    if !quiet {
        for w in &report.warnings {
            diag!("warning: {}: {w}", scene.name);
        }
    }
    Ok(scene)
}

/// Sets the scene's environment (`--env`, loading its image) and `--no-area-lights`.
pub fn apply_light_args(scene: &mut Scene, lights: &LightArgs) -> Result<()> {
    scene.no_area_lights = lights.no_area_lights;
    if let Some(spec) = &lights.env {
        scene.environment = Some(std::sync::Arc::new(prtracer::load::load_environment(spec)?));
    }
    Ok(())
}

/// The settings of `--light-samples`, `--env-samples` and `--light-selection` on `settings`.
pub fn with_light_settings(settings: RenderSettings, lights: &LightArgs) -> RenderSettings {
    RenderSettings {
        light_samples: lights.light_samples,
        env_samples: lights.env_samples,
        light_selection: lights.light_selection,
        ..settings
    }
}

/// Adds the command line's lights; adds a default light only when the scene has no light of its
/// own, none is given with `--light`, and it is not lit by emissive triangles or the environment
/// ([`Scene::lit_by_emitters_or_environment`]: they count as its lights). With the framing camera (the scene has no camera and no
/// `--eye`) it is [`Scene::default_light`] (the Embree reference's `--auto-light`); with any other
/// camera it is [`Scene::default_light_for`] that camera, so it lights the side that is seen.
pub fn apply_lights(scene: &mut Scene, view: &ViewArgs, camera: &Camera, framed: bool) {
    for &(p, c) in &view.lights {
        scene.lights.push(Light::point(p, c));
    }
    if scene.lights.is_empty() && scene.lit_by_emitters_or_environment() {
        diag!("note: the scene is lit by its emissive triangles or the environment; no default light added");
    } else if scene.lights.is_empty() {
        let light = if framed { scene.default_light() } else { scene.default_light_for(camera) };
        if let Some(l) = light {
            diag!("note: the scene has no lights; added {l}");
            scene.lights.push(l);
        }
    }
}

/// The render camera ([`camera`]) and the lights ([`apply_lights`]) for `scene`, as every command
/// that renders a view sets them up.
pub fn camera_and_lights(scene: &mut Scene, view: &ViewArgs, (width, height): (u32, u32)) -> Result<Camera> {
    let camera = camera(scene, view, width as f32 / height.max(1) as f32)?;
    let framed = scene.cameras.is_empty() && view.eye.is_none() && view.target.is_none();
    apply_lights(scene, view, &camera, framed);
    Ok(camera)
}

/// The camera: the scene's (or `--camera-index`'s), else one framed from the bounds for an image
/// of `aspect` = width/height, with the command line's `--eye/--target/--up/--fov` overriding its
/// parts. Without `--up`, the up direction is the scene's (+Y) — not the base camera's tilted
/// image axis, which would roll the view — unless the file's camera is itself rolled against +Y
/// (then its up); for a view straight along ±Y, −Z or +Z (the top of the image towards −Z
/// looking down).
pub fn camera(scene: &Scene, view: &ViewArgs, aspect: f32) -> Result<Camera> {
    let from_file = view.camera_index.is_some() || !scene.cameras.is_empty();
    let base = match view.camera_index {
        Some(i) => *scene
            .cameras
            .get(i)
            .with_context(|| format!("--camera-index {i}: the scene has {} camera(s)", scene.cameras.len()))?,
        None => match scene.cameras.first() {
            Some(c) => *c,
            None => scene.framing_camera(aspect).context("the scene is empty: nothing to frame")?,
        },
    };
    if view.eye.is_none() && view.target.is_none() && view.up.is_none() && view.fov.is_none() {
        return Ok(base);
    }
    let eye = view.eye.unwrap_or(base.eye.into());
    let target = view.target.unwrap_or((base.eye + base.forward).into());
    let up = match view.up {
        Some(up) => up,
        None => {
            // A file camera that is rolled against +Y (its right axis not horizontal) gives its
            // own up; a level one, like the framing camera, means the scene's +Y.
            let rolled = from_file && base.right.y.abs() > 1e-3;
            let hint = if rolled { Vec3::from(base.up) } else { Vec3::Y };
            let forward = (target - eye).normalize_or_zero();
            if forward.cross(hint).length_squared() > 1e-8 {
                hint
            } else if forward.y < 0.0 {
                Vec3::NEG_Z
            } else {
                Vec3::Z
            }
        }
    };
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
    // Every output before any work, so that a bad path does not fail only after the render.
    output_check::check("-o", &args.output, Format::Image)?;
    if let Some(path) = &args.adaptive_map {
        output_check::check("--adaptive-map", path, Format::Image)?;
    }
    if let Some(path) = &args.stats {
        output_check::check("--stats", path, Format::Json)?;
    }
    if let Some(a) = adaptive(args) {
        a.validate().map_err(|e| anyhow::anyhow!("--adaptive-max/--samples: {e}"))?;
    }
    let crop = crop(args)?;
    if crop.is_some() {
        let flag = if args.tile.is_some() { "--tile" } else { "--crop" };
        if ImageFormat::from_path(&args.output)? == ImageFormat::Png {
            bail!("{flag}: write the crop as .exr or .pfm (they record where it lies), not {}", args.output.display());
        }
        if args.display.auto_exposure {
            bail!("{flag}: --auto-exposure picks the EV from the whole image; give the EV with --exposure instead");
        }
        if args.adaptive_map.is_some() {
            bail!("{flag}: --adaptive-map draws the whole image's map; render it without {flag}");
        }
    }
    check_memory(memory_needed(args, crop), "the render")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start worker threads")?;
    let threads = pool.current_num_threads();
    pool.install(|| render(args, threads, crop))
}

/// The crop `--crop` or `--tile` asks for, checked against `--size`.
fn crop(args: &RenderArgs) -> Result<Option<Rect>> {
    let (w, h) = args.size;
    let rect = match (args.crop, args.tile) {
        (Some(r), _) => r,
        (None, Some((i, n))) => prtracer::tracer::tiling::tile(w, h, i, n).map_err(anyhow::Error::msg)?,
        (None, None) => return Ok(None),
    };
    rect.validate(w, h).map_err(|e| anyhow::anyhow!("--crop: {e}"))?;
    Ok(Some(rect))
}

/// Pixels per band when the image is rendered and written band by band: about 4 M pixels of
/// whole EXR tile rows (64), fewer rows for adaptive sampling, which holds ~0.5 kB of samples'
/// records per pixel of a band ([`prtracer::tracer::ADAPTIVE_BYTES_PER_PIXEL`]).
fn band_rows(args: &RenderArgs) -> u32 {
    if let Some(n) = args.band_rows {
        return n;
    }
    let w = args.size.0.max(1);
    let pixels: u32 = if args.adaptive { 1 << 20 } else { 1 << 22 };
    prtracer::output::band_rows(pixels / w)
}

/// Whether the colour image must be held whole before it is written: `--auto-exposure` reads
/// every pixel first, `--adaptive-map` writes a second image, a crop records its ray counts in
/// its header; and the hidden `--whole-image`.
fn held_whole(args: &RenderArgs, crop: Option<Rect>) -> bool {
    if args.aov != Aov::Color {
        // An AOV's PNG preview scales depth by the whole image's range.
        return args.whole_image
            || crop.is_some()
            || ImageFormat::from_path(&args.output).ok() == Some(ImageFormat::Png);
    }
    args.whole_image || crop.is_some() || args.display.auto_exposure || args.adaptive_map.is_some()
}

/// Bytes of memory the pixels of a render need (beyond the scene): the whole image when it is
/// held whole ([`held_whole`]), else one band ([`band_rows`]). Per pixel held whole: the
/// colour render's bands, film and output floats (16 + 16 + 12 B), adaptive sampling's records of
/// all three passes ([`prtracer::tracer::ADAPTIVE_BYTES_PER_PIXEL`]), 8 B more for PNG's bytes;
/// an AOV's rows and floats (2 × 12 B).
fn memory_needed(args: &RenderArgs, crop: Option<Rect>) -> u64 {
    let (w, h) = args.size;
    let pixels = match crop {
        Some(r) => r.area(),
        None if held_whole(args, crop) => w as u64 * h as u64,
        None => w as u64 * band_rows(args).min(h) as u64 + 2 * w as u64,
    };
    let per_pixel = if args.aov != Aov::Color {
        24
    } else {
        44 + if args.adaptive { prtracer::tracer::ADAPTIVE_BYTES_PER_PIXEL as u64 } else { 0 }
            + if args.adaptive_map.is_some() { 16 } else { 0 }
            + 8
    };
    pixels * per_pixel
}

/// Refuses, before any work, what needs more memory than the system has available
/// (`MemAvailable` of /proc/meminfo; no check where it cannot be read).
pub fn check_memory(bytes: u64, what: &str) -> Result<()> {
    let Some(available) = available_memory() else { return Ok(()) };
    if bytes > available {
        bail!(
            "{what} needs about {:.1} GB for its pixels, but only {:.1} GB of memory are available: \
             render the image in tiles (--tile I/N, then `prtracer assemble`), or drop the option that holds it \
             whole (--auto-exposure, --adaptive-map, an AOV as PNG, a large --crop)",
            bytes as f64 / 1e9,
            available as f64 / 1e9
        );
    }
    Ok(())
}

fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn render(args: &RenderArgs, threads: usize, crop: Option<Rect>) -> Result<()> {
    let load_start = Instant::now();
    let mut scene = load(&args.scene, args.quiet)?;
    let load_ms = load_start.elapsed().as_secs_f64() * 1e3;
    let prepare_start = Instant::now();
    if let Some(brdf) = &args.brdf {
        // One model on every material; base colours and textures stay.
        for m in &mut scene.materials {
            m.brdf = (**brdf).clone();
        }
    }
    apply_light_args(&mut scene, &args.lights)?;
    let camera = camera_and_lights(&mut scene, &args.view, args.size)?;
    let record = match crop {
        None => None,
        Some(r) => {
            let hash = settings::scene_hash(args.scene.scene.as_deref(), args.lights.env.as_ref(), &scene)
                .context("hashing the scene files")?;
            Some(CropInfo {
                full_width: args.size.0,
                full_height: args.size.1,
                x0: r.x0,
                y0: r.y0,
                width: r.width(),
                height: r.height(),
                scene: hash,
                settings: settings::settings_string(args),
                rays: None,
            })
        }
    };
    let config =
        AccelConfig { kind: args.accel, intersector: args.intersector, bvh: args.bvh.options_for(args.accel)? };
    let prepared = scene.prepare(&config)?;
    let prepare_ms = prepare_start.elapsed().as_secs_f64() * 1e3;
    let c = prepared.counts;
    if !args.quiet {
        diag!("{}", summary_line(&prepared.scene.name, &c, &prepared.bounds()));
    }
    let (width, height) = args.size;
    let rect = crop.unwrap_or(Rect::full(width, height));
    let whole = held_whole(args, crop);
    let band = band_rows(args);
    let start = Instant::now();
    let mut display = Display::default();
    let mut auto = None;
    if args.aov != Aov::Color {
        warn_display_ignored(&args.display, args.aov);
    }
    let (samples, rays) = if args.aov != Aov::Color {
        let render = |r: Rect| {
            prtracer::render_aov_region(&prepared, &camera, (width, height), args.aov, args.texture_filter, r)
        };
        if whole {
            let img = render(rect);
            let record = record.map(|r| CropInfo { rays: Some(aov_rays(rect.area())), ..r });
            write_aov_crop(&img, &args.output, record.as_ref())?;
        } else {
            let channels = args.aov.channels();
            let mut source = |r0: u32, r1: u32| Ok(render(rect.rows(r0, r1)).data);
            let shape = ImageShape { width, height, channels, crop: None };
            write_image(&args.output, &shape, band, &|c| c, &mut source)?;
        }
        (1, aov_rays(rect.area()))
    } else {
        let settings = with_light_settings(
            RenderSettings {
                width,
                height,
                samples: args.samples(),
                jitter: !args.no_jitter,
                max_depth: args.max_depth,
                seed: args.seed,
                adaptive: adaptive(args),
                texture_filter: args.texture_filter,
                ..Default::default()
            },
            &args.lights,
        );
        let bar = progress_bar(rect.height() as u64, args.quiet);
        let tick = || bar.inc(1);
        let tracer = WhittedTracer::new(&prepared, camera, settings);
        let rays = if whole {
            let (film, rays) = match (&args.adaptive_map, &settings.adaptive) {
                (Some(path), Some(a)) => {
                    let (film, rays, levels) = tracer.compute_image_adaptive_with_map(a, Some(&tick));
                    let map = Film {
                        width,
                        height,
                        pixels: levels.iter().map(|&n| Color::splat((n as f32 / a.max as f32).powf(2.2))).collect(),
                    };
                    write_film(&map, path)?;
                    (film, rays)
                }
                _ => {
                    let (pixels, rays) = tracer.compute_region(rect, Some(&tick));
                    (Film { width: rect.width(), height: rect.height(), pixels }, rays)
                }
            };
            bar.finish_and_clear();
            (display, auto) = display_for(Some(&film.pixels), &args.display, &args.output);
            let record = record.map(|r| CropInfo { rays: Some(rays), ..r });
            write_film_crop(&film, &args.output, &display, record.as_ref())?;
            rays
        } else {
            // Band by band: each band is rendered when the writer asks for it, and dropped once written.
            (display, auto) = display_for(None, &args.display, &args.output);
            let mut rays = prtracer::RayCounts::default();
            let mut source = |r0: u32, r1: u32| {
                let (pixels, c) = tracer.compute_region(rect.rows(r0, r1), Some(&tick));
                rays += c;
                Ok(pixels)
            };
            write_colors(&args.output, (width, height), None, band, &display, &mut source)?;
            bar.finish_and_clear();
            rays
        };
        let spp = (rays.camera as f64 / rect.area() as f64).round() as u32;
        (spp, rays)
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
        load_ms,
        prepare_ms,
        triangles: c.triangles,
        threads,
        texture_filter: args.texture_filter.name().to_string(),
        exposure_ev: display.exposure_ev,
        auto_exposure: auto,
        // The curve applied: only a colour render written as PNG takes one.
        tonemap: if args.aov == Aov::Color && ImageFormat::from_path(&args.output).ok() == Some(ImageFormat::Png) {
            display.tonemap.name()
        } else {
            "none"
        }
        .to_string(),
        crop,
    };
    if !args.quiet {
        out!("{}: {stats}", args.output.display());
    }
    if let Some(path) = &args.stats {
        write_json(path, &stats)?;
    }
    Ok(())
}

/// An AOV traces one camera ray per pixel.
fn aov_rays(pixels: u64) -> prtracer::RayCounts {
    prtracer::RayCounts { camera: pixels, ..Default::default() }
}

/// How the colour render is written to `output`: `--exposure` plus, with `--auto-exposure`, the
/// EV that maps the log-average luminance of `pixels` (the whole image, which it then needs) to
/// middle grey; the tone curve, which only PNG takes (warned about for EXR and PFM).
fn display_for(
    pixels: Option<&[Color]>,
    args: &DisplayArgs,
    output: &std::path::Path,
) -> (Display, Option<AutoExposure>) {
    let auto = match pixels {
        Some(pixels) if args.auto_exposure => {
            let a = auto_exposure(pixels);
            if a.is_none() {
                diag!(
                    "warning: --auto-exposure: no pixel has a finite luminance above 0; the exposure stays at --exposure"
                );
            }
            a
        }
        _ => None,
    };
    if args.tonemap != ToneMap::Clamp && ImageFormat::from_path(output).ok() != Some(ImageFormat::Png) {
        diag!(
            "warning: --tonemap {}: ignored for {} (EXR and PFM hold linear radiance; the curve applies to PNG)",
            args.tonemap,
            output.display()
        );
    }
    let exposure_ev = auto.map_or(0.0, |a| a.ev) + args.exposure;
    (Display { exposure_ev, tonemap: args.tonemap }, auto)
}

/// AOVs are not radiance: exposure and tone curves leave them alone, said once per flag given.
fn warn_display_ignored(args: &DisplayArgs, aov: Aov) {
    let given = [
        (args.exposure != 0.0, "--exposure"),
        (args.auto_exposure, "--auto-exposure"),
        (args.tonemap != ToneMap::Clamp, "--tonemap"),
    ];
    for (_, flag) in given.iter().filter(|(on, _)| *on) {
        diag!("warning: {flag}: ignored for the {aov:?} AOV (only the colour render is exposed and tone-mapped)");
    }
}

/// The one-line scene summary printed before rendering.
pub fn summary_line(name: &str, c: &prtracer::SceneCounts, bounds: &prtracer::Bounds) -> String {
    let mut left_out = Vec::new();
    if c.zero_area_triangles > 0 {
        left_out.push(format!("{} zero-area", c.zero_area_triangles));
    }
    if c.non_finite_triangles > 0 {
        left_out.push(format!("{} NaN/Inf", c.non_finite_triangles));
    }
    let left_out = if left_out.is_empty() { String::new() } else { format!(" ({} left out)", left_out.join(", ")) };
    let instanced = match c.instances {
        0 => String::new(),
        n => format!(" ({} stored: {} meshes drawn by {n} instances)", c.unique_triangles, c.prototypes),
    };
    format!(
        "{name}: {} triangles{instanced}{left_out}, {} spheres, {} meshes, {} materials, {} textures, {} lights{}, {} cameras; bounds {bounds}",
        c.triangles,
        c.spheres,
        c.meshes,
        c.materials,
        c.textures,
        c.lights,
        if c.emissive_triangles > 0 { format!(" + {} emissive triangles", c.emissive_triangles) } else { String::new() },
        c.cameras
    )
}

/// The adaptive settings `--adaptive` asks for: the coarse pass is `--samples`.
fn adaptive(args: &RenderArgs) -> Option<AdaptiveSettings> {
    args.adaptive.then_some(AdaptiveSettings {
        base: args.samples(),
        max: args.adaptive_max,
        threshold: args.adaptive_threshold,
    })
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
