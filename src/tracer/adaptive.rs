//! Adaptive supersampling: a sparse stratified pass over every pixel, then level-by-level
//! stratified refinement of only the pixels — and the parts of pixels — where the image has detail.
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
//! **Which pixels.** Four passes, each reading only results of the passes before it:
//! 1. every pixel gets the base level (default one sample);
//! 2. with a base of one sample, a pixel whose sample differs by more than the threshold (display
//!    units, see below) from a neighbour's gets the next level (2×2) — the probe: one sample
//!    cannot show an edge inside its own pixel, its neighbours' can show one near it;
//! 3. a pixel whose own samples differ holds an edge (busy) and is refined;
//! 4. a calm pixel is refined when an edge reaches it: the samples of a busy neighbour in the
//!    border strip (1/8 of a pixel wide) or corner next to it differ from its own mean — the
//!    edge crosses into it but its samples missed the sliver — or its mean differs from a calm
//!    neighbour's (an edge between two pixels that both missed).
//!
//! **Selective refinement** (passes 3 and 4, from a uniform pattern of at most 2×2; after
//! Painter & Sloan 1989, "Antialiased Ray Tracing by Adaptive Progressive Refinement", SIGGRAPH
//! '89, whose sample tree splits only the regions whose samples disagree): each sample stands for
//! its stratum (a leaf); level by level, a leaf is split into the strata of the next grid when its
//! sample differs from that of a leaf touching it (sides and corners) or, on the pixel's border,
//! from the neighbouring pixel it faces (pass 4: a busy neighbour's facing border samples, a calm
//! one's mean). Samples follow the edge through the pixel instead of filling it: for a straight
//! edge they grow as `M`, not `M²`. Every leaf holds exactly one sample, uniform in its stratum
//! (the split stratum's old sample lies uniformly in the child it fell into; the other children
//! draw theirs from [`PixelPattern`]), and the pixel's value is the area-weighted mean of its
//! leaves — a stratified estimate over strata of unequal size, exactly the `M × M` one where the
//! leaves are all at `M`. Patterns of a larger base are refined by whole levels instead.
//!
//! Without pass 4's border test, refining every calm pixel that merely *differs* from a busy
//! neighbour flagged a band of three pixels around each edge, and refining that band less
//! deeply left the slivers it missed as the largest error (measured with `prtracer converge`).
//! Contrast is measured on what the display shows: the largest channel difference after clamping
//! to [0, 1] and sRGB encoding, so that a threshold of 0.03 means about 8 of 255 display levels.
//!
//! **Determinism.** Every pixel's samples come from its own random stream (the same stream
//! continues from the coarse pass into the refinement), and each pass decides from results of
//! earlier passes only, which are complete before it starts. Camera rays are traced in packets
//! (tiles of neighbouring pixels in pass 1, a row's probes, a pixel's new samples), which gives
//! the same hits as one by one. The image does not depend on the thread count or the tiling.

use super::film::Film;
use super::settings::{AdaptiveSettings, MAX_N};
use super::stats::RayCounts;
use super::tiling::Rect;
use super::wavefront::{CameraSample, PacketScratch};
use super::whitted::WhittedTracer;
use crate::accel::PACKET;
use crate::color::Color;
use crate::material::linear_to_srgb;
use crate::rng::Rng;
use rayon::prelude::*;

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
    rng: Rng,
    /// Occupied fine cells, row-major, one bit each.
    occupied: [u64; (MAX_N * MAX_N / 64) as usize],
}

impl PixelPattern {
    /// The pattern of a pixel whose random stream is `rng`, before any level is drawn.
    pub fn new(a: &AdaptiveSettings, jitter: bool, rng: Rng) -> Self {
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
        self.draw_level_cells(n, |sx, sy, _| f(sx, sy));
    }

    /// [`Self::draw_level`], also giving each sample's fine cell (`j · max + i`).
    pub fn draw_level_cells(&mut self, n: u32, mut f: impl FnMut(f32, f32, u16)) {
        debug_assert!(n > self.n && self.max % n == 0);
        let first = self.n == 0;
        for cj in 0..n {
            for ci in 0..n {
                if first || self.stratum_is_empty(n, ci, cj) {
                    let (sx, sy, cell) = self.draw_in(n, ci, cj);
                    f(sx, sy, cell);
                }
            }
        }
        self.n = n;
    }

    /// Draws one sample in stratum `(ci, cj)` of the `n × n` grid (`n` dividing `max`) when it
    /// holds none yet: the sample's offset in the pixel, else `None`. The strata of one pixel may
    /// be drawn at different levels (selective refinement). With the offset: the sample's fine
    /// cell, `j · max + i`.
    pub fn draw_stratum(&mut self, n: u32, ci: u32, cj: u32) -> Option<(f32, f32, u16)> {
        debug_assert!(self.max % n == 0 && ci < n && cj < n);
        self.stratum_is_empty(n, ci, cj).then(|| self.draw_in(n, ci, cj))
    }

    /// Whether no sample lies in stratum `(ci, cj)` of the `n × n` grid.
    fn stratum_is_empty(&self, n: u32, ci: u32, cj: u32) -> bool {
        let k = self.max / n;
        !(cj * k..cj * k + k).any(|j| (ci * k..ci * k + k).any(|i| self.is_set(i, j)))
    }

    /// A jittered sample in stratum `(ci, cj)` of the `n × n` grid: a uniform fine cell of the
    /// stratum and a uniform point in it.
    fn draw_in(&mut self, n: u32, ci: u32, cj: u32) -> (f32, f32, u16) {
        let k = self.max / n;
        let inv = 1.0 / self.max as f32;
        let (fi, fj, jx, jy) = if self.jitter {
            let (a, b) = (self.rng.f32() * k as f32, self.rng.f32() * k as f32);
            // a < k for every draw < 1 and k ≤ 64; min() keeps that whatever the rounding.
            let (fi, fj) = ((a as u32).min(k - 1), (b as u32).min(k - 1));
            (fi, fj, a - fi as f32, b - fj as f32)
        } else {
            (k / 2, k / 2, 0.5, 0.5)
        };
        let (i, j) = (ci * k + fi, cj * k + fj);
        let bit = (j * self.max + i) as usize;
        self.occupied[bit / 64] |= 1 << (bit % 64);
        (cell_point(i, jx, inv), cell_point(j, jy, inv), bit as u16)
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

/// Width of the border strips of a pixel (as a fraction of the pixel) whose samples tell a calm
/// neighbour whether an edge reaches it.
const STRIP: f32 = 0.125;

/// Display-space ranges of the samples in a pixel's border strips and corner squares: what an
/// edge leaving the pixel looks like where it crosses into a neighbour.
#[derive(Clone, Copy)]
struct Borders {
    /// Left, right, top, bottom strips.
    sides: [Range; 4],
    /// Top-left, top-right, bottom-left, bottom-right squares.
    corners: [Range; 4],
}

impl Borders {
    const EMPTY: Borders = Borders { sides: [Range::EMPTY; 4], corners: [Range::EMPTY; 4] };

    #[inline]
    fn add(&mut self, sx: f32, sy: f32, d: [f32; 3]) {
        let (l, r, t, b) = (sx < STRIP, sx >= 1.0 - STRIP, sy < STRIP, sy >= 1.0 - STRIP);
        for (inside, side) in [l, r, t, b].into_iter().zip(self.sides.iter_mut()) {
            if inside {
                side.add(d);
            }
        }
        for (inside, corner) in [l && t, r && t, l && b, r && b].into_iter().zip(self.corners.iter_mut()) {
            if inside {
                corner.add(d);
            }
        }
    }

    /// The samples of this pixel next to its neighbour at offset `(dx, dy)` from it (the side
    /// or corner that faces that neighbour).
    #[inline]
    fn facing(&self, dx: i32, dy: i32) -> &Range {
        match (dx, dy) {
            (-1, 0) => &self.sides[0],
            (1, 0) => &self.sides[1],
            (0, -1) => &self.sides[2],
            (0, 1) => &self.sides[3],
            (-1, -1) => &self.corners[0],
            (1, -1) => &self.corners[1],
            (-1, 1) => &self.corners[2],
            _ => &self.corners[3],
        }
    }
}

impl Range {
    /// True when a sample in the range differs from `m` by more than `t` in some channel.
    #[inline]
    fn departs_from(&self, m: &[f32; 3], t: f32) -> bool {
        (0..3).any(|k| self.hi[k] >= self.lo[k] && ((self.hi[k] - m[k]).abs() > t || (self.lo[k] - m[k]).abs() > t))
    }
}

/// A pixel's samples so far: their sum, the grid they fill (`n × n`), their display-space range,
/// the ranges of its border strips and the display value of their mean.
#[derive(Clone, Copy)]
struct PixelRecord {
    sum: Color,
    n: u32,
    mean: [f32; 3],
    range: Range,
    borders: Borders,
    /// The first samples (colour, fine cell) while there are at most four, for
    /// [`WhittedTracer::refine_selectively`].
    first: [(Color, u16); 4],
    count: u32,
}

impl PixelRecord {
    const EMPTY: PixelRecord = PixelRecord {
        sum: Color::BLACK,
        n: 0,
        mean: [0.0; 3],
        range: Range::EMPTY,
        borders: Borders::EMPTY,
        first: [(Color::BLACK, 0); 4],
        count: 0,
    };

    #[inline]
    fn add(&mut self, sx: f32, sy: f32, cell: u16, c: Color) {
        if let Some(f) = self.first.get_mut(self.count as usize) {
            *f = (c, cell);
        }
        self.count += 1;
        self.sum += c;
        let d = display(c);
        self.range.add(d);
        self.borders.add(sx, sy, d);
    }

    /// Marks the `n × n` grid complete.
    #[inline]
    fn close(&mut self, n: u32) {
        self.n = n;
        self.mean = display(self.value());
    }

    #[inline]
    fn value(&self) -> Color {
        self.sum / (self.n * self.n) as f32
    }

    /// Its samples are its first ones, filling its uniform grid: the start of
    /// [`WhittedTracer::refine_selectively`].
    #[inline]
    fn selective(&self) -> bool {
        self.count == self.n * self.n && self.count <= 4
    }

    /// Its samples differ by more than `t`: the pixel holds an edge.
    #[inline]
    fn busy(&self, t: f32) -> bool {
        self.range.exceeds(t)
    }
}

/// One leaf of a selectively refined pixel: a sample standing for its stratum of the
/// `level × level` grid (the one holding the sample's fine cell).
#[derive(Clone, Copy, Debug)]
struct Leaf {
    level: u32,
    /// Fine cell of the sample, `j · max + i`.
    cell: u16,
    color: Color,
    display: [f32; 3],
}

impl Leaf {
    /// The leaf's stratum in fine cells: first column, first row, side.
    fn region(&self, max: u32) -> (u32, u32, u32) {
        let k = max / self.level;
        let (i, j) = (self.cell as u32 % max, self.cell as u32 / max);
        (i / k * k, j / k * k, k)
    }
}

/// How far [`WhittedTracer::extend_pixel`] refines.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Until {
    /// While the samples differ by more than the threshold.
    Calm,
    /// To the maximum.
    Max,
    /// Selectively, while parts of the pixel differ ([`WhittedTracer::refine_selectively`]).
    Selective,
}

/// The refinement rule, on the records of a pixel and its neighbours (display space, threshold
/// `t`; see the module docs). Kept apart from the tracing so that it can be tested on made-up
/// records.
mod rule {
    use super::{contrast, Leaf, PixelRecord, Until};

    /// Pass 2, for a pixel of a single sample: it gets the next level when its sample differs
    /// from a neighbour's mean by more than `t` (an edge between them, or through it).
    pub(super) fn probe<'a>(
        p: &PixelRecord,
        neighbours: impl IntoIterator<Item = (i32, i32, &'a PixelRecord)>,
        t: f32,
    ) -> bool {
        p.n == 1 && neighbours.into_iter().any(|(_, _, q)| contrast(&p.mean, &q.mean) > t)
    }

    /// Selective refinement: whether leaf `li` (`l`) differs by more than `t` from a leaf that
    /// touches it (sides and corners) inside the pixel — `map` gives the leaf of each fine cell —
    /// or, on the pixel's border, from the neighbouring pixel it faces in `outside` (`(dx, dy,
    /// record)`): from the samples of a busy neighbour's border facing it, from a calm
    /// neighbour's mean.
    pub(super) fn differs_from_touching(
        li: usize,
        l: &Leaf,
        leaves: &[Leaf],
        map: &[u16],
        max: u32,
        t: f32,
        outside: &[(i32, i32, &PixelRecord)],
    ) -> bool {
        let (x0, y0, k) = l.region(max);
        let (i0, i1, j0, j1) =
            (x0.saturating_sub(1), (x0 + k + 1).min(max), y0.saturating_sub(1), (y0 + k + 1).min(max));
        let inside = (j0..j1).any(|j| {
            (i0..i1).any(|i| {
                let q = map[(j * max + i) as usize] as usize;
                q != li && contrast(&l.display, &leaves[q].display) > t
            })
        });
        let touches = |d: i32, lo: u32| match d {
            -1 => lo == 0,
            1 => lo + k == max,
            _ => true,
        };
        inside
            || outside.iter().any(|(dx, dy, q)| {
                touches(*dx, x0)
                    && touches(*dy, y0)
                    && if q.busy(t) {
                        q.borders.facing(-dx, -dy).departs_from(&l.display, t)
                    } else {
                        contrast(&l.display, &q.mean) > t
                    }
            })
    }

    /// Pass 3: a pixel whose own samples differ is refined while they do.
    pub(super) fn busy(p: &PixelRecord, t: f32) -> Option<Until> {
        p.busy(t).then_some(if p.selective() { Until::Selective } else { Until::Calm })
    }

    /// Pass 4, for a calm pixel: refined to the maximum when an edge reaches it — the samples of
    /// a busy neighbour next to it (the border strip or corner facing it) differ from its mean —
    /// or when its mean differs from a calm neighbour's (an edge between them that neither
    /// pixel's samples caught). `neighbours` are `(dx, dy, record)` at offset `(dx, dy)` from it.
    pub(super) fn reached<'a>(
        p: &PixelRecord,
        neighbours: impl IntoIterator<Item = (i32, i32, &'a PixelRecord)>,
        t: f32,
    ) -> bool {
        !p.busy(t)
            && neighbours.into_iter().any(|(dx, dy, q)| {
                if q.busy(t) {
                    q.borders.facing(-dx, -dy).departs_from(&p.mean, t)
                } else {
                    contrast(&p.mean, &q.mean) > t
                }
            })
    }
}

/// Bytes per pixel that [`WhittedTracer::compute_region_adaptive`] holds for its region: the
/// records of every pass, the probe's flags and the values and levels of the results.
pub const ADAPTIVE_BYTES_PER_PIXEL: usize =
    std::mem::size_of::<PixelRecord>() + 1 + 2 * std::mem::size_of::<(Color, u32)>();

/// The records of the (up to eight) neighbours of pixel `(x, y)` inside the image of size `size`,
/// as `(dx, dy, record)` at offset `(dx, dy)` from it; `records` holds the pixels of `area`,
/// row-major.
fn around(
    records: &[PixelRecord],
    area: Rect,
    size: (u32, u32),
    x: u32,
    y: u32,
) -> [Option<(i32, i32, &PixelRecord)>; 8] {
    let mut out = [None; 8];
    let mut k = 0;
    for dy in -1i32..=1 {
        for dx in -1i32..=1 {
            let (nx, ny) = (x as i32 + dx, y as i32 + dy);
            if (dx, dy) != (0, 0) && nx >= 0 && ny >= 0 && nx < size.0 as i32 && ny < size.1 as i32 {
                let i = (ny as u32 - area.y0) * area.width() + (nx as u32 - area.x0);
                out[k] = Some((dx, dy, &records[i as usize]));
            }
            k += usize::from((dx, dy) != (0, 0));
        }
    }
    out
}

/// Reused buffers of one worker task.
#[derive(Default)]
struct Scratch {
    samples: Vec<CameraSample>,
    /// The fine cell of each sample.
    cells: Vec<u16>,
    /// Selective refinement: the pixel's leaves, the leaf of each fine cell, the leaves to split.
    leaves: Vec<Leaf>,
    map: Vec<u16>,
    split: Vec<usize>,
    colors: Vec<Color>,
    packet: PacketScratch,
}

/// The leaf refinement of [`WhittedTracer::refine_selectively`] on `pattern` (the pixel's, after
/// its uniform levels up to `rec.n`), tracing each level's new samples with `trace(samples,
/// packet, colours)`.
#[allow(clippy::too_many_arguments)] // private; the scratch and counters are the task's
fn refine_leaves(
    a: &AdaptiveSettings,
    x: u32,
    y: u32,
    rec: &mut PixelRecord,
    outside: &[(i32, i32, &PixelRecord)],
    slot: u8,
    pattern: &mut PixelPattern,
    scratch: &mut Scratch,
    mut trace: impl FnMut(&[CameraSample], &mut PacketScratch, &mut Vec<Color>),
) {
    let (max, t) = (a.max, a.threshold);
    debug_assert!(rec.n * rec.n <= 4 && rec.count == rec.n * rec.n);
    scratch.leaves.clear();
    scratch.leaves.extend(rec.first[..rec.count as usize].iter().map(|&(color, cell)| Leaf {
        level: rec.n,
        cell,
        color,
        display: display(color),
    }));
    let mut cur = rec.n;
    while let Some(next) = a.next_level(cur) {
        scratch.map.clear();
        scratch.map.resize((max * max) as usize, 0);
        for (li, l) in scratch.leaves.iter().enumerate() {
            let (x0, y0, k) = l.region(max);
            for j in y0..y0 + k {
                scratch.map[(j * max + x0) as usize..(j * max + x0 + k) as usize].fill(li as u16);
            }
        }
        scratch.split.clear();
        for (li, l) in scratch.leaves.iter().enumerate() {
            if rule::differs_from_touching(li, l, &scratch.leaves, &scratch.map, max, t, outside) {
                scratch.split.push(li);
            }
        }
        if scratch.split.is_empty() {
            break;
        }
        scratch.samples.clear();
        scratch.cells.clear();
        for &li in &scratch.split {
            let l = &mut scratch.leaves[li];
            let (r, k) = (next / l.level, max / l.level);
            let (ci, cj) = ((l.cell as u32 % max) / k, (l.cell as u32 / max) / k);
            for v in 0..r {
                for u in 0..r {
                    if let Some((sx, sy, cell)) = pattern.draw_stratum(next, ci * r + u, cj * r + v) {
                        scratch.samples.push(CameraSample { x, y, sx, sy, slot });
                        scratch.cells.push(cell);
                    }
                }
            }
            l.level = next;
        }
        trace(&scratch.samples, &mut scratch.packet, &mut scratch.colors);
        for ((c, v), cell) in scratch.samples.iter().zip(&scratch.colors).zip(&scratch.cells) {
            rec.add(c.sx, c.sy, *cell, *v);
            scratch.leaves.push(Leaf { level: next, cell: *cell, color: *v, display: display(*v) });
        }
        cur = next;
    }
    rec.sum = Color::BLACK;
    for l in &scratch.leaves {
        let w = cur / l.level;
        rec.sum += l.color * (w * w) as f32;
    }
    rec.close(cur);
}

/// Counter slots of [`CameraSample::slot`]: the region's pixels, and the apron's (traced again
/// by the crop next to it, so left out of the region's counts).
const REGION: u8 = 0;
const APRON: u8 = 1;

impl<'s> WhittedTracer<'s> {
    /// Renders with adaptive supersampling (see the module docs). The returned counts have
    /// `camera` = all samples, so `camera / pixels` is the mean sample count per pixel.
    pub fn compute_image_adaptive(
        &self,
        a: &AdaptiveSettings,
        on_row: Option<&(dyn Fn() + Sync)>,
    ) -> (Film, RayCounts) {
        let (film, counts, _) = self.compute_image_adaptive_with_map(a, on_row);
        (film, counts)
    }

    /// Draws the levels after `rec.n` for pixel `(x, y)` as far as `until` says, each level's new
    /// samples traced together.
    #[allow(clippy::too_many_arguments)] // private; the scratch and counters are the task's
    fn extend_pixel(
        &self,
        a: &AdaptiveSettings,
        x: u32,
        y: u32,
        rec: &mut PixelRecord,
        until: Until,
        slot: u8,
        scratch: &mut Scratch,
        counts: &mut [RayCounts; 2],
    ) {
        if rec.n >= a.max {
            return;
        }
        let mut pattern = self.replay(a, x, y, rec.n);
        while let Some(next) = a.next_level(rec.n) {
            scratch.samples.clear();
            scratch.cells.clear();
            pattern.draw_level_cells(next, |sx, sy, cell| {
                scratch.samples.push(CameraSample { x, y, sx, sy, slot });
                scratch.cells.push(cell);
            });
            self.trace_samples(&scratch.samples, &mut scratch.packet, &mut scratch.colors, counts);
            for ((c, v), cell) in scratch.samples.iter().zip(&scratch.colors).zip(&scratch.cells) {
                rec.add(c.sx, c.sy, *cell, *v);
            }
            rec.close(next);
            match until {
                Until::Calm if !rec.busy(a.threshold) => break,
                _ => {}
            }
        }
    }

    /// The pattern of pixel `(x, y)` after its uniform levels up to `n`, replayed without tracing
    /// (the stream and the occupancy as they were).
    fn replay(&self, a: &AdaptiveSettings, x: u32, y: u32, n: u32) -> PixelPattern {
        let s = self.settings();
        let mut pattern = PixelPattern::new(a, s.jitter, Rng::for_pixel(s.seed, x, y));
        let mut level = a.base;
        pattern.draw_level(level, |_, _| {});
        while level < n {
            level = a.next_level(level).expect("a drawn level is at most the maximum");
            pattern.draw_level(level, |_, _| {});
        }
        pattern
    }

    /// Selective refinement of a busy pixel whose (at most four) samples fill the uniform
    /// `rec.n × rec.n` grid: each sample stands for its stratum (a leaf); level by level, every
    /// leaf whose sample differs by more than the threshold from a leaf touching it (sides and
    /// corners, inside the pixel) is split into the strata of the next grid, the one holding its
    /// sample keeping it and each other one drawing a new sample — so samples follow the edge
    /// through the pixel instead of filling it. The value is the area-weighted mean of the leaves
    /// (a stratified estimate over strata of unequal size); `rec.n` becomes the finest grid
    /// reached.
    #[allow(clippy::too_many_arguments)] // private; the scratch and counters are the task's
    fn refine_selectively(
        &self,
        a: &AdaptiveSettings,
        x: u32,
        y: u32,
        rec: &mut PixelRecord,
        outside: &[(i32, i32, &PixelRecord)],
        slot: u8,
        scratch: &mut Scratch,
        counts: &mut [RayCounts; 2],
    ) {
        let mut pattern = self.replay(a, x, y, rec.n);
        refine_leaves(a, x, y, rec, outside, slot, &mut pattern, scratch, |samples, packet, colors| {
            self.trace_samples(samples, packet, colors, counts)
        });
    }

    /// [`Self::compute_image_adaptive`], also returning the finest grid `n × n` each pixel reached (a
    /// selectively refined pixel holds fewer than `n²` samples), row-major: where the sampler spent them.
    pub fn compute_image_adaptive_with_map(
        &self,
        a: &AdaptiveSettings,
        on_row: Option<&(dyn Fn() + Sync)>,
    ) -> (Film, RayCounts, Vec<u32>) {
        let (w, h) = (self.settings().width, self.settings().height);
        let (pixels, counts, levels) = self.compute_region_adaptive(a, Rect::full(w, h), on_row);
        (Film { width: w, height: h, pixels }, counts, levels)
    }

    /// The pixels of `rect` (row-major), their ray counts and final grid sizes, bitwise as the
    /// whole image's render gives them. Pass 4 of a pixel reads passes 1–3 of its eight
    /// neighbours, and pass 2 of those reads pass 1 of theirs, so pass 1 runs over `rect` grown
    /// by two pixels and passes 2 and 3 over `rect` grown by one (the aprons, clipped to the
    /// image); the aprons' rays are traced again by the crops next to it and are left out of the
    /// counts, which therefore sum over crops to the whole image's.
    pub fn compute_region_adaptive(
        &self,
        a: &AdaptiveSettings,
        rect: Rect,
        on_row: Option<&(dyn Fn() + Sync)>,
    ) -> (Vec<Color>, RayCounts, Vec<u32>) {
        let s = *self.settings();
        let (w, h) = (s.width, s.height);
        let outer = rect.grown(2, w, h);
        let inner = rect.grown(1, w, h);
        let ow = outer.width();
        let t = a.threshold;
        let index = move |x: u32, y: u32| ((y - outer.y0) * ow + (x - outer.x0)) as usize;
        let slot = move |x: u32, y: u32| if rect.contains(x, y) { REGION } else { APRON };
        // Pass 1: the base level everywhere, the camera rays of square tiles of neighbouring
        // pixels traced together (at most PACKET rays a tile).
        let per_pixel = a.base * a.base;
        let tile_pixels = (PACKET as u32 / per_pixel).max(1);
        let tile_h = tile_pixels.isqrt();
        let tile_w = tile_pixels / tile_h;
        let mut records = vec![PixelRecord::EMPTY; outer.area() as usize];
        let mut counts = records
            .par_chunks_mut((ow * tile_h) as usize)
            .enumerate()
            .map(|(b, band)| {
                let (y0, y1) = (outer.y0 + b as u32 * tile_h, (outer.y0 + (b as u32 + 1) * tile_h).min(outer.y1));
                let mut counts = [RayCounts::default(); 2];
                let mut scratch = Scratch::default();
                for x0 in (outer.x0..outer.x1).step_by(tile_w as usize) {
                    let x1 = (x0 + tile_w).min(outer.x1);
                    scratch.samples.clear();
                    scratch.cells.clear();
                    for y in y0..y1 {
                        for x in x0..x1 {
                            let mut pattern = PixelPattern::new(a, s.jitter, Rng::for_pixel(s.seed, x, y));
                            let slot = slot(x, y);
                            pattern.draw_level_cells(a.base, |sx, sy, cell| {
                                scratch.samples.push(CameraSample { x, y, sx, sy, slot });
                                scratch.cells.push(cell);
                            });
                        }
                    }
                    self.trace_samples(&scratch.samples, &mut scratch.packet, &mut scratch.colors, &mut counts);
                    for ((c, v), cell) in scratch.samples.iter().zip(&scratch.colors).zip(&scratch.cells) {
                        band[((c.y - y0) * ow + (c.x - outer.x0)) as usize].add(c.sx, c.sy, *cell, *v);
                    }
                    for y in y0..y1 {
                        for x in x0..x1 {
                            band[((y - y0) * ow + (x - outer.x0)) as usize].close(a.base);
                        }
                    }
                }
                counts[REGION as usize]
            })
            .reduce(RayCounts::default, |mut x, y| {
                x += y;
                x
            });
        // Passes 2 and 3 over the inner apron, row by row, in place: each pixel's decision reads
        // only results of the passes before.
        let refine_rows =
            |records: &mut Vec<PixelRecord>, decide: &(dyn Fn(u32, u32, &PixelRecord) -> Option<Until> + Sync)| {
                records
                    .par_chunks_mut(ow as usize)
                    .enumerate()
                    .filter(|(j, _)| inner.y0 <= outer.y0 + *j as u32 && outer.y0 + (*j as u32) < inner.y1)
                    .map(|(j, row)| {
                        let y = outer.y0 + j as u32;
                        let mut counts = [RayCounts::default(); 2];
                        let mut scratch = Scratch::default();
                        for x in inner.x0..inner.x1 {
                            let rec = &mut row[(x - outer.x0) as usize];
                            match decide(x, y, rec) {
                                Some(Until::Selective) => {
                                    self.refine_selectively(a, x, y, rec, &[], slot(x, y), &mut scratch, &mut counts)
                                }
                                Some(until) => {
                                    self.extend_pixel(a, x, y, rec, until, slot(x, y), &mut scratch, &mut counts)
                                }
                                None => {}
                            }
                        }
                        counts[REGION as usize]
                    })
                    .reduce(RayCounts::default, |mut x, y| {
                        x += y;
                        x
                    })
            };
        // Pass 2 (a base of one sample): a pixel whose sample differs from a neighbour's gets the
        // next level, so that its own samples can show whether it holds an edge.
        if a.base == 1 {
            let probe: Vec<bool> = (0..records.len())
                .into_par_iter()
                .map(|i| {
                    let (x, y) = (outer.x0 + i as u32 % ow, outer.y0 + i as u32 / ow);
                    inner.contains(x, y)
                        && rule::probe(&records[i], around(&records, outer, (w, h), x, y).into_iter().flatten(), t)
                })
                .collect();
            // The probe's samples of a row are traced together (neighbouring pixels: coherent
            // packets); each pixel's are added in its own order, so the result is as pixel by pixel.
            let next = a.next_level(1);
            let c = records
                .par_chunks_mut(ow as usize)
                .enumerate()
                .filter(|(j, _)| {
                    next.is_some() && inner.y0 <= outer.y0 + *j as u32 && outer.y0 + (*j as u32) < inner.y1
                })
                .map(|(j, row)| {
                    let y = outer.y0 + j as u32;
                    let next = next.expect("filtered");
                    let mut counts = [RayCounts::default(); 2];
                    let mut scratch = Scratch::default();
                    for x in (inner.x0..inner.x1).filter(|&x| probe[index(x, y)]) {
                        let mut pattern = self.replay(a, x, y, 1);
                        let slot = slot(x, y);
                        pattern.draw_level_cells(next, |sx, sy, cell| {
                            scratch.samples.push(CameraSample { x, y, sx, sy, slot });
                            scratch.cells.push(cell);
                        });
                    }
                    self.trace_samples(&scratch.samples, &mut scratch.packet, &mut scratch.colors, &mut counts);
                    for ((c, v), cell) in scratch.samples.iter().zip(&scratch.colors).zip(&scratch.cells) {
                        row[(c.x - outer.x0) as usize].add(c.sx, c.sy, *cell, *v);
                    }
                    for x in (inner.x0..inner.x1).filter(|&x| probe[index(x, y)]) {
                        row[(x - outer.x0) as usize].close(next);
                    }
                    counts[REGION as usize]
                })
                .reduce(RayCounts::default, |mut x, y| {
                    x += y;
                    x
                });
            counts += c;
        }
        // Pass 3: pixels whose own samples differ hold an edge: refined level by level while
        // their samples differ (they keep doing, so they go to the maximum).
        counts += refine_rows(&mut records, &|_, _, rec| rule::busy(rec, t));
        // Pass 4: a calm pixel is refined to the maximum when an edge reaches it.
        let records = &records;
        let rows: Vec<(Vec<(Color, u32)>, RayCounts)> = (rect.y0..rect.y1)
            .into_par_iter()
            .map(|y| {
                let mut counts = [RayCounts::default(); 2];
                let mut scratch = Scratch::default();
                let row = (rect.x0..rect.x1)
                    .map(|x| {
                        let r = &records[index(x, y)];
                        let nb = around(records, outer, (w, h), x, y);
                        if !rule::reached(r, nb.into_iter().flatten(), t) {
                            return (r.value(), r.n);
                        }
                        let mut rec = *r;
                        if rec.selective() {
                            let mut outside = [(0, 0, &PixelRecord::EMPTY); 8];
                            let mut m = 0;
                            for q in nb.into_iter().flatten() {
                                outside[m] = q;
                                m += 1;
                            }
                            let outside = &outside[..m];
                            self.refine_selectively(a, x, y, &mut rec, outside, REGION, &mut scratch, &mut counts);
                        } else {
                            self.extend_pixel(a, x, y, &mut rec, Until::Max, REGION, &mut scratch, &mut counts);
                        }
                        (rec.value(), rec.n)
                    })
                    .collect();
                if let Some(f) = on_row {
                    f();
                }
                (row, counts[REGION as usize])
            })
            .collect();
        let mut pixels = Vec::with_capacity(rect.area() as usize);
        let mut levels = Vec::with_capacity(rect.area() as usize);
        for (row, c) in rows {
            pixels.extend(row.iter().map(|p| p.0));
            levels.extend(row.iter().map(|p| p.1));
            counts += c;
        }
        (pixels, counts, levels)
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
                    let mut pattern = PixelPattern::new(&a, jitter, Rng::for_pixel(seed, 3, 5));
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
            let mut p = PixelPattern::new(&a, true, Rng::for_pixel(4, 1, 2));
            let mut pts = Vec::new();
            p.draw_level(2, |x, y| pts.push((x, y)));
            p.draw_level(4, |x, y| pts.push((x, y)));
            pts
        };
        assert_eq!(draw(), draw());
    }

    /// A pixel record of `n × n` samples of the grey `v` at the strata centres.
    fn uniform_record(v: f32, n: u32, max: u32) -> PixelRecord {
        let a = AdaptiveSettings { base: n, max, threshold: 0.03 };
        let mut p = PixelPattern::new(&a, false, Rng::for_pixel(0, 0, 0));
        let mut rec = PixelRecord::EMPTY;
        p.draw_level_cells(n, |sx, sy, cell| rec.add(sx, sy, cell, Color::splat(v)));
        rec.close(n);
        rec
    }

    #[test]
    fn a_flat_neighbourhood_is_never_refined() {
        let p = uniform_record(0.4, 1, 8);
        let q = uniform_record(0.4, 1, 8);
        let around: Vec<(i32, i32, &PixelRecord)> =
            [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)].map(|(dx, dy)| (dx, dy, &q)).into();
        assert!(!rule::probe(&p, around.iter().copied(), 0.03));
        assert_eq!(rule::busy(&p, 0.03), None);
        assert!(!rule::reached(&p, around.iter().copied(), 0.03));
        let p2 = uniform_record(0.4, 2, 8);
        assert_eq!(rule::busy(&p2, 0.0), None);
    }

    #[test]
    fn a_step_edge_is_probed_on_both_sides() {
        // A row of single-sample pixels 0 0 1 1: the step lies between pixels 1 and 2.
        let row = [0.0, 0.0, 1.0, 1.0].map(|v| uniform_record(v, 1, 8));
        let probed: Vec<bool> = (0..4)
            .map(|i: i32| {
                let around = [-1, 1].into_iter().filter_map(|dx| row.get((i + dx) as usize).map(|q| (dx, 0, q)));
                rule::probe(&row[i as usize], around, 0.03)
            })
            .collect();
        assert_eq!(probed, [false, true, true, false]);
        // Once probed, the two pixels next to the step are calm (each lies on one side) but their
        // means differ: both are reached; the outer ones see only their own side.
        let probed_row = [
            uniform_record(0.0, 1, 8),
            uniform_record(0.0, 2, 8),
            uniform_record(1.0, 2, 8),
            uniform_record(1.0, 1, 8),
        ];
        let reached: Vec<bool> = (0..4)
            .map(|i: i32| {
                let around = [-1, 1].into_iter().filter_map(|dx| probed_row.get((i + dx) as usize).map(|q| (dx, 0, q)));
                rule::reached(&probed_row[i as usize], around, 0.03)
            })
            .collect();
        assert_eq!(reached, [false, true, true, false]);
    }

    /// Refines one pixel of the grey image `f` (offsets in the pixel) from its 2×2 pattern, up to
    /// 8×8, next to `outside`: the record and every sample drawn, in order.
    fn refine_2_to_8(
        f: impl Fn(f32, f32) -> f32,
        outside: &[(i32, i32, &PixelRecord)],
        seed: u64,
    ) -> (PixelRecord, Vec<(f32, f32)>, Vec<Leaf>) {
        let a = AdaptiveSettings { base: 1, max: 8, threshold: 0.03 };
        let mut pattern = PixelPattern::new(&a, true, Rng::for_pixel(seed, 2, 3));
        let (mut rec, mut pts) = (PixelRecord::EMPTY, Vec::new());
        for n in [1, 2] {
            pattern.draw_level_cells(n, |sx, sy, cell| {
                rec.add(sx, sy, cell, Color::splat(f(sx, sy)));
                pts.push((sx, sy));
            });
            rec.close(n);
        }
        let mut scratch = Scratch::default();
        refine_leaves(&a, 2, 3, &mut rec, outside, REGION, &mut pattern, &mut scratch, |samples, _, out| {
            out.clear();
            out.extend(samples.iter().map(|c| Color::splat(f(c.sx, c.sy))));
            pts.extend(samples.iter().map(|c| (c.sx, c.sy)));
        });
        (rec, pts, scratch.leaves.clone())
    }

    /// Every leaf holds exactly one of the samples, and the leaves tile the pixel.
    fn leaves_are_a_stratification(leaves: &[Leaf], pts: &[(f32, f32)], max: u32) {
        assert_eq!(leaves.len(), pts.len());
        let mut covered = vec![0; (max * max) as usize];
        for l in leaves {
            let (x0, y0, k) = l.region(max);
            for j in y0..y0 + k {
                for i in x0..x0 + k {
                    covered[(j * max + i) as usize] += 1;
                }
            }
            let inside = |&(sx, sy): &&(f32, f32)| {
                let (i, j) = ((sx * max as f32) as u32, (sy * max as f32) as u32);
                (x0..x0 + k).contains(&i) && (y0..y0 + k).contains(&j)
            };
            assert_eq!(pts.iter().filter(inside).count(), 1, "leaf {l:?}");
        }
        assert!(covered.iter().all(|&c| c == 1), "{covered:?}");
    }

    #[test]
    fn selective_refinement_follows_a_step_edge_through_the_pixel() {
        // 0 left of x = 1/2, 1 right of it. Worked out on paper: the four 2×2 leaves all touch a
        // leaf across the step, so all split; of the 4×4 leaves only the two columns next to the
        // step (x in [1/4, 3/4)) touch a differing leaf and split to 8×8. Leaves: 2 columns × 4
        // of 4×4 plus 4 columns × 8 of 8×8 = 40; the right half's leaves cover exactly 1/2.
        for seed in 0..10 {
            let (rec, pts, leaves) = refine_2_to_8(|sx, _| if sx < 0.5 { 0.0 } else { 1.0 }, &[], seed);
            leaves_are_a_stratification(&leaves, &pts, 8);
            assert_eq!(leaves.len(), 40);
            assert_eq!(leaves.iter().filter(|l| l.level == 8).count(), 32);
            assert_eq!(rec.n, 8);
            assert_eq!(rec.value(), Color::splat(0.5));
        }
        // A flat pixel: no leaf differs, nothing is drawn.
        let (rec, pts, _) = refine_2_to_8(|_, _| 0.7, &[], 1);
        assert_eq!((pts.len(), rec.n), (4, 2));
    }

    #[test]
    fn selective_refinement_follows_an_edge_reaching_the_border() {
        // A flat pixel whose right neighbour (calm, mean 1) differs: the leaves on the right side
        // split, level by level — 2 of the 2×2 leaves stay, of the 8 4×4 leaves of the right half
        // the 4 on the side split into 16 8×8 leaves: 2 + 4 + 16 = 22 leaves.
        let q = uniform_record(1.0, 2, 8);
        let (rec, pts, leaves) = refine_2_to_8(|_, _| 0.0, &[(1, 0, &q)], 5);
        leaves_are_a_stratification(&leaves, &pts, 8);
        assert_eq!(leaves.len(), 22);
        assert!(leaves.iter().filter(|l| l.level == 8).all(|l| l.region(8).0 >= 6));
        assert_eq!(rec.value(), Color::BLACK);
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
