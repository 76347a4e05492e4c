//! Instancing: the identical-hits contract extended to the two-level accelerator (the list over
//! instances, each instance's triangles tested brute force in object space, returns bitwise the
//! hits of the BVH over instances with a BVH per prototype), instanced against flattened hits
//! (equal up to rounding, within a bound), the shading record and the image of an instanced
//! scene against its flattened copy, and the glTF loader's instances.

use glam::{Affine3A, Quat, Vec3, Vec3A};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use prtracer::accel::{BvhLayout, BvhOptions, BvhQuality, LeafCluster, PACKET};
use prtracer::fixtures::{self, TestMesh};
use prtracer::geometry::{Instance, InstanceSet, Prototype};
use prtracer::load::{load, LoadOptions};
use prtracer::{
    AccelConfig, AccelKind, Accelerator, Camera, Color, Geometry, Hit, IntersectorKind, Light, Material, Mesh, Ray,
    RayAccelerator, RenderSettings, Rng, Scene, Sphere, WhittedTracer,
};

/// A prototype's object-space triangles: a soup, a height field or a closed perturbed sphere
/// (the shared fixtures), around the origin.
fn prototype(rng: &mut Rng, kind: u8, n: usize) -> Vec<[Vec3A; 3]> {
    match kind {
        0 => fixtures::triangle_soup(rng, n, 10f32.powf(-2.5), 10f32.powf(-0.3)),
        1 => fixtures::height_field(rng, n),
        _ => TestMesh::perturbed_sphere(rng, 3 + n as u32 % 9, 4 + n as u32 % 13, 0.2).triangles(),
    }
}

/// A random placement: a rotation about a random axis, a uniform or per-axis scale (a quarter of
/// them mirrored), a translation — all scaled by `scale`.
fn transform(rng: &mut Rng, scale: f32) -> Affine3A {
    let axis = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5).normalize_or(Vec3::Y);
    let q = Quat::from_axis_angle(axis, rng.f32() * std::f32::consts::TAU);
    let mut s = match rng.below(2) {
        0 => Vec3::splat(0.3 + 2.7 * rng.f32()),
        _ => Vec3::new(0.3 + 2.7 * rng.f32(), 0.3 + 2.7 * rng.f32(), 0.3 + 2.7 * rng.f32()),
    };
    if rng.below(4) == 0 {
        s.x = -s.x;
    }
    let t = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5) * 6.0;
    Affine3A::from_scale_rotation_translation(s * scale, q, t * scale)
}

/// World-space primitives (a soup and spheres, maybe with a defective triangle) and instances of
/// `prototypes` prototypes, with their flattened copy: the world triangles, then every
/// instance's triangles in instance order, then the spheres.
struct Case {
    world: Geometry,
    set: InstanceSet,
    flat: Geometry,
}

fn make_case(rng: &mut Rng, kind: u8, n: usize, prototypes: usize, instances: usize, scale: f32) -> Case {
    let (n_soup, n_spheres) = (rng.below(20), rng.below(3));
    let mut world = Geometry {
        triangles: fixtures::triangle_soup(rng, n_soup, 0.01, 0.5)
            .into_iter()
            .map(|t| t.map(|p| p * scale * 4.0))
            .collect(),
        spheres: fixtures::random_spheres(rng, n_spheres, 0.05, 0.5)
            .into_iter()
            .map(|s| Sphere::new(s.center * scale * 4.0, s.radius * scale, 0))
            .collect(),
        filter: None,
    };
    if rng.below(4) == 0 && !world.triangles.is_empty() {
        let t = world.triangles.at(0);
        world.triangles.push([t[0], t[0], t[1]]);
    }
    let mut set = InstanceSet::default();
    for k in 0..prototypes {
        let mut tris = prototype(rng, (kind + k as u8) % 3, n);
        if rng.below(4) == 0 && !tris.is_empty() {
            let t = tris[0];
            tris.push([Vec3A::NAN, t[1], t[2]]);
        }
        set.prototypes.push(Geometry { triangles: tris.into(), spheres: vec![], filter: None });
    }
    for _ in 0..instances {
        let p = rng.below(prototypes) as u32;
        set.push(p, transform(rng, scale), world.len() as u32);
    }
    let mut flat = Geometry { triangles: world.triangles.clone(), spheres: world.spheres.clone(), filter: None };
    flat.triangles.extend(set.flattened_triangles());
    Case { world, set, flat }
}

/// Alpha masks and single-sided triangles on the world and on every prototype, and half the rays
/// culling back faces.
fn with_random_filters(rng: &mut Rng, case: &mut Case, rays: &mut [Ray]) {
    case.world.filter = Some(std::sync::Arc::new(fixtures::random_hit_filter(rng, case.world.triangles.len())));
    for g in &mut case.set.prototypes {
        g.filter = Some(std::sync::Arc::new(fixtures::random_hit_filter(rng, g.triangles.len())));
    }
    for r in rays.iter_mut() {
        if rng.coin() {
            *r = r.culling_back_faces();
        }
    }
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

fn config(kind: AccelKind, intersector: IntersectorKind, layout: BvhLayout, quality: BvhQuality) -> AccelConfig {
    AccelConfig { kind, intersector, bvh: BvhOptions { layout, quality, leaf_cluster: LeafCluster::Off } }
}

/// Every two-level structure against the instanced list, for `intersector`: closest hits one by
/// one and in batches, and any-hit answers, bit for bit.
fn check(case: &Case, rays: &[Ray], intersector: IntersectorKind) -> Result<(), String> {
    let list_config = config(AccelKind::List, intersector, BvhLayout::Bvh2, BvhQuality::Medium);
    let list = Accelerator::build_instanced(&case.world, &case.set, &list_config);
    assert!(list.is_instanced() && list.kind() == AccelKind::List);
    let expected: Vec<(Option<Hit>, bool)> = rays.iter().map(|r| (list.closest_hit(r), list.occluded(r))).collect();
    let trees = [
        config(AccelKind::BvhWide, intersector, BvhLayout::Bvh2, BvhQuality::Fast),
        config(AccelKind::BvhWide, intersector, BvhLayout::Bvh2, BvhQuality::Slow),
        config(AccelKind::Bvh, intersector, BvhLayout::Bvh2, BvhQuality::Medium),
        config(AccelKind::Bvh, intersector, BvhLayout::Cwbvh, BvhQuality::Medium),
    ];
    for c in trees {
        let accel = Accelerator::build_instanced(&case.world, &case.set, &c);
        let name = format!("{} {} {}", c.kind.name(), c.bvh, intersector.name());
        assert!(accel.is_instanced() && accel.kind() == c.kind, "{name}");
        let mut hits = vec![None; rays.len()];
        accel.closest_hits(rays, &mut hits);
        for ((r, &(hit, occ)), &batch) in rays.iter().zip(&expected).zip(&hits) {
            let got = accel.closest_hit(r);
            if !same(hit, got) || !same(hit, batch) {
                return Err(format!("{name}: {r}: instanced list {hit:?}, two-level {got:?} (batch {batch:?})"));
            }
            if accel.occluded(r) != occ {
                return Err(format!("{name}: {r}: instanced list occluded {occ}, two-level {}", !occ));
            }
        }
    }
    Ok(())
}

fn cases() -> u32 {
    match std::env::var("PRTRACER_HITS_CASES") {
        Err(_) => 32,
        Ok(v) => v.trim().parse().unwrap_or_else(|_| panic!("PRTRACER_HITS_CASES={v:?}: a positive whole number")),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: cases(),
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_two_level_bvh_returns_the_instanced_lists_hits(
        seed in any::<u64>(),
        kind in 0u8..3,
        n in 1usize..100,
        prototypes in 1usize..4,
        instances in 1usize..14,
        scale_exp in -2i32..3,
        filtered in any::<bool>(),
    ) {
        let mut rng = Rng::new(seed);
        let mut case = make_case(&mut rng, kind, n, prototypes, instances, 10f32.powi(scale_exp));
        // Rays aimed at the world-space copies' vertices and edges: the object-space edges of
        // the instances.
        let mut rays = fixtures::ray_packets(&mut rng, &case.flat, PACKET);
        rays.extend(fixtures::hard_rays(&mut rng, &case.flat, 160));
        if filtered {
            with_random_filters(&mut rng, &mut case, &mut rays);
        }
        for intersector in IntersectorKind::ALL {
            let r = check(&case, &rays, intersector);
            prop_assert!(r.is_ok(), "{}", r.unwrap_err());
        }
    }
}

/// The flattened primitive of instanced primitive `prim` (world triangles stay, instance
/// triangles follow them, spheres come last in the flattened copy).
fn flat_prim(case: &Case, prim: u32) -> u32 {
    let (w, s) = (case.world.triangles.len() as u32, case.world.spheres.len() as u32);
    let drawn = case.flat.triangles.len() as u32;
    if prim < w {
        prim
    } else if prim < w + s {
        drawn + (prim - w)
    } else {
        prim - s
    }
}

/// Instanced against flattened hits, with the watertight test and the wide BVH. Not bitwise:
/// the instanced test runs in object space on `W·o`, `W·d` (each component a few roundings off
/// the exact transform) against the file's vertices, the flattened one in world space on the
/// vertices `M·v` (rounded likewise). Both are exact tests of slightly different rays and
/// triangles, so a hit point differs by a few ε·κ·(‖o‖∞ + B) along the surface normal (κ the
/// transform's condition number, B the scene's magnitude), and its `t` by that over the
/// cosine of incidence. The bound checked is 2⁻¹⁶·κ·(‖o‖∞ + B)/|cos|, 256 times that, for
/// rays of |cos| ≥ 0.05 (grazing rays amplify any rounding without bound); rays within the
/// same rounding of an edge may pick the neighbouring triangle or miss: where one hits and the
/// other does not, the hit lies within 2⁻¹²·κ·(‖o‖∞ + B) of an edge of its triangle (of these
/// rays aimed at edges, 5 % do), and where both hit other triangles one of the two hits lies within 2⁻¹²·κ·(‖o‖∞ + B) of an edge of its triangle, or both at the same `t` within
/// the bound.
#[test]
fn instanced_hits_equal_the_flattened_hits_up_to_rounding() {
    let mut rng = Rng::new(11);
    let (mut compared, mut disagreed, mut missed, mut total) = (0, 0, 0, 0);
    for round in 0..24 {
        let case = make_case(&mut rng, (round % 3) as u8, 60, 2, 8, 10f32.powi(round % 3 - 1));
        let cfg = config(AccelKind::BvhWide, IntersectorKind::Watertight, BvhLayout::Bvh2, BvhQuality::Fast);
        let inst = Accelerator::build_instanced(&case.world, &case.set, &cfg);
        let flat = Accelerator::build(&case.flat, &cfg);
        let b = case.flat.bounds();
        let magnitude = b.min.abs().max(b.max.abs()).max_element();
        let kappa = case.set.instances.iter().map(|i| i.condition).fold(1.0f32, f32::max);
        let rays = fixtures::hard_rays(&mut rng, &case.flat, 200);
        for r in &rays {
            total += 1;
            let (a, f) = (inst.closest_hit(r), flat.closest_hit(r));
            let tol = |prim: u32| {
                let cos = match case.flat.triangles.get(prim as usize) {
                    Some([p0, p1, p2]) => (p1 - p0).cross(p2 - p0).normalize().dot(r.dir.normalize()).abs(),
                    None => 1.0,
                };
                (cos >= 0.05).then(|| 2f32.powi(-16) * kappa * (r.origin.abs().max_element() + magnitude) / cos)
            };
            let reach = 2f32.powi(-12) * kappa * (r.origin.abs().max_element() + magnitude);
            let near_edge = |prim: u32, h: &Hit| {
                let Some([p0, p1, p2]) = case.flat.triangles.get(prim as usize) else { return false };
                let p = p0 * (1.0 - h.u - h.v) + p1 * h.u + p2 * h.v;
                let to_line = |a: Vec3A, b: Vec3A| (p - a).cross(b - a).length() / (b - a).length();
                to_line(p0, p1).min(to_line(p1, p2)).min(to_line(p2, p0)) <= reach
            };
            match (a, f) {
                (Some(a), Some(f)) if flat_prim(&case, a.prim) == f.prim => {
                    if let Some(tol) = tol(f.prim) {
                        compared += 1;
                        assert!((a.t - f.t).abs() <= tol, "{r}: instanced {a}, flattened {f}, bound {tol}");
                    }
                }
                (Some(a), Some(f)) => {
                    // Another triangle: the neighbour across an edge (the same t), or one behind
                    // a silhouette edge the other test passed within rounding of.
                    disagreed += 1;
                    let same_t = tol(f.prim).is_some_and(|tol| (a.t - f.t).abs() <= tol);
                    let edge = near_edge(flat_prim(&case, a.prim), &a) || near_edge(f.prim, &f);
                    assert!(same_t || edge, "{r}: instanced {a}, flattened {f}");
                }
                (None, None) => {}
                (Some(a), None) => {
                    missed += 1;
                    assert!(near_edge(flat_prim(&case, a.prim), &a), "{r}: instanced {a}, flattened none");
                }
                (None, Some(f)) => {
                    missed += 1;
                    assert!(near_edge(f.prim, &f), "{r}: instanced none, flattened {f}");
                }
            }
        }
    }
    assert!(compared > total / 4, "only {compared} of {total} rays compared");
    println!("{total} rays: {compared} compared, {disagreed} on other triangles (explained), {missed} hit in one only");
    assert!(missed * 10 <= total, "{missed} of {total} rays hit in one of the two only");
}

/// A closed cube mesh with per-vertex normals (the face normals) and uvs.
fn cube_mesh(material: u32) -> Mesh {
    let cube = TestMesh::cube();
    let mut m = Mesh::new("cube", material);
    for t in 0..cube.triangles().len() {
        let [a, b, c] = cube.triangle(t);
        let n = Vec3::from((b - a).cross(c - a).normalize());
        m.push_triangle(a.into(), b.into(), c.into());
        m.normals.extend([n; 3]);
        m.uvs.extend([glam::Vec2::ZERO, glam::Vec2::X, glam::Vec2::Y]);
    }
    m
}

/// Three cubes from one prototype: turned, stretched along x, and mirrored in z; a floor drawn
/// once; a glass-free grey material that reflects a little (secondary rays leave instances).
fn instanced_scene() -> Scene {
    let mut s = Scene::new("cubes");
    let m = s.add_material(Material { reflectivity: 0.2, ..Material::default() });
    let mut floor = Mesh::new("floor", m);
    floor.positions = vec![
        Vec3::new(-6.0, -1.0, -6.0),
        Vec3::new(6.0, -1.0, -6.0),
        Vec3::new(6.0, -1.0, 6.0),
        Vec3::new(-6.0, -1.0, 6.0),
    ];
    floor.indices = vec![[0, 2, 1], [0, 3, 2]];
    s.meshes.push(floor);
    s.prototypes.push(Prototype { name: "cube".into(), meshes: vec![cube_mesh(m)] });
    let placements = [
        Affine3A::from_rotation_translation(Quat::from_rotation_y(0.6), Vec3::new(-2.5, 0.0, 0.0)),
        Affine3A::from_scale_rotation_translation(
            Vec3::new(1.5, 0.7, 0.9),
            Quat::from_rotation_z(0.3),
            Vec3::new(0.5, 0.0, 0.5),
        ),
        Affine3A::from_scale_rotation_translation(
            Vec3::new(0.8, 0.8, -0.8),
            Quat::from_rotation_x(0.4),
            Vec3::new(3.0, 0.0, -0.5),
        ),
    ];
    s.instances = placements.iter().map(|&transform| Instance { prototype: 0, transform }).collect();
    s.lights.push(Light::point(Vec3::new(-3.0, 8.0, 6.0), Color::splat(80.0)));
    s
}

/// The shading record of every primary hit, instanced against flattened: the same triangle (by
/// mesh), the same front/back side, position, normals and tangent within the rounding bound of
/// [`instanced_hits_equal_the_flattened_hits_up_to_rounding`]; and the images agree to 10⁻³ in
/// all but the pixels that see an edge within rounding.
#[test]
fn an_instanced_scene_shades_and_renders_like_its_flattened_copy() {
    let scene = instanced_scene();
    let counts = scene.counts();
    assert_eq!(
        (counts.triangles, counts.unique_triangles, counts.instances, counts.prototypes),
        (2 + 36, 2 + 12, 3, 1)
    );
    let mut flat = scene.clone();
    flat.flatten_instances();
    assert!(flat.instances.is_empty() && flat.prototypes.is_empty() && flat.meshes.len() == 4);
    let cfg = AccelConfig::default();
    let (inst, flat) = (scene.prepare(&cfg).unwrap(), flat.prepare(&cfg).unwrap());
    assert!(inst.accel.is_instanced() && !flat.accel.is_instanced());
    assert_eq!(inst.bounds(), flat.bounds(), "bounds of the same transformed vertices");
    let cam = Camera::look_at(Vec3::new(1.0, 4.0, 9.0), Vec3::ZERO, Vec3::Y, 50.0).unwrap();
    let (w, h) = (64u32, 48u32);
    let mut compared = 0;
    for y in 0..h {
        for x in 0..w {
            let r = cam.generate_ray(x, y, 0.5, 0.5, w, h);
            let (Some(a), Some(b)) = (inst.intersect(&r), flat.intersect(&r)) else { continue };
            if a.geometric_normal.dot(r.dir).abs() < 0.05 {
                continue;
            }
            compared += 1;
            let tol = 2f32.powi(-14) * 10.0;
            let close = |p: Vec3A, q: Vec3A| (p - q).abs().max_element() <= tol;
            assert!(close(a.position, b.position), "({x}, {y}): {} vs {}", a.position, b.position);
            assert!(
                close(a.geometric_normal, b.geometric_normal),
                "({x}, {y}): {} vs {}",
                a.geometric_normal,
                b.geometric_normal
            );
            assert!(
                close(a.shading_normal, b.shading_normal),
                "({x}, {y}): {} vs {}",
                a.shading_normal,
                b.shading_normal
            );
            assert_eq!(a.front_face, b.front_face, "({x}, {y})");
            assert!(a.offset_widening >= 1.0 && b.offset_widening == 1.0);
        }
    }
    assert!(compared > (w * h / 3) as usize, "{compared}");
    let settings = RenderSettings { width: w, height: h, samples: 1, jitter: false, ..Default::default() };
    let img = |s| WhittedTracer::new(s, cam, settings).compute_image(None).0;
    let (a, b) = (img(&inst), img(&flat));
    let off = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| (p.r - q.r).abs().max((p.g - q.g).abs()).max((p.b - q.b).abs()) > 1e-3)
        .count();
    assert!(off * 100 <= a.pixels.len(), "{off} of {} pixels differ", a.pixels.len());
    assert!(a.pixels.iter().any(|p| p.r > 0.05), "something is lit");
}

/// A glTF of one triangle mesh drawn by three nodes (translated, scaled, mirrored): stored once
/// and drawn by three instances unless `--flatten-instances`, which copies it three times as
/// before; both draw the same world-space triangles.
#[test]
fn a_gltf_mesh_drawn_by_several_nodes_is_stored_once() {
    let dir = std::env::temp_dir().join(format!("prtracer-instancing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let bin = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let b64 = base64_encode(&bin);
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"mesh": 0, "translation": [0.0, 0.0, 5.0]},
            {"mesh": 0, "scale": [2.0, 2.0, 2.0]},
            {"mesh": 0, "scale": [1.0, 1.0, -1.0], "translation": [10.0, 0.0, 0.0]},
            {"mesh": 0, "scale": [0.0, 0.0, 0.0]}
        ],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}}]}],
        "buffers": [{"uri": format!("data:application/octet-stream;base64,{b64}"), "byteLength": bin.len()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                        "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]}]
    });
    let p = dir.join("nodes.gltf");
    std::fs::write(&p, doc.to_string()).unwrap();
    let inst = load(&p, &LoadOptions::default()).unwrap();
    let s = &inst.scene;
    assert_eq!((s.meshes.len(), s.prototypes.len(), s.instances.len()), (0, 1, 3));
    assert!(inst.report.warnings.iter().any(|w| w.contains("singular transform")), "{:?}", inst.report.warnings);
    // The vertex (1, 0, 0) of each instance, on paper.
    let want = [Vec3::new(1.0, 0.0, 5.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(11.0, 0.0, 0.0)];
    for (i, w) in s.instances.iter().zip(want) {
        assert!((i.transform.transform_point3(Vec3::X) - w).length() < 1e-6, "{:?}", i.transform);
    }
    let flat = load(&p, &LoadOptions { flatten_instances: true, ..Default::default() }).unwrap().scene;
    assert_eq!((flat.meshes.len(), flat.prototypes.len(), flat.instances.len()), (4, 0, 0));
    assert_eq!(inst.scene.counts().unique_triangles, 1);
    assert_eq!(flat.counts().triangles, 4);
    // The same rays hit the same places (a ray down onto each copy's interior point).
    let (a, b) = (inst.scene.prepare(&AccelConfig::default()).unwrap(), flat.prepare(&AccelConfig::default()).unwrap());
    for p in [Vec3A::new(0.25, 0.25, 5.0), Vec3A::new(0.5, 0.5, 0.0), Vec3A::new(10.25, 0.25, 0.0)] {
        let r = Ray::new(p + Vec3A::new(0.0, 0.0, 3.0), Vec3A::NEG_Z);
        let (ha, hb) = (a.intersect(&r).unwrap(), b.intersect(&r).unwrap());
        assert!((ha.t - 3.0).abs() < 1e-6 && (hb.t - 3.0).abs() < 1e-6, "{} {}", ha.t, hb.t);
        assert_eq!(ha.front_face, hb.front_face, "{p}: the mirrored copy's winding");
    }
}

fn base64_encode(bytes: &[u8]) -> String {
    const T: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
