//! Alpha modes and single-sided surfaces through the whole renderer: scenes built in code, an
//! orthographic camera looking straight down, unlit or simply lit materials, so that every
//! expected radiance follows from the scene by hand.

use glam::{Vec2, Vec3};
use prtracer::material::AlphaMode;
use prtracer::texture::{Texels, Texture};
use prtracer::{
    AccelConfig, Camera, Color, Film, Light, Material, Mesh, RayCounts, RenderSettings, Scene, WhittedTracer,
};
use std::sync::Arc;

const W: u32 = 8;
const H: u32 = 6;
const PIXELS: u64 = (W * H) as u64;

/// A horizontal square at height `y` over `x0..x1` × `z0..z1`, winding normal +Y when `up`
/// (else −Y), uv = ((x − x0)/(x1 − x0), (z − z0)/(z1 − z0)).
fn quad(y: f32, [x0, x1, z0, z1]: [f32; 4], up: bool, material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = vec![Vec3::new(x0, y, z0), Vec3::new(x0, y, z1), Vec3::new(x1, y, z1), Vec3::new(x1, y, z0)];
    m.uvs = vec![Vec2::ZERO, Vec2::Y, Vec2::ONE, Vec2::X];
    // (z1 − z0)·Z × (x1 − x0)·X points along +Y: corners 0, 1, 2 wind counter-clockwise seen from above.
    m.indices = if up { vec![[0, 1, 2], [0, 2, 3]] } else { vec![[0, 2, 1], [0, 3, 2]] };
    m
}

/// The camera's view: ±1 high, stretched to the 8:6 aspect, ±4/3 wide.
const WINDOW: [f32; 4] = [-1.5, 1.5, -1.5, 1.5];

/// A scene seen from y = 5 by an orthographic camera looking down over a window ±1 high (±4/3
/// wide): pixel centres at x = ±1/6, ±1/2, ±5/6, ±7/6 and z = ±1/6, ±1/2, ±5/6.
fn scene() -> Scene {
    let mut s = Scene::new("alpha");
    s.cameras.push(Camera::orthographic(Vec3::new(0.0, 5.0, 0.0), Vec3::ZERO, -Vec3::Z, 1.0, 1.0).unwrap());
    s
}

fn unlit(name: &str, c: Color) -> Material {
    Material { unlit: true, ..Material::diffuse(name, c) }
}

fn render(scene: Scene) -> (Film, RayCounts, Camera) {
    let prepared = scene.prepare(&AccelConfig::default()).unwrap();
    let settings =
        RenderSettings { width: W, height: H, samples: 1, jitter: false, max_depth: 5, ..Default::default() };
    let camera = prepared.scene.cameras[0];
    let (film, rays) = WhittedTracer::new(&prepared, camera, settings).compute_image(None);
    (film, rays, camera)
}

fn close(a: Color, b: Color) -> bool {
    (a.r - b.r).abs() <= 1e-5 && (a.g - b.g).abs() <= 1e-5 && (a.b - b.b).abs() <= 1e-5
}

/// A masked quad whose left texel is transparent over an opaque red floor: where the pixel's
/// ray passes x < 0 the floor shows, elsewhere the quad's green. With a 2-texel repeating
/// texture (texel centres u = 1/4, 3/4) the bilinear alpha at the pixel centres (u = 1/2 + x/3)
/// is 0.28 or 0.39 left of x = 0 and 0.61 or 0.72 right of it: the cutoff 0.5 splits at x = 0.
#[test]
fn a_masked_texel_shows_what_lies_behind_it() {
    let mut s = scene();
    let alpha = Texture::from_texels("a", 2, 1, Texels::Linear8(vec![[255, 255, 255, 0], [255, 255, 255, 255]]));
    let top = Material {
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        ..unlit("top", Color::new(0.0, 1.0, 0.0)).with_texture(Arc::new(alpha.unwrap()))
    };
    let (t, f) = (s.add_material(top), s.add_material(unlit("floor", Color::new(1.0, 0.0, 0.0))));
    s.meshes.push(quad(1.0, WINDOW, true, t));
    s.meshes.push(quad(0.0, [-20.0, 20.0, -20.0, 20.0], true, f));
    assert!(s.features().masked && !s.features().blend);
    let (film, rays, cam) = render(s);
    for y in 0..H {
        for x in 0..W {
            let r = cam.generate_ray(x, y, 0.5, 0.5, W, H);
            let want = if r.origin.x < 0.0 { Color::new(1.0, 0.0, 0.0) } else { Color::new(0.0, 1.0, 0.0) };
            let got = film.pixels[(y * W + x) as usize];
            assert!(close(got, want), "pixel ({x}, {y}) at x = {}: {got}, want {want}", r.origin.x);
        }
    }
    // A cut-out texel is a miss inside the accelerator: no extra rays.
    assert_eq!(rays.camera, PIXELS);
    assert_eq!(rays.blend_continued, 0);
}

/// A single-sided quad facing down is culled for the camera above it (the floor shows), a
/// double-sided one is seen.
#[test]
fn a_single_sided_surface_is_invisible_from_behind() {
    for double_sided in [false, true] {
        let mut s = scene();
        let top = Material { double_sided, ..unlit("top", Color::new(0.0, 1.0, 0.0)) };
        let (t, f) = (s.add_material(top), s.add_material(unlit("floor", Color::new(1.0, 0.0, 0.0))));
        s.meshes.push(quad(1.0, WINDOW, false, t));
        s.meshes.push(quad(0.0, [-20.0, 20.0, -20.0, 20.0], true, f));
        assert_eq!(s.features().single_sided, !double_sided);
        let (film, _, _) = render(s);
        let want = if double_sided { Color::new(0.0, 1.0, 0.0) } else { Color::new(1.0, 0.0, 0.0) };
        assert!(film.pixels.iter().all(|&p| close(p, want)), "double-sided {double_sided}: {}", film.pixels[0]);
    }
}

/// Shadow rays do not cull: a single-sided occluder whose back faces the floor's shadow rays
/// still shadows it. The occluder (x in 1.5..4.5, outside the camera's window) lies between
/// the floor under the camera and a light at (30, 10, 0): a shadow ray from (x₀, 0, z₀) crosses
/// y = 1 at x = x₀ + 0.1·(30 − x₀) ∈ [1.95, 4.05] for |x₀| ≤ 7/6, and z = 0.9·z₀.
#[test]
fn a_single_sided_surface_casts_its_shadow_both_ways() {
    let mut s = scene();
    let occluder = Material { double_sided: false, ..Material::diffuse("occluder", Color::splat(0.5)) };
    let (o, f) = (s.add_material(occluder), s.add_material(Material::diffuse("floor", Color::splat(0.5))));
    s.meshes.push(quad(1.0, [1.5, 4.5, -2.0, 2.0], true, o));
    s.meshes.push(quad(0.0, [-20.0, 20.0, -20.0, 20.0], true, f));
    s.lights.push(Light::point(Vec3::new(30.0, 10.0, 0.0), Color::splat(1000.0)));
    let (film, rays, _) = render(s);
    assert_eq!((rays.shadow, rays.shadow_occluded), (PIXELS, PIXELS));
    assert!(film.pixels.iter().all(|p| p.is_black()), "{}", film.pixels[0]);
}

/// A blended quad of α = 0.25 (base colour factor α × vertex alpha 0.5 × texture α 1) over an
/// opaque floor: `0.25·green + 0.75·red`, one continuation ray per pixel.
#[test]
fn a_blended_surface_covers_alpha_of_what_lies_behind() {
    let mut s = scene();
    let top = Material { alpha_mode: AlphaMode::Blend, alpha: 0.5, ..unlit("top", Color::new(0.0, 1.0, 0.0)) };
    let (t, f) = (s.add_material(top), s.add_material(unlit("floor", Color::new(1.0, 0.0, 0.0))));
    let mut q = quad(1.0, WINDOW, true, t);
    q.colors = vec![glam::Vec4::new(1.0, 1.0, 1.0, 0.5); 4];
    s.meshes.push(q);
    s.meshes.push(quad(0.0, [-20.0, 20.0, -20.0, 20.0], true, f));
    let (film, rays, _) = render(s);
    let want = Color::new(0.75, 0.25, 0.0);
    assert!(film.pixels.iter().all(|&p| close(p, want)), "{} vs {want}", film.pixels[0]);
    assert_eq!((rays.camera, rays.blend_continued), (PIXELS, PIXELS));
}

/// A black blended quad of α = 0.25 between a point light and a diffuse floor: the floor gets
/// 0.75 of the light (shadow rays gather `1 − α`), and the camera sees it through the quad at
/// 0.75 again: `0.5625 ×` the floor's radiance without the quad. The quad itself reflects
/// nothing (black base colour).
#[test]
fn a_blended_surface_lets_one_minus_alpha_of_the_light_through() {
    let floor_only = || {
        let mut s = scene();
        let f = s.add_material(Material::diffuse("floor", Color::splat(0.5)));
        s.meshes.push(quad(0.0, [-20.0, 20.0, -20.0, 20.0], true, f));
        s.lights.push(Light::point(Vec3::new(0.0, 10.0, 0.0), Color::splat(100.0)));
        s
    };
    let (reference, _, _) = render(floor_only());
    let mut s = floor_only();
    let veil = Material { alpha_mode: AlphaMode::Blend, alpha: 0.25, ..Material::diffuse("veil", Color::BLACK) };
    let v = s.add_material(veil);
    s.meshes.push(quad(1.0, [-20.0, 20.0, -20.0, 20.0], true, v));
    let (film, rays, _) = render(s);
    for (got, r) in film.pixels.iter().zip(&reference.pixels) {
        assert!(!r.is_black());
        let want = *r * 0.5625;
        assert!((got.g - want.g).abs() <= 1e-5 * want.g.max(1.0), "{got} vs {want}");
    }
    assert_eq!(rays.shadow_blend_continued, PIXELS, "one shadow ray per floor hit passes the veil");
    assert_eq!(rays.shadow_occluded, 0);
}

/// A scene without masked, blended or single-sided materials gets no hit filter (the
/// accelerators' filter branch is never taken) and no continuation rays.
#[test]
fn opaque_two_sided_scenes_have_no_filter() {
    let mut s = scene();
    let f = s.add_material(Material::diffuse("floor", Color::splat(0.5)));
    s.meshes.push(quad(0.0, WINDOW, true, f));
    let prepared = s.prepare(&AccelConfig::default()).unwrap();
    assert!(prepared.geometry.filter.is_none());
    let f = prepared.features;
    assert!(!f.masked && !f.blend && !f.single_sided);
}
