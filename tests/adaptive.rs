//! Adaptive supersampling: deterministic regardless of the thread count, and spending samples
//! only where the image has detail.

use prtracer::{builtin_scene, AccelConfig, AdaptiveSettings, Camera, RenderSettings, WhittedTracer};

fn render(threads: usize, settings: RenderSettings, camera: Option<Camera>) -> (prtracer::Film, prtracer::RayCounts) {
    let scene = builtin_scene().prepare(&AccelConfig::default()).unwrap();
    let camera = camera.unwrap_or(scene.scene.cameras[0]);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| WhittedTracer::new(&scene, camera, settings).compute_image(None))
}

fn settings(base: u32, threshold: f32) -> RenderSettings {
    let a = AdaptiveSettings { base, max: 8, threshold };
    RenderSettings { width: 40, height: 30, samples: base, adaptive: Some(a), ..Default::default() }
}

#[test]
fn adaptive_image_does_not_depend_on_the_thread_count() {
    for base in [1, 2] {
        let (a, ra) = render(1, settings(base, 0.02), None);
        let (b, rb) = render(3, settings(base, 0.02), None);
        assert_eq!(a, b);
        assert_eq!(ra, rb);
        assert_eq!(a.non_finite_count(), 0);
    }
}

#[test]
fn refinement_goes_where_the_detail_is() {
    let px = 40 * 30;
    for base in [1u64, 2] {
        let b = base as u32;
        // An infinite threshold refines nothing: exactly the base pass.
        let (_, r) = render(2, settings(b, f32::INFINITY), None);
        assert_eq!(r.camera, base * base * px);
        // The built-in view has edges: some pixels are refined, never beyond 8×8.
        let (_, r) = render(2, settings(b, 0.02), None);
        assert!(r.camera > base * base * px && r.camera < 64 * px, "{}", r.camera);
        // Looking straight up into the empty sky: a flat image, nothing to refine at any threshold.
        let up =
            Camera::look_at(glam::Vec3::new(0.0, 50.0, 0.0), glam::Vec3::new(0.0, 100.0, 0.0), glam::Vec3::Z, 40.0);
        let (film, r) = render(2, settings(b, 0.0), up);
        assert_eq!(r.camera, base * base * px);
        assert!(film.pixels.iter().all(|&p| p == film.pixels[0]));
    }
}
