//! Shading tests with expected values from the formulas on paper: Lambert under a point light,
//! a mirror, a glass slab, the Blinn-Phong highlight, emission, a spot light's cone and the
//! normal AOV; hard shadows, supersampled edges, determinism across thread counts, and one pixel
//! of the built-in scene recomputed independently.

use glam::{Vec3, Vec3A};
use prtracer::material::BlinnPhong;
use prtracer::{
    builtin_scene, render_aov, AccelConfig, Aov, Brdf, Camera, Color, DirectionalLight, Light, Material, Mesh,
    PreparedScene, RenderSettings, Scene, Sphere, SpotLight, WhittedTracer,
};
use std::f64::consts::PI;

/// A square of side `2·half` in the plane z = `z`, facing +z.
fn quad(x0: f32, x1: f32, y0: f32, y1: f32, z: f32, material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = vec![Vec3::new(x0, y0, z), Vec3::new(x1, y0, z), Vec3::new(x1, y1, z), Vec3::new(x0, y1, z)];
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    m
}

/// The quad with corners `c` in order (triangles (0, 1, 2) and (0, 2, 3): its geometric normal
/// is along (c1 − c0) × (c2 − c0)).
fn quad_at(c: [Vec3; 4], material: u32) -> Mesh {
    let mut m = Mesh::new("quad", material);
    m.positions = c.to_vec();
    m.indices = vec![[0, 1, 2], [0, 2, 3]];
    m
}

/// The pixels of a 3×3 image (one sample at each pixel centre) from a camera at `eye` looking at
/// `target`. The centre pixel's ray is `normalize(target − eye)`: its centre is at ndc (0, 0).
fn render_3x3(scene: &PreparedScene, eye: Vec3, target: Vec3, fov: f32, max_depth: u32) -> prtracer::Film {
    let cam = Camera::look_at(eye, target, Vec3::Y, fov).unwrap();
    let s = RenderSettings { max_depth, ..settings(3, 3, 1, false) };
    WhittedTracer::new(scene, cam, s).compute_image(None).0
}

/// `got` against the value on paper, channel by channel, to 10⁻⁵ relative. The renderer evaluates
/// the same formulas in f32 (ε = 6·10⁻⁸) a few dozen operations deep, and its hit points are off
/// by ~ε of the distances, so rounding alone stays near 10⁻⁶; a wrong factor, weight or angle is
/// off by far more. A paper value of 0 must be rendered as exactly 0.
fn assert_paper(got: Color, want: [f64; 3], what: &str) {
    for (k, (g, w)) in [got.r, got.g, got.b].into_iter().zip(want).enumerate() {
        assert!((g as f64 - w).abs() <= 1e-5 * w.abs(), "{what}, channel {k}: rendered {g}, on paper {w}");
    }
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
fn a_mirror_at_45_degrees_shows_the_lit_floor_below_it() {
    // The centre ray d = (0, 0, −1) from the origin meets a mirror through (0, 0, −2) with normal
    // n = (0, −1, 1)/√2: r = d − 2(d·n)n = (0, −1, 0). Straight down it meets a Lambertian floor
    // y = −2 at P = (0, −2, −2), lit by a point light at P + (1.2, 1.6, 0): distance 2,
    // cosθ = 1.6/2 = 0.8 (the mirror, spanning x ∈ [−1, 1] and y ≥ −1, is off that shadow ray).
    // The mirror's base is black, so it adds no direct light of its own:
    // L = ρ · albedo/π · I·cosθ/r².
    let (albedo, rho, intensity) = (0.5, 0.9, [40.0, 20.0, 10.0]);
    let mut scene = Scene::new("mirror");
    let floor = scene.add_material(Material::diffuse("floor", Color::splat(albedo as f32)));
    let mirror = scene.add_material(Material::mirror("mirror", Color::BLACK, rho as f32));
    scene.meshes.push(quad_at(
        [
            Vec3::new(-1.0, -1.0, -3.0),
            Vec3::new(1.0, -1.0, -3.0),
            Vec3::new(1.0, 1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
        ],
        mirror,
    ));
    scene.meshes.push(quad_at(
        [
            Vec3::new(-10.0, -2.0, -10.0),
            Vec3::new(-10.0, -2.0, 10.0),
            Vec3::new(10.0, -2.0, 10.0),
            Vec3::new(10.0, -2.0, -10.0),
        ],
        floor,
    ));
    let i = intensity.map(|x: f64| x as f32);
    scene.lights.push(Light::point(Vec3::new(1.2, -0.4, -2.0), Color::new(i[0], i[1], i[2])));
    let scene = prepare(scene);
    let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, 5);
    assert_paper(film.get(1, 1), intensity.map(|i| rho * albedo / PI * i * 0.8 / 4.0), "mirror");
}

#[test]
fn a_glass_slab_at_normal_incidence_passes_the_background_through() {
    // Glass (η = 1.5) between z = −2 and z = −3, seen head-on from the origin, the background B
    // behind it; a black wall at z = 1 behind the camera, so every ray leaving the slab towards
    // the camera sees black. Schlick at normal incidence (fresnel.rs): F = F0 = ((η−1)/(η+1))²
    // = 0.04 on both faces (leaving, the transmitted angle is 0 as well), T = 1 − F = 0.96. The
    // tracer follows reflection (weight F) and refraction (weight T) at every face:
    // - max_depth 2: front face (depth 0) → refracted to the back face (1) → refracted out (2):
    //   B; the back face's echo reaches the front face at depth 2 = max_depth, which returns its
    //   emission, 0; the front face's reflection sees the wall. L = T²·B.
    // - the defaults (max_depth 5, min_throughput 10⁻³): the echo T·F, reflected again at the
    //   front face (path weight T·F² = 1.5·10⁻³ ≥ 10⁻³), leaves through the back face:
    //   T·F²·T·B; its own echo (path weight T·F³ = 6·10⁻⁵ < 10⁻³) is cut. L = T²(1 + F²)·B.
    let background = [0.2, 0.5, 0.8];
    let (f, t) = (0.04, 0.96);
    let mut scene = Scene::new("slab");
    let glass = scene.add_material(Material::glass("glass", 1.5));
    let black = scene.add_material(Material::diffuse("wall", Color::BLACK));
    // Outward normals: +z at the front, −z at the back.
    scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, -2.0, glass));
    scene.meshes.push(quad_at(
        [
            Vec3::new(-10.0, -10.0, -3.0),
            Vec3::new(-10.0, 10.0, -3.0),
            Vec3::new(10.0, 10.0, -3.0),
            Vec3::new(10.0, -10.0, -3.0),
        ],
        glass,
    ));
    scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, 1.0, black));
    scene.background = Color::new(0.2, 0.5, 0.8);
    let scene = prepare(scene);
    let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, 2);
    assert_paper(film.get(1, 1), background.map(|b| t * t * b), "slab, max depth 2");
    let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, RenderSettings::default().max_depth);
    assert_paper(film.get(1, 1), background.map(|b| t * t * (1.0 + f * f) * b), "slab, default depth");
}

#[test]
fn beer_lambert_through_a_slab_of_known_thickness() {
    // The slab above (η = 1.5, z from −2 to −3: thickness 1) with KHR_materials_volume:
    // attenuationColor c = (0.5, 0.25, 1) at attenuationDistance 2, so a path of length d inside
    // is attenuated by c^(d/2) (Beer–Lambert). Head-on, every crossing is 1 long: c^½ =
    // (0.70710678, 0.5, 1).
    // - max_depth 2: one crossing: L = T²·c^½·B.
    // - the defaults: plus the echo, reflected inside at the back and the front face (it stays in
    //   the medium) and crossing three times: L = T²(c^½ + F²c^(3/2))·B, c^(3/2) = (0.35355339,
    //   0.125, 1).
    // Thin-walled (thicknessFactor 0): no medium, the plain slab's T²·B.
    use prtracer::material::{Extensions, Volume};
    let background = [0.2, 0.5, 0.8];
    let (f, t) = (0.04, 0.96);
    let (half, three_halves) = ([std::f64::consts::FRAC_1_SQRT_2, 0.5, 1.0], [0.35355339, 0.125, 1.0]);
    for thickness in [1.0, 0.0] {
        let mut scene = Scene::new("slab");
        let volume = Volume {
            thickness,
            attenuation_distance: 2.0,
            attenuation_color: Color::new(0.5, 0.25, 1.0),
            ..Default::default()
        };
        let ext = Extensions { volume: Some(volume), ..Default::default() };
        let glass = scene.add_material(Material { ext: Some(Box::new(ext)), ..Material::glass("glass", 1.5) });
        let black = scene.add_material(Material::diffuse("wall", Color::BLACK));
        scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, -2.0, glass));
        scene.meshes.push(quad_at(
            [
                Vec3::new(-10.0, -10.0, -3.0),
                Vec3::new(-10.0, 10.0, -3.0),
                Vec3::new(10.0, 10.0, -3.0),
                Vec3::new(10.0, -10.0, -3.0),
            ],
            glass,
        ));
        scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, 1.0, black));
        scene.background = Color::new(0.2, 0.5, 0.8);
        let scene = prepare(scene);
        let thick = thickness > 0.0;
        let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, 2);
        let want: Vec<f64> = (0..3).map(|k| t * t * if thick { half[k] } else { 1.0 } * background[k]).collect();
        assert_paper(film.get(1, 1), [want[0], want[1], want[2]], "volume slab, max depth 2");
        let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, RenderSettings::default().max_depth);
        let want: Vec<f64> = (0..3)
            .map(|k| {
                let a = if thick { half[k] + f * f * three_halves[k] } else { 1.0 + f * f };
                t * t * a * background[k]
            })
            .collect();
        assert_paper(film.get(1, 1), [want[0], want[1], want[2]], "volume slab, default depth");
    }
}

#[test]
fn the_blinn_phong_highlight_where_the_half_vector_is_the_normal() {
    // A plane z = −4 facing +z; the camera at (−3, 0, 0) and a point light at (3, 0, 0) see its
    // point P = (0, 0, −4) from mirror-image directions wo = (−3, 0, 4)/5, wi = (3, 0, 4)/5, so
    // h = normalize(wi + wo) = (0, 0, 1) = n and (h·n)^s = 1. blinn_phong.rs:
    // f_r = k_d/π + k_s·N(s)·(h·n)^s, N = (s + 8)/(8π) normalized, 1 unnormalized;
    // E = I/r² = I/25, cosθ = 4/5: L = f_r·E·cosθ.
    let (kd, ks, shininess, intensity) = (0.1, 0.5, 64.0, 30.0);
    for normalized in [true, false] {
        let mut scene = Scene::new("blinn-phong");
        let m = scene.add_material(Material {
            brdf: Brdf::BlinnPhong(BlinnPhong {
                specular: Color::splat(ks as f32),
                shininess: shininess as f32,
                normalized,
            }),
            ..Material::diffuse("glossy", Color::splat(kd as f32))
        });
        scene.meshes.push(quad(-10.0, 10.0, -10.0, 10.0, -4.0, m));
        scene.lights.push(Light::point(Vec3::new(3.0, 0.0, 0.0), Color::splat(intensity as f32)));
        let scene = prepare(scene);
        let film = render_3x3(&scene, Vec3::new(-3.0, 0.0, 0.0), Vec3::new(0.0, 0.0, -4.0), 30.0, 5);
        let lobe = if normalized { (shininess + 8.0) / (8.0 * PI) } else { 1.0 };
        let want = (kd / PI + ks * lobe) * intensity / 25.0 * 0.8;
        assert_paper(film.get(1, 1), [want; 3], &format!("Blinn-Phong peak, normalized {normalized}"));
    }
}

#[test]
fn an_emissive_surface_seen_directly_has_its_emission() {
    // Two quads at z = −4 side by side: an emitter (x < 0) and a white Lambertian one (x > 0).
    // Pixels (0, 1) and (2, 1) of a 3×3 image look along (∓a, 0, −1), a = ⅔·tan 15°. Without a
    // light the emitter's pixel is its emission Le (L = Le + Σ_lights … = Le) and its neighbour is
    // black (the emitter is coplanar with it: its light arrives at 90°). With a point light of intensity I at the
    // eye, the emitter's base colour adds albedo/π·I·cosθ/r², r² = 16(1 + a²), cosθ = 1/√(1 + a²).
    let le = [1.5, 0.25, 3.0];
    let (albedo, intensity) = (0.3, 20.0);
    for lit in [false, true] {
        let mut scene = Scene::new("emission");
        let lamp = scene.add_material(Material {
            emission: Color::new(le[0] as f32, le[1] as f32, le[2] as f32),
            ..Material::diffuse("lamp", Color::splat(albedo as f32))
        });
        let white = scene.add_material(Material::diffuse("white", Color::WHITE));
        scene.meshes.push(quad(-10.0, 0.0, -10.0, 10.0, -4.0, lamp));
        scene.meshes.push(quad(0.0, 10.0, -10.0, 10.0, -4.0, white));
        if lit {
            scene.lights.push(Light::point(Vec3::ZERO, Color::splat(intensity as f32)));
        }
        let scene = prepare(scene);
        let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 30.0, 5);
        let a = 2.0 / 3.0 * (15.0f64).to_radians().tan();
        let direct = if lit { albedo / PI * intensity / (16.0 * (1.0 + a * a)) / (1.0 + a * a).sqrt() } else { 0.0 };
        assert_paper(film.get(0, 1), le.map(|e| e + direct), &format!("emitter, lit {lit}"));
        if !lit {
            assert_eq!(film.get(2, 1), Color::BLACK, "a coplanar emitter lights nothing");
        }
    }
}

#[test]
fn a_spot_light_lights_inside_its_cone_and_not_outside() {
    // Camera and spot light at the origin, both along −z (90° field of view, 3×3 pixels), over
    // a Lambertian plane z = −d. The centre of pixel (px, py) looks along (x, y, −1) with
    // x, y ∈ {−⅔, 0, ⅔} (ndc = 2(p + ½)/3 − 1, tan 45° = 1) and meets the plane at
    // d·(x, y, −1): r² = d²(1 + x² + y²), and its angle to the spot's axis is its angle of
    // incidence, cos = 1/√(1 + x² + y²). light.rs (KHR_lights_punctual):
    // t = clamp((cos − cos_outer)/(cos_inner − cos_outer), 0, 1), k = t²; L = albedo/π·k·I·cos/r².
    // With cos_inner = 0.9, cos_outer = 0.75: the centre (cos 1) is inside the inner cone, k = 1;
    // an edge pixel (cos 3/√13 = 0.832) is on the ramp, k = 0.299; a corner pixel
    // (cos 3/√17 = 0.728) is outside the cone: exactly black. On the ramp k's relative error is
    // cos's times 2cos/(t·(cos_inner − cos_outer)) ≈ 20 (and tan 45° rounds in f32): still ~10⁻⁶.
    let (albedo, intensity, d, cos_inner, cos_outer) = (0.6, 50.0, 3.0, 0.9, 0.75);
    let mut scene = Scene::new("spot");
    let m = scene.add_material(Material::diffuse("grey", Color::splat(albedo as f32)));
    scene.meshes.push(quad(-20.0, 20.0, -20.0, 20.0, -d as f32, m));
    scene.lights.push(Light::Spot(SpotLight {
        position: Vec3A::ZERO,
        direction: -Vec3A::Z,
        intensity: Color::splat(intensity as f32),
        cos_inner: cos_inner as f32,
        cos_outer: cos_outer as f32,
    }));
    let scene = prepare(scene);
    let film = render_3x3(&scene, Vec3::ZERO, -Vec3::Z, 90.0, 5);
    let paper = |x: f64, y: f64| {
        let q = 1.0 + x * x + y * y;
        let cos = 1.0 / q.sqrt();
        let t = ((cos - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
        albedo / PI * t * t * intensity * cos / (d * d * q)
    };
    assert_eq!(paper(0.0, 0.0), albedo / PI * intensity / (d * d), "the centre is inside the inner cone");
    assert!(paper(2.0 / 3.0, 2.0 / 3.0) == 0.0 && paper(2.0 / 3.0, 0.0) > 0.0);
    for (px, py) in [(1, 1), (2, 1), (0, 1), (1, 0), (2, 0), (0, 2)] {
        let ndc = |p: u32| 2.0 * (p as f64 + 0.5) / 3.0 - 1.0;
        let want = paper(ndc(px), -ndc(py));
        assert_paper(film.get(px, py), [want; 3], &format!("spot, pixel ({px}, {py})"));
    }
}

#[test]
fn the_normal_aov_is_the_planes_own_normal_from_either_side() {
    // A quad through the origin spanned by X = (1, 0, 0) and t = (0, 0.8, −0.6), wound so that
    // (c1 − c0) × (c2 − c0) ∝ X × t = (0, 0.6, 0.8) = n. Seen along −n and along +n (camera at
    // ±5n, 90° field of view), the centre pixel's AOV is n both times — the surface's own normal,
    // not turned to the viewer — and a pixel beside it (at ⅔·5 = 3.3 from the centre, off the
    // quad's ±1) misses: 0. Tolerance: the f32 normal of n's rounded vertices, a few ε.
    let n = Vec3::new(0.0, 0.6, 0.8);
    let (x, t) = (Vec3::X, Vec3::new(0.0, 0.8, -0.6));
    let mut scene = Scene::new("tilted");
    let m = scene.add_material(Material::diffuse("grey", Color::splat(0.5)));
    scene.meshes.push(quad_at([-x - t, x - t, x + t, -x + t], m));
    let scene = prepare(scene);
    for side in [1.0, -1.0] {
        let cam = Camera::look_at(n * (5.0 * side), Vec3::ZERO, Vec3::Y, 90.0).unwrap();
        let aov = render_aov(&scene, &cam, 3, 3, Aov::Normal);
        assert_eq!((aov.channels, aov.data.len()), (3, 27));
        let at = |px: usize, py: usize| Vec3::from_slice(&aov.data[(py * 3 + px) * 3..][..3]);
        assert!((at(1, 1) - n).abs().max_element() <= 1e-6, "from side {side}: {} vs {n}", at(1, 1));
        assert_eq!(at(0, 1), Vec3::ZERO, "from side {side}: a miss");
    }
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
