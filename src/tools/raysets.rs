//! The benchmark ray sets, with the Embree reference tool's conventions
//! (../shared/tools/embree_ref/README.md, "Exact conventions"), so that figures and hit counts can
//! be compared with it: primary rays through every pixel centre in row order; one shadow ray per
//! primary hit (origin `p + 1e-4·t·n` with `n` the geometric normal turned towards the light,
//! direction normalised with three divisions, `t_max` = distance to the light); incoherent rays
//! from splitmix64 (origins uniform in the scene's bounds, directions uniform on the sphere).

use crate::accel::RayAccelerator;
use crate::camera::Camera;
use crate::geometry::Geometry;
use crate::numerics::{length_exact, normalize_exact};
use crate::ray::Ray;
use crate::rng::Rng;
use glam::Vec3A;

/// `rays` (row-major, `w × h`) reordered tile by tile (`tile × tile` pixels, row-major inside):
/// the order the bench traces camera rays in, so that a packet holds neighbouring pixels.
pub fn tile_order(rays: &[Ray], w: u32, h: u32, tile: u32) -> Vec<Ray> {
    let mut out = Vec::with_capacity(rays.len());
    for ty in (0..h).step_by(tile as usize) {
        for tx in (0..w).step_by(tile as usize) {
            for y in ty..(ty + tile).min(h) {
                out.extend_from_slice(&rays[(y * w + tx) as usize..(y * w + (tx + tile).min(w)) as usize]);
            }
        }
    }
    out
}

/// Primary rays through the pixel centres, row 0 (top) first.
pub fn primary_rays(camera: &Camera, width: u32, height: u32) -> Vec<Ray> {
    (0..height).flat_map(|y| (0..width).map(move |x| camera.generate_ray(x, y, 0.5, 0.5, width, height))).collect()
}

/// `n` incoherent rays: per ray five draws ux, uy, uz, uc, uphi (embree_ref's order, each
/// `(splitmix64 >> 40) · 2⁻²⁴` as [`Rng::f32`] draws it).
pub fn incoherent_rays(geometry: &Geometry, n: usize, seed: u64) -> Vec<Ray> {
    incoherent_rays_in(&geometry.bounds(), n, seed)
}

/// [`incoherent_rays`] with origins in the box `b`.
pub fn incoherent_rays_in(b: &crate::geometry::Bounds, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let (ux, uy, uz, uc, uphi) = (rng.f32(), rng.f32(), rng.f32(), rng.f32(), rng.f32());
            let o = Vec3A::new(
                b.min.x + ux * (b.max.x - b.min.x),
                b.min.y + uy * (b.max.y - b.min.y),
                b.min.z + uz * (b.max.z - b.min.z),
            );
            let cz = 1.0 - 2.0 * uc;
            let phi = 6.283_185_5f32 * uphi;
            let s = (1.0 - cz * cz).max(0.0).sqrt();
            Ray::new(o, Vec3A::new(s * phi.cos(), s * phi.sin(), cz))
        })
        .collect()
}

/// One shadow ray per primary hit, towards the point `light`.
pub fn shadow_rays(geometry: &Geometry, accel: &impl RayAccelerator, primary: &[Ray], light: Vec3A) -> Vec<Ray> {
    let n_tri = geometry.triangles.len() as u32;
    shadow_rays_by(accel, primary, light, |h, p| {
        if h.prim < n_tri {
            let [a, b, c] = geometry.triangles.at(h.prim as usize);
            (b - a).cross(c - a)
        } else {
            p - geometry.spheres[(h.prim - n_tri) as usize].center
        }
    })
}

/// [`shadow_rays`] with the (unnormalised) normal of hit `h` at `p` from `normal`.
pub fn shadow_rays_by(
    accel: &impl RayAccelerator,
    primary: &[Ray],
    light: Vec3A,
    normal: impl Fn(&crate::ray::Hit, Vec3A) -> Vec3A,
) -> Vec<Ray> {
    primary
        .iter()
        .filter_map(|r| {
            let h = accel.closest_hit(r)?;
            let p = r.origin + r.dir * h.t;
            let ng = normal(&h, p);
            let mut n = normalize_exact(ng);
            if n.dot(light - p) < 0.0 {
                n = -n;
            }
            let origin = p + n * (1e-4 * h.t);
            let to_light = light - origin;
            Some(Ray::with_range(origin, normalize_exact(to_light), 0.0, length_exact(to_light)))
        })
        .collect()
}
