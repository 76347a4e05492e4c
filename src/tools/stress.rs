//! Numerical stability stress suite: watertightness, geometry far from the origin,
//! self-intersection of spawned rays, and bad input (grazing and parallel rays, tiny, huge and
//! degenerate triangles, NaN/Inf). Used by `tests/stability.rs` (small counts) and by
//! `prtracer stress` (≥ 10⁶ rays per watertightness cell).
//!
//! Every test runs for each intersector and, where an accelerator is involved, for each
//! accelerator in [`AccelKind::ALL`], and reports one [`StressRow`]. The failure cases and the
//! recipes come from the project's numerics notes: pbrt-v4's `Triangle.Watertight` and
//! `Triangle.Reintersect` tests, pbrt-v4 issue #186 (geometry far from the origin), Woop, Benthin
//! & Wald 2013 and Wächter & Binder 2019 (Ray Tracing Gems ch. 6).

use super::metrics;
use crate::accel::{AccelConfig, AccelKind, Accelerator, RayAccelerator};
use crate::camera::Camera;
use crate::color::Color;
use crate::fixtures::TestMesh;
use crate::geometry::{triangle_defect, Geometry, Mesh, Sphere};
use crate::intersect::{IntersectorKind, TriangleIntersector};
use crate::intersection::SHADOW_EPSILON;
use crate::light::Light;
use crate::material::Material;
use crate::numerics::{offset_ray_origin, offset_ray_origin_fixed};
use crate::ray::Ray;
use crate::rng::Rng;
use crate::scene::{PreparedScene, Scene};
use crate::tracer::{RenderSettings, WhittedTracer};
use glam::{Affine3A, Vec3, Vec3A};
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

/// One cell of the stress table.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct StressRow {
    /// Which test (`watertight sphere`, `far 1e5`, `reintersect robust`, ...).
    pub test: String,
    /// The intersector.
    pub intersector: String,
    /// The accelerator (`-` where the test calls the intersector directly).
    pub accel: String,
    /// Rays traced.
    pub rays: u64,
    /// Rays that had to hit and did not (or went through the surface they were aimed at).
    pub leaks: u64,
    /// Hits where there must be none (or before the surface a ray was aimed at).
    pub false_hits: u64,
    /// Rays through a shared edge or vertex that more than one of its triangles reported
    /// (allowed for closest-hit queries; reported for information).
    pub double_hits: u64,
    /// Spawned rays that hit the surface they left.
    pub self_hits: u64,
    /// Points lit in the reference configuration and wrongly in shadow here.
    pub acne: u64,
    /// NaN values: in hit records, or NaN/Inf pixels in renders.
    pub nan: u64,
    /// Spawned-ray origins moved by more than 1 % of their triangle's size.
    pub far_offsets: u64,
    /// Targets of a watertightness cell left out because the ray sampled for them grazes a
    /// silhouette there (not counted in `rays`).
    pub skipped: u64,
    /// Why `Scene::prepare` refused a cell's scene. Every scene the suite builds is valid as
    /// `Scene::validate` defines it (NaN/Inf and zero-area triangles are left out of the
    /// accelerator, not refused), so this is a failure, not an outcome.
    pub refused: Option<String>,
    /// Wall-clock time of the cell, seconds.
    pub seconds: f64,
    /// Extra information (image difference, ray budget).
    pub note: String,
    /// The first few failing rays, to reproduce them.
    pub failures: Vec<String>,
}

impl StressRow {
    fn record(&mut self, what: impl FnOnce() -> String) {
        if self.failures.len() < 4 {
            self.failures.push(what());
        }
    }
}

/// How much work the suite does.
#[derive(Clone, Debug)]
pub struct StressConfig {
    /// Rays per watertightness cell (each mesh × intersector × accelerator).
    pub rays: u64,
    /// A cell of an O(n) accelerator stops at about this many ray–triangle tests (the real model
    /// with the list accelerator); the row says how many rays it traced.
    pub max_list_tests: u64,
    /// Random triangles in the self-intersection test.
    pub reintersect_triangles: u32,
    /// Spawned rays per triangle in the self-intersection test.
    pub reintersect_rays: u32,
    /// Image size of the far-from-origin renders.
    pub image: (u32, u32),
    /// A real model (OBJ) to test for watertightness, if present.
    pub model: Option<PathBuf>,
    /// Accelerators to cover.
    pub accels: Vec<AccelKind>,
    /// Intersectors to cover.
    pub intersectors: Vec<IntersectorKind>,
}

impl StressConfig {
    /// The `prtracer stress` configuration: 10⁶ rays per watertightness cell.
    pub fn full(model: Option<PathBuf>) -> Self {
        StressConfig {
            rays: 1_000_000,
            max_list_tests: 4_000_000_000,
            reintersect_triangles: 1000,
            reintersect_rays: 1000,
            image: (96, 72),
            model,
            accels: AccelKind::ALL.to_vec(),
            intersectors: IntersectorKind::ALL.to_vec(),
        }
    }

    /// A configuration small enough for the test suite.
    pub fn quick(model: Option<PathBuf>) -> Self {
        StressConfig {
            rays: 20_000,
            max_list_tests: 100_000_000,
            reintersect_triangles: 200,
            reintersect_rays: 200,
            image: (48, 36),
            ..StressConfig::full(model)
        }
    }
}

/// All meshes of a scene merged in world space (not assumed closed), as the watertightness test
/// of a real model sees them.
pub fn mesh_of_scene(name: &str, scene: &Scene) -> TestMesh {
    let mut m = TestMesh { name: name.into(), ..Default::default() };
    for mesh in &scene.meshes {
        let base = m.positions.len() as u32;
        m.positions.extend(mesh.positions.iter().map(|&p| Vec3A::from(mesh.transform.transform_point3(p))));
        m.indices.extend(mesh.indices.iter().map(|t| t.map(|k| k + base)));
    }
    m
}

fn prepare<I: TriangleIntersector>(tris: &[[Vec3A; 3]]) -> Vec<I::Triangle> {
    tris.iter().map(I::prepare_triangle).collect()
}

fn hit_is_nan(h: &crate::ray::Hit) -> bool {
    h.t.is_nan() || h.u.is_nan() || h.v.is_nan()
}

/// Watertightness on one mesh: rays aimed exactly at shared vertices and at points of shared
/// edges (from inside star-shaped meshes and from outside), and rays in random directions from
/// inside closed meshes.
fn watertight_cell<I: TriangleIntersector>(mesh: &TestMesh, accel_kind: AccelKind, cfg: &StressConfig) -> StressRow {
    let start = Instant::now();
    let geometry = mesh.geometry();
    let accel =
        Accelerator::build(&geometry, &AccelConfig { kind: accel_kind, intersector: I::KIND, ..Default::default() });
    let tris = prepare::<I>(&geometry.triangles.iter().collect::<Vec<_>>());
    // Adjacency: shared edges and vertex fans.
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    let mut fans: Vec<Vec<u32>> = vec![Vec::new(); mesh.positions.len()];
    for (t, tri) in mesh.indices.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(t as u32);
            fans[tri[k] as usize].push(t as u32);
        }
    }
    // Vertices on a hole's rim (an edge used by one triangle only) are left out: a ray aimed at
    // one may pass through the hole.
    let mut rim = vec![false; mesh.positions.len()];
    for (&(a, b), ts) in &edges {
        if ts.len() < 2 {
            rim[a as usize] = true;
            rim[b as usize] = true;
        }
    }
    let used: Vec<u32> =
        (0..mesh.positions.len() as u32).filter(|&v| fans[v as usize].len() >= 2 && !rim[v as usize]).collect();
    let mut shared: Vec<((u32, u32), Vec<u32>)> = edges.into_iter().filter(|(_, ts)| ts.len() >= 2).collect();
    shared.sort();

    let mut rays = cfg.rays;
    let mut note = String::new();
    if accel_kind == AccelKind::List {
        let budget = (cfg.max_list_tests / geometry.triangles.len().max(1) as u64).max(1000);
        if budget < rays {
            rays = budget;
            note = format!("list accelerator: {rays} rays to bound the run time");
        }
    }
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY)), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let size = (hi - lo).length();
    let centre = if mesh.star_shaped { mesh.centre } else { (lo + hi) * 0.5 };
    let mut rng = Rng::new(0x57E55 ^ mesh.indices.len() as u64);
    let mut row = StressRow { rays, note, ..Default::default() };
    // Area-weighted face normals (outward for the consistently wound test meshes; for other
    // meshes only their sum around a vertex or edge is used, as the direction to come from).
    let face_n: Vec<Vec3A> = (0..mesh.indices.len())
        .map(|t| {
            let [a, b, c] = mesh.triangle(t);
            (b - a).cross(c - a)
        })
        .collect();
    let mut skipped_silhouettes = 0u64;
    for i in 0..rays {
        let category = i % 4;
        if category == 3 && mesh.star_shaped {
            // Random direction from a point near the centre of a closed mesh: must hit.
            let o = centre + rng.direction() * (0.2 * size * rng.f32());
            let r = Ray::new(o, rng.direction());
            match accel.closest_hit(&r) {
                None => {
                    row.leaks += 1;
                    row.record(|| format!("random ray from inside missed: {r}"));
                }
                Some(h) if hit_is_nan(&h) => row.nan += 1,
                _ => {}
            }
            continue;
        }
        // From inside (star-shaped meshes, categories 0 and 1), else from outside.
        let inside = mesh.star_shaped && category < 2;
        // A target on a shared vertex (exactly) or a shared edge (a + s·(b − a) in f32), and the
        // triangles that meet there.
        let (target, fan, edge): (Vec3A, &[u32], Option<(Vec3A, Vec3A)>) =
            if (category + (i / 4) as u32 as u64) % 2 == 0 && !used.is_empty() {
                let v = used[rng.below(used.len())];
                (mesh.positions[v as usize], &fans[v as usize], None)
            } else if !shared.is_empty() {
                let ((a, b), ts) = &shared[rng.below(shared.len())];
                let (pa, pb) = (mesh.positions[*a as usize], mesh.positions[*b as usize]);
                let s = if rng.below(4) == 0 { 0.5 } else { rng.f32() };
                (pa + (pb - pa) * s, ts, Some((pa, pb)))
            } else {
                continue;
            };
        let o = if inside {
            // Near the centre: a star-shaped mesh is crossed once, transversally, at the target.
            centre + rng.direction() * (0.02 * size * rng.f32())
        } else if mesh.star_shaped {
            // Outside on the line through the centre and the target: a star-shaped mesh is a
            // radial graph, so this line enters it exactly once, transversally, at the target.
            centre + (target - centre) * 3.0
        } else {
            // Outside, coming head-on (within ~11° of the mean normal of the triangles there),
            // so that the ray enters at the target instead of grazing a silhouette there; hits
            // on other parts of the mesh before the target are legitimate.
            let n = fan.iter().map(|&t| face_n[t as usize]).sum::<Vec3A>().normalize_or(Vec3A::Y);
            let d = (-n + rng.direction() * 0.2).normalize_or(-n);
            // Even so, a sharp fold (a thin fin, a crease of more than ~160°) can be a silhouette
            // from this direction: the ray then grazes past the fold and may rightly miss every
            // triangle there. Such targets are skipped (and counted in the note): the ray must
            // cross the surface transversally — at an edge, its two triangles' third vertices on
            // opposite sides of the plane through the edge and the ray; at a vertex, every
            // triangle of the fan facing the ray the same way.
            let transversal = match edge {
                Some((pa, pb)) if fan.len() == 2 => {
                    let plane = (pb - pa).cross(d);
                    let third = |t: u32| {
                        let [x, y, z] = mesh.triangle(t as usize);
                        [x, y, z].into_iter().map(|p| plane.dot(p - pa)).fold(0f32, |m, v| {
                            if v.abs() > m.abs() {
                                v
                            } else {
                                m
                            }
                        })
                    };
                    third(fan[0]) * third(fan[1]) < 0.0
                }
                _ => {
                    let signs = fan.iter().map(|&t| face_n[t as usize].dot(d));
                    signs.clone().all(|x| x < 0.0) || signs.clone().all(|x| x > 0.0)
                }
            };
            if !transversal {
                skipped_silhouettes += 1;
                continue;
            }
            target - d * size
        };
        let to = target - o;
        let dist = to.length();
        let r = Ray::new(o, to / dist);
        let fan_desc =
            || fan.iter().map(|&t| format!("{}: {:?}", t, mesh.triangle(t as usize))).collect::<Vec<_>>().join(", ");
        match accel.closest_hit(&r) {
            None => {
                row.leaks += 1;
                row.record(|| {
                    format!(
                        "{} ray aimed at {target} missed: {r}; triangles there {}",
                        if inside { "inside" } else { "outside" },
                        fan_desc()
                    )
                });
            }
            Some(h) if hit_is_nan(&h) => row.nan += 1,
            Some(h) => {
                // 1e-4 relative: far above the rounding of the aim, far below any real gap.
                if h.t > dist * (1.0 + 1e-4) {
                    row.leaks += 1;
                    row.record(|| {
                        format!(
                            "{} ray aimed at {target} (t {dist}) went through to {h}: {r}; triangles there {}",
                            if inside { "inside" } else { "outside" },
                            fan_desc()
                        )
                    });
                } else if inside && h.t < dist * (1.0 - 1e-4) {
                    row.false_hits += 1;
                    row.record(|| format!("inside ray aimed at {target} (t {dist}) hit earlier: {h}: {r}"));
                }
            }
        }
        let rd = I::prepare_ray(&r);
        let n_fan = fan.iter().filter(|&&t| I::intersect(&tris[t as usize], &r, &rd, f32::INFINITY).is_some()).count();
        row.double_hits += (n_fan >= 2) as u64;
    }
    row.skipped = skipped_silhouettes;
    if skipped_silhouettes > 0 {
        row.rays -= skipped_silhouettes;
        let sep = if row.note.is_empty() { "" } else { "; " };
        row.note += &format!("{sep}{skipped_silhouettes} targets skipped: silhouettes from the sampled direction");
    }
    row.test = format!("watertight {}", mesh.name);
    row.seconds = start.elapsed().as_secs_f64();
    row
}

/// The scene of the far-from-origin test: a floor, a triangulated box standing on it and a
/// sphere, lit by one point light, seen by one camera — everything moved by `offset`.
pub fn far_scene(offset: Vec3) -> Scene {
    let mut scene = Scene::new("far");
    let floor_m = scene.add_material(Material::diffuse("floor", Color::splat(0.7)));
    let box_m = scene.add_material(Material::diffuse("box", Color::new(0.8, 0.3, 0.2)));
    let mirror = scene.add_material(Material::mirror("mirror", Color::splat(0.1), 0.8));
    let mut floor = Mesh::new("floor", floor_m);
    let (a, b, c, d) =
        (Vec3::new(-8.0, 0.0, -8.0), Vec3::new(-8.0, 0.0, 8.0), Vec3::new(8.0, 0.0, 8.0), Vec3::new(8.0, 0.0, -8.0));
    floor.positions = vec![a, b, c, d];
    floor.indices = vec![[0, 1, 2], [0, 2, 3]];
    let cube = TestMesh::cube();
    let mut bx = Mesh::new("box", box_m);
    bx.positions = cube.positions.iter().map(|&p| Vec3::from(p) * 1.5 + Vec3::new(-2.0, 1.5, 0.0)).collect();
    bx.indices = cube.indices.clone();
    let t = Affine3A::from_translation(offset);
    for mut m in [floor, bx] {
        m.transform = t;
        scene.meshes.push(m);
    }
    scene.spheres.push(Sphere::new(Vec3::new(3.0, 2.0, 1.0) + offset, 2.0, mirror));
    scene.lights.push(Light::point(Vec3::new(4.0, 12.0, 6.0) + offset, Color::splat(150.0)));
    let cam = Camera::look_at(Vec3::new(0.0, 7.0, 14.0) + offset, Vec3::new(0.0, 1.0, 0.0) + offset, Vec3::Y, 50.0);
    scene.cameras.extend(cam);
    scene.background = Color::new(0.1, 0.1, 0.15);
    scene
}

/// Per pixel centre: primary hit (primitive) and, for each light, whether the hit is lit.
fn probe(
    scene: &PreparedScene,
    cam: &Camera,
    (w, h): (u32, u32),
    row: &mut StressRow,
) -> Vec<Option<(u32, Vec<bool>)>> {
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let ray = cam.generate_ray(x, y, 0.5, 0.5, w, h);
            row.rays += 1;
            let Some(is) = scene.intersect(&ray) else {
                out.push(None);
                continue;
            };
            if is.t.is_nan() || is.position.is_nan() {
                row.nan += 1;
            }
            let lit = scene
                .scene
                .lights
                .iter()
                .map(|l| match l.illuminate(is.position) {
                    Some(s) if is.geometric_normal.dot(s.wi) > 0.0 => {
                        row.rays += 1;
                        let sr = is.shadow_ray_towards(&s);
                        match scene.closest_hit(&sr) {
                            Some(hh) => {
                                row.self_hits += (hh.prim == is.prim) as u64;
                                false
                            }
                            None => true,
                        }
                    }
                    _ => false,
                })
                .collect();
            out.push(Some((is.prim, lit)));
        }
    }
    out
}

fn far_cells<I: TriangleIntersector>(accel: AccelKind, cfg: &StressConfig) -> Vec<StressRow> {
    let config = AccelConfig { kind: accel, intersector: I::KIND, ..Default::default() };
    let settings =
        RenderSettings { width: cfg.image.0, height: cfg.image.1, samples: 1, jitter: false, ..Default::default() };
    let render = |offset: f32, row: &mut StressRow| {
        let scene = far_scene(Vec3::splat(offset)).prepare(&config).expect("the far scene is valid");
        let cam = scene.scene.cameras[0];
        let probes = probe(&scene, &cam, cfg.image, row);
        let (film, _) = WhittedTracer::new(&scene, cam, settings).compute_image(None);
        (probes, film)
    };
    let mut base_row = StressRow::default();
    let (base, base_film) = render(0.0, &mut base_row);
    let mut rows = Vec::new();
    for offset in [0.0f32, 1e3, 1e5, 1e6] {
        let start = Instant::now();
        let mut row = StressRow { test: format!("far {offset:.0e}"), ..Default::default() };
        let (probes, film) = render(offset, &mut row);
        for (b, p) in base.iter().zip(&probes) {
            match (b, p) {
                (Some(_), None) => row.leaks += 1,
                (None, Some(_)) => row.false_hits += 1,
                (Some((bp, bl)), Some((pp, pl))) if bp == pp => {
                    row.acne += bl.iter().zip(pl).filter(|(b, p)| **b && !**p).count() as u64;
                }
                _ => {}
            }
        }
        row.nan += film.non_finite_count() as u64;
        let rmse = metrics::rmse(&film, &base_film).unwrap_or(f64::NAN);
        row.note = format!("image RMSE vs offset 0: {rmse:.2e}");
        row.seconds = start.elapsed().as_secs_f64();
        rows.push(row);
    }
    rows
}

/// pbrt-v4 `Triangle.Reintersect`'s triangle: each coordinate ±10^u with u uniform in [−8, 8].
fn random_triangle(rng: &mut Rng) -> [Vec3A; 3] {
    let mut c = || {
        let v = 10f64.powf(-8.0 + 16.0 * rng.f64()) as f32;
        if rng.below(2) == 0 {
            -v
        } else {
            v
        }
    };
    [Vec3A::new(c(), c(), c()), Vec3A::new(c(), c(), c()), Vec3A::new(c(), c(), c())]
}

/// Which offset the self-intersection test uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Offset {
    /// `p + ε·n`, ε in scene units ([`offset_ray_origin_fixed`]).
    Fixed(f32),
    /// Wächter & Binder 2019 ([`offset_ray_origin`], the renderer's default).
    Robust,
}

/// Self-intersection: hit random triangles (coordinates log-uniform over 10^±8), rebuild the
/// hit point from the barycentrics, spawn `cfg.reintersect_rays` rays in random directions
/// (half unbounded, half shadow-like towards a point at the triangle's size), and count those
/// that hit the triangle again. Also counts origins moved by more than 1 % of the triangle's size.
fn reintersect_cell<I: TriangleIntersector>(offset: Offset, cfg: &StressConfig) -> StressRow {
    let start = Instant::now();
    let mut rng = Rng::new(0x5E1F);
    let mut row = StressRow {
        test: match offset {
            Offset::Fixed(e) => format!("reintersect fixed {e:e}"),
            Offset::Robust => "reintersect robust".into(),
        },
        accel: "-".into(),
        ..Default::default()
    };
    let mut made = 0;
    while made < cfg.reintersect_triangles {
        let v = random_triangle(&mut rng);
        if triangle_defect(&v).is_some() {
            continue;
        }
        made += 1;
        let tri = I::prepare_triangle(&v);
        let extent = (v[1] - v[0]).length().max((v[2] - v[0]).length()).max((v[2] - v[1]).length());
        let ng = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        if !ng.is_finite() {
            continue;
        }
        for _ in 0..cfg.reintersect_rays {
            // A primary ray at a random interior point, from the triangle's size away.
            let (mut b1, mut b2) = (rng.f32(), rng.f32());
            if b1 + b2 > 1.0 {
                (b1, b2) = (1.0 - b1, 1.0 - b2);
            }
            let target = v[0] * (1.0 - b1 - b2) + v[1] * b1 + v[2] * b2;
            let o = target + rng.direction() * extent;
            let d = (target - o).normalize();
            let primary = Ray::new(o, d);
            row.rays += 1;
            let Some((_, u, w)) = I::intersect(&tri, &primary, &I::prepare_ray(&primary), f32::INFINITY) else {
                row.leaks += 1;
                continue;
            };
            if u.is_nan() || w.is_nan() {
                row.nan += 1;
                continue;
            }
            // The hit point from barycentrics, as `PreparedScene::intersection` computes it.
            let p = v[0] * (1.0 - u - w) + v[1] * u + v[2] * w;
            let dir = rng.direction();
            let n = if dir.dot(ng) >= 0.0 { ng } else { -ng };
            let origin = match offset {
                Offset::Fixed(e) => offset_ray_origin_fixed(p, n, e),
                Offset::Robust => offset_ray_origin(p, n),
            };
            row.far_offsets += ((origin - p).length() > 0.01 * extent) as u64;
            let t_max = if rng.below(2) == 0 { f32::INFINITY } else { extent * (1.0 - SHADOW_EPSILON) };
            let spawned = Ray::with_range(origin, dir, 0.0, t_max);
            row.rays += 1;
            if I::intersect(&tri, &spawned, &I::prepare_ray(&spawned), t_max).is_some() {
                row.self_hits += 1;
            }
        }
    }
    row.note = "leaks: primary rays at interior points that missed".into();
    row.seconds = start.elapsed().as_secs_f64();
    row
}

/// Bad input through the accelerator: grazing and parallel rays, tiny and huge triangles,
/// degenerate triangles and NaN/Inf in rays and vertices. Returns rows `grazing`, `parallel`,
/// `tiny 1e-6`, `huge 1e6`, `degenerate`, `nan/inf`.
fn edge_case_cells<I: TriangleIntersector>(accel_kind: AccelKind, cfg: &StressConfig) -> Vec<StressRow> {
    let build = |tris: Vec<[Vec3A; 3]>, spheres: Vec<Sphere>| {
        Accelerator::build(
            &Geometry { triangles: tris.into(), spheres, filter: None },
            &AccelConfig { kind: accel_kind, intersector: I::KIND, ..Default::default() },
        )
    };
    let mut rng = Rng::new(0xED6E);
    let n = (cfg.rays / 20).max(1000);
    let mut rows = Vec::new();
    let check = |row: &mut StressRow, accel: &Accelerator, r: &Ray, must_hit: bool| {
        row.rays += 1;
        match accel.closest_hit(r) {
            Some(h) if hit_is_nan(&h) => row.nan += 1,
            Some(_) if !must_hit => row.false_hits += 1,
            None if must_hit => row.leaks += 1,
            _ => {}
        }
        let _ = accel.occluded(r);
    };
    let unit = vec![[Vec3A::new(-1.0, -1.0, 0.0), Vec3A::new(1.0, -1.0, 0.0), Vec3A::new(0.0, 1.0, 0.0)]];

    // Grazing: rays at angles 1e-2 .. 1e-6 rad to the plane z = 0 aimed at interior points must
    // hit; aimed at points 1 % outside the edges they must miss.
    let start = Instant::now();
    let accel = build(unit.clone(), vec![]);
    let mut row = StressRow { test: "grazing".into(), ..Default::default() };
    for _ in 0..n {
        let angle = 10f32.powf(-2.0 - 4.0 * rng.f32());
        let phi = std::f32::consts::TAU * rng.f32();
        let d = Vec3A::new(angle.cos() * phi.cos(), angle.cos() * phi.sin(), -angle.sin());
        let (x, y) = (0.6 * (rng.f32() - 0.5), -0.5 + 0.8 * rng.f32() * 0.5);
        let target = Vec3A::new(x, y, 0.0);
        check(&mut row, &accel, &Ray::new(target - d * 10.0, d), true);
        let outside = Vec3A::new(0.0, 1.01 + rng.f32(), 0.0);
        check(&mut row, &accel, &Ray::new(outside - d * 10.0, d), false);
    }
    row.seconds = start.elapsed().as_secs_f64();
    rows.push(row);

    // Parallel: rays in the plane of the triangle and 1e-3 above it must miss.
    let start = Instant::now();
    let mut row = StressRow { test: "parallel".into(), ..Default::default() };
    for _ in 0..n {
        let phi = std::f32::consts::TAU * rng.f32();
        let d = Vec3A::new(phi.cos(), phi.sin(), 0.0);
        let through = Vec3A::new(0.4 * (rng.f32() - 0.5), -0.5 + 0.5 * rng.f32(), 0.0);
        check(&mut row, &accel, &Ray::new(through - d * 5.0, d), false);
        check(&mut row, &accel, &Ray::new(through - d * 5.0 + Vec3A::Z * 1e-3, d), false);
    }
    row.seconds = start.elapsed().as_secs_f64();
    rows.push(row);

    // Tiny and huge: the unit triangle scaled by 1e-6 (at the origin and at (1, 1, 1), where
    // 1e-6 is ~8 units in the last place) and by 1e6; rays at interior points must hit, rays at
    // points 10 % outside must miss.
    for (name, scale, at) in
        [("tiny 1e-6", 1e-6f32, Vec3A::ZERO), ("tiny 1e-6 at 1", 1e-6, Vec3A::ONE), ("huge 1e6", 1e6, Vec3A::ZERO)]
    {
        let start = Instant::now();
        let tri = [unit[0].map(|p| at + p * scale)];
        let accel = build(tri.to_vec(), vec![]);
        let mut row = StressRow { test: name.into(), ..Default::default() };
        for _ in 0..n {
            // Uniform on the triangle, then shrunk by 10 % towards the centroid: strictly inside.
            let (mut b1, mut b2) = (rng.f32(), rng.f32());
            if b1 + b2 > 1.0 {
                (b1, b2) = (1.0 - b1, 1.0 - b2);
            }
            let (b1, b2) = (1.0 / 3.0 + 0.9 * (b1 - 1.0 / 3.0), 1.0 / 3.0 + 0.9 * (b2 - 1.0 / 3.0));
            let [a, b, c] = tri[0];
            let inside = a * (1.0 - b1 - b2) + b * b1 + c * b2;
            let d = (Vec3A::new(0.3 * (rng.f32() - 0.5), 0.3 * (rng.f32() - 0.5), -1.0)).normalize();
            check(&mut row, &accel, &Ray::new(inside - d * (10.0 * scale), d), true);
            let outside = at + Vec3A::new(0.0, 1.1 + rng.f32(), 0.0) * scale;
            check(&mut row, &accel, &Ray::new(outside - d * (10.0 * scale), d), false);
        }
        row.seconds = start.elapsed().as_secs_f64();
        rows.push(row);
    }

    // Degenerate: zero-area (collinear, repeated-vertex, all-equal) triangles, through the
    // accelerator and straight through the intersector: never hit, never NaN.
    let start = Instant::now();
    let degenerate = vec![
        [Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0],
        [Vec3A::ZERO, Vec3A::ZERO, Vec3A::Y],
        [Vec3A::ONE, Vec3A::ONE, Vec3A::ONE],
        [Vec3A::new(0.0, 0.0, 0.0), Vec3A::new(1e-30, 0.0, 0.0), Vec3A::new(0.0, 1e-30, 0.0)],
    ];
    let accel = build(degenerate.clone(), vec![]);
    // Straight through the intersector only the exactly degenerate ones: the 1e-30 sliver has
    // a real (if tiny) area that an exact test may rightly see; the accelerator leaves it out
    // because its f32 area is zero.
    let direct = prepare::<I>(&degenerate[..3]);
    let mut row = StressRow { test: "degenerate".into(), ..Default::default() };
    let mut direct_row =
        StressRow { test: "degenerate direct".into(), note: "the intersector alone".into(), ..Default::default() };
    for _ in 0..n {
        let target = Vec3A::new(2.0 * rng.f32(), 0.0, 0.0) + Vec3A::ONE * (rng.below(3) as f32 * 0.5 * rng.f32());
        let o = target + rng.direction() * 3.0;
        let r = Ray::new(o, (target - o).normalize());
        check(&mut row, &accel, &r, false);
        let rd = I::prepare_ray(&r);
        for (k, t) in direct.iter().enumerate() {
            direct_row.rays += 1;
            match I::intersect(t, &r, &rd, f32::INFINITY) {
                Some((t, u, v)) if t.is_nan() || u.is_nan() || v.is_nan() => direct_row.nan += 1,
                Some(h) => {
                    direct_row.false_hits += 1;
                    direct_row.record(|| format!("{r} hit degenerate triangle {:?} at {h:?}", degenerate[k]));
                }
                None => {}
            }
        }
    }
    row.seconds = start.elapsed().as_secs_f64();
    direct_row.seconds = row.seconds;
    rows.push(row);
    rows.push(direct_row);

    // NaN/Inf: rays with NaN or infinite origins, directions or ranges, zero directions, against a
    // scene whose vertex data also holds NaN and Inf; and a render of such a scene.
    let start = Instant::now();
    let mut tris = unit.clone();
    tris.push([Vec3A::new(f32::NAN, 0.0, 0.0), Vec3A::X, Vec3A::Y]);
    tris.push([Vec3A::splat(f32::INFINITY), Vec3A::X, Vec3A::Y]);
    tris.push([Vec3A::new(0.0, f32::NEG_INFINITY, 0.0), Vec3A::ZERO, Vec3A::Z]);
    let accel = build(tris, vec![Sphere::new(Vec3A::new(0.0, 0.0, -3.0), 1.0, 0)]);
    let mut row = StressRow { test: "nan/inf".into(), ..Default::default() };
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
    for i in 0..n {
        let mut o = Vec3A::new(0.1, 0.1, 2.0);
        let mut d = -Vec3A::Z;
        let (mut t_min, mut t_max) = (0.0, f32::INFINITY);
        let b = bad[i as usize % 3];
        match (i / 3) % 6 {
            0 => o[rng.below(3)] = b,
            1 => d[rng.below(3)] = b,
            2 => d = Vec3A::ZERO,
            3 => t_max = f32::NAN,
            4 => t_min = f32::NAN,
            _ => {
                o = Vec3A::splat(b);
                d = Vec3A::splat(b);
            }
        }
        // None of these rays can hit anything: a NaN or infinite origin or direction, or a NaN
        // end of the range, makes it untraceable, and a zero direction is parallel to every
        // triangle and has no sphere root (the intersectors' contract: a miss, never NaN).
        // Every answer but "no hit" is counted, NaN parts of a hit besides.
        let r = Ray::with_range(o, d, t_min, t_max);
        row.rays += 1;
        if let Some(h) = accel.closest_hit(&r) {
            row.false_hits += 1;
            row.nan += hit_is_nan(&h) as u64;
            row.record(|| format!("closest_hit of {r} reported {h}"));
        }
        if accel.occluded(&r) {
            row.false_hits += 1;
            row.record(|| format!("occluded({r}) reported a blocker"));
        }
    }
    // A render of a scene holding NaN/Inf vertices, zero-area triangles, a tiny and a huge one.
    let mut scene = far_scene(Vec3::ZERO);
    let mut junk = Mesh::new("junk", 0);
    junk.positions = vec![
        Vec3::new(f32::NAN, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::splat(f32::INFINITY),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0 + 1e-6, 1.0),
        Vec3::new(1e-6, 1.0, 1.0),
        Vec3::new(-1e6, -1.0, -1e6),
        Vec3::new(1e6, -1.0, -1e6),
        Vec3::new(0.0, -1.0, 1e6),
    ];
    junk.normals = vec![Vec3::new(f32::NAN, 0.0, 0.0); junk.positions.len()];
    junk.indices = vec![[0, 1, 2], [3, 1, 2], [4, 5, 1], [4, 6, 7], [4, 4, 4], [8, 10, 9]];
    scene.meshes.push(junk);
    let settings = RenderSettings { width: cfg.image.0 / 2, height: cfg.image.1 / 2, samples: 2, ..Default::default() };
    match scene.prepare(&AccelConfig { kind: accel_kind, intersector: I::KIND, ..Default::default() }) {
        Ok(prepared) => {
            let (film, rays) = WhittedTracer::new(&prepared, prepared.scene.cameras[0], settings).compute_image(None);
            row.rays += rays.total();
            row.nan += film.non_finite_count() as u64;
            row.note = "rays with NaN/Inf parts; render with NaN/Inf vertices and normals".into();
        }
        Err(e) => {
            row.note = format!("scene refused: {e}");
            row.refused = Some(e.to_string());
        }
    }
    row.seconds = start.elapsed().as_secs_f64();
    rows.push(row);
    rows
}

/// Runs the whole suite. `progress` is called with each finished row.
pub fn run(cfg: &StressConfig, mut progress: impl FnMut(&StressRow)) -> Vec<StressRow> {
    let mut meshes = vec![TestMesh::perturbed_sphere(&mut Rng::new(7), 32, 64, 0.05), TestMesh::cube()];
    if let Some(path) = &cfg.model {
        match crate::load::load_scene(path, &Default::default()) {
            Ok(scene) => {
                let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or("model");
                meshes.push(mesh_of_scene(name, &scene));
            }
            Err(e) => diag!("note: stress: {e}; the real-model test is left out"),
        }
    }
    let mut rows = Vec::new();
    let mut push = |mut row: StressRow, i: IntersectorKind, a: Option<AccelKind>| {
        row.intersector = i.name().to_string();
        if let Some(a) = a {
            row.accel = a.name().to_string();
        }
        progress(&row);
        rows.push(row);
    };
    for &i in &cfg.intersectors {
        for &a in &cfg.accels {
            for m in &meshes {
                push(crate::with_intersector!(i, I => watertight_cell::<I>(m, a, cfg)), i, Some(a));
            }
            for r in crate::with_intersector!(i, I => far_cells::<I>(a, cfg)) {
                push(r, i, Some(a));
            }
            for r in crate::with_intersector!(i, I => edge_case_cells::<I>(a, cfg)) {
                push(r, i, Some(a));
            }
        }
        for offset in [Offset::Fixed(1e-4), Offset::Robust] {
            push(crate::with_intersector!(i, I => reintersect_cell::<I>(offset, cfg)), i, None);
        }
    }
    rows
}

/// The table `prtracer stress` prints (Markdown).
pub fn table(rows: &[StressRow]) -> String {
    let mut s = String::from(
        "| test | intersector | accel | rays | leaks | false hits | double hits | self hits | acne | NaN | offsets > 1% | s | note |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {} |\n",
            r.test,
            r.intersector,
            r.accel,
            r.rays,
            r.leaks,
            r.false_hits,
            r.double_hits,
            r.self_hits,
            r.acne,
            r.nan,
            r.far_offsets,
            r.seconds,
            r.note
        ));
    }
    s
}
