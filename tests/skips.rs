//! The tracer skips work a scene does not need, and its ray counters show it. Every expected
//! count below is derived from the scene's geometry (an orthographic camera looking straight
//! down at a floor, so every one of the W·H pixel-centre rays hits it), not by running the code.

use glam::Vec3;
use prtracer::{
    AccelConfig, Camera, Color, Light, Material, Mesh, RayCounts, RenderSettings, Scene, Texture, WhittedTracer,
};

const W: u32 = 8;
const H: u32 = 6;
const PIXELS: u64 = (W * H) as u64;

/// A horizontal square at height `y`, ±20 in x and z, normal +Y.
fn quad(y: f32, material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = vec![
        Vec3::new(-20.0, y, -20.0),
        Vec3::new(-20.0, y, 20.0),
        Vec3::new(20.0, y, 20.0),
        Vec3::new(20.0, y, -20.0),
    ];
    m.uvs = vec![glam::Vec2::ZERO, glam::Vec2::Y, glam::Vec2::ONE, glam::Vec2::X];
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    m
}

/// A floor at y = 0 of `floor`, seen from y = 5 by an orthographic camera looking down over a
/// ±1 window: every camera ray hits the floor head-on.
fn floor_scene(floor: Material) -> Scene {
    let mut s = Scene::new("test");
    let m = s.add_material(floor);
    s.meshes.push(quad(0.0, m));
    s.cameras.push(Camera::orthographic(Vec3::new(0.0, 5.0, 0.0), Vec3::ZERO, -Vec3::Z, 1.0, 1.0).unwrap());
    s
}

fn render(scene: Scene, max_depth: u32, min_throughput: f32) -> RayCounts {
    let prepared = scene.prepare(&AccelConfig::default()).unwrap();
    let settings = RenderSettings {
        width: W,
        height: H,
        samples: 1,
        jitter: false,
        max_depth,
        min_throughput,
        ..Default::default()
    };
    let (film, rays) = WhittedTracer::new(&prepared, prepared.scene.cameras[0], settings).compute_image(None);
    assert_eq!(film.non_finite_count(), 0);
    rays
}

fn counts(camera: u64) -> RayCounts {
    RayCounts { camera, ..Default::default() }
}

#[test]
fn diffuse_floor_lit_from_above_traces_one_shadow_ray_per_hit_and_nothing_else() {
    let mut s = floor_scene(Material::diffuse("d", Color::splat(0.5)));
    s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
    let f = s.features();
    assert!(f.lights && !f.reflection && !f.refraction && !f.textures);
    assert_eq!(render(s, 5, 1e-3), RayCounts { shadow: PIXELS, ..counts(PIXELS) });
}

#[test]
fn no_lights_no_shadow_rays() {
    let s = floor_scene(Material::diffuse("d", Color::splat(0.5)));
    assert!(!s.features().lights);
    assert_eq!(render(s, 5, 1e-3), counts(PIXELS));
}

#[test]
fn light_below_the_surface_skips_every_shadow_ray() {
    let mut s = floor_scene(Material::diffuse("d", Color::splat(0.5)));
    s.lights.push(Light::point(Vec3::new(0.0, -10.0, 0.0), Color::splat(100.0)));
    assert_eq!(render(s, 5, 1e-3), RayCounts { shadow_skipped: PIXELS, ..counts(PIXELS) });
}

#[test]
fn blocked_light_every_shadow_ray_finds_the_blocker() {
    let mut s = floor_scene(Material::diffuse("d", Color::splat(0.5)));
    // A blocker at y = 7, above the camera (whose rays go down from y = 5), below the light.
    let m = s.add_material(Material::diffuse("blocker", Color::splat(0.5)));
    s.meshes.push(quad(7.0, m));
    s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
    assert_eq!(render(s, 5, 1e-3), RayCounts { shadow: PIXELS, shadow_occluded: PIXELS, ..counts(PIXELS) });
}

#[test]
fn perfect_mirror_reflects_once_and_needs_no_shadow_rays() {
    // Diffuse weight (1 − r) = 0: no direct light, so no shadow rays even with a light. The
    // reflected ray goes straight up and leaves the scene.
    let mut s = floor_scene(Material::mirror("m", Color::splat(0.5), 1.0));
    s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
    let f = s.features();
    assert!(f.reflection && !f.refraction);
    assert_eq!(render(s, 5, 1e-3), RayCounts { reflection: PIXELS, ..counts(PIXELS) });
}

/// Two parallel mirrors, at y = 0 and y = 7, of reflectivity `r`: a camera ray (down from y = 5)
/// bounces straight up and down between them.
fn mirror_pair(r: f32) -> Scene {
    let mut s = floor_scene(Material::mirror("m", Color::BLACK, r));
    s.meshes.push(quad(7.0, 0));
    s
}

#[test]
fn recursion_stops_at_the_maximum_depth() {
    // Depths 0, 1, 2 each spawn a reflection; the hit at depth 3 = max_depth is cut.
    assert_eq!(
        render(mirror_pair(1.0), 3, 1e-3),
        RayCounts { reflection: 3 * PIXELS, cut_depth: PIXELS, ..counts(PIXELS) }
    );
}

#[test]
fn recursion_stops_when_the_throughput_falls_below_the_threshold() {
    // r = 0.5, min_throughput 0.1: the reflection weights are 0.5, 0.25, 0.125 (traced) and
    // 0.0625 (< 0.1: cut), well before max_depth 20.
    assert_eq!(
        render(mirror_pair(0.5), 20, 0.1),
        RayCounts { reflection: 3 * PIXELS, cut_throughput: PIXELS, ..counts(PIXELS) }
    );
}

#[test]
fn glass_refracts_and_reflects_once_each() {
    // A single glass surface at normal incidence: the refracted ray goes straight down and the
    // Fresnel reflection (F = 0.04) straight up; both leave the scene. Glass has no diffuse part.
    let mut s = floor_scene(Material::glass("g", 1.5));
    s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
    let f = s.features();
    assert!(f.refraction);
    assert_eq!(render(s, 5, 1e-3), RayCounts { reflection: PIXELS, refraction: PIXELS, ..counts(PIXELS) });
    // Fresnel reflection weight 0.04 falls below a 0.05 threshold: cut, the refraction is kept.
    let mut s = floor_scene(Material::glass("g", 1.5));
    s.lights.clear();
    assert_eq!(render(s, 5, 0.05), RayCounts { refraction: PIXELS, cut_throughput: PIXELS, ..counts(PIXELS) });
}

#[test]
fn textures_are_looked_up_only_for_textured_materials() {
    let tex = Texture::new("t", 2, 2, vec![Color::WHITE, Color::BLACK, Color::BLACK, Color::WHITE]).unwrap();
    let textured = Material::diffuse("t", Color::WHITE).with_texture(std::sync::Arc::new(tex));
    let mut s = floor_scene(textured);
    s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
    assert!(s.features().textures);
    assert_eq!(render(s, 5, 1e-3), RayCounts { shadow: PIXELS, texture_lookups: PIXELS, ..counts(PIXELS) });
    // The untextured floor of the first test did no lookups (its expected counts have 0).
}
