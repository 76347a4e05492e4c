//! The Lambertian (perfectly diffuse) BRDF.

use super::spec::{Key, Params};
use super::{above, Bxdf};
use crate::color::Color;
use glam::Vec3A;
use std::f32::consts::FRAC_1_PI;
use std::fmt;

/// Lambert 1760, *Photometria*: a constant BRDF `f_r = albedo / π`, which reflects the fraction
/// `albedo` of the incident irradiance (`∫ f_r cosθ dω = albedo`). The albedo is the material's
/// base colour. Reciprocal; energy-conserving for albedo ≤ 1. `--brdf lambert` (no keys).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lambert;

impl Bxdf for Lambert {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A, base_color: Color) -> Color {
        if !above(wo, wi) {
            return Color::BLACK;
        }
        base_color * FRAC_1_PI
    }
}

impl Params for Lambert {
    const NAME: &'static str = "lambert";
    const KEYS: &'static [Key] = &[];
    fn set(&mut self, _key: &str, _value: &str) -> Result<bool, String> {
        Ok(false)
    }
    fn write_params(&self, _f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Ok(())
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
        // Exactly at the horizon (n·l = 0): black, not a division by zero somewhere.
        assert_eq!(Lambert.eval(Vec3A::Z, Vec3A::X, a), Color::BLACK);
    }
}
