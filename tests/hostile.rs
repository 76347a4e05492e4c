//! Hostile assets (issue "Untrusted assets"): files made to escape the asset's folder, reach the
//! network, exhaust memory or make the BVH build go quadratic. Each must end in a clear error
//! naming the reference and the problem — or, for the degenerate meshes, load, build a BVH and
//! render with bounded work.
//!
//! The committed corpus is in `tests/hostile/` (made by `tests/hostile/make_corpus.py`; see the
//! README there). What cannot be committed — files outside the asset folder, symbolic links,
//! million-triangle meshes — is written by the tests into a scratch folder at run time.

use prtracer::accel::LeafCluster;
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
        Err(mpsc::RecvTimeoutError::Timeout) => {
            panic!("{what}: still running after {limit:?} (hang or quadratic work?)")
        }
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
    let (lo, hi) = positions.iter().chain(good.iter()).fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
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

/// Loads `file`, prepares it with `kind` (`--accel bvh` or `bvh-wide`, the default), renders
/// 24 × 24 pixels from a camera looking down −z at the good triangle (and through the cluster at
/// the origin).
fn load_prepare_render(file: PathBuf, config: AccelConfig) -> DegenerateRun {
    let loaded = load(&file, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} should load: {e}", file.display()));
    let counts = loaded.scene.counts();
    let mut scene = loaded.scene;
    scene.lights.push(Light::point(glam::Vec3::new(0.0, 0.0, 3.0), Color::splat(10.0)));
    let scene = scene.prepare(&config).expect("prepare");
    let stats = scene.accel.info().stats.unwrap_or_default();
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
    run_degenerate_with(name, positions, triangles, AccelKind::Bvh)
}

fn run_degenerate_with(
    name: &str,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    kind: AccelKind,
) -> DegenerateRun {
    run_degenerate_config(name, positions, triangles, AccelConfig { kind, ..Default::default() })
}

fn run_degenerate_config(
    name: &str,
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    config: AccelConfig,
) -> DegenerateRun {
    let dir = scratch(&format!("{name}-{}-{:?}", config.kind.name(), config.bvh.leaf_cluster));
    let file = dir.join(format!("{name}.glb"));
    std::fs::write(&file, cluster_glb(&positions, &triangles)).unwrap();
    drop((positions, triangles));
    let run = with_watchdog(name, Duration::from_secs(120), move || load_prepare_render(file, config));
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
    for kind in [AccelKind::Bvh, AccelKind::BvhWide] {
        let r = run_degenerate_with("tiny-cluster", positions.clone(), triangles.clone(), kind);
        assert_eq!((r.triangles, r.zero_area), (MILLION + 1, 0));
        assert_eq!(r.kind, kind, "the BVH must stay traversable (no fallback to the list)");
        // The copies are bitwise equal: only the first can ever be the reported hit, so the
        // builder gets one of them and the good triangle (before this, PLOC built a 10⁶-deep
        // chain in quadratic time: BENCHMARKS.md, "Degenerate inputs").
        assert!(r.nodes <= 3, "{}: {} nodes", kind.name(), r.nodes);
        assert!(r.depth <= 2, "{}: depth {}", kind.name(), r.depth);
        assert!(r.centre_lit);
    }
}

#[test]
fn a_million_distinct_triangles_with_one_bounding_box_build_a_linear_shallow_bvh() {
    // Each triangle spans the same 10⁻⁶ cube's diagonal, its third vertex elsewhere inside: a
    // million distinct triangles with bitwise-identical boxes. PLOC's merge costs all tie there
    // (before the fix: 8.7 s for 10⁴ triangles, ×4 per doubling, and a chain 10⁴ deep).
    let e = 1e-6f32;
    let mut positions = vec![[0.0, 0.0, 0.0], [e, e, e]];
    positions.extend((0..MILLION).map(|k| {
        let r = e * (k as f32 + 0.5) / MILLION as f32;
        [r, e - r, r]
    }));
    let triangles: Vec<[u32; 3]> = (0..MILLION as u32).map(|k| [0, 1, 2 + k]).collect();
    // The wide BVH also over leaf clusters: the million boxes become ~10⁵ identical cluster boxes,
    // which must get the same stand-ins.
    for (kind, leaf_cluster) in [
        (AccelKind::Bvh, LeafCluster::Off),
        (AccelKind::BvhWide, LeafCluster::Off),
        (AccelKind::BvhWide, LeafCluster::Size(16)),
    ] {
        let mut config = AccelConfig { kind, ..Default::default() };
        config.bvh.leaf_cluster = leaf_cluster;
        let r = run_degenerate_config("one-box", positions.clone(), triangles.clone(), config);
        assert_eq!(r.triangles, MILLION + 1);
        assert_eq!(r.kind, kind, "the BVH must stay traversable (no fallback to the list)");
        // A binary tree over N leaves has 2N − 1 nodes; collapsing leaves and widening only
        // remove nodes. Depth stays logarithmic (a chain would be 10⁶ deep).
        assert!(r.nodes <= 2 * (MILLION + 1), "{}: {} nodes", kind.name(), r.nodes);
        assert!(r.depth <= 40, "{}: depth {}", kind.name(), r.depth);
        assert!(r.centre_lit);
    }
}

/// The corpus copied into `<scratch>/asset/`, with what its escapes aim at placed one and two
/// levels up (`secret.bin`, a valid 36-byte triangle buffer; `x.mtl`; `t.png`) and
/// `asset/link.bin`, a symbolic link to `../secret.bin`.
fn planted_corpus(name: &str) -> PathBuf {
    let base = scratch(name);
    let asset = base.join("asset");
    std::fs::create_dir_all(&asset).unwrap();
    for entry in std::fs::read_dir(corpus()).unwrap() {
        let p = entry.unwrap().path();
        std::fs::copy(&p, asset.join(p.file_name().unwrap())).unwrap();
    }
    std::fs::copy(corpus().join("bytelength-bomb.bin"), base.join("secret.bin")).unwrap();
    std::fs::write(base.join("x.mtl"), "newmtl m\nKd 1 0 0\n").unwrap();
    let mut png = Vec::new();
    image::RgbImage::from_pixel(2, 2, image::Rgb([200, 10, 10]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(base.join("t.png"), png).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(base.join("secret.bin"), asset.join("link.bin")).unwrap();
    asset
}

fn error_of(file: &Path, options: &LoadOptions) -> String {
    match load(file, options) {
        Ok(_) => panic!("{} must be refused", file.display()),
        Err(e) => e.to_string(),
    }
}

/// (file, what the error must contain besides the file's name) with the default options.
const REFUSED: &[(&str, &[&str])] = &[
    (
        "escape-buffer.gltf",
        &["buffer 0", "'../secret.bin'", "leads outside the asset's folder", "--allow-external-files"],
    ),
    ("escape-image.gltf", &["image 0", "'../../etc/passwd'", "leads outside the asset's folder"]),
    ("absolute-buffer.gltf", &["buffer 0", "'/etc/passwd'", "absolute path refused"]),
    ("absolute-windows-image.gltf", &["image 0", r"'C:\Windows\win.ini'", "absolute path refused"]),
    ("file-uri-buffer.gltf", &["buffer 0", "'/etc/passwd'", "absolute path refused"]),
    ("encoded-dots-buffer.gltf", &["buffer 0", "'../secret.bin'", "leads outside the asset's folder"]),
    ("encoded-slash-buffer.gltf", &["buffer 0", "'../secret.bin'", "leads outside the asset's folder"]),
    ("http-buffer.gltf", &["buffer 0", "'http://example.com/secret.bin'", "http: URIs are refused", "network"]),
    ("https-image.gltf", &["image 0", "'https://example.com/t.png'", "https: URIs are refused"]),
    ("ftp-buffer.gltf", &["buffer 0", "'ftp://example.com/secret.bin'", "ftp: URIs are refused"]),
    ("escape-mtllib.obj", &["mtllib '../x.mtl'", "leads outside the asset's folder"]),
    ("escape-map-kd.obj", &["map_Kd '../t.png'", "leads outside the asset's folder"]),
    ("absolute-mtllib.obj", &["mtllib '/etc/passwd'", "absolute path refused"]),
    ("absolute-map-kd.obj", &["map_Kd '/etc/passwd'", "absolute path refused"]),
    (
        "accessor-count-bomb.gltf",
        &["accessor 0 (POSITION)", "2147483648 elements", "do not fit in bufferView 0 (36 bytes)"],
    ),
    ("bytelength-bomb.gltf", &["buffer 0 has 36 bytes", "declares byteLength 1000000000000"]),
    ("index-count-bomb.gltf", &["1000000000 triangles", "limit of 50000000", "--max-triangles"]),
    ("glb-chunk-length-lie.glb", &["malformed GLB container", "chunk length"]),
    ("png-header-bomb.gltf", &["image 0 (png-header-bomb.png)", "100000 × 100000", "--max-texture-pixels"]),
    ("png-header-bomb.obj", &["png-header-bomb.png", "100000 × 100000", "--max-texture-pixels"]),
];

#[test]
fn every_hostile_file_is_refused_with_a_message_naming_the_reference_and_the_problem() {
    let asset = planted_corpus("refused");
    for (name, expected) in REFUSED {
        let e = with_watchdog(name, Duration::from_secs(30), {
            let file = asset.join(name);
            move || error_of(&file, &LoadOptions::default())
        });
        assert!(e.contains(name), "{name}: the error must name the file: {e}");
        for x in *expected {
            assert!(e.contains(x), "{name}: expected «{x}» in: {e}");
        }
    }
    #[cfg(unix)]
    {
        let e = error_of(&asset.join("symlink-buffer.gltf"), &LoadOptions::default());
        assert!(e.contains("'link.bin'") && e.contains("symbolic link leads outside"), "{e}");
    }
}

#[test]
fn with_allow_external_files_escapes_load_but_the_network_stays_refused() {
    let asset = planted_corpus("allowed");
    let open = LoadOptions { allow_external_files: true, ..Default::default() };
    let mut allowed = vec!["escape-buffer.gltf", "encoded-dots-buffer.gltf", "encoded-slash-buffer.gltf"];
    if cfg!(unix) {
        allowed.push("symlink-buffer.gltf");
    }
    for name in allowed {
        let l = load(&asset.join(name), &open).unwrap_or_else(|e| panic!("{name} should load with the flag: {e}"));
        assert_eq!(l.scene.counts().triangles, 1, "{name}: the triangle of ../secret.bin");
    }
    let l = load(&asset.join("escape-mtllib.obj"), &open).unwrap();
    assert_eq!(l.scene.materials[0].name, "m", "the material of ../x.mtl");
    let l = load(&asset.join("escape-map-kd.obj"), &open).unwrap();
    let t = l.scene.materials[0].base_color_texture.as_ref().expect("the texture ../t.png");
    assert_eq!((t.texture.width, t.texture.height), (2, 2));
    for name in ["http-buffer.gltf", "https-image.gltf", "ftp-buffer.gltf"] {
        let e = error_of(&asset.join(name), &open);
        assert!(e.contains("URIs are refused (the renderer never reads from the network)"), "{name}: {e}");
    }
}

#[test]
fn size_bombs_are_refused_by_their_declarations_even_with_raised_caps() {
    let asset = planted_corpus("bombs");
    // With the triangle cap lifted, the index accessor itself is found not to fit its buffer.
    // (The decoder's allocation cap stays: `LoadLimits::unlimited()` would let it try 30 GB.)
    let caps = LoadLimits { max_triangles: u64::MAX, max_texture_pixels: u64::MAX, ..Default::default() };
    let lifted = LoadOptions { limits: caps, ..Default::default() };
    let e = error_of(&asset.join("index-count-bomb.gltf"), &lifted);
    assert!(e.contains("accessor 1 (indices): 3000000000 elements") && e.contains("do not fit"), "{e}");
    let e = error_of(&asset.join("png-header-bomb.gltf"), &lifted);
    assert!(
        e.contains("image 0") && e.contains("cannot decode the image"),
        "the decoder's own caps still refuse it: {e}"
    );
    // The zlib bomb is 2048 × 2048 RGBA16 (32 MiB decoded, 4 Mpx) in a 32 KiB file: within the
    // default caps it is a legitimate texture; the decoder's allocation cap stops it below that.
    // (Decoded in full: the material names its size. The corpus mesh has no texture coordinates,
    // so the material drops the texture for it, with a warning.)
    let ok = load(&asset.join("zlib-bomb.gltf"), &LoadOptions::default()).unwrap();
    assert!(ok.report.material_sources.iter().any(|m| m.contains("texture image 0 (2048×2048)")), "{:?}", ok.report);
    let tight =
        LoadOptions { limits: LoadLimits { max_decode_bytes: 16 << 20, ..Default::default() }, ..Default::default() };
    let e = error_of(&asset.join("zlib-bomb.gltf"), &tight);
    assert!(e.contains("image 0 (zlib-bomb.png)") && e.contains("cannot decode the image"), "{e}");
    let few =
        LoadOptions { limits: LoadLimits { max_texture_pixels: 1 << 20, ..Default::default() }, ..Default::default() };
    let e = error_of(&asset.join("zlib-bomb.gltf"), &few);
    assert!(e.contains("2048 × 2048 = 4194304 pixels") && e.contains("limit of 1048576"), "{e}");
}

#[test]
fn a_mesh_drawn_by_many_nodes_counts_every_instance_against_the_triangle_cap() {
    // One 1-triangle mesh drawn by 1000 nodes: 1000 triangles from a file that declares one.
    let dir = scratch("instances");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(corpus().join("escape-buffer.gltf")).unwrap()).unwrap();
    doc["buffers"][0]["uri"] = serde_json::Value::from("t.bin");
    doc["nodes"] = (0..1000).map(|_| serde_json::json!({"mesh": 0})).collect();
    doc["scenes"][0]["nodes"] = (0..1000).collect();
    std::fs::copy(corpus().join("bytelength-bomb.bin"), dir.join("t.bin")).unwrap();
    let file = dir.join("instances.gltf");
    std::fs::write(&file, doc.to_string()).unwrap();
    // Copied per node (--flatten-instances), every copy counts against the cap.
    let cap = |n| LoadOptions {
        limits: LoadLimits { max_triangles: n, ..Default::default() },
        flatten_instances: true,
        ..Default::default()
    };
    assert_eq!(load(&file, &cap(1000)).unwrap().scene.counts().triangles, 1000);
    let e = error_of(&file, &cap(999));
    assert!(e.contains("1000 triangles, more than the limit of 999") && e.contains("node 999"), "{e}");
    // Stored once (the default), memory follows the one stored triangle: the cap counts it once.
    let stored = LoadOptions { limits: LoadLimits { max_triangles: 1, ..Default::default() }, ..Default::default() };
    let c = load(&file, &stored).unwrap().scene.counts();
    assert_eq!((c.triangles, c.unique_triangles, c.instances), (1000, 1, 1000));
    // The instance cap counts every node that draws a mesh: 1000 pass a cap of 1000, not of 999.
    let inst_cap =
        |n| LoadOptions { limits: LoadLimits { max_instances: n, ..Default::default() }, ..Default::default() };
    assert_eq!(load(&file, &inst_cap(1000)).unwrap().scene.counts().instances, 1000);
    let e = error_of(&file, &inst_cap(999));
    assert!(
        e.contains("1000 mesh instances, more than the limit of 999 (--max-instances)") && e.contains("node 999"),
        "{e}"
    );
}

#[test]
fn the_command_line_exits_non_zero_with_the_message() {
    let asset = planted_corpus("cli");
    for (name, needle) in [
        ("escape-buffer.gltf", "leads outside the asset's folder"),
        ("http-buffer.gltf", "never reads from the network"),
        ("escape-mtllib.obj", "mtllib '../x.mtl'"),
        ("png-header-bomb.gltf", "100000 × 100000"),
        ("accessor-count-bomb.gltf", "do not fit"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_prtracer"))
            .args(["render", "--size", "8x8", "-o"])
            .arg(asset.join("out.png"))
            .arg(asset.join(name))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: exit status {}", out.status);
        assert!(stderr.contains(name) && stderr.contains(needle), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    // And with the flag the escape renders.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_prtracer"))
        .args(["render", "--size", "8x8", "--allow-external-files", "-o"])
        .arg(asset.join("out.png"))
        .arg(asset.join("escape-buffer.gltf"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
