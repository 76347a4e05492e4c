//! Render time against image error: sweeps of uniform N×N and adaptive sampling against a
//! high-sample reference, repeated to get a median and a spread on a noisy machine.

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::metrics::{image_error, ImageError};
use crate::plot::{write_loglog_png, PlotPanel, PlotPoint, PlotSeries};
use crate::scene::PreparedScene;
use crate::tracer::{AdaptiveSettings, Film, RayCounts, RenderSettings, WhittedTracer};
use std::io::Write;
use std::path::Path;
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

impl SweepPoint {
    /// Spread of the render times.
    pub fn seconds(&self) -> Spread {
        Spread::of(self.runs.iter().map(|r| r.seconds))
    }
    /// Spread of the mean samples per pixel.
    pub fn spp(&self) -> Spread {
        Spread::of(self.runs.iter().map(|r| r.samples_per_pixel))
    }
    /// Spread of the RMSE.
    pub fn rmse(&self) -> Spread {
        Spread::of(self.runs.iter().map(|r| r.error.rmse))
    }
    /// Spread of the relative MSE.
    pub fn rel_mse(&self) -> Spread {
        Spread::of(self.runs.iter().map(|r| r.error.rel_mse))
    }
    /// Spread of the mean FLIP error, if it was computed.
    pub fn flip(&self) -> Option<Spread> {
        let v: Vec<f64> = self.runs.iter().filter_map(|r| r.error.flip).collect();
        (!v.is_empty()).then(|| Spread::of(v))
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
pub fn write_summary_csv(path: &Path, points: &[SweepPoint]) -> Result<()> {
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
    std::fs::write(path, out).map_err(|e| Error::io(path, e))
}

/// Writes every render (one row per run) to `path`: `method,label,repeat,seed,samples_per_pixel,
/// seconds,rmse,rel_mse,flip,camera_rays,total_rays`.
pub fn write_runs_csv(path: &Path, points: &[SweepPoint]) -> Result<()> {
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    let mut write = || -> std::io::Result<()> {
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
    write().map_err(|e| Error::io(path, e))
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

/// Draws the time-versus-error plot (RMSE, relative MSE and, when computed, FLIP; log-log,
/// median with min–max bars on both axes) to `path`.
pub fn write_plot(path: &Path, title: &str, points: &[SweepPoint]) -> Result<()> {
    let series = |metric: &dyn Fn(&SweepPoint) -> Option<Spread>| -> Vec<PlotSeries> {
        [("uniform NxN", "uniform", (31, 119, 180)), ("adaptive", "adaptive", (214, 39, 40))]
            .into_iter()
            .map(|(name, method, color)| PlotSeries {
                name: name.to_string(),
                color,
                points: points
                    .iter()
                    .filter(|p| p.sampling.method() == method)
                    .filter_map(|p| {
                        let (t, e) = (p.seconds(), metric(p)?);
                        let label = match p.sampling {
                            Sampling::Uniform(n) => format!("{n}"),
                            Sampling::Adaptive(a) => format!("{}", a.threshold),
                        };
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
            })
            .collect()
    };
    let mut panels = vec![
        PlotPanel {
            title: format!("{title}: RMSE"),
            x_label: "render time (s)".into(),
            y_label: "RMSE".into(),
            series: series(&|p| Some(p.rmse())),
        },
        PlotPanel {
            title: "relative MSE".into(),
            x_label: "render time (s)".into(),
            y_label: "relMSE".into(),
            series: series(&|p| Some(p.rel_mse())),
        },
    ];
    if points.iter().any(|p| p.flip().is_some()) {
        panels.push(PlotPanel {
            title: "mean FLIP (8-bit sRGB)".into(),
            x_label: "render time (s)".into(),
            y_label: "FLIP".into(),
            series: series(&|p| p.flip()),
        });
    }
    let mut caption =
        vec!["median of the repeats, bars: min..max; labels: N of NxN (blue), contrast threshold (red)".to_string()];
    caption.extend(match_lines(points));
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
    }
}
