//! Adaptive supersampling: a coarse stratified pass over every pixel, then level-by-level
//! stratified refinement of only the pixels where the image has detail.
//!
//! After Mitchell 1987, "Generating Antialiased Images at Low Sampling Densities" (SIGGRAPH '87):
//! sample every pixel sparsely, find where the samples disagree (a contrast test), and spend the
//! dense samples there. In a Whitted image the only source of variance inside a pixel is an edge
//! (silhouettes, shadow boundaries, texture and checker edges, and their reflections and
//! refractions): flat regions are exact with one sample, so refinement concentrates on the pixels
//! along edges.
//!
//! **Levels.** Grids go `base → 2·base → 4·base … → max` (a level whose doubling would not divide
//! `max` jumps to `max`). Each level *completes* the previous pattern instead of discarding it:
//! every stratum of the finer grid that holds no sample yet gets one jittered sample, so after each
//! level the pixel holds exactly one sample per stratum of that level's grid — a true `n × n`
//! stratified pattern at the cost of only the new samples (see [`PixelPattern`]).
//!
//! **Which pixels.** After the coarse pass a pixel is refined when (a) its own samples differ by
//! more than the threshold, or (b) its coarse mean differs by more than the threshold from that of
//! one of its 8 neighbours — an edge that fell between the coarse samples usually shows as a step
//! between neighbours. A refined pixel goes on to the next level only while its samples still
//! differ by more than the threshold, so the band of neighbours that (b) flags beside an edge costs
//! one level, and only the pixels the edge crosses go to `max`. Contrast is measured on what the
//! display shows: the largest channel difference after clamping to [0, 1] and sRGB encoding, so a
//! threshold of 0.02 means about 5 of 255 display levels.
//!
//! **Determinism.** Every pixel's samples come from its own random stream (the same stream
//! continues from the coarse pass into the refinement), and the decision to refine reads only
//! coarse-pass results, which are complete before refinement starts, and the pixel's own samples.
//! The image does not depend on the thread count.

use super::film::Film;
use super::sampler::PixelRng;
use super::stats::RayCounts;
use super::whitted::WhittedTracer;
use crate::color::Color;
use crate::material::linear_to_srgb;
use rayon::prelude::*;

/// Settings of the adaptive sampler.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// `base × base` coarse samples in every pixel (≥ 1).
    pub base: u32,
    /// `max × max` samples at most; a multiple of `base`, at most [`MAX_N`].
    pub max: u32,
    /// Display-space contrast (0..1) above which a pixel is refined further.
    pub threshold: f32,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        AdaptiveSettings { base: 2, max: 8, threshold: 0.02 }
    }
}

/// Largest `max` supported (the occupancy bitset of [`PixelPattern`] holds `MAX_N²` fine cells).
pub const MAX_N: u32 = 64;

impl AdaptiveSettings {
    /// Checks the settings; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if self.base == 0 || self.max < self.base || self.max % self.base != 0 || self.max > MAX_N {
            return Err(format!(
                "adaptive sampling: the maximum {m}×{m} must be a multiple of the base {b}×{b} \
                 (base ≥ 1, maximum ≤ {MAX_N})",
                m = self.max,
                b = self.base
            ));
        }
        if self.threshold.is_nan() || self.threshold < 0.0 {
            return Err(format!("adaptive sampling: threshold {} must be ≥ 0", self.threshold));
        }
        Ok(())
    }

    /// The grid after `n × n`: `2n × 2n` when that divides `max`, else `max`; `None` at `max`.
    pub fn next_level(&self, n: u32) -> Option<u32> {
        (n < self.max).then(|| if self.max % (2 * n) == 0 { 2 * n } else { self.max })
    }
}

/// The sample pattern of one pixel, level by level.
///
/// Every sample is placed in a cell of the finest (`max × max`) grid: a sample for a stratum of a
/// level-`n` grid picks one of the stratum's `(max/n)²` fine cells uniformly and a uniform point
/// in that cell, so it is uniform in its stratum — and which stratum of any level holds it is an
/// exact integer division, with no rounding at cell boundaries. Conditioned on lying in a given
/// finer stratum, an old sample is uniform there too, so completing the empty strata gives
/// exactly a jittered stratified pattern.
pub struct PixelPattern {
    max: u32,
    n: u32,
    jitter: bool,
    rng: PixelRng,
    /// Occupied fine cells, row-major, one bit each.
    occupied: [u64; (MAX_N * MAX_N / 64) as usize],
}

impl PixelPattern {
    /// The pattern of a pixel whose random stream is `rng`, before any level is drawn.
    pub fn new(a: &AdaptiveSettings, jitter: bool, rng: PixelRng) -> Self {
        PixelPattern { max: a.max, n: 0, jitter, rng, occupied: [0; (MAX_N * MAX_N / 64) as usize] }
    }

    #[inline]
    fn is_set(&self, i: u32, j: u32) -> bool {
        let b = (j * self.max + i) as usize;
        self.occupied[b / 64] >> (b % 64) & 1 == 1
    }

    /// Draws level `n` (finer than the last, dividing `max`): calls `f(sx, sy)` for one new sample
    /// in each `n × n` stratum that holds none yet, in row-major order.
    pub fn draw_level(&mut self, n: u32, mut f: impl FnMut(f32, f32)) {
        debug_assert!(n > self.n && self.max % n == 0);
        let k = self.max / n;
        let inv = 1.0 / self.max as f32;
        for cj in 0..n {
            for ci in 0..n {
                if self.n > 0 && (cj * k..cj * k + k).any(|j| (ci * k..ci * k + k).any(|i| self.is_set(i, j))) {
                    continue;
                }
                let (fi, fj, jx, jy) = if self.jitter {
                    let (a, b) = (self.rng.next_f32() * k as f32, self.rng.next_f32() * k as f32);
                    // a < k for every next_f32 < 1 and k ≤ 64; min() keeps that whatever the rounding.
                    let (fi, fj) = ((a as u32).min(k - 1), (b as u32).min(k - 1));
                    (fi, fj, a - fi as f32, b - fj as f32)
                } else {
                    (k / 2, k / 2, 0.5, 0.5)
                };
                let (i, j) = (ci * k + fi, cj * k + fj);
                let bit = (j * self.max + i) as usize;
                self.occupied[bit / 64] |= 1 << (bit % 64);
                f(cell_point(i, jx, inv), cell_point(j, jy, inv));
            }
        }
        self.n = n;
    }
}

/// `(cell + jitter) / n`, kept below 1.
#[inline(always)]
fn cell_point(cell: u32, jitter: f32, inv: f32) -> f32 {
    ((cell as f32 + jitter) * inv).min(1.0 - f32::EPSILON / 2.0)
}

/// What the display shows of a colour (clamped, sRGB-encoded), for the contrast test.
#[inline]
fn display(c: Color) -> [f32; 3] {
    c.to_array().map(|v| if v.is_finite() { linear_to_srgb(v.clamp(0.0, 1.0)) } else { 0.0 })
}

/// Running display-space range of a pixel's samples.
#[derive(Clone, Copy)]
struct Range {
    lo: [f32; 3],
    hi: [f32; 3],
}

impl Range {
    const EMPTY: Range = Range { lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3] };
    #[inline]
    fn add(&mut self, d: [f32; 3]) {
        for ((lo, hi), v) in self.lo.iter_mut().zip(self.hi.iter_mut()).zip(d) {
            *lo = lo.min(v);
            *hi = hi.max(v);
        }
    }
    #[inline]
    fn exceeds(&self, t: f32) -> bool {
        (0..3).any(|k| self.hi[k] - self.lo[k] > t)
    }
}

#[inline]
fn contrast(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (a[0] - b[0]).abs().max((a[1] - b[1]).abs()).max((a[2] - b[2]).abs())
}

/// Coarse-pass result of one pixel.
#[derive(Clone, Copy)]
struct Coarse {
    sum: Color,
    mean_display: [f32; 3],
    range: Range,
}

impl<'s> WhittedTracer<'s> {
    /// Renders with adaptive supersampling (see the module docs). The returned counts have
    /// `camera` = all samples, so `camera / pixels` is the mean sample count per pixel.
    pub fn compute_image_adaptive(
        &self,
        a: &AdaptiveSettings,
        on_row: Option<&(dyn Fn() + Sync)>,
    ) -> (Film, RayCounts) {
        let s = *self.settings();
        let (w, h) = (s.width, s.height);
        let nb = (a.base * a.base) as f32;
        // Pass 1: the coarse level everywhere.
        let rows: Vec<(Vec<Coarse>, RayCounts)> = (0..h)
            .into_par_iter()
            .map(|y| {
                let mut counts = RayCounts::default();
                let row = (0..w)
                    .map(|x| {
                        let mut pattern = PixelPattern::new(a, s.jitter, PixelRng::new(s.seed, x, y));
                        let (mut sum, mut range) = (Color::BLACK, Range::EMPTY);
                        pattern.draw_level(a.base, |sx, sy| {
                            let c = self.trace_sample(x, y, sx, sy, &mut counts);
                            sum += c;
                            range.add(display(c));
                        });
                        Coarse { sum, mean_display: display(sum / nb), range }
                    })
                    .collect();
                (row, counts)
            })
            .collect();
        let mut counts = RayCounts::default();
        let mut coarse = Vec::with_capacity((w * h) as usize);
        for (row, c) in rows {
            coarse.extend(row);
            counts += c;
        }
        let flagged = |x: u32, y: u32| -> bool {
            let c = &coarse[(y * w + x) as usize];
            if c.range.exceeds(a.threshold) {
                return true;
            }
            let (x0, x1, y0, y1) = (x.saturating_sub(1), (x + 1).min(w - 1), y.saturating_sub(1), (y + 1).min(h - 1));
            (y0..=y1).any(|ny| {
                (x0..=x1)
                    .any(|nx| contrast(&c.mean_display, &coarse[(ny * w + nx) as usize].mean_display) > a.threshold)
            })
        };
        // Pass 2: refine flagged pixels level by level while their samples disagree.
        let rows: Vec<(Vec<Color>, RayCounts)> = (0..h)
            .into_par_iter()
            .map(|y| {
                let mut counts = RayCounts::default();
                let row = (0..w)
                    .map(|x| {
                        let c = &coarse[(y * w + x) as usize];
                        let Some(mut n) = a.next_level(a.base).filter(|_| flagged(x, y)) else {
                            return c.sum / nb;
                        };
                        // Replay the coarse level (no tracing) to restore the stream and occupancy.
                        let mut pattern = PixelPattern::new(a, s.jitter, PixelRng::new(s.seed, x, y));
                        pattern.draw_level(a.base, |_, _| {});
                        let (mut sum, mut range) = (c.sum, c.range);
                        loop {
                            pattern.draw_level(n, |sx, sy| {
                                let v = self.trace_sample(x, y, sx, sy, &mut counts);
                                sum += v;
                                range.add(display(v));
                            });
                            match a.next_level(n) {
                                Some(next) if range.exceeds(a.threshold) => n = next,
                                _ => break,
                            }
                        }
                        sum / (n * n) as f32
                    })
                    .collect();
                if let Some(f) = on_row {
                    f();
                }
                (row, counts)
            })
            .collect();
        let mut film = Film { width: w, height: h, pixels: Vec::with_capacity((w * h) as usize) };
        for (row, c) in rows {
            film.pixels.extend(row);
            counts += c;
        }
        (film, counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks that the samples drawn so far are one per stratum of the `n × n` grid.
    fn one_per_stratum(pts: &[(f32, f32)], n: u32) {
        assert_eq!(pts.len(), (n * n) as usize);
        let mut seen = vec![0; (n * n) as usize];
        for &(x, y) in pts {
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            let (i, j) = ((x * n as f32) as u32, (y * n as f32) as u32);
            seen[(j * n + i) as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1), "{n}x{n}: {seen:?}");
    }

    #[test]
    fn every_level_completes_a_stratified_pattern() {
        for (base, max) in [(1, 4), (2, 4), (2, 6), (2, 8), (3, 12), (4, 4), (1, 16)] {
            let a = AdaptiveSettings { base, max, threshold: 0.0 };
            for seed in 0..20 {
                for jitter in [true, false] {
                    let mut pattern = PixelPattern::new(&a, jitter, PixelRng::new(seed, 3, 5));
                    let mut pts = Vec::new();
                    let mut n = base;
                    pattern.draw_level(n, |x, y| pts.push((x, y)));
                    one_per_stratum(&pts, n);
                    while let Some(next) = a.next_level(n) {
                        n = next;
                        pattern.draw_level(n, |x, y| pts.push((x, y)));
                        one_per_stratum(&pts, n);
                    }
                    assert_eq!(n, max);
                }
            }
        }
    }

    #[test]
    fn levels_double_then_jump_to_the_maximum() {
        let a = AdaptiveSettings { base: 2, max: 8, threshold: 0.0 };
        assert_eq!((a.next_level(2), a.next_level(4), a.next_level(8)), (Some(4), Some(8), None));
        let b = AdaptiveSettings { base: 2, max: 6, threshold: 0.0 };
        assert_eq!((b.next_level(2), b.next_level(6)), (Some(6), None));
    }

    #[test]
    fn replaying_the_coarse_level_gives_the_same_samples() {
        let a = AdaptiveSettings { base: 2, max: 8, threshold: 0.0 };
        let draw = || {
            let mut p = PixelPattern::new(&a, true, PixelRng::new(4, 1, 2));
            let mut pts = Vec::new();
            p.draw_level(2, |x, y| pts.push((x, y)));
            p.draw_level(4, |x, y| pts.push((x, y)));
            pts
        };
        assert_eq!(draw(), draw());
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(AdaptiveSettings { base: 2, max: 7, threshold: 0.1 }.validate().is_err());
        assert!(AdaptiveSettings { base: 4, max: 2, threshold: 0.1 }.validate().is_err());
        assert!(AdaptiveSettings { base: 0, max: 2, threshold: 0.1 }.validate().is_err());
        assert!(AdaptiveSettings { base: 2, max: 128, threshold: 0.1 }.validate().is_err());
        assert!(AdaptiveSettings { base: 2, max: 8, threshold: f32::NAN }.validate().is_err());
        assert!(AdaptiveSettings::default().validate().is_ok());
    }
}
