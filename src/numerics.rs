//! Floating-point helpers in one place: the ray-origin offset that keeps secondary rays from
//! re-hitting the surface they leave, and the exact vector operations of the camera convention.

use glam::Vec3A;

/// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
/// Ray Tracing Gems (2019), ch. 6: below this magnitude integer ULP steps vanish and a
/// float offset is used instead.
const ORIGIN: f32 = 1.0 / 32.0;
/// Float offset scale near the origin (Wächter & Binder 2019, listing 6-1).
const FLOAT_SCALE: f32 = 1.0 / 65536.0;
/// Integer (ULP) offset scale away from the origin (Wächter & Binder 2019, listing 6-1).
const INT_SCALE: f32 = 256.0;

/// Moves `p` off its surface along `n` (the geometric normal, already flipped to the side the new
/// ray leaves towards), by a distance that scales with the magnitude of `p`'s coordinates.
///
/// This is Wächter & Binder 2019 (Ray Tracing Gems ch. 6): each coordinate is stepped by
/// `int(256·n_i)` units in the last place — so the offset grows with |p| exactly as float spacing
/// does — and near zero (|p_i| < 1/32) by `n_i / 65536` instead. `p` should be computed from
/// barycentrics (not `o + t·d`), so that its own error is a few ULPs.
#[inline]
pub fn offset_ray_origin(p: Vec3A, n: Vec3A) -> Vec3A {
    #[inline(always)]
    fn step(p: f32, n: f32) -> f32 {
        let of = (INT_SCALE * n) as i32;
        let stepped = f32::from_bits((p.to_bits() as i32).wrapping_add(if p < 0.0 { -of } else { of }) as u32);
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            stepped
        }
    }
    Vec3A::new(step(p.x, n.x), step(p.y, n.y), step(p.z, n.z))
}

/// The fixed-epsilon offset the course skeleton used (`p + ε·n`), kept for comparison with
/// [`offset_ray_origin`] in the stability tests. `epsilon` is in scene units.
#[inline]
pub fn offset_ray_origin_fixed(p: Vec3A, n: Vec3A, epsilon: f32) -> Vec3A {
    p + n * epsilon
}

/// `sqrt((x·x + y·y) + z·z)`, in exactly this order (the camera convention's `len`).
#[inline]
pub fn length_exact(v: Vec3A) -> f32 {
    ((v.x * v.x + v.y * v.y) + v.z * v.z).sqrt()
}

/// `v / len(v)` with three divisions, as the camera convention specifies (glam's `normalize`
/// multiplies by a reciprocal, which rounds differently).
#[inline]
pub fn normalize_exact(v: Vec3A) -> Vec3A {
    let len = length_exact(v);
    Vec3A::new(v.x / len, v.y / len, v.z / len)
}

/// `(a.y·b.z − a.z·b.y, a.z·b.x − a.x·b.z, a.x·b.y − a.y·b.x)`, component by component.
#[inline]
pub fn cross_exact(a: Vec3A, b: Vec3A) -> Vec3A {
    Vec3A::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// An orthonormal basis `(t, b)` around the unit vector `n`, continuous except on one half-line.
///
/// Duff, Burgess, Christensen, Hery, Kensler, Liani, Villemin 2017, "Building an Orthonormal Basis,
/// Revisited" (JCGT 6(1)), listing 3.
#[inline]
pub fn orthonormal_basis(n: Vec3A) -> (Vec3A, Vec3A) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3A::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_moves_to_the_normal_side_at_every_scale() {
        for &scale in &[1e-6f32, 1e-3, 0.5, 1.0, 1e3, 1e6, 1e9] {
            for &n in &[Vec3A::X, -Vec3A::Y, Vec3A::new(0.6, -0.8, 0.0)] {
                let p = Vec3A::new(scale, -scale * 0.7, scale * 0.3);
                let q = offset_ray_origin(p, n);
                assert!((q - p).dot(n) > 0.0, "scale {scale} n {n}: {p} -> {q}");
                // Far from the origin the step is a few hundred ULPs, not a fixed distance.
                assert!((q - p).length() < scale.max(1.0) * 1e-3, "offset too large at {scale}");
            }
        }
    }

    #[test]
    fn exact_normalize_matches_the_three_division_form() {
        let v = Vec3A::new(3.0, 4.0, 12.0);
        assert_eq!(normalize_exact(v), Vec3A::new(3.0 / 13.0, 4.0 / 13.0, 12.0 / 13.0));
        assert_eq!(cross_exact(Vec3A::X, Vec3A::Y), Vec3A::Z);
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [Vec3A::Z, -Vec3A::Z, Vec3A::new(0.48, 0.6, 0.64), Vec3A::new(0.0, 0.0, -1.0)] {
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-5 && (b.length() - 1.0).abs() < 1e-5);
            assert!(t.dot(n).abs() < 1e-5 && b.dot(n).abs() < 1e-5 && t.dot(b).abs() < 1e-5);
            assert!((t.cross(b) - n).length() < 1e-5, "right-handed");
        }
    }
}
