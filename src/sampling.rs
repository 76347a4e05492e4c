//! Monte Carlo sampling for direct light (distribution ray tracing, Cook, Porter, Carpenter 1984):
//! piecewise-constant 1-D and 2-D distributions, stratified points of the unit square, uniform
//! points of a triangle and cosine-weighted directions.
//!
//! The distributions follow pbrt-v4 (`PiecewiseConstant1D`/`PiecewiseConstant2D`,
//! `util/sampling.h`; Pharr, Jakob, Humphreys, *Physically Based Rendering*, 4th ed., §A.4): a
//! function tabulated over `n` equal buckets of [0, 1) is sampled by inverting its CDF, linearly
//! within the bucket, so that a stratified `u` stays stratified in the output.

use crate::rng::Rng;
use glam::{Vec2, Vec3A};

/// A piecewise-constant density over [0, 1) with `n` equal buckets, proportional to the given
/// non-negative function (pbrt-v4 `PiecewiseConstant1D`). An all-zero (or empty-sum) function is
/// sampled uniformly.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    /// `cdf[i]` = probability of buckets `0..i`; `cdf[0] = 0`, `cdf[n] = 1`.
    cdf: Vec<f32>,
    /// The function's integral over [0, 1) (its mean over the buckets), before any uniform
    /// fallback: 0 for an all-zero function.
    integral: f64,
}

/// A point drawn from a [`Distribution1D`] by [`Distribution1D::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample1D {
    /// The point in [0, 1).
    pub x: f32,
    /// Its density.
    pub pdf: f32,
    /// The bucket it lies in.
    pub bucket: usize,
}

impl Distribution1D {
    /// The distribution of `f` (values below zero or NaN count as zero). Panics on an empty `f`.
    pub fn new(f: &[f32]) -> Self {
        assert!(!f.is_empty(), "a distribution needs at least one bucket");
        let n = f.len();
        let mut sums = Vec::with_capacity(n + 1);
        let mut acc = 0f64;
        sums.push(0f64);
        for &v in f {
            acc += if v > 0.0 && v.is_finite() { v as f64 } else { 0.0 };
            sums.push(acc);
        }
        let cdf: Vec<f32> = if acc > 0.0 {
            sums.iter().map(|&s| (s / acc) as f32).collect()
        } else {
            (0..=n).map(|i| i as f32 / n as f32).collect()
        };
        Distribution1D { cdf, integral: acc / n as f64 }
    }

    /// Buckets.
    #[inline]
    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    /// Never: a distribution has at least one bucket.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The function's mean over [0, 1) (0 for an all-zero function).
    #[inline]
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// The probability of bucket `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.cdf[i + 1] - self.cdf[i]
    }

    /// The density at `x` in [0, 1).
    #[inline]
    pub fn pdf(&self, x: f32) -> f32 {
        let n = self.len();
        let i = ((x * n as f32) as usize).min(n - 1);
        self.pmf(i) * n as f32
    }

    /// The bucket `u` in [0, 1) falls in: the last `i < n` with `cdf[i] ≤ u` (a bucket of
    /// probability 0 is never chosen).
    #[inline]
    fn find(&self, u: f32) -> usize {
        let n = self.len();
        // Entries cdf[1..n] that are ≤ u: every bucket before the chosen one.
        self.cdf[1..n].partition_point(|&c| c <= u)
    }

    /// Inverts the CDF at `u` in [0, 1): the point, its density and its bucket.
    #[inline]
    pub fn sample(&self, u: f32) -> Sample1D {
        let n = self.len();
        let (i, rest) = self.sample_discrete(u);
        let x = ((i as f32 + rest) / n as f32).min(1.0 - f32::EPSILON / 2.0);
        Sample1D { x, pdf: self.pmf(i) * n as f32, bucket: i }
    }

    /// Chooses a bucket with probability [`Self::pmf`] from `u` in [0, 1), and returns it with `u`
    /// remapped to [0, 1) within the bucket's share of the CDF (so that one stratified number
    /// both chooses and places, pbrt-v4's `SampleDiscrete`).
    #[inline]
    pub fn sample_discrete(&self, u: f32) -> (usize, f32) {
        let i = self.find(u);
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let rest = if hi > lo { ((u - lo) / (hi - lo)).clamp(0.0, 1.0 - f32::EPSILON / 2.0) } else { 0.0 };
        (i, rest)
    }
}

/// A piecewise-constant density over [0, 1)², `nu × nv` equal cells, proportional to the given
/// function (pbrt-v4 `PiecewiseConstant2D`): the marginal density of `v` (rows), then the
/// conditional density of `u` within the chosen row.
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    /// The distribution of `f`, row-major: `f[v·nu + u]`. Panics unless `f.len() == nu·nv > 0`.
    pub fn new(f: &[f32], nu: usize, nv: usize) -> Self {
        assert!(nu > 0 && nv > 0 && f.len() == nu * nv, "{} values for {nu}×{nv} cells", f.len());
        let conditional: Vec<Distribution1D> = f.chunks(nu).map(Distribution1D::new).collect();
        let rows: Vec<f32> = conditional.iter().map(|d| d.integral() as f32).collect();
        Distribution2D { marginal: Distribution1D::new(&rows), conditional }
    }

    /// The function's mean over [0, 1)².
    #[inline]
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// Warps `u` in [0, 1)² to a point of density [`Self::pdf`]; returns the point and its density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let v = self.marginal.sample(u.y);
        let c = self.conditional[v.bucket].sample(u.x);
        (Vec2::new(c.x, v.x), c.pdf * v.pdf)
    }

    /// The density at `p` in [0, 1)².
    #[inline]
    pub fn pdf(&self, p: Vec2) -> f32 {
        let nv = self.marginal.len();
        let row = ((p.y * nv as f32) as usize).min(nv - 1);
        self.marginal.pdf(p.y) * self.conditional[row].pdf(p.x)
    }
}

/// Calls `f` with one point in each of the `n × n` equal strata of [0, 1)², row by row, jittered
/// uniformly within its stratum by two draws of `rng` (jittered sampling, Cook 1986).
#[inline]
pub fn stratified_2d(n: u32, rng: &mut Rng, mut f: impl FnMut(Vec2)) {
    let inv = 1.0 / n as f32;
    for j in 0..n {
        for i in 0..n {
            let (a, b) = (rng.f32(), rng.f32());
            // min(): (i + ξ)/n can round up to 1.0 for ξ just below 1.
            let x = ((i as f32 + a) * inv).min(1.0 - f32::EPSILON / 2.0);
            let y = ((j as f32 + b) * inv).min(1.0 - f32::EPSILON / 2.0);
            f(Vec2::new(x, y));
        }
    }
}

/// Barycentrics `(b0, b1, b2)` of a uniformly distributed point of a triangle from `u` in
/// [0, 1)²: Heitz 2019, "A Low-Distortion Map Between Triangle and Square" (pbrt-v4
/// `SampleUniformTriangle`). Each half of the square (`u0 < u1` and the rest) maps linearly onto
/// half of the triangle, so the map preserves area (the density is `1/area`) and keeps strata
/// compact, unlike the square-root map.
#[inline]
pub fn uniform_triangle(u: Vec2) -> [f32; 3] {
    let (b0, b1) = if u.x < u.y {
        let b0 = u.x * 0.5;
        (b0, u.y - b0)
    } else {
        let b1 = u.y * 0.5;
        (u.x - b1, b1)
    };
    [b0, b1, 1.0 - b0 - b1]
}

/// The solid-angle density of a point drawn uniformly by area on a surface of area `area`, seen
/// at distance² `dist2` and at cosine `cos_light` to that surface's normal: `r² / (A·|cos θ_l|)`
/// (the area-to-solid-angle Jacobian, pbrt-v4 §4.2.3 and §12.2). Infinite for a grazing point.
#[inline]
pub fn area_to_solid_angle_pdf(area: f32, dist2: f32, cos_light: f32) -> f32 {
    dist2 / (area * cos_light.abs())
}

/// A cosine-weighted direction of the hemisphere around local +Z from `u` in [0, 1)², by
/// Shirley & Chiu 1997's concentric map of the square to the disk lifted to the hemisphere
/// (Malley's method; pbrt-v4 `SampleCosineHemisphere`): density `cos θ / π`.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3A::new(d.x, d.y, z)
}

/// Shirley & Chiu 1997, "A Low Distortion Map Between Disk and Square": `u` in [0, 1)² to the
/// unit disk, area-preserving, squares to concentric rings.
#[inline]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = u * 2.0 - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, std::f32::consts::FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (o.x / o.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-6 * b.abs().max(1.0)
    }

    /// f = [1, 3]: CDF [0, 1/4, 1]. u = 0.1 lies in bucket 0 at 0.4 of its share: x = 0.2, density
    /// (1/4)·2 = 1/2. u = 0.5 lies in bucket 1 at (0.5 − 0.25)/0.75 = 1/3: x = (1 + 1/3)/2 = 2/3,
    /// density (3/4)·2 = 3/2; as a discrete choice, bucket 1 with the remainder 1/3.
    #[test]
    fn one_d_inverts_the_cdf_by_hand() {
        let d = Distribution1D::new(&[1.0, 3.0]);
        assert_eq!(d.len(), 2);
        assert!(close(d.integral() as f32, 2.0));
        let s = d.sample(0.1);
        assert!(close(s.x, 0.2) && close(s.pdf, 0.5) && s.bucket == 0, "{s:?}");
        let s = d.sample(0.5);
        assert!(close(s.x, 2.0 / 3.0) && close(s.pdf, 1.5) && s.bucket == 1, "{s:?}");
        let (i, rest) = d.sample_discrete(0.5);
        assert!(i == 1 && close(rest, 1.0 / 3.0));
        assert!(close(d.pmf(0), 0.25) && close(d.pdf(0.7), 1.5));
    }

    /// f = [0, 2, 0, 2]: CDF [0, 0, 1/2, 1/2, 1]; empty buckets are never chosen: u = 0 is bucket
    /// 1's start (x = 1/4), u = 1/2 bucket 3's start (x = 3/4). All zero: uniform.
    #[test]
    fn one_d_never_picks_an_empty_bucket() {
        let d = Distribution1D::new(&[0.0, 2.0, 0.0, 2.0]);
        assert_eq!(d.sample(0.0).x, 0.25);
        assert_eq!(d.sample(0.5).x, 0.75);
        assert!(close(d.sample(0.25).x, 0.375));
        for k in 0..1000 {
            let b = d.sample(k as f32 / 1000.0).bucket;
            assert!(b == 1 || b == 3, "{k}: {b}");
        }
        let flat = Distribution1D::new(&[0.0, 0.0, f32::NAN, -1.0]);
        assert_eq!(flat.integral(), 0.0);
        let s = flat.sample(0.6);
        assert!(close(s.x, 0.6) && close(s.pdf, 1.0), "{s:?}");
    }

    /// Rows v = 0: [1, 1], v = 1: [2, 6]; row means 1 and 4, marginal CDF [0, 0.2, 1]. u = (0.5,
    /// 0.6): row 1 at (0.6 − 0.2)/0.8 = 1/2 (y = 3/4, density 0.8·2 = 1.6), then within the row
    /// CDF [0, 1/4, 1] at 1/3 of bucket 1 (x = 2/3, density 1.5): 2.4 = f / mean = 6 / 2.5.
    #[test]
    fn two_d_by_hand() {
        let d = Distribution2D::new(&[1.0, 1.0, 2.0, 6.0], 2, 2);
        assert!(close(d.integral() as f32, 2.5));
        let (p, pdf) = d.sample(Vec2::new(0.5, 0.6));
        assert!(close(p.x, 2.0 / 3.0) && close(p.y, 0.75) && close(pdf, 2.4), "{p} {pdf}");
        assert!(close(d.pdf(Vec2::new(0.1, 0.2)), 1.0 / 2.5));
        assert!(close(d.pdf(p), 2.4));
    }

    #[test]
    fn strata_hold_one_point_each() {
        let mut rng = Rng::new(3);
        let mut seen = vec![];
        stratified_2d(3, &mut rng, |u| seen.push(u));
        assert_eq!(seen.len(), 9);
        for (k, u) in seen.iter().enumerate() {
            let (i, j) = ((k % 3) as f32, (k / 3) as f32);
            assert!(u.x >= i / 3.0 && u.x < (i + 1.0) / 3.0 && u.y >= j / 3.0 && u.y < (j + 1.0) / 3.0, "{k}: {u}");
        }
    }

    /// Heitz's map by hand: u = (0.2, 0.6) (u0 < u1): b0 = 0.1, b1 = 0.6 − 0.1 = 0.5; u = (0.6,
    /// 0.2): b1 = 0.1, b0 = 0.5. Each half of the square is a linear map of determinant 1/2 onto
    /// half of the triangle (b1 ≥ b0 or b0 ≥ b1), so the centres of a fine grid of strata average
    /// to the centroid (1/3, 1/3, 1/3).
    #[test]
    fn triangle_map_by_hand() {
        let b = uniform_triangle(Vec2::new(0.2, 0.6));
        assert!(close(b[0], 0.1) && close(b[1], 0.5) && close(b[2], 0.4), "{b:?}");
        let b = uniform_triangle(Vec2::new(0.6, 0.2));
        assert!(close(b[0], 0.5) && close(b[1], 0.1) && close(b[2], 0.4), "{b:?}");
        let n = 64;
        let mut mean = [0f64; 3];
        for j in 0..n {
            for i in 0..n {
                let b = uniform_triangle(Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32));
                assert!(b.iter().all(|&x| (0.0..=1.0).contains(&x)), "{b:?}");
                for k in 0..3 {
                    mean[k] += b[k] as f64 / (n * n) as f64;
                }
            }
        }
        assert!(mean.iter().all(|m| (m - 1.0 / 3.0).abs() < 2e-3), "{mean:?}");
    }

    /// The disk map by hand: the centre maps to the pole; u = (3/4, 1/2) is offset (1/2, 0): r =
    /// 1/2 at angle 0, z = √(1 − 1/4); u = (1/2, 1) is (0, 1): r = 1 at π/2, on the horizon.
    #[test]
    fn cosine_hemisphere_by_hand() {
        assert_eq!(cosine_hemisphere(Vec2::splat(0.5)), Vec3A::Z);
        let d = cosine_hemisphere(Vec2::new(0.75, 0.5));
        assert!((d - Vec3A::new(0.5, 0.0, 0.75f32.sqrt())).length() < 1e-6, "{d}");
        let d = cosine_hemisphere(Vec2::new(0.5, 1.0));
        assert!((d - Vec3A::new(0.0, 1.0, 0.0)).length() < 1e-6, "{d}");
        assert!(close(area_to_solid_angle_pdf(2.0, 9.0, -0.5), 9.0));
    }
}
