//! The identical-hits contract: for the same intersector, every BVH layout and preset returns
//! bitwise the list's closest hit (primitive, t, u, v) and the same any-hit answer, for every ray —
//! random rays, rays aimed exactly at vertices and edges, rays from inside closed meshes,
//! axis-parallel rays along shared axis-aligned faces, and directions with −0.0 components.

use glam::{Vec3, Vec3A};
use proptest::prelude::*;
use prtracer::accel::{AccelFor, BvhAccelerator, BvhLayout, BvhOptions, BvhQuality, WideBvh, WideIsa};
use prtracer::{
    AccelConfig, AccelKind, Geometry, Hit, ListAccelerator, MollerTrumbore, PlaneBarycentric, Ray, RayAccelerator,
    Sphere, TriangleIntersector, Watertight,
};

/// splitmix64 (Steele, Lea, Flood 2014): deterministic, seedable.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 * (1.0 / 16_777_216.0)
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn dir(&mut self) -> Vec3A {
        let z = 1.0 - 2.0 * self.f();
        let phi = std::f32::consts::TAU * self.f();
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vec3A::new(s * phi.cos(), s * phi.sin(), z)
    }
}

/// Mesh families: a triangle soup, a height field on an integer grid (shared axis-aligned edges,
/// flat axis-aligned patches, needle/sliver triangles at steep steps), and a closed perturbed
/// sphere (rays from inside must find the shell).
fn make_geometry(rng: &mut Rng, kind: u8, n: usize, spheres: usize, scale: f32, offset: Vec3A) -> Geometry {
    let mut tris: Vec<[Vec3A; 3]> = Vec::new();
    match kind {
        0 => {
            for _ in 0..n {
                let c = Vec3A::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                let size = 10f32.powf(rng.range(-2.5, -0.3));
                tris.push([c, c + rng.dir() * size, c + rng.dir() * size]);
            }
        }
        1 => {
            let k = ((n as f32 / 2.0).sqrt().ceil() as usize).clamp(1, 24);
            let h: Vec<f32> = (0..(k + 1) * (k + 1))
                .map(|_| if rng.below(3) == 0 { 0.0 } else { (rng.below(5) as f32) * 0.25 })
                .collect();
            let p = |i: usize, j: usize| Vec3A::new(i as f32 / k as f32, h[i * (k + 1) + j], j as f32 / k as f32);
            for i in 0..k {
                for j in 0..k {
                    tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                    tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
                }
            }
        }
        _ => {
            let (rings, segs) = (3 + n % 9, 4 + n % 13);
            let mut v = vec![Vec3A::Y];
            for r in 1..rings {
                let th = std::f32::consts::PI * r as f32 / rings as f32;
                for s in 0..segs {
                    let ph = std::f32::consts::TAU * s as f32 / segs as f32;
                    let rad = rng.range(0.8, 1.2);
                    v.push(Vec3A::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * rad);
                }
            }
            v.push(-Vec3A::Y);
            let ring = |r: usize, s: usize| 1 + (r - 1) * segs + s % segs;
            for s in 0..segs {
                tris.push([v[0], v[ring(1, s + 1)], v[ring(1, s)]]);
                tris.push([v[v.len() - 1], v[ring(rings - 1, s)], v[ring(rings - 1, s + 1)]]);
            }
            for r in 1..rings - 1 {
                for s in 0..segs {
                    let (a, b, c, d) = (ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1));
                    tris.push([v[a], v[b], v[d]]);
                    tris.push([v[a], v[d], v[c]]);
                }
            }
        }
    }
    // Defective triangles keep their index and must be skipped by every accelerator alike.
    if rng.below(4) == 0 && !tris.is_empty() {
        let t = tris[0];
        tris.push([t[0], t[0], t[1]]);
        tris.push([Vec3A::NAN, t[1], t[2]]);
    }
    for t in &mut tris {
        for p in t.iter_mut() {
            *p = *p * scale + offset;
        }
    }
    let spheres = (0..spheres)
        .map(|_| {
            let c = Vec3A::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            Sphere::new(c * scale + offset, rng.range(0.05, 0.5) * scale, 0)
        })
        .collect();
    Geometry { triangles: tris, spheres }
}

/// Packets of 64 rays from one origin (the wide BVH's packet path, `closest_hits`): towards
/// nearby points of the mesh (directions of one sign: the interval test runs), towards points all
/// over it (mixed signs: the packet falls back to single rays), and an axis-grazing packet with a
/// −0.0 component in every ray.
fn make_packets(rng: &mut Rng, g: &Geometry) -> Vec<Ray> {
    let b = g.bounds();
    let ext = (b.max - b.min).max(Vec3A::splat(1e-6));
    let mut rays = Vec::new();
    for k in 0..4 {
        let o = b.center() + Vec3A::new(rng.range(-1.5, 1.5), rng.range(-1.5, 1.5), rng.range(-1.5, 1.5)) * ext;
        let target = if g.triangles.is_empty() { b.center() } else { g.triangles[rng.below(g.triangles.len())][0] };
        for _ in 0..64 {
            let d = match k {
                0 | 1 => (target + rng.dir() * ext * 0.05 * (k + 1) as f32 - o).normalize_or_zero(),
                2 => rng.dir(),
                _ => Vec3A::new(rng.range(0.01, 0.2), -1.0, -0.0),
            };
            rays.push(Ray::new(o, if d == Vec3A::ZERO { Vec3A::X } else { d }));
        }
    }
    rays
}

/// Rays of every hard kind for `g`.
fn make_rays(rng: &mut Rng, g: &Geometry, count: usize) -> Vec<Ray> {
    let b = g.bounds();
    let (lo, hi) = (b.min, b.max);
    let ext = (hi - lo).max(Vec3A::splat(1e-6));
    let centre = b.center();
    let verts: Vec<Vec3A> = g.triangles.iter().flatten().copied().filter(|p| p.is_finite()).collect();
    let mut rays = Vec::with_capacity(count);
    let axis_dirs = [
        Vec3A::X,
        -Vec3A::X,
        Vec3A::Y,
        -Vec3A::Y,
        Vec3A::Z,
        -Vec3A::Z,
        Vec3A::new(-0.0, -1.0, -0.0),
        Vec3A::new(-0.0, 1.0, 0.0),
        Vec3A::new(1.0, -0.0, -0.0),
        Vec3A::new(-0.0, -0.0, -1.0),
    ];
    let point_in = |rng: &mut Rng, pad: f32| {
        Vec3A::new(
            rng.range(lo.x - pad * ext.x, hi.x + pad * ext.x),
            rng.range(lo.y - pad * ext.y, hi.y + pad * ext.y),
            rng.range(lo.z - pad * ext.z, hi.z + pad * ext.z),
        )
    };
    while rays.len() < count {
        let o = point_in(rng, 0.5);
        let r = match rng.below(8) {
            // Random.
            0 => Ray::new(o, rng.dir()),
            // Exactly at a vertex (unnormalised direction: the target is at t = 1 exactly).
            1 if !verts.is_empty() => {
                let v = verts[rng.below(verts.len())];
                Ray::new(o, v - o)
            }
            // At a point of an edge (midpoint or random), normalised.
            2 if !g.triangles.is_empty() => {
                let t = g.triangles[rng.below(g.triangles.len())];
                let k = rng.below(3);
                let s = if rng.below(2) == 0 { 0.5 } else { rng.f() };
                let p = t[k] + (t[(k + 1) % 3] - t[k]) * s;
                Ray::new(o, (p - o).normalize_or_zero())
            }
            // From inside: the centre of the bounds or a point inside.
            3 => Ray::new(if rng.below(2) == 0 { centre } else { point_in(rng, 0.0) }, rng.dir()),
            // Axis-parallel, from an origin whose other coordinates are a vertex's (so the ray
            // runs along shared axis-aligned edges and faces), including −0.0 components.
            4 | 5 if !verts.is_empty() => {
                let d = axis_dirs[rng.below(axis_dirs.len())];
                let v = verts[rng.below(verts.len())];
                let mut o = o;
                for a in 0..3 {
                    if d[a] == 0.0 && rng.below(4) != 0 {
                        o[a] = v[a];
                    }
                }
                Ray::new(o, d)
            }
            // A generic direction with one or two components forced to ±0.0.
            6 => {
                let mut d = rng.dir();
                d[rng.below(3)] = if rng.below(2) == 0 { -0.0 } else { 0.0 };
                if rng.below(2) == 0 {
                    d[rng.below(3)] = -0.0;
                }
                Ray::new(o, if d == Vec3A::ZERO { Vec3A::X } else { d })
            }
            // Bounded ranges (shadow-ray-like), some starting past t = 0.
            _ => {
                let t_min = if rng.below(2) == 0 { 0.0 } else { rng.range(0.0, 0.5) * ext.length() };
                Ray::with_range(o, rng.dir(), t_min, t_min + rng.range(0.0, 1.5) * ext.length())
            }
        };
        rays.push(r);
    }
    rays
}

fn same(a: Option<Hit>, b: Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => {
            a.prim == b.prim
                && a.t.to_bits() == b.t.to_bits()
                && a.u.to_bits() == b.u.to_bits()
                && a.v.to_bits() == b.v.to_bits()
        }
        _ => false,
    }
}

fn all_options() -> Vec<BvhOptions> {
    BvhLayout::ALL
        .into_iter()
        .flat_map(|layout| {
            BvhQuality::ALL.into_iter().map(move |quality| BvhOptions { layout, quality, leaf_cluster: 1 })
        })
        .collect()
}

/// The wide BVH variants the contract is checked for: every instruction set (those this machine
/// lacks fall back to the scalar loop of the same width) with the medium preset, and every preset
/// with this machine's own choice.
fn wide_variants() -> Vec<(BvhQuality, WideIsa)> {
    let mut v: Vec<_> = WideIsa::ALL.into_iter().map(|isa| (BvhQuality::Medium, isa)).collect();
    v.extend(BvhQuality::ALL.into_iter().filter(|&q| q != BvhQuality::Medium).map(|q| (q, WideIsa::detect())));
    v
}

/// `accel` against the list's answers; `name` labels a mismatch.
fn compare(
    accel: &dyn RayAccelerator,
    name: &str,
    rays: &[Ray],
    expected: &[(Option<Hit>, bool)],
) -> Result<(), String> {
    let mut hits = vec![None; rays.len()];
    accel.closest_hits(rays, &mut hits);
    for ((r, &(hit, _)), &got) in rays.iter().zip(expected).zip(&hits) {
        if !same(hit, got) {
            return Err(format!("{name}: closest_hits: {r}: list {hit:?}, accelerator {got:?}"));
        }
    }
    for (r, &(hit, occ)) in rays.iter().zip(expected) {
        let got = accel.closest_hit(r);
        if !same(hit, got) {
            return Err(format!("{name}: {r}: list {hit:?}, accelerator {got:?}"));
        }
        let got_occ = accel.occluded(r);
        if got_occ != occ {
            return Err(format!("{name}: {r}: list occluded {occ}, accelerator {got_occ}"));
        }
    }
    Ok(())
}

/// Every BVH variant (and every wide BVH variant) against the list, for intersector `I`.
/// Returns the first mismatch.
fn check<I: TriangleIntersector>(g: &Geometry, rays: &[Ray]) -> Result<(), String> {
    let list = ListAccelerator::<I>::build(g);
    let expected: Vec<(Option<Hit>, bool)> = rays.iter().map(|r| (list.closest_hit(r), list.occluded(r))).collect();
    for opt in all_options() {
        let bvh = BvhAccelerator::<I>::build(g, opt).map_err(|e| e.to_string())?;
        compare(&bvh, &format!("{} {opt}", I::NAME), rays, &expected)?;
    }
    for (quality, isa) in wide_variants() {
        let wide = WideBvh::<I>::build_with(g, quality, isa).map_err(|e| e.to_string())?;
        compare(&wide, &format!("{} wide {} {}", I::NAME, isa.name(), quality.name()), rays, &expected)?;
    }
    // PLOC over leaf clusters (small, odd and the largest size), this machine's instruction set.
    for cluster in [2, 5, 16, 64] {
        let wide = WideBvh::<I>::build_clustered(g, BvhQuality::Fast, cluster).map_err(|e| e.to_string())?;
        compare(&wide, &format!("{} wide, leaf clusters of {cluster}", I::NAME), rays, &expected)?;
    }
    Ok(())
}

fn check_every_intersector(g: &Geometry, rays: &[Ray]) -> Result<(), String> {
    check::<PlaneBarycentric>(g, rays)?;
    check::<MollerTrumbore>(g, rays)?;
    check::<Watertight>(g, rays)
}

/// Cases of the proptest below: 48 in CI; `PRTRACER_HITS_CASES=2000` for a longer hunt.
fn cases() -> u32 {
    std::env::var("PRTRACER_HITS_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn bvh_returns_the_lists_hits(
        seed in any::<u64>(),
        kind in 0u8..3,
        n in 1usize..160,
        spheres in 0usize..4,
        scale_exp in -3i32..4,
        far in any::<bool>(),
    ) {
        let mut rng = Rng(seed);
        let scale = 10f32.powi(scale_exp);
        let offset = if far { Vec3A::new(1.0, -2.0, 0.5) * scale * 100.0 } else { Vec3A::ZERO };
        let g = make_geometry(&mut rng, kind, n, spheres, scale, offset);
        let mut rays = make_packets(&mut rng, &g);
        rays.extend(make_rays(&mut rng, &g, 160));
        let r = check_every_intersector(&g, &rays);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

/// A larger mesh (deeper trees, multi-primitive leaves, CWBVH groups) with many rays, plus
/// spheres: the same contract.
#[test]
fn bvh_returns_the_lists_hits_on_a_larger_mesh() {
    let mut rng = Rng(7);
    let mut g = make_geometry(&mut rng, 1, 4000, 0, 1.0, Vec3A::ZERO);
    let soup = make_geometry(&mut rng, 0, 2000, 6, 1.0, Vec3A::ZERO);
    g.triangles.extend(soup.triangles);
    g.spheres = soup.spheres;
    let mut rays = make_packets(&mut rng, &g);
    rays.extend(make_rays(&mut rng, &g, 1500));
    check_every_intersector(&g, &rays).unwrap();
}

/// Hand-picked cases the BVH notes report as failing with obvhs's own traversal.
#[test]
fn obvhs_gotchas_are_mended() {
    // Two triangles sharing the axis-aligned edge z = 0 (x in [0,1], y = 0), one on each side.
    let g = Geometry {
        triangles: vec![
            [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(0.5, 0.0, 1.0)],
            [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(0.5, 0.0, -1.0), Vec3A::new(1.0, 0.0, 0.0)],
        ],
        spheres: vec![],
    };
    let rays = [
        // G3: vertical rays exactly onto the shared axis-aligned edge, d.z = +0 and −0.
        Ray::new(Vec3A::new(0.25, 5.0, 0.0), Vec3A::new(0.0, -1.0, 0.0)),
        Ray::new(Vec3A::new(0.25, 5.0, 0.0), Vec3A::new(-0.0, -1.0, -0.0)),
        // G1: −0.0 components, G2: a hit closer than 1e-4.
        Ray::new(Vec3A::new(0.5, 5e-5, 0.5), Vec3A::new(-0.0, -1.0, -0.0)),
    ];
    for opt in all_options() {
        let bvh = BvhAccelerator::<Watertight>::build(&g, opt).unwrap();
        for r in &rays {
            let h = bvh.closest_hit(r).unwrap_or_else(|| panic!("{opt}: {r} must hit"));
            assert!(h.t == 5.0 || h.t == 5e-5, "{opt}: {r}: {h}");
            assert!(bvh.occluded(r), "{opt}: {r}");
        }
        // On the shared edge both triangles are hit at t = 5: the tie goes to primitive 0.
        assert_eq!(bvh.closest_hit(&rays[0]).unwrap().prim, 0, "{opt}");
    }
    for (quality, isa) in wide_variants() {
        let wide = WideBvh::<Watertight>::build_with(&g, quality, isa).unwrap();
        for r in &rays {
            let h = wide.closest_hit(r).unwrap_or_else(|| panic!("wide {isa:?}: {r} must hit"));
            assert!(h.t == 5.0 || h.t == 5e-5, "wide {isa:?}: {r}: {h}");
            assert!(wide.occluded(r), "wide {isa:?}: {r}");
        }
        assert_eq!(wide.closest_hit(&rays[0]).unwrap().prim, 0, "wide {isa:?}");
    }
}

#[test]
fn empty_and_single_primitive_scenes() {
    let empty = Geometry::default();
    let r = Ray::new(Vec3A::ZERO, Vec3A::X);
    for opt in all_options() {
        let bvh = BvhAccelerator::<Watertight>::build(&empty, opt).unwrap();
        assert!(bvh.closest_hit(&r).is_none() && !bvh.occluded(&r));
        let one = Geometry { triangles: vec![], spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)] };
        let bvh = BvhAccelerator::<Watertight>::build(&one, opt).unwrap();
        let h = bvh.closest_hit(&r).unwrap();
        assert_eq!((h.t, h.prim), (2.0, 0), "{opt}");
    }
    for (quality, isa) in wide_variants() {
        let wide = WideBvh::<Watertight>::build_with(&empty, quality, isa).unwrap();
        assert!(wide.closest_hit(&r).is_none() && !wide.occluded(&r));
        let one = Geometry { triangles: vec![], spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)] };
        let wide = WideBvh::<Watertight>::build_with(&one, quality, isa).unwrap();
        let h = wide.closest_hit(&r).unwrap();
        assert_eq!((h.t, h.prim), (2.0, 0), "wide {isa:?}");
    }
}

#[test]
fn auto_picks_the_list_for_tiny_scenes_and_the_wide_bvh_for_large_ones() {
    let mut rng = Rng(3);
    let tiny = Geometry {
        triangles: vec![[Vec3A::ZERO, Vec3A::X, Vec3A::Y]],
        spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)],
    };
    let large = make_geometry(&mut rng, 0, 500, 0, 1.0, Vec3A::ZERO);
    let cfg = AccelConfig::default();
    assert_eq!(cfg.kind, AccelKind::Auto);
    assert_eq!(AccelFor::<Watertight>::build(&tiny, &cfg).kind(), AccelKind::List);
    assert_eq!(AccelFor::<Watertight>::build(&large, &cfg).kind(), AccelKind::BvhWide);
}

/// `render --aov depth|prim` writes byte-identical PFMs with `--accel list` and every BVH layout
/// on a real model (skipped when ../shared/models is absent). Small image: the list is O(n).
#[test]
fn render_aovs_are_byte_identical_between_list_and_bvh() {
    let model =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/models/stanford-bunny/stanford-bunny.obj");
    if !model.exists() {
        eprintln!("note: {} not found; skipping", model.display());
        return;
    }
    let dir = std::env::temp_dir().join(format!("prtracer-identical-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let render = |aov: &str, accel: &[&str], name: &str| {
        let out = dir.join(format!("{name}-{aov}.pfm"));
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_prtracer"))
            .arg("render")
            .arg(&model)
            .args(["--aov", aov, "--size", "64x48", "-q", "-o"])
            .arg(&out)
            .args(accel)
            .status()
            .unwrap();
        assert!(status.success(), "render {aov} {accel:?}");
        std::fs::read(&out).unwrap()
    };
    for aov in ["depth", "prim"] {
        let list = render(aov, &["--accel", "list"], "list");
        for layout in ["bvh2", "cwbvh"] {
            let bvh = render(aov, &["--accel", "bvh", "--bvh-layout", layout], layout);
            assert!(list == bvh, "{aov}: list and {layout} differ");
        }
        let wide = render(aov, &["--accel", "bvh-wide"], "wide");
        assert!(list == wide, "{aov}: list and bvh-wide differ");
        // The AOV is not trivially empty: some pixels hit the bunny, some miss.
        let v: Vec<f32> =
            list[list.len() - 64 * 48 * 4..].chunks(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        assert!(v.iter().any(|x| x.is_finite() && *x >= 0.0) && v.iter().any(|x| !x.is_finite() || *x < 0.0), "{aov}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
