//! The wavefront tracer (src/tracer/wavefront.rs) against the recursive reference, bit for bit:
//! every pixel of a render shaded in waves equals the recursion's `trace_pixel` (sample by
//! sample, `trace` recursing into reflections and refractions), and the ray counts are equal —
//! on scenes that take every branch of the fold: misses, mirrors, glass with Fresnel and total
//! internal reflection, an absorbing medium, a tinted Fresnel (KHR_materials_specular), several
//! point lights, area lights and the environment, blended layers, the depth and throughput cuts;
//! and the adaptive path (camera samples from many pixels in one batch) against itself shaded
//! by the recursion.

use glam::Vec3;
use prtracer::light::Environment;
use prtracer::load::{load_scene, LoadOptions};
use prtracer::material::{AlphaMode, Extensions, Specular, Volume};
use prtracer::tracer::AdaptiveSettings;
use prtracer::{
    builtin_scene, AccelConfig, Camera, Color, Light, Material, Mesh, PreparedScene, RayCounts, RenderSettings, Scene,
    Sphere, WhittedTracer,
};
use std::sync::Arc;

/// Renders `scene` through `camera` with `settings` in waves, then compares every pixel and the
/// ray counts with the recursion's; returns the counts (for the caller's checks that the scene
/// took the branches it is meant to).
fn assert_waves_equal_recursion(
    scene: &PreparedScene,
    camera: Camera,
    settings: RenderSettings,
    what: &str,
) -> RayCounts {
    let tracer = WhittedTracer::new(scene, camera, settings).in_waves(true);
    let (film, counts) = tracer.compute_image(None);
    let reference = WhittedTracer::new(scene, camera, settings).in_waves(false);
    let mut want_counts = RayCounts::default();
    for y in 0..settings.height {
        for x in 0..settings.width {
            let want = reference.trace_pixel(x, y, &mut want_counts);
            let got = film.pixels[(y * settings.width + x) as usize];
            assert!(
                got.r.to_bits() == want.r.to_bits()
                    && got.g.to_bits() == want.g.to_bits()
                    && got.b.to_bits() == want.b.to_bits(),
                "{what}: pixel ({x}, {y}) {got:?} in waves, {want:?} by the recursion"
            );
        }
    }
    assert_eq!(counts, want_counts, "{what}: ray counts");
    counts
}

fn settings(width: u32, height: u32, samples: u32) -> RenderSettings {
    RenderSettings { width, height, samples, jitter: true, max_depth: 6, ..Default::default() }
}

fn square(y: f32, half: f32, material: u32) -> Mesh {
    let mut m = Mesh::new("square", material);
    m.positions = vec![
        Vec3::new(-half, y, -half),
        Vec3::new(half, y, -half),
        Vec3::new(half, y, half),
        Vec3::new(-half, y, half),
    ];
    m.indices = vec![[0, 2, 1], [0, 3, 2]];
    m
}

/// Partly diffuse glass that absorbs (KHR_materials_volume) and tints its Fresnel reflection
/// (KHR_materials_specular), a blended pane, an emissive square (an area light), two point
/// lights and a constant environment, over a grey floor.
fn glass_room() -> Scene {
    let mut s = Scene::new("glass room");
    let grey = s.add_material(Material::diffuse("grey", Color::splat(0.6)));
    let ext = Extensions {
        specular: Some(Specular { factor: 1.0, color: Color::new(1.0, 0.4, 0.2), ..Default::default() }),
        volume: Some(Volume {
            thickness: 1.0,
            attenuation_distance: 0.7,
            attenuation_color: Color::new(0.9, 0.5, 0.2),
            ..Default::default()
        }),
        ..Default::default()
    };
    // Partly diffuse, so that its own light, the refracted and the reflected ray all add up.
    let tinted = s.add_material(Material {
        ext: Some(Box::new(ext)),
        transparency: 0.8,
        base_color: Color::new(0.3, 0.2, 0.1),
        ..Material::glass("tinted glass", 1.5)
    });
    let mirror = s.add_material(Material::mirror("mirror", Color::splat(0.1), 0.8));
    let pane = s.add_material(Material {
        alpha: 0.4,
        alpha_mode: AlphaMode::Blend,
        ..Material::diffuse("pane", Color::new(0.2, 0.7, 0.3))
    });
    let lamp = s.add_material(Material {
        emission: Color::splat(6.0),
        double_sided: false,
        ..Material::diffuse("lamp", Color::BLACK)
    });
    s.meshes.push(square(0.0, 8.0, grey));
    s.meshes.push(square(1.2, 0.8, pane));
    let mut lamp_square = square(5.0, 1.0, lamp);
    lamp_square.indices = vec![[0, 1, 2], [0, 2, 3]]; // facing down
    s.meshes.push(lamp_square);
    s.spheres.push(Sphere::new(Vec3::new(-1.0, 1.0, 0.0), 1.0, tinted));
    s.spheres.push(Sphere::new(Vec3::new(1.6, 1.0, -0.8), 0.9, mirror));
    s.lights.push(Light::point(Vec3::new(3.0, 6.0, 4.0), Color::splat(60.0)));
    s.lights.push(Light::point(Vec3::new(-4.0, 3.0, 2.0), Color::new(20.0, 10.0, 5.0)));
    s.environment = Some(Arc::new(Environment::Constant(Color::new(0.05, 0.07, 0.1))));
    s.cameras.push(Camera::look_at(Vec3::new(0.5, 3.0, 6.0), Vec3::new(0.0, 0.8, 0.0), Vec3::Y, 45.0).unwrap());
    s
}

#[test]
fn the_builtin_scene_in_waves_equals_the_recursion() {
    let scene = builtin_scene().prepare(&AccelConfig::default()).unwrap();
    let cam = scene.scene.cameras[0];
    // 8×8 tiles of one sample, 3×2 of nine, odd image edges.
    for samples in [1, 3] {
        let c = assert_waves_equal_recursion(&scene, cam, settings(29, 19, samples), &format!("{samples}×{samples}"));
        assert!(c.reflection > 0 && c.refraction > 0 && c.shadow > 0 && c.shadow_occluded > 0);
    }
    // The depth cut at one bounce, and the throughput cut.
    let c =
        assert_waves_equal_recursion(&scene, cam, RenderSettings { max_depth: 1, ..settings(24, 16, 1) }, "depth 1");
    assert!(c.cut_depth > 0);
    let cut = RenderSettings { min_throughput: 0.5, ..settings(24, 16, 1) };
    assert!(assert_waves_equal_recursion(&scene, cam, cut, "throughput cut").cut_throughput > 0);
}

#[test]
fn absorbing_tinted_glass_blended_layers_and_every_light_in_waves_equal_the_recursion() {
    let scene = glass_room().prepare(&AccelConfig::default()).unwrap();
    assert!(scene.features.blend && scene.features.refraction && scene.area_lights.is_some());
    let cam = scene.scene.cameras[0];
    let s = RenderSettings { light_samples: 3, env_samples: 3, ..settings(32, 24, 2) };
    let c = assert_waves_equal_recursion(&scene, cam, s, "glass room");
    assert!(c.refraction > 0 && c.reflection > 0 && c.blend_continued > 0 && c.shadow_blend_continued > 0);
    assert!(c.area_shadow > 0 && c.env_shadow > 0 && c.shadow_occluded > 0);
    // Without the pane: no blended material, so shadow rays go through the any-hit batches.
    let mut opaque = glass_room();
    opaque.meshes.remove(1);
    let scene = opaque.prepare(&AccelConfig::default()).unwrap();
    assert!(!scene.features.blend);
    let c = assert_waves_equal_recursion(&scene, cam, s, "glass room, no pane");
    assert!(c.refraction > 0 && c.shadow_occluded > 0);
}

#[test]
fn an_adaptive_render_in_waves_equals_the_recursion() {
    let scene = glass_room().prepare(&AccelConfig::default()).unwrap();
    let cam = scene.scene.cameras[0];
    let s =
        RenderSettings { adaptive: Some(AdaptiveSettings { base: 1, max: 4, threshold: 0.02 }), ..settings(40, 30, 1) };
    let (a, ca) = WhittedTracer::new(&scene, cam, s).in_waves(true).compute_image(None);
    let (b, cb) = WhittedTracer::new(&scene, cam, s).in_waves(false).compute_image(None);
    let bits = |f: &prtracer::Film| f.pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
    let (a_bits, b_bits) = (bits(&a), bits(&b));
    let first = a_bits.iter().zip(&b_bits).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "pixel {} differs: {:?} in waves, {:?} by the recursion",
        first.unwrap_or(0) / 3,
        a.pixels[first.unwrap_or(0) / 3],
        b.pixels[first.unwrap_or(0) / 3]
    );
    assert_eq!(ca, cb);
    assert!(ca.camera > 40 * 30, "some pixels were refined");
}

/// The Khronos sample models with transmission, clearcoat, sheen and textures (skipped when the
/// shared models are absent), framed by their bounding box under the default light.
#[test]
fn khronos_models_in_waves_equal_the_recursion() {
    for model in [
        "khronos/ToyCar/glTF/ToyCar.gltf",
        "khronos/TransmissionRoughnessTest/glTF-Binary/TransmissionRoughnessTest.glb",
    ] {
        let Some(path) = prtracer::fixtures::shared_model(model) else {
            eprintln!("skipped: {model} not found");
            continue;
        };
        let mut scene = load_scene(&path, &LoadOptions::default()).unwrap();
        let cam = scene.framing_camera(4.0 / 3.0).unwrap();
        if scene.lights.is_empty() {
            scene.lights.extend(scene.default_light_for(&cam));
        }
        let scene = scene.prepare(&AccelConfig::default()).unwrap();
        let c = assert_waves_equal_recursion(&scene, cam, settings(32, 24, 2), model);
        assert!(c.shadow > 0, "{model}: lit");
    }
}
