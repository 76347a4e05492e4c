//! Integrators: the Whitted tracer, its sampler and film, the AOV renderer and render statistics.

mod adaptive;
mod aov;
mod film;
mod sampler;
mod stats;
mod whitted;

pub use adaptive::{AdaptiveSettings, PixelPattern};
pub use aov::{render_aov, Aov, AovImage};
pub use film::Film;
pub use sampler::{splitmix64, PixelRng, StratifiedSampler};
pub use stats::{RayCounts, RenderStats};
pub use whitted::{RenderSettings, WhittedTracer};
