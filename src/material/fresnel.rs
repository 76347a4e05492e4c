//! Fresnel reflectance and Snell refraction.

use glam::Vec3A;

/// Refraction direction of the unit incident direction `i` (pointing *towards* the surface) at
/// unit normal `n` on the incident side (`i·n < 0`), with `eta = η_incident / η_transmitted`.
/// `None` on total internal reflection.
///
/// The course derivation ("Refraction", Snell's law): with `r = −i·n` and
/// `c = 1 − η²(1 − r²)`, `t = η·i + (η·r − √c)·n`; `c < 0` is total internal reflection.
#[inline]
pub fn refract(i: Vec3A, n: Vec3A, eta: f32) -> Option<Vec3A> {
    let r = -i.dot(n);
    let c = 1.0 - eta * eta * (1.0 - r * r);
    if c < 0.0 {
        return None;
    }
    Some(i * eta + n * (eta * r - c.sqrt()))
}

/// Fresnel reflectance by Schlick's approximation (Schlick 1994, "An Inexpensive BRDF Model for
/// Physically-based Rendering", eq. 24): `F = F0 + (1 − F0)(1 − cosθ)⁵` with
/// `F0 = ((η1 − η2)/(η1 + η2))²`.
///
/// `cos_i` is the cosine of the incident angle on the incident side, `eta = η1/η2`. When leaving
/// the denser medium (`η1 > η2`) the cosine of the *transmitted* angle is used, which keeps the
/// approximation right on both sides of an interface; beyond the critical angle `F = 1`.
#[inline]
pub fn fresnel_schlick(cos_i: f32, eta: f32) -> f32 {
    fresnel_schlick_f0(cos_i, eta, ((eta - 1.0) / (eta + 1.0)).powi(2))
}

/// [`fresnel_schlick`] with the normal-incidence reflectance `f0` given (KHR_materials_specular
/// scales the one of the index), the angle still from `eta`.
#[inline]
pub fn fresnel_schlick_f0(cos_i: f32, eta: f32, f0: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let cos = if eta > 1.0 {
        let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
        if sin2_t >= 1.0 {
            return 1.0;
        }
        (1.0 - sin2_t).sqrt()
    } else {
        cos_i
    };
    let m = 1.0 - cos;
    f0 + (1.0 - f0) * m * m * m * m * m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3A, b: Vec3A) -> bool {
        (a - b).length() < 1e-6
    }

    #[test]
    fn normal_incidence_goes_straight_through() {
        let n = Vec3A::Y;
        assert!(close(refract(-Vec3A::Y, n, 1.0 / 1.5).unwrap(), -Vec3A::Y));
        assert!(close(refract(-Vec3A::Y, n, 1.5).unwrap(), -Vec3A::Y));
    }

    #[test]
    fn snell_at_45_degrees_into_glass() {
        // sin θt = sin 45° / 1.5 = 0.4714045; cos θt = 0.8819171.
        let s = std::f32::consts::FRAC_1_SQRT_2;
        let t = refract(Vec3A::new(s, -s, 0.0), Vec3A::Y, 1.0 / 1.5).unwrap();
        assert!(close(t, Vec3A::new(0.4714045, -0.8819171, 0.0)), "{t}");
        assert!((t.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn critical_angle_and_total_internal_reflection_when_leaving() {
        // Leaving glass (η = 1.5): critical angle asin(1/1.5) = 41.810315°.
        let crit = (1.0f32 / 1.5).asin();
        let below = crit - 1e-3;
        let i = Vec3A::new(below.sin(), -below.cos(), 0.0);
        let t = refract(i, Vec3A::Y, 1.5).expect("just below the critical angle refracts");
        assert!(t.y.abs() < 0.06, "grazes the surface: {t}");
        let above = crit + 1e-3;
        assert!(refract(Vec3A::new(above.sin(), -above.cos(), 0.0), Vec3A::Y, 1.5).is_none());
        // Leaving at 30°: sin θt = 1.5 · 0.5 = 0.75.
        let t = refract(Vec3A::new(0.5, -(0.75f32).sqrt(), 0.0), Vec3A::Y, 1.5).unwrap();
        assert!(close(t, Vec3A::new(0.75, -(1.0f32 - 0.5625).sqrt(), 0.0)), "{t}");
    }

    #[test]
    fn schlick_limits() {
        // Normal incidence on glass: F0 = (0.5/2.5)² = 0.04, from either side.
        assert!((fresnel_schlick(1.0, 1.0 / 1.5) - 0.04).abs() < 1e-6);
        assert!((fresnel_schlick(1.0, 1.5) - 0.04).abs() < 1e-6);
        // Grazing: 1.
        assert!((fresnel_schlick(0.0, 1.0 / 1.5) - 1.0).abs() < 1e-6);
        // Beyond the critical angle when leaving: 1.
        assert_eq!(fresnel_schlick(0.5, 1.5), 1.0);
        // 60° entering: 0.04 + 0.96 · 0.5⁵ = 0.07.
        assert!((fresnel_schlick(0.5, 1.0 / 1.5) - 0.07).abs() < 1e-6);
    }
}
