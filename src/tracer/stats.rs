//! Ray counters and the render summary.

use std::ops::{Add, AddAssign};

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RayCounts {
    /// Primary rays from the camera.
    pub camera: u64,
    /// Shadow (any-hit) rays towards lights.
    pub shadow: u64,
    /// Mirror and Fresnel reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
    /// Shadow rays that found a blocker (any-hit queries that stopped early).
    pub shadow_occluded: u64,
    /// Shadow rays not traced: the light is below the shading or geometric horizon (n·l ≤ 0) or
    /// the BRDF is black for it.
    pub shadow_skipped: u64,
    /// Reflection/refraction rays not traced because the path's throughput fell below
    /// `min_throughput`.
    pub cut_throughput: u64,
    /// Reflection/refraction rays not traced because the maximum depth was reached.
    pub cut_depth: u64,
    /// Texture lookups (material inputs read from textures).
    pub texture_lookups: u64,
    /// Camera and secondary rays continued through an alpha-blended surface.
    pub blend_continued: u64,
    /// Shadow rays continued through an alpha-blended surface.
    pub shadow_blend_continued: u64,
    /// Shadow rays towards area-light samples (emissive triangles).
    pub area_shadow: u64,
    /// Area-light samples without a shadow ray: the sampled point faces away from the shading
    /// point (or emits nothing there), lies below its shading or geometric horizon, or the BRDF is
    /// black for it; and every sample of a point that the whole light set lies below.
    pub area_skipped: u64,
    /// Area-light shadow rays that found a blocker.
    pub area_occluded: u64,
    /// Shadow rays towards environment samples.
    pub env_shadow: u64,
    /// Environment samples without a shadow ray: below the shading or geometric horizon, zero
    /// density or radiance, or a black BRDF.
    pub env_skipped: u64,
    /// Environment shadow rays that found a blocker.
    pub env_occluded: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera
            + self.shadow
            + self.reflection
            + self.refraction
            + self.blend_continued
            + self.shadow_blend_continued
            + self.area_shadow
            + self.env_shadow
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
            shadow_occluded: self.shadow_occluded + o.shadow_occluded,
            shadow_skipped: self.shadow_skipped + o.shadow_skipped,
            cut_throughput: self.cut_throughput + o.cut_throughput,
            cut_depth: self.cut_depth + o.cut_depth,
            texture_lookups: self.texture_lookups + o.texture_lookups,
            blend_continued: self.blend_continued + o.blend_continued,
            shadow_blend_continued: self.shadow_blend_continued + o.shadow_blend_continued,
            area_shadow: self.area_shadow + o.area_shadow,
            area_skipped: self.area_skipped + o.area_skipped,
            area_occluded: self.area_occluded + o.area_occluded,
            env_shadow: self.env_shadow + o.env_shadow,
            env_skipped: self.env_skipped + o.env_skipped,
            env_occluded: self.env_occluded + o.env_occluded,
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
    /// Samples per pixel (N² for N×N; the mean for adaptive sampling, rounded).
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
    /// Time to read the scene file into a scene (parsing, decoding, textures), in milliseconds.
    pub load_ms: f64,
    /// Time from the loaded scene to the prepared one (the accelerator build, `build_ms`, included),
    /// in milliseconds. `load_ms + prepare_ms + seconds` is the time to the written image.
    pub prepare_ms: f64,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Threads used.
    pub threads: usize,
    /// Texture filter (`--texture-filter`): "bilinear" or "trilinear".
    pub texture_filter: String,
    /// Exposure applied when writing, in EV (`--exposure`, plus `--auto-exposure`'s).
    pub exposure_ev: f64,
    /// What `--auto-exposure` measured; absent without it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub auto_exposure: Option<crate::display::AutoExposure>,
    /// The tone curve applied (`--tonemap`), or "none" when the output is not a colour PNG
    /// (EXR and PFM are linear; AOVs are not radiance).
    pub tonemap: String,
    /// The crop rendered (`--crop`, `--tile`): `rays` are those of its pixels; absent for the
    /// whole image.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<super::Rect>,
}

impl std::fmt::Display for RenderStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}x{}, {} spp: {:.3} s, {:.2} Mrays/s (camera {}, shadow {}, reflection {}, refraction {}); \
             skipped: {} shadow (n·l ≤ 0 or black BRDF), {} secondary (throughput), {} secondary (depth); \
             {} shadow rays occluded, {} texture lookups ({}); {} + {} built in {:.1} ms, {} threads",
            self.width,
            self.height,
            self.samples,
            self.seconds,
            self.mrays_per_s,
            self.rays.camera,
            self.rays.shadow,
            self.rays.reflection,
            self.rays.refraction,
            self.rays.shadow_skipped,
            self.rays.cut_throughput,
            self.rays.cut_depth,
            self.rays.shadow_occluded,
            self.rays.texture_lookups,
            self.texture_filter,
            self.accel,
            self.intersector,
            self.build_ms,
            self.threads
        )?;
        let r = &self.rays;
        if r.area_shadow + r.area_skipped > 0 {
            write!(
                f,
                "; area lights: {} shadow rays, {} occluded, {} samples skipped",
                r.area_shadow, r.area_occluded, r.area_skipped
            )?;
        }
        if r.env_shadow + r.env_skipped > 0 {
            write!(
                f,
                "; environment: {} shadow rays, {} occluded, {} samples skipped",
                r.env_shadow, r.env_occluded, r.env_skipped
            )?;
        }
        if self.rays.blend_continued + self.rays.shadow_blend_continued > 0 {
            write!(
                f,
                "; through blended surfaces: {} camera/secondary, {} shadow",
                self.rays.blend_continued, self.rays.shadow_blend_continued
            )?;
        }
        if self.exposure_ev != 0.0 || self.auto_exposure.is_some() {
            write!(f, "; exposure {:+.3} EV", self.exposure_ev)?;
            if let Some(a) = &self.auto_exposure {
                write!(
                    f,
                    " (auto {:+.3} EV: log-average luminance {:.4e} over {} pixels)",
                    a.ev, a.log_average_luminance, a.pixels
                )?;
            }
        }
        if !matches!(self.tonemap.as_str(), "" | "clamp" | "none") {
            write!(f, "; tone map {}", self.tonemap)?;
        }
        Ok(())
    }
}
