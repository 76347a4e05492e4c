//! Ray counters and the render summary.

use std::ops::{Add, AddAssign};

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    /// Primary rays from the camera.
    pub camera: u64,
    /// Shadow (any-hit) rays towards lights.
    pub shadow: u64,
    /// Mirror and Fresnel reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.reflection + self.refraction
    }
}

impl Add for RayCounts {
    type Output = RayCounts;
    fn add(self, o: RayCounts) -> RayCounts {
        RayCounts {
            camera: self.camera + o.camera,
            shadow: self.shadow + o.shadow,
            reflection: self.reflection + o.reflection,
            refraction: self.refraction + o.refraction,
        }
    }
}
impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: RayCounts) {
        *self = *self + o;
    }
}

/// The summary of a render (`--stats FILE.json` writes it).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RenderStats {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Samples per pixel (N² for N×N).
    pub samples: u32,
    /// Render time in seconds (tracing only; loading and building excluded).
    pub seconds: f64,
    /// Rays by kind.
    pub rays: RayCounts,
    /// Millions of rays per second (all kinds).
    pub mrays_per_s: f64,
    /// Accelerator used.
    pub accel: String,
    /// Intersector used.
    pub intersector: String,
    /// Accelerator build time in milliseconds.
    pub build_ms: f64,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Threads used.
    pub threads: usize,
}

impl std::fmt::Display for RenderStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}x{}, {} spp: {:.3} s, {:.2} Mrays/s (camera {}, shadow {}, reflection {}, refraction {}); \
             {} + {} built in {:.1} ms, {} threads",
            self.width,
            self.height,
            self.samples,
            self.seconds,
            self.mrays_per_s,
            self.rays.camera,
            self.rays.shadow,
            self.rays.reflection,
            self.rays.refraction,
            self.accel,
            self.intersector,
            self.build_ms,
            self.threads
        )
    }
}
