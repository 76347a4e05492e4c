//! Deterministic per-pixel random numbers and N×N stratified (jittered) pixel samples.

/// splitmix64 (Steele, Lea, Flood 2014, "Fast Splittable Pseudorandom Number Generators"):
/// advances `state` and returns the next 64-bit output. The same generator as the Embree
/// reference's incoherent rays.
#[inline]
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A small random stream for one pixel, seeded from the pixel's coordinates and a render seed,
/// so that the image does not depend on which thread renders which pixel.
#[derive(Clone, Copy, Debug)]
pub struct PixelRng {
    state: u64,
}

impl PixelRng {
    /// The stream of pixel `(x, y)` under `seed`.
    #[inline]
    pub fn new(seed: u64, x: u32, y: u32) -> Self {
        let mut s = seed ^ ((y as u64) << 32 | x as u64).wrapping_mul(0xD6E8_FEB8_6659_FD93);
        // One scramble so that neighbouring pixels start far apart.
        let state = splitmix64(&mut s);
        PixelRng { state }
    }

    /// A stream from a raw state.
    pub fn from_state(state: u64) -> Self {
        PixelRng { state }
    }

    /// Uniform in [0, 1): the top 24 bits as a float (exactly representable).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (splitmix64(&mut self.state) >> 40) as f32 * (1.0 / 16_777_216.0)
    }
}

/// `n × n` strata per pixel, one sample in each: jittered within the stratum, or at its centre.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StratifiedSampler {
    /// Strata per axis (≥ 1).
    pub n: u32,
    /// Jitter within each stratum (false: stratum centres).
    pub jitter: bool,
}

impl StratifiedSampler {
    /// Calls `f(sx, sy)` for each of the `n²` sample offsets in `[0,1)²`, row by row.
    #[inline]
    pub fn for_each_sample(&self, rng: &mut PixelRng, mut f: impl FnMut(f32, f32)) {
        let inv = 1.0 / self.n as f32;
        for j in 0..self.n {
            for i in 0..self.n {
                let (jx, jy) = if self.jitter { (rng.next_f32(), rng.next_f32()) } else { (0.5, 0.5) };
                // min(): (i + ξ)/n can round up to 1.0 for ξ just below 1.
                let sx = ((i as f32 + jx) * inv).min(1.0 - f32::EPSILON / 2.0);
                let sy = ((j as f32 + jy) * inv).min(1.0 - f32::EPSILON / 2.0);
                f(sx, sy);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // First outputs for state 0, from the published reference implementation.
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn one_sample_per_stratum() {
        let mut rng = PixelRng::new(1, 3, 4);
        let mut seen = vec![];
        StratifiedSampler { n: 4, jitter: true }.for_each_sample(&mut rng, |x, y| seen.push((x, y)));
        assert_eq!(seen.len(), 16);
        for (k, (x, y)) in seen.iter().enumerate() {
            let (i, j) = ((k % 4) as f32, (k / 4) as f32);
            assert!(*x >= i / 4.0 && *x < (i + 1.0) / 4.0 && *y >= j / 4.0 && *y < (j + 1.0) / 4.0);
        }
        let mut centres = vec![];
        StratifiedSampler { n: 1, jitter: false }.for_each_sample(&mut rng, |x, y| centres.push((x, y)));
        assert_eq!(centres, vec![(0.5, 0.5)]);
    }

    #[test]
    fn streams_are_deterministic_and_distinct() {
        let a: Vec<f32> = (0..4)
            .map({
                let mut r = PixelRng::new(7, 10, 20);
                move |_| r.next_f32()
            })
            .collect();
        let b: Vec<f32> = (0..4)
            .map({
                let mut r = PixelRng::new(7, 10, 20);
                move |_| r.next_f32()
            })
            .collect();
        let c: Vec<f32> = (0..4)
            .map({
                let mut r = PixelRng::new(7, 11, 20);
                move |_| r.next_f32()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|&x| (0.0..1.0).contains(&x)));
    }
}
