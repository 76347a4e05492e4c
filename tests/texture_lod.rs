//! Texture filtering through the renderer: the level of detail a camera ray's cone gives on a
//! quad of known size (on paper), the cone carried through a flat mirror, renders that do not
//! move where textures are magnified, and aliasing of a distant high-frequency checker at 1 spp
//! against a supersampled reference.

use glam::{Vec2, Vec3};
use prtracer::{
    AccelConfig, Camera, Color, Material, Mesh, PreparedScene, RenderSettings, Scene, Texture, TextureFilter,
    WhittedTracer,
};
use std::sync::Arc;

/// An `n × n` checker of single texels, black and white (linear float).
fn checker(n: usize) -> Arc<Texture> {
    let t = (0..n * n).map(|i| if (i % n + i / n) % 2 == 0 { Color::BLACK } else { Color::WHITE }).collect();
    Arc::new(Texture::new("checker", n, n, t).unwrap())
}

/// An `n × n` texture of white noise, uniform in [0, 1] per channel: every level of its pyramid
/// differs from the next (a checker's levels below 0 are all ½).
fn noise(n: usize) -> Arc<Texture> {
    let mut rng = prtracer::Rng::new(3);
    let t = (0..n * n).map(|_| Color::new(rng.f32(), rng.f32(), rng.f32())).collect();
    Arc::new(Texture::new("noise", n, n, t).unwrap())
}

/// A quad with corners `c` (triangles (0, 1, 2), (0, 2, 3)) carrying uvs `uv`.
fn quad(c: [Vec3; 4], uv: [Vec2; 4], material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = c.to_vec();
    m.uvs = uv.to_vec();
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    m
}

/// uvs (0, 0), (s, 0), (s, s), (0, s): the texture `s × s` times over the quad.
fn tiled(s: f32) -> [Vec2; 4] {
    [Vec2::ZERO, Vec2::new(s, 0.0), Vec2::new(s, s), Vec2::new(0.0, s)]
}

/// An unlit material showing `texture` (radiance = texel).
fn shows(texture: Arc<Texture>) -> Material {
    Material { unlit: true, ..Material::diffuse("tex", Color::WHITE).with_texture(texture) }
}

fn prepare(meshes: Vec<Mesh>, materials: Vec<Material>) -> PreparedScene {
    let mut s = Scene::new("t");
    s.meshes = meshes;
    s.materials = materials;
    s.prepare(&AccelConfig::default()).expect("valid scene")
}

fn render(scene: &PreparedScene, cam: Camera, size: (u32, u32), samples: u32, filter: TextureFilter) -> Vec<Color> {
    let s = RenderSettings {
        width: size.0,
        height: size.1,
        samples,
        jitter: true,
        seed: 5,
        texture_filter: filter,
        ..Default::default()
    };
    WhittedTracer::new(scene, cam, s).compute_image(None).0.pixels
}

fn mean_squared_error(a: &[Color], b: &[Color]) -> f64 {
    let sq = |x: f32| (x as f64) * (x as f64);
    let sum: f64 = a.iter().zip(b).map(|(a, b)| sq(a.r - b.r) + sq(a.g - b.g) + sq(a.b - b.b)).sum();
    sum / (3 * a.len()) as f64
}

#[test]
fn one_texel_per_pixel_is_lod_zero_and_twice_as_far_lod_one() {
    // vfov 90° over 64 rows: at distance d a pixel is 2d/64 wide. A unit quad carrying a 64 × 64
    // texture has texels 1/64 wide: one texel per pixel at d = 1/2 (lod 0), two at d = 1
    // (lod 1). The cone's spread is atan(1/32) rather than 1/32 and the ray through the pixel
    // next to the centre is 0.9° off the normal: both move lod by < 10⁻³.
    let tex = checker(64);
    let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 90.0).unwrap();
    for (d, want) in [(0.5, 0.0), (1.0, 1.0), (4.0, 3.0)] {
        let c =
            [Vec3::new(-0.5, -0.5, -d), Vec3::new(0.5, -0.5, -d), Vec3::new(0.5, 0.5, -d), Vec3::new(-0.5, 0.5, -d)];
        let scene = prepare(vec![quad(c, tiled(1.0), 0)], vec![shows(tex.clone())]);
        let settings = RenderSettings { width: 64, height: 64, samples: 1, ..Default::default() };
        let tracer = WhittedTracer::new(&scene, cam, settings);
        let cone = tracer.camera_cone();
        assert_eq!(cone, cam.ray_cone(64, 1));
        let ray = cam.generate_ray(31, 31, 0.5, 0.5, 64, 64);
        let mut is = scene.intersect(&ray).expect("the quad is hit");
        is.cone_width = cone.width_at(is.t);
        let lod = is.point().lod[0] + tex.lod_bias();
        assert!((lod - want).abs() < 1e-3, "d = {d}: lod {lod}, on paper {want}");
        // 2 × 2 samples per pixel: each sample's footprint is half as wide, one level finer.
        let s2 = RenderSettings { samples: 2, ..settings };
        assert_eq!(WhittedTracer::new(&scene, cam, s2).camera_cone(), cam.ray_cone(64, 2));
        let s_bi = RenderSettings { texture_filter: TextureFilter::Bilinear, ..settings };
        assert_eq!(WhittedTracer::new(&scene, cam, s_bi).camera_cone(), prtracer::RayCone::NONE);
    }
    // A scene without textures gets no cone (and pays nothing for one).
    let c = [
        Vec3::new(-1.0, -1.0, -1.0),
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(1.0, 1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
    ];
    let plain = prepare(vec![quad(c, tiled(1.0), 0)], vec![Material::default()]);
    let settings = RenderSettings { width: 64, height: 64, ..Default::default() };
    assert_eq!(WhittedTracer::new(&plain, cam, settings).camera_cone(), prtracer::RayCone::NONE);
}

#[test]
fn magnified_textures_render_as_bilinear_bit_for_bit() {
    // An 8 × 8 checker filling the view at distance 1: a texel covers ~8 pixels (lod ≈ −3), so
    // trilinear reads level 0 alone and every pixel is the bilinear one.
    let c = [
        Vec3::new(-1.0, -1.0, -1.0),
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(1.0, 1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
    ];
    let scene = prepare(vec![quad(c, tiled(1.0), 0)], vec![shows(checker(8))]);
    let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 90.0).unwrap();
    let tri = render(&scene, cam, (64, 64), 1, TextureFilter::Trilinear);
    let bi = render(&scene, cam, (64, 64), 1, TextureFilter::Bilinear);
    assert!(tri.iter().zip(&bi).all(|(a, b)| a == b), "magnified: trilinear must equal bilinear exactly");
    assert!(bi.iter().any(|c| c.r > 0.9) && bi.iter().any(|c| c.r < 0.1), "the checker is visible");
}

#[test]
fn the_cone_goes_on_through_a_flat_mirror() {
    // A 256 × 256 noise texture on a 4 × 4 quad at distance 8 (≈ 8.6 texels per pixel of a
    // 32-pixel image at vfov 30°: lod ≈ 3.1), seen head-on, and the same quad seen in a 45°
    // mirror 4 units away, placed where the mirror maps it onto the first (a point (x, y, −8)
    // reflects about the plane x + z = −4 to (4, y, −4 − x)). The paths have the same lengths and
    // angles, so with the cone carried through the mirror (β = 0 is exact for a flat mirror) the
    // images agree up to rounding; a cone restarted at the mirror would read a level finer.
    let tex = noise(256);
    let direct = [
        Vec3::new(-2.0, -2.0, -8.0),
        Vec3::new(2.0, -2.0, -8.0),
        Vec3::new(2.0, 2.0, -8.0),
        Vec3::new(-2.0, 2.0, -8.0),
    ];
    let reflect = |p: Vec3| Vec3::new(4.0, p.y, -4.0 - p.x);
    let mirror = Material { reflectivity: 1.0, ..Material::diffuse("mirror", Color::BLACK) };
    let m = [
        Vec3::new(-6.0, -6.0, 2.0),
        Vec3::new(6.0, -6.0, -10.0),
        Vec3::new(6.0, 6.0, -10.0),
        Vec3::new(-6.0, 6.0, 2.0),
    ];
    let cam = Camera::look_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y, 30.0).unwrap();
    let seen = prepare(vec![quad(direct, tiled(1.0), 0)], vec![shows(tex.clone())]);
    let mirrored = prepare(
        vec![quad(direct.map(reflect), tiled(1.0), 0), quad(m, tiled(1.0), 1)],
        vec![shows(tex.clone()), mirror],
    );
    let a = render(&seen, cam, (32, 32), 1, TextureFilter::Trilinear);
    let b = render(&mirrored, cam, (32, 32), 1, TextureFilter::Trilinear);
    let bilinear = render(&seen, cam, (32, 32), 1, TextureFilter::Bilinear);
    let (same, aliased) = (mean_squared_error(&a, &b), mean_squared_error(&a, &bilinear));
    eprintln!("MSE direct vs mirrored {same:.2e}, trilinear vs bilinear {aliased:.2e}");
    assert!(aliased > 0.01, "the bilinear image aliases: {aliased}");
    assert!(same < 1e-6, "direct and mirrored differ by {same} (bilinear vs trilinear: {aliased})");
}

#[test]
fn a_distant_checker_aliases_far_less_with_trilinear_filtering() {
    // A ground plane 400 units deep carrying a 64 × 64 single-texel checker every 2 units (texels
    // 1/32 wide), seen from 1 unit above at vfov 40° over 48 rows: a pixel covers 0.05 units at
    // distance 3, and all but the nearest rows cover many texels. The reference is 16 × 16
    // jittered samples per pixel, bilinear (the box-filtered pixel, up to ~1/16 of the
    // per-sample spread). At 1 spp a bilinear pixel is one bilinear sample at a random spot of
    // the checker: between neighbours 0, 1 / 1, 0 it is `fx + fy − 2·fx·fy` for uniform fx, fy,
    // whose mean is the pixel's ½ and whose variance is 5/18 − 1/4 = 1/36 ≈ 0.028: the squared
    // error of every minified pixel. Trilinear reads the footprint's mean from the pyramid
    // instead, so its error is only what the footprint's shape and the level blend leave.
    // Below the horizon lies (20° + 5.7°)/40° ≈ 64 % of the image, most of it minified:
    // bilinear's error is expected near 0.64/36 ≈ 0.018, trilinear's an order of magnitude lower.
    let c = [
        Vec3::new(-100.0, 0.0, 0.0),
        Vec3::new(100.0, 0.0, 0.0),
        Vec3::new(100.0, 0.0, -400.0),
        Vec3::new(-100.0, 0.0, -400.0),
    ];
    let uv = [Vec2::ZERO, Vec2::new(100.0, 0.0), Vec2::new(100.0, 200.0), Vec2::new(0.0, 200.0)];
    let scene = prepare(vec![quad(c, uv, 0)], vec![shows(checker(64))]);
    let cam = Camera::look_at(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, -10.0), Vec3::Y, 40.0).unwrap();
    let size = (64, 48);
    let reference = render(&scene, cam, size, 16, TextureFilter::Bilinear);
    let bilinear = render(&scene, cam, size, 1, TextureFilter::Bilinear);
    let trilinear = render(&scene, cam, size, 1, TextureFilter::Trilinear);
    let (eb, et) = (mean_squared_error(&bilinear, &reference), mean_squared_error(&trilinear, &reference));
    eprintln!("MSE vs 16×16-spp reference: bilinear {eb:.5}, trilinear {et:.5}, ratio {:.1}", eb / et);
    assert!(eb > 0.01, "the bilinear image aliases: {eb}");
    assert!(et * 5.0 < eb, "trilinear {et} is not far below bilinear {eb}");
}
