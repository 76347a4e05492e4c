//! Shading tests with expected values from the formulas on paper: Lambert under a point light,
//! hard shadows, supersampled edges, determinism across thread counts, and one pixel of the
//! built-in scene recomputed independently.

use glam::{Vec3, Vec3A};
use prtracer::{
    builtin_scene, AccelConfig, Camera, Color, DirectionalLight, Light, Material, Mesh, PreparedScene, RenderSettings,
    Scene, Sphere, WhittedTracer,
};

/// A square of side `2·half` in the plane z = `z`, facing +z.
fn quad(x0: f32, x1: f32, y0: f32, y1: f32, z: f32, material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = vec![Vec3::new(x0, y0, z), Vec3::new(x1, y0, z), Vec3::new(x1, y1, z), Vec3::new(x0, y1, z)];
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    m
}

fn settings(w: u32, h: u32, samples: u32, jitter: bool) -> RenderSettings {
    RenderSettings { width: w, height: h, samples, jitter, ..Default::default() }
}

fn prepare(scene: Scene) -> PreparedScene {
    scene.prepare(&AccelConfig::default()).expect("valid scene")
}

#[test]
fn lambert_plane_lit_head_on() {
    // Camera and a point light at the origin, a plane at distance d: the centre pixel sees
    // L = albedo/π · I/d² (cosθ = 1).
    let (albedo, intensity, d) = (0.6f32, 50.0f32, 4.0f32);
    let mut scene = Scene::new("lambert");
    let m = scene.add_material(Material::diffuse("grey", Color::splat(albedo)));
    scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, -d, m));
    scene.lights.push(Light::point(Vec3::ZERO, Color::splat(intensity)));
    let scene = prepare(scene);
    let cam = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 30.0).unwrap();
    let (film, rays) = WhittedTracer::new(&scene, cam, settings(3, 3, 1, false)).compute_image(None);
    let expected = albedo / std::f32::consts::PI * intensity / (d * d);
    let got = film.get(1, 1);
    assert!((got.r - expected).abs() < 1e-5 * expected, "{got} vs {expected}");
    assert_eq!(got.r, got.g);
    assert_eq!(rays.camera, 9);
    assert_eq!(rays.shadow, 9, "one shadow ray per lit hit");
    assert_eq!(rays.reflection + rays.refraction, 0, "nothing reflects or refracts");
}

#[test]
fn a_point_behind_an_occluder_is_black() {
    // Light at (0, 0, 0) shining on a plane at z = −4; a sphere at (0, 0, −2) radius 0.5 shadows
    // the plane around (0, 0, −4). The camera looks from the side so it sees the shadowed point.
    let mut scene = Scene::new("shadow");
    let m = scene.add_material(Material::diffuse("grey", Color::splat(0.8)));
    scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, -4.0, m));
    scene.spheres.push(Sphere::new(Vec3A::new(0.0, 0.0, -2.0), 0.5, m));
    scene.lights.push(Light::point(Vec3::ZERO, Color::splat(50.0)));
    let scene = prepare(scene);
    let eye = Vec3::new(3.0, 0.0, 0.0);
    let cam = Camera::look_at(eye, Vec3::new(0.0, 0.0, -4.0), Vec3::Y, 20.0).unwrap();
    let (film, _) = WhittedTracer::new(&scene, cam, settings(5, 5, 1, false)).compute_image(None);
    assert_eq!(film.get(2, 2), Color::BLACK, "the centre pixel looks at (0,0,−4), in the sphere's shadow");
    // Looking at (3, 0, −4) instead: the light reaches it.
    let cam = Camera::look_at(Vec3::new(3.0, 0.0, 0.0), Vec3::new(3.0, 0.0, -4.0), Vec3::Y, 20.0).unwrap();
    let (film, _) = WhittedTracer::new(&scene, cam, settings(5, 5, 1, false)).compute_image(None);
    assert!(film.get(2, 2).r > 0.0);
}

#[test]
fn supersampled_edge_pixels_become_fractional() {
    // A plane covering x ≥ 0 at z = −1 under a directional light along −z: every hit has the same
    // radiance L = albedo/π · E. In a 3×3 image with a 90° field of view the plane's edge x = 0
    // splits the middle column in half, so with 4×4 strata at their centres exactly 8 of the 16
    // samples hit: the edge pixel is L/2.
    let (albedo, e) = (0.5f32, 2.0f32);
    let mut scene = Scene::new("edge");
    let m = scene.add_material(Material::diffuse("grey", Color::splat(albedo)));
    scene.meshes.push(quad(0.0, 10.0, -10.0, 10.0, -1.0, m));
    scene.lights.push(Light::Directional(DirectionalLight { direction: -Vec3A::Z, irradiance: Color::splat(e) }));
    let scene = prepare(scene);
    let cam = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 90.0).unwrap();
    let (film, _) = WhittedTracer::new(&scene, cam, settings(3, 3, 4, false)).compute_image(None);
    let full = albedo / std::f32::consts::PI * e;
    assert_eq!(film.get(0, 1), Color::BLACK);
    assert!((film.get(2, 1).r - full).abs() < 1e-6);
    assert!((film.get(1, 1).r - full / 2.0).abs() < 1e-6, "edge pixel {}", film.get(1, 1));
    // With one sample at the centre the edge pixel is all or nothing.
    let (film, _) = WhittedTracer::new(&scene, cam, settings(3, 3, 1, false)).compute_image(None);
    let c = film.get(1, 1).r;
    assert!(c == 0.0 || (c - full).abs() < 1e-6);
}

#[test]
fn image_does_not_depend_on_the_thread_count() {
    let scene = prepare(builtin_scene());
    let cam = scene.scene.cameras[0];
    let render = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| WhittedTracer::new(&scene, cam, settings(40, 30, 2, true)).compute_image(None))
    };
    let (one, rays_one) = render(1);
    for threads in [2, 3] {
        let (many, rays) = render(threads);
        assert!(one.pixels == many.pixels, "{threads} threads changed the image");
        assert_eq!(rays_one, rays);
    }
    assert_eq!(one.non_finite_count(), 0);
}

/// Independent recomputation of one built-in-scene pixel that sees the floor: ray–plane
/// intersection, the checkerboard colour and both lights' I/r²·albedo/π·cosθ with visibility
/// tested against the five spheres, all in f64 here — none of it through the renderer.
#[test]
fn builtin_floor_pixel_matches_an_independent_computation() {
    let scene_desc = builtin_scene();
    let cam = scene_desc.cameras[0];
    let (w, h) = (64u32, 64u32);
    let scene = prepare(scene_desc.clone());
    let (film, _) = WhittedTracer::new(&scene, cam, settings(w, h, 1, false)).compute_image(None);
    let mut checked = 0;
    for (px, py) in [(32u32, 60u32), (10, 40), (50, 45), (30, 50)] {
        let ray = cam.generate_ray(px, py, 0.5, 0.5, w, h);
        let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
        // Floor: y = 0, |x|, |z| ≤ 16, tiles of side 2; tile (i, j) is light when i + j is even.
        let t = -o.y / d.y;
        let p = o + d * t;
        let blocks = |o: glam::DVec3, d: glam::DVec3, t_max: f64| {
            scene_desc.spheres.iter().any(|s| {
                let f = o - s.center.as_dvec3();
                let b = f.dot(d);
                let c = f.dot(f) - (s.radius as f64).powi(2);
                let disc = b * b - c;
                disc >= 0.0 && {
                    let t0 = -b - disc.sqrt();
                    let t1 = -b + disc.sqrt();
                    (t0 > 1e-6 && t0 < t_max) || (t1 > 1e-6 && t1 < t_max)
                }
            })
        };
        if t.is_nan() || t <= 0.0 || p.x.abs() >= 16.0 || p.z.abs() >= 16.0 || blocks(o, d, t) {
            continue; // this pixel does not see the floor directly
        }
        let (i, j) = (((p.x + 16.0) / 2.0).floor() as i32, ((p.z + 16.0) / 2.0).floor() as i32);
        let albedo = if (i + j) % 2 == 0 { [0.75, 0.75, 0.72] } else { [0.18, 0.18, 0.2] };
        let mut l = [0.0f64; 3];
        for light in &scene_desc.lights {
            let Light::Point(pl) = light else { unreachable!("the built-in scene has point lights") };
            let to = pl.position.as_dvec3() - p;
            let dist = to.length();
            let wi = to / dist;
            if blocks(p, wi, dist) {
                continue;
            }
            let e = [pl.intensity.r as f64, pl.intensity.g as f64, pl.intensity.b as f64];
            for k in 0..3 {
                l[k] += e[k] / (dist * dist) * albedo[k] / std::f64::consts::PI * wi.y;
            }
        }
        let got = film.get(px, py);
        for (k, g) in [got.r, got.g, got.b].into_iter().enumerate() {
            assert!((g as f64 - l[k]).abs() < 1e-4 * l[k].max(1e-3), "pixel ({px},{py}) channel {k}: {g} vs {}", l[k]);
        }
        checked += 1;
    }
    assert!(checked >= 3, "expected most probe pixels to see the floor, checked {checked}");
}

/// A regression guard for everything the analytic tests above do not pin down (reflection,
/// refraction, Blinn-Phong, anti-aliasing): the built-in scene at 48×48, 2×2 jittered samples,
/// against `assets/golden/builtin-48.pfm`. The golden image was checked by eye (it is the README
/// picture at a small size) and its floor pixels by `builtin_floor_pixel_matches_an_independent_computation`.
/// Regenerate with `PRTRACER_BLESS=1 cargo test --release --test render golden` after a deliberate
/// change to shading, and look at the new image before committing it.
#[test]
fn golden_builtin_image() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/golden/builtin-48.pfm");
    let scene = prepare(builtin_scene());
    let cam = scene.scene.cameras[0];
    let (film, _) = WhittedTracer::new(&scene, cam, settings(48, 48, 2, true)).compute_image(None);
    if std::env::var_os("PRTRACER_BLESS").is_some() {
        prtracer::output::write_film(&film, &path).unwrap();
        return;
    }
    let (w, h, c, golden) = prtracer::output::read_pfm(&path).expect("the golden image is in assets/golden");
    assert_eq!((w, h, c), (48, 48, 3));
    let got: Vec<f32> = film.pixels.iter().flat_map(|p| p.to_array()).collect();
    let max_diff = got.iter().zip(&golden).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    let rmse = (got.iter().zip(&golden).map(|(a, b)| (a - b).powi(2)).sum::<f32>() / got.len() as f32).sqrt();
    // Tolerances allow last-bit differences from libm or compiler changes, not a shading change.
    assert!(max_diff < 1e-3 && rmse < 1e-4, "differs from the golden image: max {max_diff}, rmse {rmse}");
}

/// The tiled path (`compute_image` → `trace_band`, camera rays traced together in tiles) gives
/// every pixel bitwise `trace_pixel`'s colour and the same ray counts, for sample counts whose
/// tiles are 8×8, 4×4, 3×2, 2×2 and 1×1 pixels and an image size that leaves partial tiles at the
/// right and bottom edges.
#[test]
fn tiled_image_equals_pixel_by_pixel() {
    let scene = prepare(builtin_scene());
    let cam = scene.scene.cameras[0];
    for samples in [1, 2, 3, 4, 9] {
        let (w, h) = (21, 13);
        let tracer = WhittedTracer::new(&scene, cam, settings(w, h, samples, true));
        let (film, counts) = tracer.compute_image(None);
        let mut want_counts = Default::default();
        for y in 0..h {
            for x in 0..w {
                let want = tracer.trace_pixel(x, y, &mut want_counts);
                let got = film.pixels[(y * w + x) as usize];
                assert!(got == want, "samples {samples}, pixel ({x}, {y}): {got:?} vs {want:?}");
            }
        }
        assert_eq!(counts, want_counts, "samples {samples}");
    }
}

/// The closed box [−5, 5]³ as 12 triangles (winding irrelevant: surfaces are shaded from the side
/// the ray arrives on).
fn closed_box(material: u32) -> Mesh {
    let mut m = Mesh::new("room", material);
    m.positions = (0..8)
        .map(|i| {
            let c = |bit: u32| if i & bit == 0 { -5.0 } else { 5.0 };
            Vec3::new(c(1), c(2), c(4))
        })
        .collect();
    // Faces as quads of corner indices (bit 0 = x, bit 1 = y, bit 2 = z).
    for [a, b, c, d] in [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]] {
        m.indices.push([a, b, c]);
        m.indices.push([a, c, d]);
    }
    m
}

#[test]
fn the_default_light_of_a_camera_inside_a_closed_room_lights_what_it_sees() {
    // A light placed a diagonal away from the eye (the rule for cameras outside the scene) would
    // sit outside the walls and leave the whole image black.
    let mut scene = Scene::new("room");
    let m = scene.add_material(Material::diffuse("wall", Color::splat(0.8)));
    scene.meshes.push(closed_box(m));
    let cam = Camera::look_at(Vec3::new(1.0, 0.5, 2.0), Vec3::new(-1.0, 0.0, -5.0), Vec3::Y, 60.0).unwrap();
    let light = scene.default_light_for(&cam).expect("a non-empty scene gets a light");
    scene.lights.push(light);
    let scene = prepare(scene);
    let (w, h) = (16, 12);
    let (film, _) = WhittedTracer::new(&scene, cam, settings(w, h, 1, false)).compute_image(None);
    for y in 0..h {
        for x in 0..w {
            let c = film.get(x, y);
            assert!(c.r > 1e-3 && c.r.is_finite(), "pixel ({x}, {y}) is {c}: the room is not lit");
        }
    }
}
