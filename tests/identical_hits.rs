//! The identical-hits contract: for the same intersector, every BVH layout and preset returns
//! bitwise the list's closest hit (primitive, t, u, v) and the same any-hit answer, for every ray —
//! random rays, rays aimed exactly at vertices and edges, rays from inside closed meshes,
//! axis-parallel rays along shared axis-aligned faces, and directions with −0.0 components.

use glam::{Vec3, Vec3A};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use prtracer::accel::{BvhAccelerator, BvhLayout, BvhOptions, BvhQuality, LeafCluster, WideBvh, WideIsa, PACKET};
use prtracer::fixtures::{self, TestMesh};
use prtracer::{
    AccelConfig, AccelKind, Accelerator, Geometry, Hit, ListAccelerator, MollerTrumbore, PlaneBarycentric, Ray,
    RayAccelerator, Rng, Sphere, TriangleIntersector, Watertight,
};

/// Mesh families from the shared fixtures: a triangle soup, a height field on an integer grid
/// (shared axis-aligned edges, flat axis-aligned patches, needle/sliver triangles at steep steps),
/// and a closed perturbed sphere (rays from inside must find the shell); some with defective
/// triangles, all scaled and moved.
fn make_geometry(rng: &mut Rng, kind: u8, n: usize, spheres: usize, scale: f32, offset: Vec3A) -> Geometry {
    let mut tris: Vec<[Vec3A; 3]> = match kind {
        0 => fixtures::triangle_soup(rng, n, 10f32.powf(-2.5), 10f32.powf(-0.3)),
        1 => fixtures::height_field(rng, n),
        _ => TestMesh::perturbed_sphere(rng, 3 + n as u32 % 9, 4 + n as u32 % 13, 0.2).triangles(),
    };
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
    let spheres = fixtures::random_spheres(rng, spheres, 0.05, 0.5)
        .into_iter()
        .map(|s| Sphere::new(s.center * scale + offset, s.radius * scale, 0))
        .collect();
    Geometry { triangles: tris.into(), spheres, filter: None }
}

/// Alpha masks and single-sided triangles on `g` (`fixtures::random_hit_filter`), and half the
/// rays culling back faces: the accelerators must filter hits alike, during traversal.
fn with_random_filter(rng: &mut Rng, g: &mut Geometry, rays: &mut [Ray]) {
    g.filter = Some(std::sync::Arc::new(fixtures::random_hit_filter(rng, g.triangles.len())));
    for r in rays.iter_mut() {
        if rng.coin() {
            *r = r.culling_back_faces();
        }
    }
}

/// The shared hard ray sets: packets for the wide BVH's packet path, then rays of every hard kind.
fn make_rays(rng: &mut Rng, g: &Geometry, count: usize) -> Vec<Ray> {
    let mut rays = fixtures::ray_packets(rng, g, PACKET);
    rays.extend(fixtures::hard_rays(rng, g, count));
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
            BvhQuality::ALL.into_iter().map(move |quality| BvhOptions {
                layout,
                quality,
                leaf_cluster: LeafCluster::Off,
            })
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

/// The wide BVH for `isa`, and the instruction set it actually uses ([`WideBvh::isa`]): `isa`
/// itself where this machine has it, else — said in a note, once per instruction set — the
/// portable loop of the same width, so that the variant still checks a tree of that width.
fn build_wide<I: TriangleIntersector>(
    g: &Geometry,
    quality: BvhQuality,
    cluster: LeafCluster,
    isa: WideIsa,
) -> Result<(WideBvh<I>, WideIsa), String> {
    static NOTED: [std::sync::Once; 4] = [const { std::sync::Once::new() }; 4];
    let wide = WideBvh::<I>::build(g, quality, cluster, isa).map_err(|e| e.to_string())?;
    let used = wide.isa();
    if isa.is_available() {
        assert_eq!(used, isa, "{} is available here and must be used", isa.name());
    } else {
        let k = WideIsa::ALL.iter().position(|&k| k == isa).expect("one of WideIsa::ALL");
        NOTED[k].call_once(|| {
            println!("note: {} is not available here; its variant runs {} instead", isa.name(), used.name());
        });
        assert_eq!(
            used.width(),
            isa.width(),
            "{} fell back to {}, a tree of another width ({} for {})",
            isa.name(),
            used.name(),
            used.width(),
            isa.width()
        );
    }
    Ok((wide, used))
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
        let (wide, used) = build_wide::<I>(g, quality, LeafCluster::Off, isa)?;
        let name = format!("{} wide {} (as {}) {}", I::NAME, isa.name(), used.name(), quality.name());
        compare(&wide, &name, rays, &expected)?;
    }
    // PLOC over leaf clusters (small, odd and the largest size), this machine's instruction set.
    for cluster in [2, 5, 16, 64] {
        let (wide, _) = build_wide::<I>(g, BvhQuality::Fast, LeafCluster::Size(cluster), WideIsa::detect())?;
        compare(&wide, &format!("{} wide, leaf clusters of {cluster}", I::NAME), rays, &expected)?;
    }
    Ok(())
}

fn check_every_intersector(g: &Geometry, rays: &[Ray]) -> Result<(), String> {
    check::<PlaneBarycentric>(g, rays)?;
    check::<MollerTrumbore>(g, rays)?;
    check::<Watertight>(g, rays)
}

/// Cases of the proptest below: 48 in CI; `PRTRACER_HITS_CASES=2000` for a longer hunt. Zero or
/// anything but a whole number is refused: a run of no cases would pass having checked nothing.
fn cases() -> u32 {
    match std::env::var("PRTRACER_HITS_CASES") {
        Err(std::env::VarError::NotPresent) => 48,
        Ok(v) => match v.trim().parse::<u32>() {
            Ok(n) if n > 0 => n,
            _ => panic!("PRTRACER_HITS_CASES={v:?}: expected a positive whole number of cases (unset: 48)"),
        },
        Err(e) => panic!("PRTRACER_HITS_CASES: {e}"),
    }
}

proptest! {
    // A failing case is written to tests/identical_hits.proptest-regressions (its seed, as
    // tests/loader_fuzz.rs keeps its own) and replayed first by every later run.
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn bvh_returns_the_lists_hits(
        seed in any::<u64>(),
        kind in 0u8..3,
        n in 1usize..160,
        spheres in 0usize..4,
        scale_exp in -3i32..4,
        far in any::<bool>(),
        filtered in any::<bool>(),
    ) {
        let mut rng = Rng::new(seed);
        let scale = 10f32.powi(scale_exp);
        let offset = if far { Vec3A::new(1.0, -2.0, 0.5) * scale * 100.0 } else { Vec3A::ZERO };
        let mut g = make_geometry(&mut rng, kind, n, spheres, scale, offset);
        let mut rays = make_rays(&mut rng, &g, 160);
        if filtered {
            with_random_filter(&mut rng, &mut g, &mut rays);
        }
        let r = check_every_intersector(&g, &rays);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

/// A larger mesh (deeper trees, multi-primitive leaves, CWBVH groups) with many rays, plus
/// spheres: the same contract.
#[test]
fn bvh_returns_the_lists_hits_on_a_larger_mesh() {
    let mut rng = Rng::new(7);
    let mut g = make_geometry(&mut rng, 1, 4000, 0, 1.0, Vec3A::ZERO);
    let soup = make_geometry(&mut rng, 0, 2000, 6, 1.0, Vec3A::ZERO);
    g.triangles.extend(soup.triangles.iter());
    g.spheres = soup.spheres;
    let rays = make_rays(&mut rng, &g, 1500);
    check_every_intersector(&g, &rays).unwrap();
    // And with alpha masks and single-sided triangles: the filters must reject some hits and cull
    // some back faces, or the check above says nothing about them.
    let (mut filtered, mut culling) = (g.clone(), rays.clone());
    with_random_filter(&mut rng, &mut filtered, &mut culling);
    let list = ListAccelerator::<Watertight>::build(&g);
    let list_filtered = ListAccelerator::<Watertight>::build(&filtered);
    let changed = culling.iter().filter(|r| !same(list.closest_hit(r), list_filtered.closest_hit(r))).count();
    assert!(changed > culling.len() / 20, "the filter changed only {changed} of {} closest hits", culling.len());
    check_every_intersector(&filtered, &culling).unwrap();
}

/// Hand-picked cases the BVH notes report as failing with obvhs's own traversal.
#[test]
fn obvhs_gotchas_are_mended() {
    // Two triangles sharing the axis-aligned edge z = 0 (x in [0,1], y = 0), one on each side.
    let g = Geometry {
        triangles: vec![
            [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1.0, 0.0, 0.0), Vec3A::new(0.5, 0.0, 1.0)],
            [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(0.5, 0.0, -1.0), Vec3A::new(1.0, 0.0, 0.0)],
        ]
        .into(),
        spheres: vec![],
        filter: None,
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
        let (wide, _) = build_wide::<Watertight>(&g, quality, LeafCluster::Off, isa).unwrap();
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
        let one = Geometry {
            triangles: Default::default(),
            spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)],
            filter: None,
        };
        let bvh = BvhAccelerator::<Watertight>::build(&one, opt).unwrap();
        let h = bvh.closest_hit(&r).unwrap();
        assert_eq!((h.t, h.prim), (2.0, 0), "{opt}");
    }
    for (quality, isa) in wide_variants() {
        let (wide, _) = build_wide::<Watertight>(&empty, quality, LeafCluster::Off, isa).unwrap();
        assert!(wide.closest_hit(&r).is_none() && !wide.occluded(&r));
        let one = Geometry {
            triangles: Default::default(),
            spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)],
            filter: None,
        };
        let (wide, _) = build_wide::<Watertight>(&one, quality, LeafCluster::Off, isa).unwrap();
        let h = wide.closest_hit(&r).unwrap();
        assert_eq!((h.t, h.prim), (2.0, 0), "wide {isa:?}");
    }
}

#[test]
fn auto_picks_the_list_for_tiny_scenes_and_the_wide_bvh_for_large_ones() {
    let mut rng = Rng::new(3);
    let tiny = Geometry {
        triangles: vec![[Vec3A::ZERO, Vec3A::X, Vec3A::Y]].into(),
        spheres: vec![Sphere::new(Vec3::new(3.0, 0.0, 0.0), 1.0, 0)],
        filter: None,
    };
    let large = make_geometry(&mut rng, 0, 500, 0, 1.0, Vec3A::ZERO);
    let cfg = AccelConfig::default();
    assert_eq!(cfg.kind, AccelKind::Auto);
    assert_eq!(Accelerator::build(&tiny, &cfg).kind(), AccelKind::List);
    assert_eq!(Accelerator::build(&large, &cfg).kind(), AccelKind::BvhWide);
}

/// `render --aov depth|prim` writes byte-identical PFMs with `--accel list` and every BVH layout
/// on a real model (skipped when ../shared/models is absent). Small image: the list is O(n).
#[test]
fn render_aovs_are_byte_identical_between_list_and_bvh() {
    let Some(model) = fixtures::shared_model("stanford-bunny/stanford-bunny.obj") else { return };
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

/// A quad at z = 0 whose left half is cut out by its alpha texture, and an opaque quad behind it:
/// in every accelerator, with every intersector, a ray through the hole hits the quad behind, a
/// shadow ray through it is not occluded, the opaque half still blocks both; a single-sided quad
/// is culled from behind only by rays that cull back faces.
#[test]
fn a_cut_out_texel_is_a_miss_and_a_back_face_is_culled_in_every_accelerator() {
    use prtracer::geometry::{AlphaSource, HitFilter};
    use prtracer::texture::{Texels, Texture};
    let quad = |z: f32| {
        let p = |x: f32, y: f32| Vec3A::new(x, y, z);
        [[p(0.0, 0.0), p(1.0, 0.0), p(1.0, 1.0)], [p(0.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]]
    };
    let mut triangles: Vec<[Vec3A; 3]> = quad(0.0).to_vec();
    triangles.extend(quad(-1.0));
    // Left texel transparent, right opaque; the quad's uvs are its x, y.
    let alpha = Texture::from_texels("a", 2, 1, Texels::Linear8(vec![[0, 0, 0, 0], [0, 0, 0, 255]])).unwrap();
    let mut filter = HitFilter::new(triangles.len());
    let s = filter.add_source(AlphaSource {
        factor: 1.0,
        cutoff: 0.5,
        texture: Some(std::sync::Arc::new(alpha)),
        channel: 3,
    });
    for (prim, t) in triangles.iter().enumerate().take(2) {
        filter.mask(prim as u32, s, t.map(|p| glam::Vec2::new(p.x, p.y)), [1.0; 3]);
        filter.single_sided(prim as u32);
    }
    let g = Geometry { triangles: triangles.into(), spheres: vec![], filter: Some(std::sync::Arc::new(filter)) };
    let down = |x: f32| Ray::new(Vec3A::new(x, 0.5, 1.0), -Vec3A::Z);
    let up = |x: f32| Ray::new(Vec3A::new(x, 0.5, -0.5), Vec3A::Z);
    for kind in [AccelKind::List, AccelKind::Bvh, AccelKind::BvhObvhs, AccelKind::BvhWide] {
        for intersector in prtracer::IntersectorKind::ALL {
            let a = Accelerator::build(&g, &AccelConfig { kind, intersector, ..Default::default() });
            let what = format!("{kind:?} {intersector:?}");
            // Through the hole (x < y: triangles 1 and 3): the quad behind (t = 2); shadow ray short of it: not occluded.
            assert_eq!(a.closest_hit(&down(0.25)).map(|h| (h.prim, h.t)), Some((3, 2.0)), "{what}");
            assert!(!a.occluded(&Ray { t_max: 1.5, ..down(0.25) }), "{what}");
            // The opaque half: the front quad (t = 1) blocks both.
            assert_eq!(a.closest_hit(&down(0.75)).map(|h| h.t), Some(1.0), "{what}");
            assert!(a.occluded(&Ray { t_max: 1.5, ..down(0.75) }), "{what}");
            // From behind, at the opaque half: seen by a plain ray, culled by a culling one (and
            // nothing else is above it); shadow rays do not cull.
            assert_eq!(a.closest_hit(&up(0.75)).map(|h| h.t), Some(0.5), "{what}");
            assert_eq!(a.closest_hit(&up(0.75).culling_back_faces()), None, "{what}");
            assert!(a.occluded(&up(0.75)), "{what}");
            // The packet path filters alike.
            let rays = [down(0.25), down(0.75), up(0.75).culling_back_faces(), up(0.75)];
            let mut hits = [None; 4];
            a.closest_hits(&rays, &mut hits);
            assert_eq!(hits.map(|h| h.map(|h| h.t)), [Some(2.0), Some(1.0), None, Some(0.5)], "{what}");
        }
    }
}
