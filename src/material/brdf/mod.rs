//! BRDF models, one file each, behind the small [`Bxdf`] trait; [`Brdf`] is the enum a
//! [`Material`](crate::Material) holds (enum dispatch: one branch per evaluation).

mod blinn_phong;
mod lambert;

pub use blinn_phong::BlinnPhong;
pub use lambert::Lambert;

use crate::color::Color;
use glam::Vec3A;

/// A reflectance model for light from point-like sources.
///
/// `eval(wo, wi, base_color)` returns the BRDF value f_r(wi → wo) in 1/sr, **without** the cosine
/// factor (pbrt's convention; Mitsuba folds `cosθ_i` in — the two must not be mixed). Directions
/// are unit vectors in the local shading frame (z = shading normal, x = tangent), both pointing
/// away from the surface; `base_color` is the material's (possibly textured) base colour.
/// Implementations return black when either direction is below the surface.
pub trait Bxdf {
    /// f_r(wi → wo) for unit local directions.
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color;
}

/// The BRDF models, by name (`--brdf NAME`).
#[derive(Clone, Debug, PartialEq)]
pub enum Brdf {
    /// [`Lambert`].
    Lambert(Lambert),
    /// [`BlinnPhong`].
    BlinnPhong(BlinnPhong),
}

impl Brdf {
    /// The `--brdf` name of the model.
    pub fn name(&self) -> &'static str {
        match self {
            Brdf::Lambert(_) => "lambert",
            Brdf::BlinnPhong(_) => "blinn-phong",
        }
    }
}

impl Bxdf for Brdf {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        match self {
            Brdf::Lambert(b) => b.eval(wo, wi, base_color),
            Brdf::BlinnPhong(b) => b.eval(wo, wi, base_color),
        }
    }
}
