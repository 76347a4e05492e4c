//! Across intersectors hits agree except where f32 rounding decides, at edges and vertices; and
//! only the watertight test never lets a ray escape a closed mesh (pbrt-v4's watertightness
//! recipe).
//!
//! Where two tests may answer differently. Each decides on which side of an edge a ray passes
//! from edge functions or barycentrics built of coordinate differences of magnitude at most
//! D = ‖o‖∞ + ‖v‖∞ (ray origin, vertices), a handful of operations deep, each rounded by at most
//! ε = 2⁻²⁴ relative. Carried to the plane across the ray — where an edge is a line and the ray a
//! point — each test's error is a few ε·D: Möller–Trumbore's u = (s·(d × e2))/det starts from
//! s = o − v0, off by √3·ε·D, and its dot product adds ~3ε·D (in the triangle's plane the error is
//! that over cosθ, and the projection across the ray multiplies cosθ back): ~6ε·D; the watertight
//! test's sheared coordinates a − o − S·(a − o)_z are off by ~3ε·D each, its edge functions'
//! signs then exact: ~4ε·D; the plane test's t = −(n·o + m)/(n·d) and Q = o + t·d alike. Two tests
//! can therefore disagree about a triangle only for a ray passing within about 10ε·D of its
//! boundary, across the ray — W = 32ε·D leaves a factor 3 — or, both hitting the same triangle,
//! in t by no more than that rounding along the ray, 2W/|n̂·d̂|. Both are checked ray by ray
//! ([`explained`]); how many rays pass that close to an edge follows from the mesh's edges and
//! where the rays come from ([`near_edge_bound`]).

use glam::{DVec3, Vec3A};
use prtracer::accel::{BvhAccelerator, BvhOptions};
use prtracer::fixtures::TestMesh;
use prtracer::{
    Geometry, Hit, MollerTrumbore, PlaneBarycentric, Ray, RayAccelerator, Rng, TriangleIntersector, Watertight,
};
use std::collections::HashSet;
use std::f64::consts::PI;

/// W per unit of D: 32ε (module docs).
const W_PER_D: f64 = 32.0 / 16_777_216.0;

/// Rays from interior points: half random directions, half aimed exactly at vertices.
fn interior_rays(rng: &mut Rng, g: &Geometry, n: usize) -> Vec<Ray> {
    (0..n)
        .map(|i| {
            let o = rng.direction() * (0.5 * rng.f32());
            if i % 2 == 0 {
                Ray::new(o, rng.direction())
            } else {
                let t = g.triangles.at(rng.below(g.triangles.len()));
                Ray::new(o, t[i % 3] - o)
            }
        })
        .collect()
}

/// The largest coordinate magnitude of the mesh.
fn magnitude(g: &Geometry) -> f64 {
    g.triangles.iter().flatten().map(|v| v.abs().max_element() as f64).fold(0.0, f64::max)
}

/// W for `r` on a mesh of coordinate magnitude `m`.
fn width(r: &Ray, m: f64) -> f64 {
    W_PER_D * (r.origin.abs().max_element() as f64 + m)
}

/// How close `r` passes to the boundary of `tri` across the ray: in the plane perpendicular to
/// the ray, the distance from the ray to the nearest edge of the triangle's projection (f64, from
/// the f32 data).
fn clearance(r: &Ray, tri: &[Vec3A; 3]) -> f64 {
    let (o, d) = (r.origin.as_dvec3(), r.dir.as_dvec3().normalize());
    let p = tri.map(|v| {
        let q = v.as_dvec3() - o;
        q - d * q.dot(d)
    });
    (0..3).map(|k| segment_distance(DVec3::ZERO, p[k], p[(k + 1) % 3])).fold(f64::INFINITY, f64::min)
}

/// The distance from `x` to the segment `a`–`b`.
fn segment_distance(x: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let s = if ab.length_squared() > 0.0 { ((x - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * s - x).length()
}

/// Legendre's χ₂(x) = Σ x^(2k+1)/(2k+1)², for 0 ≤ x < 1.
fn chi2(x: f64) -> f64 {
    let (mut sum, mut k) = (0.0, 0.0);
    loop {
        let term = x.powf(2.0 * k + 1.0) / (2.0 * k + 1.0).powi(2);
        sum += term;
        if term < 1e-18 {
            return sum;
        }
        k += 1.0;
    }
}

/// sup over the mesh's points x of E[1/|o − x|²] for origins o = a·U·ω (U uniform in [0, 1], ω
/// a uniform direction), as the tests draw them. For |x| = ρ, averaging 1/|o − x|² over ω gives
/// atanh(s/ρ)/(sρ) (acoth beyond ρ) at |o| = s, and over s ∈ [0, a]: χ₂(a/ρ)/(aρ) for a ≤ ρ,
/// (π²/4 − χ₂(ρ/a))/(aρ) for a > ρ; both fall as ρ grows, so the sup is at the mesh's nearest
/// point to the centre, ρ_min.
fn inverse_square_mean(a: f64, rho_min: f64) -> f64 {
    let j = if a <= rho_min { chi2(a / rho_min) } else { PI * PI / 4.0 - chi2(rho_min / a) };
    j / (a * rho_min)
}

/// The unique edges of `mesh` as segments.
fn edges(mesh: &TestMesh) -> Vec<(DVec3, DVec3)> {
    let mut seen: HashSet<(u32, u32)> = HashSet::new();
    for t in &mesh.indices {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            seen.insert((a.min(b), a.max(b)));
        }
    }
    let p = |i: u32| mesh.positions[i as usize].as_dvec3();
    seen.into_iter().map(|(a, b)| (p(a), p(b))).collect()
}

/// Rays that pass within `w` of some edge, across the ray: at most how many, from the mesh's
/// edges and where the rays come from.
///
/// The rays within w of a segment of length ℓ at distance r from a point form, seen from it, a
/// band of solid angle Ω ≤ (2wℓ + πw²)/r² (an end cap of radius w at each end). `random`: that
/// many rays from o = a·U·ω in uniform directions (each with probability Ω/4π), whose mean of
/// 1/r² is at most [`inverse_square_mean`]. `pinhole`: rays from one eye through a grid, at most
/// `density` rays per steradian. The count is at most a sum of such Bernoulli variables of mean
/// μ; μ + 5√μ + 5 exceeds it with probability below 10⁻⁶.
fn near_edge_bound(mesh: &TestMesh, random: Option<(usize, f64, f64)>, pinhole: Option<(DVec3, f64, f64)>) -> f64 {
    let edges = edges(mesh);
    let rho_min = edges.iter().map(|&(a, b)| segment_distance(DVec3::ZERO, a, b)).fold(f64::INFINITY, f64::min);
    let mut mu = 0.0;
    if let Some((n, a, w)) = random {
        let c = inverse_square_mean(a, rho_min);
        mu += n as f64
            * edges.iter().map(|&(p, q)| (2.0 * w * (q - p).length() + PI * w * w) * c / (4.0 * PI)).sum::<f64>();
    }
    if let Some((eye, density, w)) = pinhole {
        mu += density
            * edges
                .iter()
                .map(|&(p, q)| (2.0 * w * (q - p).length() + PI * w * w) / segment_distance(eye, p, q).powi(2))
                .sum::<f64>();
    }
    println!("{} edges (ρ_min {rho_min:.4}): at most {mu:.1} rays expected within W of one", edges.len());
    mu + 5.0 * mu.sqrt() + 5.0
}

#[test]
fn only_the_watertight_test_never_leaks() {
    let mut rng = Rng::new(11);
    let mesh = TestMesh::perturbed_sphere(&mut rng, 60, 120, 0.1);
    let g = mesh.geometry();
    let rays = interior_rays(&mut rng, &g, 100_000);
    let water = BvhAccelerator::<Watertight>::build(&g, BvhOptions::default()).unwrap();
    let m = magnitude(&g);
    // Every ray from inside must hit the closed mesh; the watertight test never lets one out.
    let hits: Vec<Option<Hit>> = rays.iter().map(|r| water.closest_hit(r)).collect();
    assert_eq!(hits.iter().filter(|h| h.is_none()).count(), 0, "the watertight test must not leak");
    // The others let a ray out only where it passes within W of an edge of the triangle it
    // crosses: every one of the vertex-aimed half (aimed at an edge's end, exactly) may, of the
    // random half only the few that pass that close ([`near_edge_bound`]; |o| ≤ 0.5).
    let w_max = W_PER_D * (0.5 + m);
    let random_bound = near_edge_bound(&mesh, Some((rays.len() / 2, 0.5, w_max)), None);
    fn escapes<I: TriangleIntersector>(g: &Geometry, rays: &[Ray], hits: &[Option<Hit>], m: f64) -> (usize, usize) {
        let bvh = BvhAccelerator::<I>::build(g, BvhOptions::default()).unwrap();
        let (mut random, mut at_vertices) = (0, 0);
        for (i, (r, h)) in rays.iter().zip(hits).enumerate() {
            if bvh.closest_hit(r).is_some() {
                continue;
            }
            if i % 2 == 1 {
                at_vertices += 1;
                continue;
            }
            random += 1;
            let h = h.expect("the watertight test hits every ray");
            let c = clearance(r, &g.triangles.at(h.prim as usize));
            assert!(
                c <= width(r, m),
                "{}: {r} escaped {:.2e} inside triangle {} (W {:.2e})",
                I::NAME,
                c,
                h.prim,
                width(r, m)
            );
        }
        (random, at_vertices)
    }
    let plane = escapes::<PlaneBarycentric>(&g, &rays, &hits, m);
    let moller = escapes::<MollerTrumbore>(&g, &rays, &hits, m);
    println!(
        "rays escaping a closed mesh of {} triangles, of {} (random, at vertices): plane {plane:?}, moller {moller:?}",
        g.triangles.len(),
        rays.len()
    );
    assert!(plane.1 + moller.1 > 0, "the vertex-aimed rays should expose the non-watertight tests");
    for (name, (random, _)) in [("plane", plane), ("moller", moller)] {
        assert!(random as f64 <= random_bound, "{name}: {random} random rays escaped, bound {random_bound:.1}");
    }
}

#[derive(Default, Debug)]
struct Disagreement {
    /// One test hits, the other misses.
    hit_miss: usize,
    /// Both hit, different triangles.
    prim: usize,
    /// Both hit the same triangle, at distances further apart than rounding explains.
    t_beyond_rounding: usize,
    /// Disagreements not at an edge (the first few).
    unexplained: Vec<String>,
    /// The largest clearance/W among the disagreements (≤ 1 when all are at edges).
    worst: f64,
}

/// Whether a disagreement of `a` and `b` on `r` is one rounding can make (module docs): a
/// triangle either reports is within W of the ray across it, or both report the same triangle at
/// distances within 2W/|n̂·d̂| of each other.
fn explained(r: &Ray, g: &Geometry, m: f64, a: Option<Hit>, b: Option<Hit>) -> bool {
    let w = width(r, m);
    let near = |h: Option<Hit>| h.is_some_and(|h| clearance(r, &g.triangles.at(h.prim as usize)) <= w);
    if near(a) || near(b) {
        return true;
    }
    match (a, b) {
        (Some(x), Some(y)) if x.prim == y.prim => {
            let [p, q, s] = g.triangles.at(x.prim as usize).map(|v| v.as_dvec3());
            let cos = (q - p).cross(s - p).normalize().dot(r.dir.as_dvec3().normalize()).abs();
            (x.t as f64 - y.t as f64).abs() * cos <= 2.0 * w
        }
        _ => false,
    }
}

fn compare<A: RayAccelerator, B: RayAccelerator>(a: &A, b: &B, g: &Geometry, rays: &[Ray]) -> Disagreement {
    let m = magnitude(g);
    let mut d = Disagreement::default();
    for r in rays {
        let (x, y) = (a.closest_hit(r), b.closest_hit(r));
        match (x, y) {
            (Some(p), Some(q)) if p.prim != q.prim => d.prim += 1,
            (Some(p), Some(q)) => {
                let [v0, v1, v2] = g.triangles.at(p.prim as usize).map(|v| v.as_dvec3());
                let cos = (v1 - v0).cross(v2 - v0).normalize().dot(r.dir.as_dvec3().normalize()).abs();
                if (p.t as f64 - q.t as f64).abs() * cos <= 2.0 * width(r, m) {
                    continue;
                }
                d.t_beyond_rounding += 1;
            }
            (None, None) => continue,
            _ => d.hit_miss += 1,
        }
        let c = [x, y]
            .iter()
            .flatten()
            .map(|h| clearance(r, &g.triangles.at(h.prim as usize)))
            .fold(f64::INFINITY, f64::min);
        d.worst = d.worst.max(c / width(r, m));
        if !explained(r, g, m, x, y) && d.unexplained.len() < 4 {
            d.unexplained.push(format!("{r}: {x:?} vs {y:?}"));
        }
    }
    d
}

/// Camera and random rays on a smooth closed mesh: the three tests agree except at rays that
/// pass within rounding of an edge or vertex, and there are few of those.
#[test]
fn intersectors_agree_except_on_a_tiny_set() {
    let mut rng = Rng::new(5);
    let mesh = TestMesh::perturbed_sphere(&mut rng, 200, 400, 0.1);
    let g = mesh.geometry();
    let mut rays: Vec<Ray> = Vec::new();
    let eye = Vec3A::new(0.3, 0.5, 3.0);
    let h = 1.0 / 128.0;
    for y in 0..256 {
        for x in 0..256 {
            let target = Vec3A::new(x as f32 / 128.0 - 1.0, 1.0 - y as f32 / 128.0, 0.0);
            rays.push(Ray::new(eye, (target - eye).normalize()));
        }
    }
    let random = 65536;
    for _ in 0..random {
        rays.push(Ray::new(rng.direction() * 2.0 * rng.f32(), rng.direction()));
    }
    // The camera rays cross the plane z = 0 on a grid of spacing h from an eye at height 3: a ray
    // whose grid point is s0 away holds the solid angle h²·cosα/s0² = 3h²/s0³, so at most
    // s0_max³/(3h²) rays per steradian, s0_max at the grid's corner farthest from the eye.
    let s0_max = (DVec3::new(-1.0, -1.0, 0.0) - eye.as_dvec3()).length();
    let density = s0_max.powi(3) / (3.0 * h * h);
    let m = magnitude(&g);
    let bound = near_edge_bound(
        &mesh,
        Some((random, 2.0, W_PER_D * (2.0 + m))),
        Some((eye.as_dvec3(), density, W_PER_D * (3.0 + m))),
    );
    let opt = BvhOptions::default();
    let plane = BvhAccelerator::<PlaneBarycentric>::build(&g, opt).unwrap();
    let moller = BvhAccelerator::<MollerTrumbore>::build(&g, opt).unwrap();
    let water = BvhAccelerator::<Watertight>::build(&g, opt).unwrap();
    for (name, d) in [
        ("plane vs watertight", compare(&plane, &water, &g, &rays)),
        ("moller vs watertight", compare(&moller, &water, &g, &rays)),
        ("plane vs moller", compare(&plane, &moller, &g, &rays)),
    ] {
        println!("{name}, of {} rays: {d:?}", rays.len());
        assert!(d.unexplained.is_empty(), "{name}: disagreements away from every edge: {:?}", d.unexplained);
        assert_eq!(d.t_beyond_rounding, 0, "{name}");
        assert!(d.hit_miss as f64 <= bound && d.prim as f64 <= bound, "{name}: {d:?}, bound {bound:.1}");
    }
}
