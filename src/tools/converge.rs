//! Render time against image error: sweeps of uniform N×N and adaptive sampling against a
//! high-sample reference, repeated to get a median and a spread on a noisy machine; and another
//! renderer's timed images of the same view ([`ExternalCurve`], e.g. Mitsuba 3's by
//! `tools/mitsuba/render.py --curve`) measured against the same reference, for the time to equal
//! error.

use super::metrics::{image_error, ImageError};
use super::plot::{write_loglog_png, PlotPanel, PlotPoint, PlotSeries};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::scene::PreparedScene;
use crate::tracer::{AdaptiveSettings, Film, RayCounts, RenderSettings, WhittedTracer};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One sampling setting of a sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// `n × n` stratified samples in every pixel.
    Uniform(u32),
    /// Adaptive supersampling.
    Adaptive(AdaptiveSettings),
}

impl Sampling {
    /// `uniform` or `adaptive` (the CSV's `method` column).
    pub fn method(&self) -> &'static str {
        match self {
            Sampling::Uniform(_) => "uniform",
            Sampling::Adaptive(_) => "adaptive",
        }
    }

    /// A short label: `4x4`, or `2-8 t=0.02`.
    pub fn label(&self) -> String {
        match self {
            Sampling::Uniform(n) => format!("{n}x{n}"),
            Sampling::Adaptive(a) => format!("{}-{} t={}", a.base, a.max, a.threshold),
        }
    }

    /// The render settings for this sampling on top of `base`.
    pub fn settings(&self, base: &RenderSettings) -> RenderSettings {
        match *self {
            Sampling::Uniform(n) => RenderSettings { samples: n, adaptive: None, ..*base },
            Sampling::Adaptive(a) => RenderSettings { samples: a.base, adaptive: Some(a), ..*base },
        }
    }
}

/// One render of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Run {
    /// Which repetition (its seed is `repeat + 1`).
    pub repeat: u32,
    /// Tracing time in seconds.
    pub seconds: f64,
    /// Mean camera samples per pixel.
    pub samples_per_pixel: f64,
    /// Error against the reference.
    pub error: ImageError,
    /// Rays traced.
    pub rays: RayCounts,
}

/// The repetitions of one setting.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// The setting.
    pub sampling: Sampling,
    /// Its renders.
    pub runs: Vec<Run>,
}

/// Median, smallest and largest of a sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    /// Median (mean of the two middle values for an even count).
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; all NaN for an empty sample.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Spread {
        let mut v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return Spread { median: f64::NAN, min: f64::NAN, max: f64::NAN };
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
        Spread { median, min: v[0], max: v[n - 1] }
    }
}

/// The spreads over a point's repeated renders, for the sweep's points and an external
/// renderer's alike.
pub trait Repeats {
    /// The renders.
    fn runs(&self) -> &[Run];
    /// Spread of the render times.
    fn seconds(&self) -> Spread {
        Spread::of(self.runs().iter().map(|r| r.seconds))
    }
    /// Spread of the mean samples per pixel.
    fn spp(&self) -> Spread {
        Spread::of(self.runs().iter().map(|r| r.samples_per_pixel))
    }
    /// Spread of the RMSE.
    fn rmse(&self) -> Spread {
        Spread::of(self.runs().iter().map(|r| r.error.rmse))
    }
    /// Spread of the relative MSE.
    fn rel_mse(&self) -> Spread {
        Spread::of(self.runs().iter().map(|r| r.error.rel_mse))
    }
    /// Spread of the mean FLIP error, if it was computed.
    fn flip(&self) -> Option<Spread> {
        let v: Vec<f64> = self.runs().iter().filter_map(|r| r.error.flip).collect();
        (!v.is_empty()).then(|| Spread::of(v))
    }
}

impl Repeats for SweepPoint {
    fn runs(&self) -> &[Run] {
        &self.runs
    }
}

/// Another renderer's renders of the view, each timed by that renderer and compared here with
/// the same reference as the sweep ([`ExternalCurve::from_rows`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalCurve {
    /// The renderer (the CSV's `renderer` column), e.g. `Mitsuba 3 llvm_ad_rgb`.
    pub renderer: String,
    /// One point per setting (`label`), in the order of their first row.
    pub points: Vec<ExternalPoint>,
}

/// One setting of an [`ExternalCurve`] and its repeats (their `rays` are zero: not known).
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalPoint {
    /// The setting, e.g. `64 spp`.
    pub label: String,
    /// Its renders.
    pub runs: Vec<Run>,
}

impl Repeats for ExternalPoint {
    fn runs(&self) -> &[Run] {
        &self.runs
    }
}

/// One row of an external renderer's runs file ([`read_external_csv`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalRow {
    /// Renderer name.
    pub renderer: String,
    /// Setting.
    pub label: String,
    /// Repetition.
    pub repeat: u32,
    /// Samples per pixel.
    pub samples_per_pixel: f64,
    /// Render time in seconds, as the renderer measured it.
    pub seconds: f64,
    /// The image (linear PFM or EXR), resolved against the CSV's folder.
    pub image: PathBuf,
}

/// Reads an external renderer's runs file: a header, then rows
/// `renderer,label,repeat,seed,samples_per_pixel,seconds,image` (the format
/// `tools/mitsuba/render.py --curve` writes; `image` relative to the file's folder). One renderer
/// per file.
pub fn read_external_csv(path: &Path) -> Result<Vec<ExternalRow>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, m: &str| Error::load(path, format!("line {line}: {m}"));
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut rows: Vec<ExternalRow> = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 7 {
            return Err(bad(
                i + 1,
                "expected 7 comma-separated fields: renderer,label,repeat,seed,samples_per_pixel,seconds,image",
            ));
        }
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(i + 1, &format!("'{}' is not a number", f[k])));
        let seconds = num(5)?;
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(bad(i + 1, &format!("seconds '{}' is not a time", f[5])));
        }
        let row = ExternalRow {
            renderer: f[0].to_string(),
            label: f[1].to_string(),
            repeat: f[2].parse().map_err(|_| bad(i + 1, &format!("repeat '{}' is not a count", f[2])))?,
            samples_per_pixel: num(4)?,
            seconds,
            image: folder.join(f[6]),
        };
        if let Some(first) = rows.first() {
            if first.renderer != row.renderer {
                return Err(bad(
                    i + 1,
                    &format!("renderer '{}' after '{}': one renderer per file", row.renderer, first.renderer),
                ));
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(Error::load(path, "no runs"));
    }
    Ok(rows)
}

impl ExternalCurve {
    /// The curve of `rows`, each image's error given by `error(row)` (read and compared with the
    /// reference by the caller).
    pub fn from_rows<E>(
        rows: &[ExternalRow],
        mut error: impl FnMut(&ExternalRow) -> std::result::Result<ImageError, E>,
    ) -> std::result::Result<Self, E> {
        let mut points: Vec<ExternalPoint> = Vec::new();
        for row in rows {
            let run = Run {
                repeat: row.repeat,
                seconds: row.seconds,
                samples_per_pixel: row.samples_per_pixel,
                error: error(row)?,
                rays: RayCounts::default(),
            };
            match points.iter_mut().find(|p| p.label == row.label) {
                Some(p) => p.runs.push(run),
                None => points.push(ExternalPoint { label: row.label.clone(), runs: vec![run] }),
            }
        }
        Ok(ExternalCurve { renderer: rows.first().map(|r| r.renderer.clone()).unwrap_or_default(), points })
    }

    fn time_error(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.rmse().median, p.seconds().median)).collect()
    }
}

/// Renders `sampling` once with seed `seed`: the film, the tracing time and the ray counts.
pub fn render(
    scene: &PreparedScene,
    camera: Camera,
    base: &RenderSettings,
    sampling: Sampling,
    seed: u64,
) -> (Film, f64, RayCounts) {
    let settings = RenderSettings { seed, ..sampling.settings(base) };
    let tracer = WhittedTracer::new(scene, camera, settings);
    let start = Instant::now();
    let (film, rays) = tracer.compute_image(None);
    (film, start.elapsed().as_secs_f64(), rays)
}

/// The seed of the reference render, far from the sweep's `1..=repeats`.
pub const REFERENCE_SEED: u64 = 0x5EED_0000_0F0F_F00D;

/// Runs the sweep: `repeats` rounds, each rendering every setting once (interleaved, so that slow
/// drifts of a shared machine affect all settings alike), each render compared with `reference`.
/// `progress(done, total, sampling, run)` is called after each render.
#[allow(clippy::too_many_arguments)] // one call site (the command); a struct would only rename them
pub fn sweep(
    scene: &PreparedScene,
    camera: Camera,
    base: &RenderSettings,
    settings: &[Sampling],
    repeats: u32,
    reference: &Film,
    with_flip: bool,
    mut progress: impl FnMut(usize, usize, &Sampling, &Run),
) -> Result<Vec<SweepPoint>> {
    let mut points: Vec<SweepPoint> = settings.iter().map(|&s| SweepPoint { sampling: s, runs: Vec::new() }).collect();
    let total = settings.len() * repeats as usize;
    let mut done = 0;
    for repeat in 0..repeats {
        for p in points.iter_mut() {
            let (film, seconds, rays) = render(scene, camera, base, p.sampling, repeat as u64 + 1);
            let error = image_error(&film, reference, with_flip).map_err(|e| Error::Scene(format!("converge: {e}")))?;
            let pixels = (film.width as f64 * film.height as f64).max(1.0);
            let run = Run { repeat, seconds, samples_per_pixel: rays.camera as f64 / pixels, error, rays };
            p.runs.push(run);
            done += 1;
            progress(done, total, &p.sampling, &run);
        }
    }
    Ok(points)
}

/// Writes one row per setting (medians and spreads) to `path`. Columns:
/// `method,label,base,max,threshold,repeats,samples_per_pixel,seconds,seconds_min,seconds_max,
/// rmse,rmse_min,rmse_max,rel_mse,rel_mse_min,rel_mse_max[,flip,flip_min,flip_max]`
/// (`base` is N for uniform N×N; FLIP columns only when FLIP was computed).
/// An [`ExternalCurve`]'s settings follow as `external` rows, labelled `renderer: label`, with
/// `base`, `max` and `threshold` empty.
pub fn write_summary_csv(path: &Path, points: &[SweepPoint], external: Option<&ExternalCurve>) -> Result<()> {
    let with_flip = points.iter().any(|p| p.flip().is_some());
    let mut out = String::from(
        "method,label,base,max,threshold,repeats,samples_per_pixel,seconds,seconds_min,seconds_max,\
         rmse,rmse_min,rmse_max,rel_mse,rel_mse_min,rel_mse_max",
    );
    if with_flip {
        out.push_str(",flip,flip_min,flip_max");
    }
    out.push('\n');
    for p in points {
        let (base, max, threshold) = match p.sampling {
            Sampling::Uniform(n) => (n, n, String::new()),
            Sampling::Adaptive(a) => (a.base, a.max, format!("{}", a.threshold)),
        };
        let (t, e, r) = (p.seconds(), p.rmse(), p.rel_mse());
        out.push_str(&format!(
            "{},{},{base},{max},{threshold},{},{:.3},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            p.sampling.method(),
            p.sampling.label(),
            p.runs.len(),
            p.spp().median,
            t.median,
            t.min,
            t.max,
            e.median,
            e.min,
            e.max,
            r.median,
            r.min,
            r.max
        ));
        if with_flip {
            match p.flip() {
                Some(f) => out.push_str(&format!(",{:.6e},{:.6e},{:.6e}", f.median, f.min, f.max)),
                None => out.push_str(",,,"),
            }
        }
        out.push('\n');
    }
    for p in external.map_or(&[][..], |c| &c.points) {
        let (t, e, r) = (p.seconds(), p.rmse(), p.rel_mse());
        out.push_str(&format!(
            "external,{}: {},,,,{},{:.3},{:.6},{:.6},{:.6},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}",
            external.map_or("", |c| &c.renderer),
            p.label,
            p.runs.len(),
            p.spp().median,
            t.median,
            t.min,
            t.max,
            e.median,
            e.min,
            e.max,
            r.median,
            r.min,
            r.max
        ));
        if with_flip {
            match p.flip() {
                Some(f) => out.push_str(&format!(",{:.6e},{:.6e},{:.6e}", f.median, f.min, f.max)),
                None => out.push_str(",,,"),
            }
        }
        out.push('\n');
    }
    crate::output::write_atomically(path, |w| w.write_all(out.as_bytes()).map_err(|e| Error::io(path, e)))
}

/// Writes every render (one row per run) to `path`: `method,label,repeat,seed,samples_per_pixel,
/// seconds,rmse,rel_mse,flip,camera_rays,total_rays`.
pub fn write_runs_csv(path: &Path, points: &[SweepPoint]) -> Result<()> {
    let write = |w: &mut std::io::BufWriter<std::fs::File>| -> std::io::Result<()> {
        writeln!(w, "method,label,repeat,seed,samples_per_pixel,seconds,rmse,rel_mse,flip,camera_rays,total_rays")?;
        for p in points {
            for r in &p.runs {
                let flip = r.error.flip.map(|f| format!("{f:.6e}")).unwrap_or_default();
                writeln!(
                    w,
                    "{},{},{},{},{:.3},{:.6},{:.6e},{:.6e},{flip},{},{}",
                    p.sampling.method(),
                    p.sampling.label(),
                    r.repeat,
                    r.repeat + 1,
                    r.samples_per_pixel,
                    r.seconds,
                    r.error.rmse,
                    r.error.rel_mse,
                    r.rays.camera,
                    r.rays.total()
                )?;
            }
        }
        w.flush()
    };
    crate::output::write_atomically(path, |w| write(w).map_err(|e| Error::io(path, e)))
}

/// Reads a file written by [`write_runs_csv`] back into sweep points (to redraw the plot and
/// the summary without rendering again). Ray counts other than `camera` are not stored there.
pub fn read_runs_csv(path: &Path) -> Result<Vec<SweepPoint>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, m: &str| Error::load(path, format!("line {line}: {m}"));
    let mut points: Vec<SweepPoint> = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1).filter(|(_, l)| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 11 {
            return Err(bad(i + 1, "expected 11 comma-separated fields"));
        }
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(i + 1, &format!("'{}' is not a number", f[k])));
        let sampling = match f[0] {
            "uniform" => {
                let n = f[1].split('x').next().and_then(|n| n.parse().ok()).ok_or_else(|| bad(i + 1, "bad label"))?;
                Sampling::Uniform(n)
            }
            "adaptive" => {
                let parse = || -> Option<AdaptiveSettings> {
                    let (levels, t) = f[1].split_once(" t=")?;
                    let (b, m) = levels.split_once('-')?;
                    Some(AdaptiveSettings { base: b.parse().ok()?, max: m.parse().ok()?, threshold: t.parse().ok()? })
                };
                Sampling::Adaptive(parse().ok_or_else(|| bad(i + 1, "bad adaptive label"))?)
            }
            m => return Err(bad(i + 1, &format!("unknown method '{m}'"))),
        };
        let flip = if f[8].is_empty() { None } else { Some(num(8)?) };
        let run = Run {
            repeat: num(2)? as u32,
            seconds: num(5)?,
            samples_per_pixel: num(4)?,
            error: ImageError { rmse: num(6)?, rel_mse: num(7)?, flip },
            rays: RayCounts { camera: num(9)? as u64, ..Default::default() },
        };
        match points.iter_mut().find(|p| p.sampling == sampling) {
            Some(p) => p.runs.push(run),
            None => points.push(SweepPoint { sampling, runs: vec![run] }),
        }
    }
    Ok(points)
}

/// For each uniform setting above 1×1: the fastest adaptive setting whose median RMSE is at most
/// the uniform one's, as `(uniform, adaptive, time ratio adaptive/uniform)` on median times.
pub fn adaptive_matches(points: &[SweepPoint]) -> Vec<(&SweepPoint, &SweepPoint, f64)> {
    let uniform = points.iter().filter(|p| matches!(p.sampling, Sampling::Uniform(n) if n > 1));
    uniform
        .filter_map(|u| {
            points
                .iter()
                .filter(|a| matches!(a.sampling, Sampling::Adaptive(_)) && a.rmse().median <= u.rmse().median)
                .min_by(|a, b| a.seconds().median.total_cmp(&b.seconds().median))
                .map(|a| (u, a, a.seconds().median / u.seconds().median))
        })
        .collect()
}

/// Human-readable lines stating, for each uniform setting, how fast adaptive sampling reaches
/// its error (used as the plot's caption and printed by the command).
pub fn match_lines(points: &[SweepPoint]) -> Vec<String> {
    adaptive_matches(points)
        .into_iter()
        .map(|(u, a, ratio)| {
            format!(
                "uniform {} (rmse {:.3e}, {:.2} s) <- adaptive {} (rmse {:.3e}, {:.2} s, {:.1} spp): {:.2}x the time",
                u.sampling.label(),
                u.rmse().median,
                u.seconds().median,
                a.sampling.label(),
                a.rmse().median,
                a.seconds().median,
                a.spp().median,
                ratio
            )
        })
        .collect()
}

/// The median time uniform sampling would need for a median RMSE of `rmse`: log-log
/// interpolation between the two measured uniform settings whose errors bracket it (`None`
/// outside the measured range: no extrapolation).
pub fn uniform_time_at(points: &[SweepPoint], rmse: f64) -> Option<f64> {
    let u: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| matches!(p.sampling, Sampling::Uniform(_)))
        .map(|p| (p.rmse().median, p.seconds().median))
        .collect();
    time_at(u, rmse)
}

/// The time at error `rmse` on a curve of `(rmse, seconds)` points: log-log interpolation
/// between the two points whose errors bracket it, in order of falling error; `None` outside.
fn time_at(mut u: Vec<(f64, f64)>, rmse: f64) -> Option<f64> {
    u.retain(|(e, t)| *e > 0.0 && *t > 0.0);
    u.sort_by(|a, b| b.0.total_cmp(&a.0));
    u.windows(2).find(|w| w[0].0 >= rmse && rmse >= w[1].0).map(|w| {
        let ((e0, t0), (e1, t1)) = (w[0], w[1]);
        if e0 == e1 {
            return t0.min(t1);
        }
        let f = (rmse.ln() - e0.ln()) / (e1.ln() - e0.ln());
        (t0.ln() + f * (t1.ln() - t0.ln())).exp()
    })
}

/// For each adaptive setting within the uniform settings' error range: its median time over the
/// (interpolated) time uniform sampling needs for the same median RMSE.
pub fn equal_error_lines(points: &[SweepPoint]) -> Vec<String> {
    points
        .iter()
        .filter(|p| matches!(p.sampling, Sampling::Adaptive(_)))
        .filter_map(|a| {
            let (e, t) = (a.rmse().median, a.seconds().median);
            uniform_time_at(points, e).map(|tu| {
                format!(
                    "adaptive {}: rmse {e:.3e} in {t:.2} s ({:.1} spp); uniform, interpolated: {tu:.2} s -> {:.2}x the time",
                    a.sampling.label(),
                    a.spp().median,
                    t / tu
                )
            })
        })
        .collect()
}

/// Time to equal error against an external renderer: for each of prtracer's uniform settings,
/// the external renderer's time for the same median RMSE (interpolated log-log between its
/// settings) and the ratio prtracer / external; then for each external setting, prtracer's
/// uniform time for its RMSE and the same ratio. Settings outside the other curve's error range
/// are left out (no extrapolation).
pub fn external_lines(points: &[SweepPoint], curve: &ExternalCurve) -> Vec<String> {
    let mut out = Vec::new();
    for u in points.iter().filter(|p| matches!(p.sampling, Sampling::Uniform(_))) {
        let (e, t) = (u.rmse().median, u.seconds().median);
        if let Some(tx) = time_at(curve.time_error(), e) {
            out.push(format!(
                "prtracer {}: rmse {e:.3e} in {t:.3} s; {}, interpolated: {tx:.3} s -> prtracer {:.2}x its time",
                u.sampling.label(),
                curve.renderer,
                t / tx
            ));
        }
    }
    for x in &curve.points {
        let (e, t) = (x.rmse().median, x.seconds().median);
        if let Some(tu) = uniform_time_at(points, e) {
            out.push(format!(
                "{} {}: rmse {e:.3e} in {t:.3} s; prtracer uniform, interpolated: {tu:.3} s -> prtracer {:.2}x its time",
                curve.renderer,
                x.label,
                tu / t
            ));
        }
    }
    out
}

/// Draws the time-versus-error plot (RMSE, relative MSE and, when computed, FLIP; log-log,
/// median with min–max bars on both axes) to `path`: uniform N×N as one curve (labels N),
/// adaptive sampling as one curve per threshold (labels: the maximum M of M×M).
/// An [`ExternalCurve`] is drawn as one more curve (labels: samples per pixel), and the time to
/// equal error against it ([`external_lines`]) goes into the caption.
pub fn write_plot(path: &Path, title: &str, points: &[SweepPoint], external: Option<&ExternalCurve>) -> Result<()> {
    let mut thresholds: Vec<f32> = points
        .iter()
        .filter_map(|p| match p.sampling {
            Sampling::Adaptive(a) => Some(a.threshold),
            Sampling::Uniform(_) => None,
        })
        .collect();
    thresholds.sort_by(|a, b| b.total_cmp(a));
    thresholds.dedup();
    const REDS: [(u8, u8, u8); 4] = [(214, 39, 40), (255, 127, 14), (148, 103, 189), (140, 86, 75)];
    // A metric of a setting's runs.
    type Metric = fn(&[Run]) -> Option<Spread>;
    let rmse: Metric = |runs| Some(Spread::of(runs.iter().map(|r| r.error.rmse)));
    let rel_mse: Metric = |runs| Some(Spread::of(runs.iter().map(|r| r.error.rel_mse)));
    let flip: Metric = |runs| {
        let v: Vec<f64> = runs.iter().filter_map(|r| r.error.flip).collect();
        (!v.is_empty()).then(|| Spread::of(v))
    };
    let series = |metric: Metric| -> Vec<PlotSeries> {
        let to_point = |p: &SweepPoint, label: String| {
            let (t, e) = (p.seconds(), metric(&p.runs)?);
            Some(PlotPoint { x: t.median, x_lo: t.min, x_hi: t.max, y: e.median, y_lo: e.min, y_hi: e.max, label })
        };
        let mut out = vec![PlotSeries {
            name: if external.is_some() { "prtracer uniform NxN (N)" } else { "uniform NxN (N)" }.into(),
            color: (31, 119, 180),
            points: points
                .iter()
                .filter_map(|p| match p.sampling {
                    Sampling::Uniform(n) => to_point(p, format!("{n}")),
                    Sampling::Adaptive(_) => None,
                })
                .collect(),
        }];
        for (k, &th) in thresholds.iter().enumerate() {
            let mut pts: Vec<(u32, PlotPoint)> = points
                .iter()
                .filter_map(|p| match p.sampling {
                    Sampling::Adaptive(a) if a.threshold == th => to_point(p, format!("{}", a.max)).map(|q| (a.max, q)),
                    _ => None,
                })
                .collect();
            pts.sort_by_key(|(m, _)| *m);
            out.push(PlotSeries {
                name: format!("adaptive t={th} (max M)"),
                color: REDS[k % REDS.len()],
                points: pts.into_iter().map(|(_, q)| q).collect(),
            });
        }
        if let Some(c) = external {
            out.push(PlotSeries {
                name: format!("{} (spp)", c.renderer),
                color: (44, 160, 44),
                points: c
                    .points
                    .iter()
                    .filter_map(|p| {
                        let (t, e) = (p.seconds(), metric(&p.runs)?);
                        let label = format!("{}", p.spp().median);
                        Some(PlotPoint {
                            x: t.median,
                            x_lo: t.min,
                            x_hi: t.max,
                            y: e.median,
                            y_lo: e.min,
                            y_hi: e.max,
                            label,
                        })
                    })
                    .collect(),
            });
        }
        out
    };
    let mut panels = vec![
        PlotPanel {
            title: format!("{title}: RMSE"),
            x_label: "render time (s)".into(),
            y_label: "RMSE".into(),
            series: series(rmse),
        },
        PlotPanel {
            title: "relative MSE".into(),
            x_label: "render time (s)".into(),
            y_label: "relMSE".into(),
            series: series(rel_mse),
        },
    ];
    if points.iter().any(|p| p.flip().is_some()) {
        panels.push(PlotPanel {
            title: "mean FLIP (8-bit sRGB)".into(),
            x_label: "render time (s)".into(),
            y_label: "FLIP".into(),
            series: series(flip),
        });
    }
    let mut caption = vec![if thresholds.is_empty() {
        "median of the repeats, bars: min..max.".to_string()
    } else {
        "median of the repeats, bars: min..max. Adaptive B-M: BxB everywhere, up to MxM where needed.".to_string()
    }];
    let mut section = |heading: String, lines: Vec<String>| {
        if !lines.is_empty() {
            caption.push(heading);
            caption.extend(lines.into_iter().map(|l| format!("  {l}")));
        }
    };
    section(
        "At equal error (uniform time interpolated log-log between its measured settings):".into(),
        equal_error_lines(points),
    );
    section(
        "Fastest adaptive setting at most as far from the reference as a measured uniform one:".into(),
        match_lines(points),
    );
    if let Some(c) = external {
        section(
            format!("Time to equal error against {} (interpolated log-log):", c.renderer),
            external_lines(points, c),
        );
    }
    write_loglog_png(path, &panels, (520, 420), &caption)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_of_odd_and_even_samples() {
        let s = Spread::of([3.0, 1.0, 2.0]);
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        assert_eq!(Spread::of([4.0, 1.0, 2.0, 3.0]).median, 2.5);
        assert!(Spread::of(std::iter::empty()).median.is_nan());
    }

    fn point(sampling: Sampling, seconds: f64, rmse: f64) -> SweepPoint {
        let error = ImageError { rmse, rel_mse: rmse, flip: None };
        let run = Run { repeat: 0, seconds, samples_per_pixel: 1.0, error, rays: RayCounts::default() };
        SweepPoint { sampling, runs: vec![run] }
    }

    #[test]
    fn matches_pick_the_fastest_adaptive_setting_at_least_as_accurate() {
        let a = |t: f32| Sampling::Adaptive(AdaptiveSettings { base: 2, max: 8, threshold: t });
        let pts = vec![
            point(Sampling::Uniform(1), 1.0, 0.1),
            point(Sampling::Uniform(8), 10.0, 0.01),
            point(a(0.1), 2.0, 0.02),
            point(a(0.02), 4.0, 0.009),
            point(a(0.01), 6.0, 0.008),
        ];
        let m = adaptive_matches(&pts);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].1.sampling, a(0.02));
        assert!((m[0].2 - 0.4).abs() < 1e-12);
        // Interpolation between 1x1 (0.1, 1 s) and 8x8 (0.01, 10 s): log-log linear, so the
        // geometric middle 0.0316 of the errors takes the geometric middle 3.16 s.
        let t = uniform_time_at(&pts, 0.1f64.sqrt() * 0.1).unwrap();
        assert!((t - 10f64.sqrt()).abs() < 1e-9, "{t}");
        assert_eq!(uniform_time_at(&pts, 0.001), None);
        assert!((uniform_time_at(&pts, 0.01).unwrap() - 10.0).abs() < 1e-9);
    }

    #[test]
    fn runs_round_trip_through_the_csv() {
        let a = Sampling::Adaptive(AdaptiveSettings { base: 2, max: 8, threshold: 0.03 });
        let pts = vec![point(Sampling::Uniform(4), 1.5, 0.01), point(a, 0.5, 0.02)];
        let path = std::env::temp_dir().join(format!("prtracer-runs-{}.csv", std::process::id()));
        write_runs_csv(&path, &pts).unwrap();
        let back = read_runs_csv(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].sampling, a);
        assert_eq!(back[0].runs[0].seconds, 1.5);
        assert_eq!(back[1].runs[0].error.rmse, 0.02);
    }

    #[test]
    fn external_runs_are_read_grouped_and_compared_at_equal_error() {
        let dir = std::env::temp_dir().join(format!("prtracer-external-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("runs.csv");
        std::fs::write(
            &csv,
            "renderer,label,repeat,seed,samples_per_pixel,seconds,image\n\
             Other,4 spp,0,1000,4,0.5,a.pfm\n\
             Other,16 spp,0,1000,16,2.0,b.pfm\n\
             Other,4 spp,1,1001,4,0.7,c.pfm\n",
        )
        .unwrap();
        let rows = read_external_csv(&csv).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[2].image, dir.join("c.pfm"));
        assert_eq!((rows[1].samples_per_pixel, rows[1].seconds, rows[2].repeat), (16.0, 2.0, 1));
        // The errors: 0.04 for the 4-spp images, 0.01 for the 16-spp one.
        let curve = ExternalCurve::from_rows(&rows, |r| {
            let rmse = if r.label == "4 spp" { 0.04 } else { 0.01 };
            Ok::<_, Error>(ImageError { rmse, rel_mse: rmse, flip: None })
        })
        .unwrap();
        assert_eq!(curve.renderer, "Other");
        assert_eq!(curve.points.len(), 2);
        assert_eq!(curve.points[0].runs.len(), 2);
        assert_eq!(curve.points[0].seconds().median, 0.6);
        // prtracer: 1x1 rmse 0.08 in 0.1 s, 4x4 rmse 0.02 in 0.4 s. Its 4x4 error 0.02 lies halfway
        // (log) between the other's 0.04 (0.6 s) and 0.01 (2 s): √(0.6·2) s, and 0.4 s over it.
        // The other's 0.04 lies halfway between prtracer's 0.08 (0.1 s) and 0.02 (0.4 s): 0.2 s,
        // prtracer 0.2/0.6 of its time; its 0.01 is beyond prtracer's range: left out.
        let pts = vec![point(Sampling::Uniform(1), 0.1, 0.08), point(Sampling::Uniform(4), 0.4, 0.02)];
        let lines = external_lines(&pts, &curve);
        assert_eq!(lines.len(), 2, "{lines:?}");
        let t = (0.6f64 * 2.0).sqrt();
        assert!(lines[0].contains(&format!("interpolated: {t:.3} s -> prtracer {:.2}x", 0.4 / t)), "{}", lines[0]);
        assert!(lines[1].starts_with("Other 4 spp: rmse 4.000e-2 in 0.600 s"), "{}", lines[1]);
        assert!(lines[1].contains(&format!("interpolated: 0.200 s -> prtracer {:.2}x", 0.2 / 0.6)), "{}", lines[1]);
        // One renderer per file; seven fields per row.
        std::fs::write(&csv, "h\nA,1 spp,0,0,1,0.1,a.pfm\nB,1 spp,0,0,1,0.1,b.pfm\n").unwrap();
        let e = read_external_csv(&csv).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("one renderer per file"), "{e}");
        std::fs::write(&csv, "h\nA,1 spp,0,0,1,0.1\n").unwrap();
        let e = read_external_csv(&csv).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("7 comma-separated fields"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
