//! `prtracer converge`: render time against image error.

use super::args::ConvergeArgs;
use super::output_check::{self, Format};
use anyhow::{bail, Context, Result};
use prtracer::output::{read_pfm, write_film};
use prtracer::tools::converge::{self, ExternalCurve, Sampling, REFERENCE_SEED};
use prtracer::tools::metrics::image_error;
use prtracer::{AccelConfig, AdaptiveSettings, Color, Film, RenderSettings};
use std::path::Path;

/// Runs `converge`.
pub fn run(args: &ConvergeArgs) -> Result<()> {
    let sweep: Vec<Sampling> = args
        .uniform
        .iter()
        .map(|&n| {
            if !(1..=64).contains(&n) {
                bail!("--uniform {n}: N must be in 1..=64");
            }
            Ok(Sampling::Uniform(n))
        })
        .chain(
            (if args.adaptive_set.is_empty() {
                args.adaptive_max
                    .iter()
                    .flat_map(|&max| args.thresholds.iter().map(move |&t| (args.adaptive_base, max, t)))
                    .collect()
            } else {
                args.adaptive_set.clone()
            })
            .into_iter()
            .filter(|_| !args.no_adaptive)
            .map(|(base, max, threshold)| {
                let a = AdaptiveSettings { base, max, threshold };
                a.validate().map_err(|e| anyhow::anyhow!("--adaptive-base/--adaptive-max: {e}"))?;
                Ok(Sampling::Adaptive(a))
            }),
        )
        .collect::<Result<_>>()?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("{}: cannot create the output folder", args.out_dir.display()))?;
    // Every file this run will write, before any work.
    let mut outputs = vec![("converge.csv", Format::Csv), ("converge.png", Format::Png)];
    if args.from_runs.is_none() {
        outputs.push(("converge_runs.csv", Format::Csv));
        if args.reference.is_none() {
            outputs.push(("reference.pfm", Format::Image));
        }
    }
    for (name, format) in outputs {
        output_check::check("output", &args.out_dir.join(name), format)?;
    }
    if let Some(runs) = &args.from_runs {
        let points = converge::read_runs_csv(runs)?;
        let external = match (&args.compare, &args.reference) {
            (None, _) => None,
            (Some(csv), Some(reference)) => {
                Some(external_curve(csv, &read_image(reference, "reference", None)?, args)?)
            }
            (Some(_), None) => bail!("--compare with --from-runs needs the --reference the runs were measured against"),
        };
        let title = args.title.clone().unwrap_or_else(|| "built-in".into());
        return write_outputs(args, &title, &points, external.as_ref());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0) as usize)
        .build()
        .context("cannot start worker threads")?;
    pool.install(|| converge_in_pool(args, &sweep))
}

fn converge_in_pool(args: &ConvergeArgs, sweep: &[Sampling]) -> Result<()> {
    let mut scene = super::render::load(&args.scene, false)?;
    super::render::apply_light_args(&mut scene, &args.lights)?;
    let camera = super::render::camera_and_lights(&mut scene, &args.view, args.size)?;
    let prepared =
        scene.prepare(&AccelConfig { kind: args.accel, intersector: args.intersector, ..Default::default() })?;
    let (width, height) = args.size;
    let base = super::render::with_light_settings(
        RenderSettings { width, height, max_depth: args.max_depth, ..Default::default() },
        &args.lights,
    );
    let reference = match &args.reference {
        Some(path) => read_image(path, "reference", Some((width, height)))?,
        None => {
            let n = args.reference_samples;
            diag!("rendering the {n}x{n} reference ({width}x{height}) ...");
            let (film, seconds, _) = converge::render(&prepared, camera, &base, Sampling::Uniform(n), REFERENCE_SEED);
            let path = args.out_dir.join("reference.pfm");
            write_film(&film, &path)?;
            diag!("reference: {seconds:.1} s, written to {}", path.display());
            film
        }
    };
    // Read before the sweep: a bad file fails now, not after minutes of rendering.
    let external = args.compare.as_ref().map(|csv| external_curve(csv, &reference, args)).transpose()?;
    let points = converge::sweep(
        &prepared,
        camera,
        &base,
        sweep,
        args.repeats,
        &reference,
        !args.no_flip,
        |done, total, s, run| {
            diag!(
                "[{done}/{total}] {:<8} {:<14} {:6.2} spp {:7.3} s  rmse {:.4e}  relmse {:.4e}{}",
                s.method(),
                s.label(),
                run.samples_per_pixel,
                run.seconds,
                run.error.rmse,
                run.error.rel_mse,
                run.error.flip.map(|f| format!("  flip {f:.4e}")).unwrap_or_default()
            )
        },
    )?;
    converge::write_runs_csv(&args.out_dir.join("converge_runs.csv"), &points)?;
    let title = args.title.clone().unwrap_or_else(|| prepared.scene.name.clone());
    out!(
        "{}: {} settings x {} repeats, {} + {}",
        title,
        sweep.len(),
        args.repeats,
        prepared.accel.kind().name(),
        prepared.accel.intersector().name()
    );
    write_outputs(args, &title, &points, external.as_ref())
}

/// The external renderer's curve of `--compare`: every image it lists, compared with `reference`.
fn external_curve(csv: &Path, reference: &Film, args: &ConvergeArgs) -> Result<ExternalCurve> {
    let rows = converge::read_external_csv(csv)?;
    let size = Some((reference.width, reference.height));
    let curve = ExternalCurve::from_rows(&rows, |row| {
        let image = read_image(&row.image, "--compare image", size)?;
        image_error(&image, reference, !args.no_flip).with_context(|| format!("{}", row.image.display()))
    })?;
    diag!("{}: {} setting(s), {} render(s) of {}", csv.display(), curve.points.len(), rows.len(), curve.renderer);
    Ok(curve)
}

/// Writes converge.csv and converge.png and prints the comparisons.
fn write_outputs(
    args: &ConvergeArgs,
    title: &str,
    points: &[converge::SweepPoint],
    external: Option<&ExternalCurve>,
) -> Result<()> {
    let csv = args.out_dir.join("converge.csv");
    converge::write_summary_csv(&csv, points, external)?;
    let png = args.out_dir.join("converge.png");
    converge::write_plot(&png, title, points, external)?;
    let section = |heading: String, lines: Vec<String>| {
        if !lines.is_empty() {
            out!("{heading}");
            for line in lines {
                out!("  {line}");
            }
        }
    };
    section(
        "fastest adaptive setting at most as far from the reference as each uniform one:".into(),
        converge::match_lines(points),
    );
    section(
        "at equal error (uniform time interpolated log-log between measured settings):".into(),
        converge::equal_error_lines(points),
    );
    if let Some(c) = external {
        section(
            format!("time to equal error against {} (interpolated log-log):", c.renderer),
            converge::external_lines(points, c),
        );
    }
    out!("wrote {} and {}", csv.display(), png.display());
    Ok(())
}

/// Reads a linear image (PFM or EXR), `what` naming it in errors, of the size `size` when given.
fn read_image(path: &Path, what: &str, size: Option<(u32, u32)>) -> Result<Film> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    let (w, h, pixels) = match ext.as_deref() {
        Some("pfm") => {
            let (w, h, channels, data) = read_pfm(path)?;
            let px: Vec<Color> = match channels {
                3 => data.chunks_exact(3).map(|c| Color::new(c[0], c[1], c[2])).collect(),
                _ => data.iter().map(|&v| Color::splat(v)).collect(),
            };
            (w, h, px)
        }
        Some("exr") => {
            let img = image::open(path)
                .with_context(|| format!("{}: cannot read the {what} image", path.display()))?
                .into_rgb32f();
            let (w, h) = img.dimensions();
            (w, h, img.pixels().map(|p| Color::new(p.0[0], p.0[1], p.0[2])).collect())
        }
        _ => bail!("{}: the {what} must be a linear .pfm or .exr image", path.display()),
    };
    if let Some((width, height)) = size {
        if (w, h) != (width, height) {
            bail!("{}: the {what} is {w}x{h} but the image size is {width}x{height}", path.display());
        }
    }
    let film = Film { width: w, height: h, pixels };
    let bad = film.non_finite_count();
    if bad > 0 {
        bail!("{}: {bad} {what} pixel(s) are NaN or infinite", path.display());
    }
    Ok(film)
}
