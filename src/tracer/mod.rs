//! Integrators: the Whitted tracer, its sampler and film, the AOV renderer and render statistics.

mod adaptive;
mod aov;
mod direct;
mod film;
mod sampler;
mod settings;
mod stats;
pub mod tiling;
mod wavefront;
mod whitted;

pub use adaptive::{PixelPattern, ADAPTIVE_BYTES_PER_PIXEL};
pub use aov::{render_aov, render_aov_filtered, render_aov_region, Aov, AovImage};
pub use film::Film;
pub use sampler::StratifiedSampler;
pub use settings::{AdaptiveSettings, RenderSettings, MAX_N};
pub use stats::{RayCounts, RenderStats};
pub use tiling::Rect;
pub use whitted::WhittedTracer;
