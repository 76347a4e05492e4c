//! Integrators: the Whitted tracer, its sampler and film, the AOV renderer and render statistics.

mod adaptive;
mod aov;
mod direct;
mod film;
mod sampler;
mod settings;
mod stats;
mod whitted;

pub use adaptive::PixelPattern;
pub use aov::{render_aov, render_aov_filtered, Aov, AovImage};
pub use film::Film;
pub use sampler::StratifiedSampler;
pub use settings::{AdaptiveSettings, RenderSettings, MAX_N};
pub use stats::{RayCounts, RenderStats};
pub use whitted::WhittedTracer;
