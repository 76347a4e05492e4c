//! The look-at pinhole camera (and glTF's orthographic one), with the project's exact
//! pixel → ray convention.

use crate::numerics::{cross_exact, normalize_exact};
use crate::ray::{Ray, RayCone};
use glam::{Vec3, Vec3A};
use std::fmt;

/// How a camera maps the image plane to rays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole: rays start at the eye and fan out over the vertical field of view.
    Perspective {
        /// Vertical field of view in degrees.
        vertical_fov_deg: f32,
    },
    /// Parallel rays along the forward axis over a `2·xmag × 2·ymag` window (glTF's convention).
    Orthographic {
        /// Half the window's width in scene units.
        xmag: f32,
        /// Half the window's height in scene units.
        ymag: f32,
    },
}

/// A camera placed with `look_at`. The convention (relied on by tests and by external checks):
///
/// forward `f = normalize(target − eye)`, right `r = normalize(f × up)`, `u = r × f`; for pixel
/// `(px, py)` (row 0 at the top) and sample offset `(sx, sy) ∈ [0,1)²`:
/// `ndc_x = (2(px+sx)/W − 1)·tan(vfov/2)·W/H`, `ndc_y = (1 − 2(py+sy)/H)·tan(vfov/2)`,
/// `dir = normalize(f + ndc_x·r + ndc_y·u)`, origin = eye. Right-handed, Y up.
/// All of it is evaluated in `f32` in exactly that order, without fused multiply-adds.
#[derive(Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3A,
    /// Unit forward axis.
    pub forward: Vec3A,
    /// Unit right axis.
    pub right: Vec3A,
    /// Unit up axis of the image plane (`right × forward`).
    pub up: Vec3A,
    /// Perspective or orthographic.
    pub projection: Projection,
    /// `tan(vfov/2)` for perspective cameras (cached).
    tan_half: f32,
    /// Aspect ratio the camera was authored for (glTF's `aspectRatio`), if any. The image's own
    /// aspect ratio is used for rendering; this is informational.
    pub authored_aspect: Option<f32>,
}

impl Camera {
    /// A perspective camera at `eye` looking at `target`, with `up` giving the roll and
    /// `vertical_fov_deg` the vertical field of view. Returns `None` when the frame is degenerate
    /// (eye == target, `up` parallel to the view direction, non-finite input or fov outside (0, 180)).
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, vertical_fov_deg: f32) -> Option<Camera> {
        if !(vertical_fov_deg > 0.0 && vertical_fov_deg < 180.0) {
            return None;
        }
        let mut cam = Self::frame(eye, target, up, Projection::Perspective { vertical_fov_deg })?;
        cam.tan_half = (vertical_fov_deg.to_radians() * 0.5).tan();
        Some(cam)
    }

    /// An orthographic camera at `eye` looking at `target` over a window of half-extents
    /// `xmag × ymag`. The window is stretched to the image's aspect ratio by `ymag` (height kept).
    pub fn orthographic(eye: Vec3, target: Vec3, up: Vec3, xmag: f32, ymag: f32) -> Option<Camera> {
        if !(xmag.is_finite() && ymag.is_finite() && xmag > 0.0 && ymag > 0.0) {
            return None;
        }
        Self::frame(eye, target, up, Projection::Orthographic { xmag, ymag })
    }

    /// A camera from an explicit orthonormal frame (used by loaders that have a camera-to-world
    /// matrix). `forward` and `up` need not be exactly orthogonal; they are re-orthonormalized.
    pub fn from_frame(eye: Vec3, forward: Vec3, up: Vec3, projection: Projection) -> Option<Camera> {
        let mut cam = Self::frame(eye, eye + forward, up, projection)?;
        if let Projection::Perspective { vertical_fov_deg } = projection {
            if !(vertical_fov_deg > 0.0 && vertical_fov_deg < 180.0) {
                return None;
            }
            cam.tan_half = (vertical_fov_deg.to_radians() * 0.5).tan();
        }
        Some(cam)
    }

    fn frame(eye: Vec3, target: Vec3, up: Vec3, projection: Projection) -> Option<Camera> {
        let (eye, target, up) = (Vec3A::from(eye), Vec3A::from(target), Vec3A::from(up));
        if !(eye.is_finite() && target.is_finite() && up.is_finite()) {
            return None;
        }
        let forward = normalize_exact(target - eye);
        let right = normalize_exact(cross_exact(forward, up));
        let cam_up = cross_exact(right, forward);
        if !(forward.is_finite() && right.is_finite() && cam_up.is_finite()) {
            return None;
        }
        Some(Camera { eye, forward, right, up: cam_up, projection, tan_half: 1.0, authored_aspect: None })
    }

    /// `tan(vfov / 2)` (1 for orthographic cameras).
    pub fn tan_half_fov(&self) -> f32 {
        self.tan_half
    }

    /// The ray cone of a camera ray of a `height`-pixel-high image sampled with
    /// `samples_per_axis × samples_per_axis` samples per pixel (Akenine-Möller et al. 2019, Ray
    /// Tracing Gems ch. 20, §20.3.4): a pinhole's cone starts at width 0 with the spread angle of
    /// one pixel, `γ = atan(2·tan(ψ/2) / H)` for the vertical field of view `ψ`; an orthographic
    /// camera's is a cylinder as wide as a pixel, `2·ymag / H`, spread 0. With N × N samples each
    /// sample stands for a pixel N times smaller on each axis, so `H` becomes `N·H` (the
    /// footprint shrinks by N). The chapter uses one cone for every pixel, the centre pixel's:
    /// towards the image's corners a pixel subtends a slightly smaller angle, so the footprint
    /// errs a little on the blurry side there.
    pub fn ray_cone(&self, height: u32, samples_per_axis: u32) -> RayCone {
        let rows = height.max(1) as f32 * samples_per_axis.max(1) as f32;
        match self.projection {
            Projection::Perspective { .. } => RayCone { width: 0.0, spread: (2.0 * self.tan_half / rows).atan() },
            Projection::Orthographic { ymag, .. } => RayCone { width: 2.0 * ymag / rows, spread: 0.0 },
        }
    }

    /// The ray through pixel `(px, py)` of a `width × height` image at sample offset `(sx, sy)`
    /// within the pixel (`(0.5, 0.5)` is the centre). The direction is unit length.
    #[inline]
    pub fn generate_ray(&self, px: u32, py: u32, sx: f32, sy: f32, width: u32, height: u32) -> Ray {
        let (w, h) = (width as f32, height as f32);
        let x = (2.0 * (px as f32 + sx)) / w - 1.0;
        let y = 1.0 - (2.0 * (py as f32 + sy)) / h;
        match self.projection {
            Projection::Perspective { .. } => {
                let aspect = w / h;
                let ndc_x = (x * self.tan_half) * aspect;
                let ndc_y = y * self.tan_half;
                let dir = normalize_exact((self.forward + self.right * ndc_x) + self.up * ndc_y);
                Ray::new(self.eye, dir)
            }
            Projection::Orthographic { ymag, .. } => {
                let aspect = w / h;
                let origin = self.eye + self.right * (x * ymag * aspect) + self.up * (y * ymag);
                Ray::new(origin, self.forward)
            }
        }
    }
}

impl fmt::Debug for Camera {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Camera {{ eye: {}, forward: {}, right: {}, up: {}, {:?} }}",
            self.eye, self.forward, self.right, self.up, self.projection
        )
    }
}
impl fmt::Display for Camera {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.projection {
            Projection::Perspective { vertical_fov_deg } => {
                write!(f, "perspective camera at {} looking {} (vfov {vertical_fov_deg}°)", self.eye, self.forward)
            }
            Projection::Orthographic { xmag, ymag } => {
                write!(f, "orthographic camera at {} looking {} ({xmag} × {ymag})", self.eye, self.forward)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_pixel_looks_forward_and_axes_are_right_handed() {
        let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 90.0).unwrap();
        assert_eq!(cam.right, Vec3A::X);
        assert_eq!(cam.up, Vec3A::Y);
        // 2x2 image: pixel (1, 0) sample (0, 1) sits exactly at the image centre.
        let r = cam.generate_ray(1, 0, 0.0, 1.0, 2, 2);
        assert_eq!(r.dir, Vec3A::new(0.0, 0.0, -1.0));
        // Top-left corner of a square image with vfov 90°: ndc (-1, 1).
        let c = cam.generate_ray(0, 0, 0.0, 0.0, 4, 4);
        let e = Vec3A::new(-1.0, 1.0, -1.0) / 3f32.sqrt();
        assert!((c.dir - e).length() < 1e-6, "{}", c.dir);
    }

    #[test]
    fn aspect_ratio_widens_x_only() {
        let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 90.0).unwrap();
        // Right edge of a 2:1 image at mid height: ndc_x = 2.
        let r = cam.generate_ray(8, 2, 0.0, 0.0, 8, 4);
        assert!((r.dir - Vec3A::new(2.0, 0.0, -1.0) / 5f32.sqrt()).length() < 1e-6);
    }

    #[test]
    fn degenerate_frames_are_refused() {
        assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Y, 45.0).is_none());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Y, Vec3::Y, 45.0).is_none());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, 0.0).is_none());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Z, Vec3::Y, f32::NAN).is_none());
    }

    #[test]
    fn ray_cone_spans_one_pixel() {
        // vfov 90° over 100 rows: the image plane at distance 1 is 2 high, a pixel 0.02, so the
        // spread is atan(0.02) and the width at distance 10 is ≈ 0.2 (a pixel's footprint there).
        let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 90.0).unwrap();
        let c = cam.ray_cone(100, 1);
        assert_eq!(c.width, 0.0);
        assert!((c.spread - 0.02f32.atan()).abs() < 1e-7, "{c:?}");
        assert!((c.width_at(10.0) - 0.2).abs() < 1e-4);
        // 4 × 4 samples: a quarter of that.
        assert!((cam.ray_cone(100, 4).spread - 0.005f32.atan()).abs() < 1e-7);
        // Orthographic, window 2·ymag = 4 high over 100 rows: 0.04 wide wherever it goes.
        let o = Camera::orthographic(Vec3::Z, Vec3::ZERO, Vec3::Y, 3.0, 2.0).unwrap();
        assert_eq!(o.ray_cone(100, 1), RayCone { width: 0.04, spread: 0.0 });
        assert_eq!(o.ray_cone(100, 1).width_at(7.0), 0.04);
        // Continued by a mirror at distance 10 (β = 0): the width there, the same spread.
        let m = c.continued(10.0, 0.0);
        assert_eq!((m.width, m.spread), (c.width_at(10.0), c.spread));
    }

    #[test]
    fn orthographic_rays_are_parallel() {
        let cam = Camera::orthographic(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 1.0, 1.0).unwrap();
        let a = cam.generate_ray(0, 0, 0.0, 0.0, 2, 2);
        let b = cam.generate_ray(1, 1, 1.0, 1.0, 2, 2);
        assert_eq!(a.dir, b.dir);
        assert_eq!(a.origin, Vec3A::new(-1.0, 1.0, 5.0));
        assert_eq!(b.origin, Vec3A::new(1.0, -1.0, 5.0));
    }
}
