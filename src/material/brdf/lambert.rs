//! The Lambertian (perfectly diffuse) BRDF.

use super::Bxdf;
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::FRAC_1_PI;

/// Lambert 1760: a constant BRDF `f_r = albedo / π`, which reflects the fraction `albedo` of the
/// incident irradiance (∫ f_r cosθ dω = albedo). The albedo is the material's base colour.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lambert;

impl Bxdf for Lambert {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Color::BLACK;
        }
        base_color * FRAC_1_PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_over_the_hemisphere_and_black_below() {
        let a = Color::new(0.5, 0.25, 1.0);
        let f = Lambert.eval(Vec3A::Z, Vec3A::new(0.6, 0.0, 0.8), a);
        assert_eq!(f, a * FRAC_1_PI);
        assert_eq!(Lambert.eval(Vec3A::Z, Vec3A::new(0.6, 0.0, -0.8), a), Color::BLACK);
    }
}
