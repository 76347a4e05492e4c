//! What a render asks for: image size, sampling (uniform or adaptive), recursion, seed, texture
//! filtering.

use crate::light::LightSelection;
use crate::texture::TextureFilter;

/// What to render and how finely.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// `N` for N×N stratified samples per pixel.
    pub samples: u32,
    /// Jitter samples within their strata (false: stratum centres).
    pub jitter: bool,
    /// Maximum recursion depth for reflection/refraction (0: direct light only).
    pub max_depth: u32,
    /// Seed of the per-pixel random streams.
    pub seed: u64,
    /// Secondary rays whose path weight falls below this are not traced (their contribution
    /// is at most this fraction of the pixel).
    pub min_throughput: f32,
    /// Adaptive supersampling instead of uniform `samples × samples` (see
    /// [`AdaptiveSettings`]); `samples` is then ignored.
    pub adaptive: Option<AdaptiveSettings>,
    /// Bilinear on level 0, or trilinear at the level of each ray's cone (see
    /// [`crate::RayCone`]; `WhittedTracer::new`).
    pub texture_filter: TextureFilter,
    /// `N` for N×N stratified area-light samples per shading point (over all emissive triangles
    /// together; `--light-samples`).
    pub light_samples: u32,
    /// `N` for N×N stratified environment samples per shading point (`--env-samples`).
    pub env_samples: u32,
    /// How area-light samples choose among the emissive triangles (`--light-selection`).
    pub light_selection: LightSelection,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            width: 512,
            height: 512,
            samples: 1,
            jitter: true,
            max_depth: 5,
            seed: 0,
            min_throughput: 1e-3,
            adaptive: None,
            texture_filter: TextureFilter::Trilinear,
            light_samples: 2,
            env_samples: 2,
            light_selection: LightSelection::Auto,
        }
    }
}

/// Settings of the adaptive sampler.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveSettings {
    /// `base × base` coarse samples in every pixel (≥ 1).
    pub base: u32,
    /// `max × max` samples at most; a multiple of `base`, at most `MAX_N`.
    pub max: u32,
    /// Display-space contrast (0..1) above which a pixel is refined further.
    pub threshold: f32,
}

impl Default for AdaptiveSettings {
    fn default() -> Self {
        AdaptiveSettings { base: 1, max: 8, threshold: 0.03 }
    }
}

/// Largest `max` supported (the occupancy bitset of `PixelPattern`, `adaptive.rs`, holds
/// `MAX_N²` fine cells).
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
