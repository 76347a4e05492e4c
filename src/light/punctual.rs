//! Punctual lights: point, spot and directional.
//!
//! Units: point and spot lights have a radiant *intensity* `I` in W/sr per RGB channel, so the
//! irradiance at distance `r` facing the light is `I / r²`; directional lights have an
//! *irradiance* `E` in W/m². (glTF's candela and lux are converted by the loader; see README.)

use crate::color::Color;
use glam::{Vec3, Vec3A};
use std::fmt;

/// A point light radiating `intensity` (W/sr) equally in all directions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// World position.
    pub position: Vec3A,
    /// Radiant intensity, W/sr per channel.
    pub intensity: Color,
}

/// A spot light: a point light whose intensity falls off from `inner` to `outer` cone angle
/// around `direction`, with glTF's smooth falloff (KHR_lights_punctual: the squared linear ramp
/// in cosθ between the two cones).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// World position.
    pub position: Vec3A,
    /// Unit direction the spot points to.
    pub direction: Vec3A,
    /// Radiant intensity on the axis, W/sr per channel.
    pub intensity: Color,
    /// Cosine of the inner cone angle (full intensity inside).
    pub cos_inner: f32,
    /// Cosine of the outer cone angle (dark outside).
    pub cos_outer: f32,
}

/// A light infinitely far away, giving irradiance `irradiance` (W/m²) on a surface facing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction the light travels in.
    pub direction: Vec3A,
    /// Irradiance, W/m² per channel.
    pub irradiance: Color,
}

/// Any light of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// [`PointLight`].
    Point(PointLight),
    /// [`SpotLight`].
    Spot(SpotLight),
    /// [`DirectionalLight`].
    Directional(DirectionalLight),
}

/// What a light delivers at a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the point towards the light.
    pub wi: Vec3A,
    /// Distance to the light (+inf for directional lights).
    pub distance: f32,
    /// Irradiance on a surface facing the light (`I/r²`, or `E`), W/m².
    pub irradiance: Color,
}

impl Light {
    /// A point light at `position` with intensity `intensity` (W/sr).
    pub fn point(position: Vec3, intensity: Color) -> Light {
        Light::Point(PointLight { position: position.into(), intensity })
    }

    /// What the light delivers at `p`; `None` when it delivers nothing (outside a spot's cone,
    /// or `p` at the light's position).
    #[inline]
    pub fn illuminate(&self, p: Vec3A) -> Option<LightSample> {
        match self {
            Light::Point(l) => point_sample(l.position, l.intensity, p),
            Light::Spot(l) => {
                let s = point_sample(l.position, l.intensity, p)?;
                let cos = (-s.wi).dot(l.direction);
                let k = spot_falloff(cos, l.cos_inner, l.cos_outer);
                (k > 0.0).then(|| LightSample { irradiance: s.irradiance * k, ..s })
            }
            Light::Directional(l) => {
                Some(LightSample { wi: -l.direction, distance: f32::INFINITY, irradiance: l.irradiance })
            }
        }
    }

    /// Position for lights that have one.
    pub fn position(&self) -> Option<Vec3A> {
        match self {
            Light::Point(l) => Some(l.position),
            Light::Spot(l) => Some(l.position),
            Light::Directional(_) => None,
        }
    }

    /// True when position, direction and power are finite.
    pub fn is_valid(&self) -> bool {
        match self {
            Light::Point(l) => l.position.is_finite() && l.intensity.is_finite(),
            Light::Spot(l) => {
                l.position.is_finite() && l.direction.is_finite() && l.intensity.is_finite() && l.cos_inner.is_finite()
            }
            Light::Directional(l) => l.direction.is_finite() && l.irradiance.is_finite(),
        }
    }
}

#[inline]
fn point_sample(position: Vec3A, intensity: Color, p: Vec3A) -> Option<LightSample> {
    let d = position - p;
    let dist2 = d.length_squared();
    if !(dist2 > 0.0) {
        return None;
    }
    let dist = dist2.sqrt();
    Some(LightSample { wi: d / dist, distance: dist, irradiance: intensity / dist2 })
}

/// KHR_lights_punctual's spot attenuation: `t = clamp((cosθ − cos_outer)/(cos_inner − cos_outer))`, `t²`.
#[inline]
fn spot_falloff(cos: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    let scale = 1.0 / (cos_inner - cos_outer).max(1e-4);
    let t = ((cos - cos_outer) * scale).clamp(0.0, 1.0);
    t * t
}

impl fmt::Display for Light {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Light::Point(l) => write!(f, "point light at {} ({} W/sr)", l.position, l.intensity),
            Light::Spot(l) => write!(f, "spot light at {} towards {} ({} W/sr)", l.position, l.direction, l.intensity),
            Light::Directional(l) => write!(f, "directional light towards {} ({} W/m²)", l.direction, l.irradiance),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_square_falloff() {
        let l = Light::point(Vec3::new(0.0, 2.0, 0.0), Color::splat(8.0));
        let s = l.illuminate(Vec3A::ZERO).unwrap();
        assert_eq!(s.wi, Vec3A::Y);
        assert_eq!(s.distance, 2.0);
        assert_eq!(s.irradiance, Color::splat(2.0));
        assert!(l.illuminate(Vec3A::new(0.0, 2.0, 0.0)).is_none());
    }

    #[test]
    fn spot_cone() {
        let l = Light::Spot(SpotLight {
            position: Vec3A::ZERO,
            direction: -Vec3A::Y,
            intensity: Color::WHITE,
            cos_inner: 0.9,
            cos_outer: 0.8,
        });
        assert_eq!(l.illuminate(-Vec3A::Y).unwrap().irradiance, Color::WHITE);
        assert!(l.illuminate(Vec3A::X).is_none());
        let mid = Vec3A::new((1.0f32 - 0.85 * 0.85).sqrt(), -0.85, 0.0);
        assert!((l.illuminate(mid).unwrap().irradiance.r - 0.25).abs() < 1e-4);
    }

    #[test]
    fn directional_is_constant() {
        let l = Light::Directional(DirectionalLight { direction: -Vec3A::Y, irradiance: Color::splat(3.0) });
        let s = l.illuminate(Vec3A::splat(100.0)).unwrap();
        assert_eq!((s.wi, s.distance, s.irradiance), (Vec3A::Y, f32::INFINITY, Color::splat(3.0)));
    }
}
