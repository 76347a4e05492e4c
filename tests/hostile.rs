//! Hostile assets (issue "Untrusted assets"): files made to escape the asset's folder, reach the
//! network, exhaust memory or make the BVH build go quadratic. Each must end in a clear error
//! naming the reference and the problem — or, for the degenerate meshes, load, build a BVH and
//! render with bounded work.
//!
//! The committed corpus is in `tests/hostile/` (made by `tests/hostile/make_corpus.py`; see the
//! README there). What cannot be committed — files outside the asset folder, symbolic links,
//! million-triangle meshes — is written by the tests into a scratch folder at run time.

use prtracer::load::limits::LoadLimits;
use prtracer::load::{load, LoadOptions};
use prtracer::{AccelConfig, AccelKind, Camera, Color, Light, RenderSettings, WhittedTracer};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/hostile")
}

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `f` on its own thread and fails (instead of hanging CI) if it takes longer than
/// `limit`. The limit is a generous watchdog, not a performance measurement: the bounds on work
/// are asserted structurally (node counts, depth); timings are in BENCHMARKS.md.
fn with_watchdog<T: Send + 'static>(what: &str, limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(limit) {
        Ok(v) => {
            handle.join().unwrap();
            v
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            // The closure panicked: re-raise its panic.
            match handle.join() {
                Err(p) => std::panic::resume_unwind(p),
                Ok(()) => unreachable!("the closure returned without sending"),
            }
        }
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{what}: still running after {limit:?} (hang or quadratic work?)"),
    }
}

/// A GLB container (glTF 2.0 §4.4) from a JSON document and a binary chunk.
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while j.len() % 4 != 0 {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while b.len() % 4 != 0 {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

/// A GLB with two primitives: `cluster` (positions, and triangles as index triples) and one
/// ordinary 2 × 2 triangle at z = −1 behind it, so the scene always has something to render.
fn cluster_glb(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let good: [[f32; 3]; 3] = [[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [0.0, 1.0, -1.0]];
    let mut bin = Vec::new();
    for p in positions.iter().chain(good.iter()) {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in triangles {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    let n = positions.len();
    let (lo, hi) = positions
        .iter()
        .chain(good.iter())
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            (std::array::from_fn(|k| lo[k].min(p[k])), std::array::from_fn(|k| hi[k].max(p[k])))
        });
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}},{{"attributes":{{"POSITION":2}}}}]}}],
        "buffers":[{{"byteLength":{total}}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{cluster_pos}}},
                       {{"buffer":0,"byteOffset":{pos_len},"byteLength":{idx_len}}},
                       {{"buffer":0,"byteOffset":{cluster_pos},"byteLength":36}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{lo:?},"max":{hi:?}}},
                     {{"bufferView":1,"componentType":5125,"count":{ni},"type":"SCALAR"}},
                     {{"bufferView":2,"componentType":5126,"count":3,"type":"VEC3","min":{lo:?},"max":{hi:?}}}]}}"#,
        total = bin.len(),
        cluster_pos = n * 12,
        idx_len = triangles.len() * 12,
        ni = triangles.len() * 3,
    );
    glb(&json, &bin)
}

/// What happened to a degenerate scene: counts from the loader, the accelerator that was built,
/// BVH nodes and depth, and the rendered centre pixel.
struct DegenerateRun {
    triangles: usize,
    zero_area: usize,
    kind: AccelKind,
    nodes: usize,
    depth: usize,
    centre_lit: bool,
}

/// Loads `file`, prepares it with `--accel bvh`, renders 24 × 24 pixels from a camera looking
/// down −z at the good triangle (and through the cluster at the origin).
fn load_prepare_render(file: PathBuf) -> DegenerateRun {
    let loaded = load(&file, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} should load: {e}", file.display()));
    let counts = loaded.scene.counts();
    let mut scene = loaded.scene;
    scene.lights.push(Light::point(glam::Vec3::new(0.0, 0.0, 3.0), Color::splat(10.0)));
    let config = AccelConfig { kind: AccelKind::Bvh, ..Default::default() };
    let scene = scene.prepare(&config).expect("prepare");
    let (_, stats) = scene.accel.bvh_info().unwrap_or_default();
    let kind = scene.accel.kind();
    let cam = Camera::look_at(glam::Vec3::new(0.0, 0.0, 3.0), glam::Vec3::ZERO, glam::Vec3::Y, 60.0).unwrap();
    let settings = RenderSettings { width: 24, height: 24, samples: 1, jitter: false, ..Default::default() };
    let (film, _) = WhittedTracer::new(&scene, cam, settings).compute_image(None);
    // A pixel below the centre sees the good triangle at z = −1 (y ≈ −0.67 there).
    let c = film.get(12, 16);
    DegenerateRun {
        triangles: counts.triangles,
        zero_area: counts.zero_area_triangles,
        kind,
        nodes: stats.nodes,
        depth: stats.depth,
        centre_lit: c.r > 0.0 && c.r.is_finite(),
    }
}

const MILLION: usize = 1_000_000;

fn run_degenerate(name: &str, positions: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> DegenerateRun {
    let dir = scratch(name);
    let file = dir.join(format!("{name}.glb"));
    std::fs::write(&file, cluster_glb(&positions, &triangles)).unwrap();
    drop((positions, triangles));
    let run = with_watchdog(name, Duration::from_secs(120), move || load_prepare_render(file));
    let _ = std::fs::remove_dir_all(&dir);
    run
}

#[test]
fn a_million_zero_area_triangles_stay_out_of_the_bvh() {
    // Collinear vertices along x: triangle i = (i, i+1, i+2), all of zero area.
    let positions: Vec<[f32; 3]> = (0..MILLION + 2).map(|i| [i as f32 * 1e-6, 0.0, 0.0]).collect();
    let triangles: Vec<[u32; 3]> = (0..MILLION as u32).map(|i| [i, i + 1, i + 2]).collect();
    let r = run_degenerate("zero-area", positions, triangles);
    assert_eq!((r.triangles, r.zero_area), (MILLION + 1, MILLION));
    assert_eq!(r.kind, AccelKind::Bvh);
    assert_eq!(r.nodes, 1, "only the good triangle is in the tree");
    assert!(r.centre_lit, "the good triangle is visible");
}

#[test]
fn a_million_triangles_at_one_point_stay_out_of_the_bvh() {
    let positions = vec![[0.0f32; 3]; 3];
    let triangles = vec![[0u32, 1, 2]; MILLION];
    let r = run_degenerate("one-point", positions, triangles);
    assert_eq!((r.triangles, r.zero_area), (MILLION + 1, MILLION));
    assert_eq!(r.kind, AccelKind::Bvh);
    assert_eq!(r.nodes, 1);
    assert!(r.centre_lit);
}

#[test]
fn a_million_tiny_triangles_at_one_location_build_a_linear_shallow_bvh() {
    // 10⁻⁶-sized triangles (non-zero area, so they are in the tree), all with one centroid:
    // identical Morton codes and identical boxes, the worst case for a PLOC builder.
    let e = 1e-6f32;
    let positions = vec![[0.0, 0.0, 0.0], [e, 0.0, 0.0], [0.0, e, 0.0]];
    let triangles = vec![[0u32, 1, 2]; MILLION];
    let r = run_degenerate("tiny-cluster", positions, triangles);
    assert_eq!((r.triangles, r.zero_area), (MILLION + 1, 0));
    assert_eq!(r.kind, AccelKind::Bvh, "the BVH must stay traversable (no fallback to the list)");
    // A binary tree over N leaves has 2N − 1 nodes; collapsing leaves only removes nodes.
    assert!(r.nodes >= 1 && r.nodes <= 2 * (MILLION + 1), "{} nodes", r.nodes);
    assert!(r.depth <= 64, "depth {}", r.depth);
    assert!(r.centre_lit);
}

#[allow(dead_code)]
fn unused(_: &Path, _: LoadLimits) {}
