//! Across intersectors hits agree except on a small, measured set of edge cases; and only the
//! watertight test never lets a ray escape a closed mesh (pbrt-v4's watertightness recipe).

use glam::Vec3A;
use prtracer::accel::{BvhAccelerator, BvhOptions};
use prtracer::{Geometry, MollerTrumbore, PlaneBarycentric, Ray, RayAccelerator, TriangleIntersector, Watertight};

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / 16_777_216.0
    }
    fn dir(&mut self) -> Vec3A {
        let z = 1.0 - 2.0 * self.f();
        let phi = std::f32::consts::TAU * self.f();
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3A::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// A closed UV sphere with per-vertex radius noise (shared vertices, so it is watertight in exact
/// arithmetic): every ray from an interior point must hit it.
fn closed_bumpy_sphere(rng: &mut Rng, rings: usize, segs: usize) -> Geometry {
    let mut v = vec![Vec3A::Y];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segs {
            let ph = std::f32::consts::TAU * s as f32 / segs as f32;
            v.push(Vec3A::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * (0.9 + 0.2 * rng.f()));
        }
    }
    v.push(-Vec3A::Y);
    let ring = |r: usize, s: usize| 1 + (r - 1) * segs + s % segs;
    let mut t = Vec::new();
    for s in 0..segs {
        t.push([v[0], v[ring(1, s + 1)], v[ring(1, s)]]);
        t.push([v[v.len() - 1], v[ring(rings - 1, s)], v[ring(rings - 1, s + 1)]]);
    }
    for r in 1..rings - 1 {
        for s in 0..segs {
            let (a, b, c, d) = (ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1));
            t.push([v[a], v[b], v[d]]);
            t.push([v[a], v[d], v[c]]);
        }
    }
    Geometry { triangles: t, spheres: vec![] }
}

/// Rays from interior points: half random directions, half aimed exactly at vertices.
fn interior_rays(rng: &mut Rng, g: &Geometry, n: usize) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let o = rng.dir() * (0.5 * rng.f());
            if i % 2 == 0 {
                Ray::new(o, rng.dir())
            } else {
                let t = g.triangles[(rng.f() * g.triangles.len() as f32) as usize % g.triangles.len()];
                Ray::new(o, t[i % 3] - o)
            }
        })
        .collect()
}

fn escapes<I: TriangleIntersector>(g: &Geometry, rays: &[Ray]) -> usize {
    let bvh = BvhAccelerator::<I>::build(g, BvhOptions::default()).unwrap();
    rays.iter().filter(|r| bvh.closest_hit(r).is_none()).count()
}

#[test]
fn only_the_watertight_test_never_leaks() {
    let mut rng = Rng(11);
    let g = closed_bumpy_sphere(&mut rng, 60, 120);
    let rays = interior_rays(&mut rng, &g, 100_000);
    let (plane, moller, water) = (
        escapes::<PlaneBarycentric>(&g, &rays),
        escapes::<MollerTrumbore>(&g, &rays),
        escapes::<Watertight>(&g, &rays),
    );
    println!(
        "rays escaping a closed mesh of {} triangles, of {}: plane {plane}, moller {moller}, watertight {water}",
        g.triangles.len(),
        rays.len()
    );
    assert_eq!(water, 0, "the watertight test must not leak");
    // The non-watertight tests do leak at vertices (a third of the vertex-aimed rays and more:
    // the figure is printed above); bound them so that a regression to a much leakier test shows.
    assert!(plane + moller > 0, "the stress rays should expose the non-watertight tests");
    assert!(plane < rays.len() / 4 && moller < rays.len() / 4, "plane {plane} moller {moller}");
}

#[derive(Default, Debug)]
struct Disagreement {
    hit_miss: usize,
    prim: usize,
    t_over_1e4: usize,
}

fn compare<A: RayAccelerator, B: RayAccelerator>(a: &A, b: &B, rays: &[Ray]) -> Disagreement {
    let mut d = Disagreement::default();
    for r in rays {
        match (a.closest_hit(r), b.closest_hit(r)) {
            (Some(x), Some(y)) => {
                d.prim += (x.prim != y.prim) as usize;
                d.t_over_1e4 += ((x.t - y.t).abs() > 1e-4 * x.t.abs().max(y.t.abs())) as usize;
            }
            (None, None) => {}
            _ => d.hit_miss += 1,
        }
    }
    d
}

/// Camera and random rays on a smooth closed mesh: the three tests agree except at a measured
/// handful of rays (edges/vertices hit by one test and not the other, equal-t neighbours).
#[test]
fn intersectors_agree_except_on_a_tiny_set() {
    let mut rng = Rng(5);
    let g = closed_bumpy_sphere(&mut rng, 200, 400);
    let mut rays: Vec<Ray> = Vec::new();
    let eye = Vec3A::new(0.3, 0.5, 3.0);
    for y in 0..256 {
        for x in 0..256 {
            let target = Vec3A::new(x as f32 / 128.0 - 1.0, 1.0 - y as f32 / 128.0, 0.0);
            rays.push(Ray::new(eye, (target - eye).normalize()));
        }
    }
    for _ in 0..65536 {
        rays.push(Ray::new(rng.dir() * 2.0 * rng.f(), rng.dir()));
    }
    let opt = BvhOptions::default();
    let plane = BvhAccelerator::<PlaneBarycentric>::build(&g, opt).unwrap();
    let moller = BvhAccelerator::<MollerTrumbore>::build(&g, opt).unwrap();
    let water = BvhAccelerator::<Watertight>::build(&g, opt).unwrap();
    for (name, d) in [
        ("plane vs watertight", compare(&plane, &water, &rays)),
        ("moller vs watertight", compare(&moller, &water, &rays)),
        ("plane vs moller", compare(&plane, &moller, &rays)),
    ] {
        println!("{name}, of {} rays: {d:?}", rays.len());
        // Measured on this mesh: at most a few dozen of 131,072 rays per figure (see BENCHMARKS.md).
        let bound = rays.len() / 1000;
        assert!(d.hit_miss <= bound && d.prim <= bound && d.t_over_1e4 <= bound, "{name}: {d:?}");
    }
}
