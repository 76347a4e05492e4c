//! The loaders end to end: counts, transforms, uv orientation (by ray casting and by rendering),
//! the material mapping, and the errors malformed files must give. Expected values are worked
//! out by hand from the asset definitions in assets/make_assets.py (or, for the shared models,
//! taken from ../shared/models/README.md, which was written independently).

use glam::{Vec2, Vec3, Vec3A};
use prtracer::load::{load, LoadOptions, Loaded};
use prtracer::{AccelConfig, Brdf, Color, Ray, RenderSettings, Scene, WhittedTracer};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets")
}

fn shared_models() -> Option<PathBuf> {
    let d = prtracer::fixtures::shared_models_dir();
    if d.is_none() {
        eprintln!("note: ../shared/models is absent; skipping the shared-model test");
    }
    d
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-loaders-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load_ok(p: &Path) -> Loaded {
    load(p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} should load: {e}", p.display()))
}

/// The error of a file that must not load. That it names the file holds by construction
/// (`Error::Load` and `Error::Io` print the path first); what each caller checks is what the
/// message says about the problem, which must follow the name.
fn load_err(p: &Path) -> String {
    match load(p, &LoadOptions::default()) {
        Ok(_) => panic!("{} should not load", p.display()),
        Err(e) => {
            let msg = e.to_string();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            assert!(msg.contains(&name), "the error must name the file {name}: {msg}");
            let problem = match &e {
                prtracer::Error::Load { message, .. } => message.clone(),
                prtracer::Error::Io { error, .. } => error.to_string(),
                other => panic!("a loader error is Load or Io: {other:?}"),
            };
            assert!(!problem.trim().is_empty(), "the error must say what is wrong: {msg}");
            msg
        }
    }
}

fn mesh<'a>(s: &'a Scene, name: &str) -> &'a prtracer::Mesh {
    s.meshes.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no mesh '{name}'"))
}

fn material<'a>(s: &'a Scene, name: &str) -> &'a prtracer::Material {
    s.materials.iter().find(|m| m.name == name).unwrap_or_else(|| panic!("no material '{name}'"))
}

fn world_vertices(m: &prtracer::Mesh) -> Vec<Vec3> {
    m.positions.iter().map(|&p| m.transform.transform_point3(p)).collect()
}

fn has_vertex(m: &prtracer::Mesh, p: Vec3) -> bool {
    world_vertices(m).iter().any(|v| (*v - p).length() < 1e-5)
}

/// The base colour the first hit along `ray` sees (texture × factor at the hit's uv).
fn colour_seen(scene: &prtracer::PreparedScene, origin: Vec3, dir: Vec3) -> (String, Color) {
    let ray = Ray::new(Vec3A::from(origin), Vec3A::from(dir.normalize()));
    let is = scene.intersect(&ray).expect("the ray hits");
    (is.material.name.clone(), is.material.base_color_at(&is.point()))
}

const RED: Color = Color::new(1.0, 0.0, 0.0);
const GREEN: Color = Color::new(0.0, 1.0, 0.0);
const BLUE: Color = Color::new(0.0, 0.0, 1.0);

#[test]
fn obj_objects_counts_and_material_mapping() {
    let l = load_ok(&assets().join("materials.obj"));
    let s = &l.scene;
    let names: Vec<&str> = s.meshes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["floor", "red_box", "mirror", "glass", "lamp", "l_shape"]);
    // Quads give 2 triangles, boxes 12, the hexagon 4.
    assert_eq!(s.counts().triangles, 2 + 12 + 2 + 12 + 2 + 4);
    assert_eq!(s.counts().textures, 1);
    assert!(!mesh(s, "floor").normals.is_empty() && !mesh(s, "floor").uvs.is_empty());
    assert!(mesh(s, "red_box").normals.is_empty(), "no vn: flat shading");
    // illum 2: Blinn-Phong with Ks and Ns as written.
    let m = material(s, "blinn_phong");
    assert_eq!(m.base_color, Color::new(0.8, 0.1, 0.1));
    match &m.brdf {
        Brdf::BlinnPhong(b) => assert_eq!((b.specular, b.shininess), (Color::splat(0.5), 64.0)),
        other => panic!("{other:?}"),
    }
    // illum 3: mirror weight max(Ks); illum 7: glass of index Ni; Ke: emission; illum 1 textured.
    assert_eq!(material(s, "mirror").reflectivity, 0.9);
    let g = material(s, "glass");
    assert_eq!((g.transparency, g.ior), (1.0, 1.5));
    assert_eq!(material(s, "emitter").emission, Color::new(4.0, 4.0, 3.5));
    let t = material(s, "textured");
    assert_eq!(t.brdf.name(), "lambert");
    assert_eq!(t.base_color_texture.as_ref().map(|t| (t.texture.width, t.texture.height)), Some((32, 32)));
    // Pr 0.4, no Pm: a dielectric Cook-Torrance (glTF's GGX/Smith) of roughness 0.4 and F0 0.04.
    match &material(s, "pbr").brdf {
        Brdf::CookTorrance(b) => {
            assert_eq!((b.roughness, b.metallic), (0.4, 0.0));
            assert!((b.f0 - 0.04).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
    assert!(l.report.warnings.iter().any(|w| w.contains("concave")), "{:?}", l.report.warnings);
}

#[test]
fn obj_concave_face_is_tiled_exactly() {
    let s = load_ok(&assets().join("materials.obj")).scene;
    let m = mesh(&s, "l_shape");
    assert_eq!(m.indices.len(), 4);
    let mut area = 0.0;
    for i in 0..m.indices.len() {
        let [a, b, c] = m.world_triangle(i);
        let n = (b - a).cross(c - a);
        assert!(n.y > 0.0, "winding kept (normal up)");
        area += 0.5 * n.length();
        // The notch of the L is x > −1.3, z < 1.3: no triangle may reach into it.
        let centroid = (a + b + c) / 3.0;
        assert!(!(centroid.x > -1.3 && centroid.z < 1.3), "triangle {i} covers the notch: {centroid}");
    }
    // A 0.5 × 1 column plus a 0.5 × 0.5 foot.
    assert!((area - 0.75).abs() < 1e-5, "{area}");
}

#[test]
fn obj_uvs_have_the_origin_at_the_bottom_left() {
    let s = load_ok(&assets().join("materials.obj")).scene.prepare(&AccelConfig::default()).unwrap();
    // The floor's vt (0,0) is at x = −2, z = +2 (front left) and the texture's bottom-left
    // quadrant is blue; rays straight down at spots no other object covers.
    let down = -Vec3::Y;
    assert_eq!(colour_seen(&s, Vec3::new(-0.3, 5.0, 1.0), down), ("textured".into(), BLUE));
    assert_eq!(colour_seen(&s, Vec3::new(1.8, 5.0, 0.3), down), ("textured".into(), Color::WHITE));
    assert_eq!(colour_seen(&s, Vec3::new(-1.8, 5.0, -1.0), down), ("textured".into(), RED));
    assert_eq!(colour_seen(&s, Vec3::new(1.0, 5.0, -1.0), down), ("textured".into(), GREEN));
}

/// The hierarchy asset's expected world-space facts, computed by hand: the root turns its
/// children 90° about +Y, (x, y, z) → (z, y, −x).
fn check_hierarchy(s: &Scene) {
    let names: Vec<&str> = s.meshes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["quad", "cube", "strip", "floor"], "depth-first node order");
    // quad_node: T(0,1,0)·S(2): corner (1,1,0) → (2,3,0), turned → (0,3,−2).
    let quad = mesh(s, "quad");
    assert!(has_vertex(quad, Vec3::new(0.0, 3.0, -2.0)) && has_vertex(quad, Vec3::new(0.0, -1.0, 2.0)));
    // arm matrix T(3,0,0), cube_node T(0,0,1): corner (.5,.5,.5) → (3.5,.5,1.5) → (1.5,.5,−3.5).
    assert!(has_vertex(mesh(s, "cube"), Vec3::new(1.5, 0.5, -3.5)));
    // strip_node: T(1,−1.6,2)·R_y(90°): (1,.25,0) → (0,.25,−1) → (1,−1.35,1).
    let strip = mesh(s, "strip");
    assert!(has_vertex(strip, Vec3::new(1.0, -1.35, 1.0)));
    // A 4-vertex strip is two triangles, both wound like the first (facing local +Z → world +X).
    assert_eq!(strip.indices.len(), 2);
    for i in 0..2 {
        let [a, b, c] = strip.world_triangle(i);
        assert!((b - a).cross(c - a).x > 0.0, "strip triangle {i} winding");
    }
    assert_eq!(s.cameras.len(), 1);
    let cam = s.cameras[0];
    assert!((cam.eye - Vec3A::new(10.0, 1.0, 0.0)).length() < 1e-5);
    assert!((cam.forward - Vec3A::new(-1.0, 0.0, 0.0)).length() < 1e-6, "{}", cam.forward);
    match cam.projection {
        prtracer::Projection::Perspective { vertical_fov_deg } => {
            assert!((vertical_fov_deg - 0.8f32.to_degrees()).abs() < 1e-4)
        }
        p => panic!("{p:?}"),
    }
    // 683·120 cd → 120 W/sr; the spot points down with cones 0.4 and 0.7 rad, 683·30 cd × colour.
    assert_eq!(s.lights.len(), 2);
    match s.lights[0] {
        prtracer::Light::Point(p) => {
            assert_eq!(p.position, Vec3A::new(6.0, 6.0, 4.0));
            assert!((p.intensity.g - 120.0).abs() < 1e-3);
        }
        l => panic!("{l:?}"),
    }
    match s.lights[1] {
        prtracer::Light::Spot(p) => {
            assert!((p.direction - Vec3A::new(0.0, -1.0, 0.0)).length() < 1e-6);
            assert!((p.cos_inner - 0.4f32.cos()).abs() < 1e-6 && (p.cos_outer - 0.7f32.cos()).abs() < 1e-6);
            assert!((p.intensity.r - 30.0).abs() < 1e-3 && (p.intensity.b - 24.0).abs() < 1e-3);
        }
        l => panic!("{l:?}"),
    }
    // Emissive factor × KHR_materials_emissive_strength; transmission + ior → dielectric.
    assert_eq!(material(s, "emitter").emission, Color::new(4.0, 2.0, 1.0));
    let g = material(s, "glass");
    assert_eq!((g.transparency, g.ior), (1.0, 1.45));
    let tex = material(s, "textured").base_color_texture.clone().expect("textured").texture;
    assert_eq!(
        (tex.wrap_u, tex.wrap_v),
        (prtracer::material::WrapMode::ClampToEdge, prtracer::material::WrapMode::MirroredRepeat)
    );
}

#[test]
fn gltf_hierarchy_camera_lights_and_materials() {
    let l = load_ok(&assets().join("hierarchy.gltf"));
    check_hierarchy(&l.scene);
    assert!(l.report.warnings.iter().any(|w| w.contains("quaternion")), "{:?}", l.report.warnings);
}

#[test]
fn glb_is_the_same_scene_as_gltf() {
    let a = load_ok(&assets().join("hierarchy.gltf")).scene;
    let b = load_ok(&assets().join("hierarchy.glb")).scene;
    check_hierarchy(&b);
    for (ma, mb) in a.meshes.iter().zip(&b.meshes) {
        assert_eq!(world_vertices(ma), world_vertices(mb));
        assert_eq!((&ma.indices, &ma.uvs, &ma.normals), (&mb.indices, &mb.uvs, &mb.normals));
    }
    let ta = material(&a, "textured").base_color_texture.clone().unwrap();
    let tb = material(&b, "textured").base_color_texture.clone().unwrap();
    assert_eq!(ta.texture.texels(), tb.texture.texels());
}

#[test]
fn gltf_with_data_uris_loads_without_companion_files() {
    use base64_shim::encode;
    let dir = scratch("datauri");
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(assets().join("hierarchy.gltf")).unwrap()).unwrap();
    let bin = std::fs::read(assets().join("hierarchy.bin")).unwrap();
    let png = std::fs::read(assets().join("quadrants.png")).unwrap();
    doc["buffers"][0]["uri"] = Value::from(format!("data:application/octet-stream;base64,{}", encode(&bin)));
    doc["images"][0]["uri"] = Value::from(format!("data:image/png;base64,{}", encode(&png)));
    let p = dir.join("inline.gltf");
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    check_hierarchy(&load_ok(&p).scene);
}

#[test]
fn gltf_uvs_are_flipped_to_the_bottom_left_origin() {
    let s = load_ok(&assets().join("hierarchy.gltf")).scene.prepare(&AccelConfig::default()).unwrap();
    // The quad faces +X; image right is world −Z. Its glTF uv (0,0) is at the top-left corner,
    // which must show the texture's top-left (red) quadrant.
    let towards = -Vec3::X;
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 2.0, 1.0), towards), ("textured".into(), RED));
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 2.0, -1.0), towards), ("textured".into(), GREEN));
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 0.0, 1.0), towards), ("textured".into(), BLUE));
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 0.0, -1.0), towards), ("textured".into(), Color::WHITE));
}

#[test]
fn texture_transform_is_applied_before_the_flip() {
    // KHR_texture_transform scale (0.5, 1), offset (0.5, 0): u' = 0.5·u + 0.5, so the quad shows
    // only the texture's right half: green on top, white below, on both sides of the quad.
    let dir = scratch("transform");
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(assets().join("hierarchy.gltf")).unwrap()).unwrap();
    doc["extensionsUsed"].as_array_mut().unwrap().push(Value::from("KHR_texture_transform"));
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        serde_json::json!({"KHR_texture_transform": {"offset": [0.5, 0.0], "scale": [0.5, 1.0]}});
    for f in ["hierarchy.bin", "quadrants.png"] {
        std::fs::copy(assets().join(f), dir.join(f)).unwrap();
    }
    let p = dir.join("transformed.gltf");
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    let s = load_ok(&p).scene.prepare(&AccelConfig::default()).unwrap();
    let towards = -Vec3::X;
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 2.0, 1.5), towards).1, GREEN);
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 2.0, -1.5), towards).1, GREEN);
    assert_eq!(colour_seen(&s, Vec3::new(10.0, 0.0, 1.5), towards).1, Color::WHITE);
}

#[test]
fn rendered_textured_quad_shows_each_quadrant_in_place() {
    // Through the file's own camera the quad spans the middle 47% of a square image
    // (half-size 2 at distance 10 with tan(0.4) = 0.4228); its quadrant centres sit at 38% and 62%.
    let s = load_ok(&assets().join("hierarchy.glb")).scene;
    let camera = s.cameras[0];
    let prepared = s.prepare(&AccelConfig::default()).unwrap();
    let settings = RenderSettings { width: 64, height: 64, samples: 1, jitter: false, ..Default::default() };
    let (film, _) = WhittedTracer::new(&prepared, camera, settings).compute_image(None);
    let at = |x: usize, y: usize| film.pixels[y * 64 + x];
    let dominant = |c: Color| {
        let m = c.max_component();
        assert!(m > 0.02, "lit: {c}");
        [c.r, c.g, c.b].map(|v| v > 0.5 * m)
    };
    assert_eq!(dominant(at(24, 24)), [true, false, false], "top left red: {}", at(24, 24));
    assert_eq!(dominant(at(40, 24)), [false, true, false], "top right green: {}", at(40, 24));
    assert_eq!(dominant(at(24, 40)), [false, false, true], "bottom left blue: {}", at(24, 40));
    assert_eq!(dominant(at(40, 40)), [true, true, true], "bottom right white: {}", at(40, 40));
}

/// Writes `doc` (with an inline buffer made of `bin`) as a .gltf in `dir`.
fn write_gltf(dir: &Path, name: &str, mut doc: Value, bin: &[u8]) -> PathBuf {
    doc["buffers"] = serde_json::json!([{
        "uri": format!("data:application/octet-stream;base64,{}", base64_shim::encode(bin)),
        "byteLength": bin.len()
    }]);
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    p
}

/// A one-triangle glTF whose positions are `pos` bytes of `ctype`, with optional indices.
fn triangle_doc(ctype: u32, normalized: bool, pos_len: usize, index: Option<(u32, usize)>) -> Value {
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": pos_len}],
        "accessors": [{"bufferView": 0, "componentType": ctype, "normalized": normalized, "count": 3, "type": "VEC3"}],
    });
    if let Some((ictype, off)) = index {
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"buffer": 0, "byteOffset": off, "byteLength": 6}));
        doc["accessors"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"bufferView": 1, "componentType": ictype, "count": 3, "type": "SCALAR"}));
        doc["meshes"][0]["primitives"][0]["indices"] = Value::from(1);
    }
    doc
}

#[test]
fn quantized_positions_are_decoded_not_panicked_on() {
    // KHR_mesh_quantization: normalized i16 positions (c / 32767), padded to 4-byte elements.
    let dir = scratch("quant");
    let vals: [[i16; 4]; 3] = [[0, 0, 0, 0], [32767, 0, 0, 0], [0, -32767, 16384, 0]];
    let bin: Vec<u8> = vals.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
    let mut doc = triangle_doc(5122, true, bin.len(), None);
    doc["bufferViews"][0]["byteStride"] = Value::from(8);
    doc["extensionsUsed"] = serde_json::json!(["KHR_mesh_quantization"]);
    doc["extensionsRequired"] = serde_json::json!(["KHR_mesh_quantization"]);
    let s = load_ok(&write_gltf(&dir, "quantized.gltf", doc, &bin)).scene;
    let p = &s.meshes[0].positions;
    assert_eq!(p[1], Vec3::X);
    assert_eq!(p[2], Vec3::new(0.0, -1.0, 16384.0 / 32767.0));
}

#[test]
fn gltf_errors_name_the_file_and_the_problem() {
    let dir = scratch("gltf-errors");
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let tri = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);

    // An index past the vertex count.
    let mut bin = tri.clone();
    bin.extend([0u16, 1, 7].iter().flat_map(|v| v.to_le_bytes()));
    let e = load_err(&write_gltf(&dir, "bad-index.gltf", triangle_doc(5126, false, 36, Some((5123, 36))), &bin));
    assert!(e.contains("index 2 is 7") && e.contains("3 vertices"), "{e}");

    // An accessor whose elements run past its buffer view; with a billion, the triangle cap
    // refuses it before anything is read.
    let mut doc = triangle_doc(5126, false, 36, None);
    doc["accessors"][0]["count"] = Value::from(999);
    let e = load_err(&write_gltf(&dir, "long-count.gltf", doc.clone(), &tri));
    assert!(e.contains("999 elements") && e.contains("do not fit"), "{e}");
    doc["accessors"][0]["count"] = Value::from(1_000_000_000u64);
    let e = load_err(&write_gltf(&dir, "huge-count.gltf", doc, &tri));
    assert!(e.contains("333333333 triangles, more than the limit of 50000000"), "{e}");

    // A buffer view past its buffer.
    let mut doc = triangle_doc(5126, false, 36, None);
    doc["bufferViews"][0]["byteOffset"] = Value::from(4000);
    let e = load_err(&write_gltf(&dir, "view-past-buffer.gltf", doc, &tri));
    assert!(e.contains("runs past the end of buffer 0"), "{e}");

    // A required extension that is not supported is named.
    let mut doc = triangle_doc(5126, false, 36, None);
    doc["extensionsUsed"] = serde_json::json!(["EXT_meshopt_compression"]);
    doc["extensionsRequired"] = serde_json::json!(["EXT_meshopt_compression"]);
    let e = load_err(&write_gltf(&dir, "meshopt.gltf", doc, &tri));
    assert!(e.contains("requires extension EXT_meshopt_compression"), "{e}");

    // A node that is its own child.
    let mut doc = triangle_doc(5126, false, 36, None);
    doc["nodes"][0]["children"] = serde_json::json!([0]);
    let e = load_err(&write_gltf(&dir, "cycle.gltf", doc, &tri));
    assert!(e.contains("node 0 appears twice in the scene's hierarchy"), "{e}");

    // NaN positions: loaded, left out and counted.
    let mut nan = tri.clone();
    nan[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
    let mut doc = triangle_doc(5126, false, 72, None);
    doc["accessors"][0]["count"] = Value::from(6);
    nan.extend(f32s(&[0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0]));
    let l = load_ok(&write_gltf(&dir, "nan.gltf", doc, &nan));
    assert_eq!(l.scene.counts().non_finite_triangles, 1);
    assert!(l.report.warnings.iter().any(|w| w.contains("NaN")), "{:?}", l.report.warnings);

    // Malformed JSON, a missing .bin, a scene index out of range, an undecodable image.
    let text = std::fs::read_to_string(assets().join("hierarchy.gltf")).unwrap();
    let p = dir.join("truncated.gltf");
    std::fs::write(&p, &text[..text.len() / 2]).unwrap();
    assert!(load_err(&p).contains("malformed glTF JSON"));
    let p = dir.join("lonely.gltf");
    std::fs::write(&p, &text).unwrap();
    let e = load_err(&p);
    assert!(e.contains("buffer 0") && e.contains("cannot read") && e.contains("hierarchy.bin"), "{e}");
    let e = load(&assets().join("hierarchy.gltf"), &LoadOptions { scene_index: Some(3), ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("--scene-index 3") && e.contains("1 scene"), "{e}");
    std::fs::copy(assets().join("hierarchy.bin"), dir.join("hierarchy.bin")).unwrap();
    std::fs::write(dir.join("quadrants.png"), b"\x89PNG\r\n\x1a\n but not really").unwrap();
    let e = load_err(&p);
    assert!(e.contains("image 0 (quadrants.png)") && e.contains("cannot read the image header"), "{e}");
}

#[test]
fn obj_problems_are_warnings_or_errors_as_documented() {
    let dir = scratch("obj-errors");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";
    // A missing .mtl: warning and the default material.
    let l = load_ok(&write("no-mtl.obj", &format!("mtllib gone.mtl\n{quad}usemtl red\nf 1 2 3 4\n")));
    assert_eq!(l.scene.materials.len(), 1);
    assert_eq!(l.scene.materials[0].name, "default");
    assert!(l.report.warnings.iter().any(|w| w.contains("gone.mtl")), "{:?}", l.report.warnings);
    // A missing texture: warning, the material keeps Kd.
    std::fs::write(dir.join("tex.mtl"), "newmtl t\nKd 0.5\nmap_Kd -s 2 2 missing.png\n").unwrap();
    let l = load_ok(&write("no-tex.obj", &format!("mtllib tex.mtl\n{quad}usemtl t\nf 1 2 3 4\n")));
    assert_eq!(l.scene.materials[0].base_color, Color::splat(0.5));
    assert!(l.scene.materials[0].base_color_texture.is_none());
    assert!(l.report.warnings.iter().any(|w| w.contains("missing.png")), "{:?}", l.report.warnings);
    // A texture that exists but does not decode: an error naming it.
    std::fs::write(dir.join("junk.png"), b"this is not a PNG").unwrap();
    std::fs::write(dir.join("junk.mtl"), "newmtl t\nmap_Kd junk.png\n").unwrap();
    let p = write("junk-tex.obj", &format!("mtllib junk.mtl\n{quad}usemtl t\nf 1 2 3 4\n"));
    let e = load(&p, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("junk.png") && e.contains("junk-tex.obj") && e.contains("not an image in a known format"),
        "{e}"
    );
    // Out-of-range faces: an error with the line number.
    let e = load_err(&write("bad-face.obj", &format!("{quad}f 1 2 9\n")));
    assert!(e.contains("line 5") && e.contains("vertex index 9"), "{e}");
    // NaN and zero-area triangles are counted, not rendered.
    let l =
        load_ok(&write("defects.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nv 2 0 0\nf 1 2 3\nf 1 2 4\nf 1 2 5\n"));
    let c = l.scene.counts();
    assert_eq!((c.triangles, c.non_finite_triangles, c.zero_area_triangles), (3, 1, 1));
    // Nothing to render.
    assert!(load_err(&write("empty.obj", "# nothing\nv 0 0 0\n")).contains("no triangles"));
    assert!(load_err(&write("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")).contains("none of its 1 triangles"));
    // Line elements are skipped, not turned into triangles (tobj would).
    let l = load_ok(&write("lines.obj", &format!("{quad}l 1 2 3\nf 1 2 3\n")));
    assert_eq!(l.scene.counts().triangles, 1);
}

#[test]
fn references_outside_the_folder_and_limits() {
    let dir = scratch("confine");
    let inner = dir.join("model");
    std::fs::create_dir_all(&inner).unwrap();
    std::fs::copy(assets().join("hierarchy.bin"), dir.join("hierarchy.bin")).unwrap();
    std::fs::copy(assets().join("quadrants.png"), inner.join("quadrants.png")).unwrap();
    let mut doc: Value =
        serde_json::from_str(&std::fs::read_to_string(assets().join("hierarchy.gltf")).unwrap()).unwrap();
    doc["buffers"][0]["uri"] = Value::from("../hierarchy.bin");
    let p = inner.join("escape.gltf");
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    let e = load_err(&p);
    assert!(e.contains("outside the asset's folder"), "{e}");
    let opts = LoadOptions { allow_external_files: true, ..Default::default() };
    check_hierarchy(&load(&p, &opts).unwrap().scene);
    // An MTL outside the folder is refused with an error (a missing one is only a warning).
    std::fs::write(dir.join("outside.mtl"), "newmtl m\nKd 1 0 0\n").unwrap();
    let o = inner.join("escape.obj");
    std::fs::write(&o, "mtllib ../outside.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n").unwrap();
    let e = load_err(&o);
    assert!(e.contains("mtllib '../outside.mtl'") && e.contains("outside the asset's folder"), "{e}");
    let l = load(&o, &opts).unwrap();
    assert_eq!(l.scene.materials[0].name, "m");
    // Triangle and texture caps.
    let limits = prtracer::load::limits::LoadLimits { max_triangles: 10, ..Default::default() };
    let e =
        load(&assets().join("materials.obj"), &LoadOptions { limits, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("34 triangles") && e.contains("limit of 10"), "{e}");
    let e =
        load(&assets().join("hierarchy.glb"), &LoadOptions { limits, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("18 triangles, more than the limit of 10"), "{e}");
    let limits = prtracer::load::limits::LoadLimits { max_texture_pixels: 100, ..Default::default() };
    let e =
        load(&assets().join("hierarchy.gltf"), &LoadOptions { limits, ..Default::default() }).unwrap_err().to_string();
    assert!(e.contains("32 × 32 = 1024 pixels, more than the limit of 100"), "{e}");
}

#[test]
fn wrong_extensions_and_missing_files() {
    let dir = scratch("sniff");
    let copy = |from: &str, to: &str| {
        let p = dir.join(to);
        std::fs::copy(assets().join(from), &p).unwrap();
        p
    };
    assert!(load_err(&copy("quadrants.png", "image.obj")).contains("PNG image"));
    assert!(load_err(&copy("hierarchy.glb", "binary.gltf")).contains("rename it to .glb"));
    assert!(load_err(&copy("hierarchy.gltf", "json.glb")).contains("rename it to .gltf"));
    assert!(load_err(&copy("materials.obj", "text.glb")).contains("but the content is text"));
    assert!(load_err(&copy("materials.obj", "model.fbx")).contains("unsupported scene format"));
    // A missing file: an I/O error of kind "not found" (its text is the operating system's).
    assert!(load_err(&dir.join("absent.obj")).contains("absent.obj"));
    match load(&dir.join("absent.obj"), &LoadOptions::default()).err() {
        Some(prtracer::Error::Io { error, .. }) => assert_eq!(error.kind(), std::io::ErrorKind::NotFound, "{error}"),
        other => panic!("absent.obj: expected a not-found I/O error, got {other:?}"),
    }
    std::fs::write(dir.join("zero.glb"), b"").unwrap();
    assert!(load_err(&dir.join("zero.glb")).contains("the file is empty"));
}

#[test]
fn cli_info_and_render_report_loader_problems() {
    let exe = env!("CARGO_BIN_EXE_prtracer");
    let o = std::process::Command::new(exe).args(["info"]).arg(assets().join("hierarchy.glb")).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(out.contains("cameras: 1") && out.contains("W/sr") && out.contains("from glTF material"), "{out}");
    let dir = scratch("cli");
    std::fs::write(dir.join("broken.gltf"), "{\"asset\": ").unwrap();
    let o = std::process::Command::new(exe)
        .args(["render", "broken.gltf", "-o", "x.png"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && err.contains("broken.gltf")
            && err.contains("malformed glTF JSON")
            && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn shared_models_load_with_their_documented_counts_and_bounds() {
    let Some(d) = shared_models() else { return };
    // (file, triangles, bounds min, max) from ../shared/models/README.md.
    let cases: &[(&str, usize, [f32; 3], [f32; 3])] = &[
        ("Duck/Duck.glb", 4212, [-0.692985, 0.099294, -0.613282], [0.961799, 1.6397, 0.539252]),
        ("Avocado/Avocado.gltf", 682, [-0.021281, -0.000048, -0.013809], [0.021281, 0.062848, 0.013809]),
        // With its non-unit quaternion normalized.
        ("Cameras/Cameras.gltf", 2, [0.0, 0.0, -0.6], [1.0, 0.8, 0.0]),
        ("stanford-bunny/stanford-bunny.obj", 69451, [-0.09469, 0.032987, -0.061874], [0.061009, 0.187321, 0.0588]),
        ("sponza-dabrovic/sponza.obj", 66454, [-17.40276, -0.906689, -7.798512], [17.41724, 15.653312, 7.801489]),
    ];
    for &(file, tris, lo, hi) in cases {
        let p = d.join(file);
        if !p.is_file() {
            eprintln!("note: {file} is absent; skipped");
            continue;
        }
        let s = load_ok(&p).scene;
        assert_eq!(s.counts().triangles, tris, "{file}");
        let b = s.bounds();
        let tol = 1e-4 * (Vec3A::from_array(hi) - Vec3A::from_array(lo)).length().max(1.0);
        assert!((b.min - Vec3A::from_array(lo)).abs().max_element() < tol, "{file}: min {} vs {lo:?}", b.min);
        assert!((b.max - Vec3A::from_array(hi)).abs().max_element() < tol, "{file}: max {} vs {hi:?}", b.max);
        match file {
            "Duck/Duck.glb" => {
                assert_eq!((s.counts().textures, s.cameras.len()), (1, 1));
                assert!(!s.meshes[0].uvs.is_empty() && !s.meshes[0].normals.is_empty());
            }
            // Base colour, metallicRoughness and normal textures; TANGENT supplied.
            "Avocado/Avocado.gltf" => {
                assert_eq!(s.counts().textures, 3);
                assert!(!s.meshes[0].tangents.is_empty() && !s.meshes[0].tangents_generated);
            }
            "Cameras/Cameras.gltf" => {
                assert_eq!(s.cameras.len(), 2);
                assert!(matches!(s.cameras[1].projection, prtracer::Projection::Orthographic { xmag: 1.0, ymag: 1.0 }));
                assert!((s.cameras[0].eye - Vec3A::new(0.5, 0.5, 3.0)).length() < 1e-6);
            }
            "sponza-dabrovic/sponza.obj" => assert!(s.meshes.len() >= 34, "one mesh per group: {}", s.meshes.len()),
            _ => {}
        }
        let _ = Vec2::ZERO;
    }
}

/// A 2×1 PNG (red, blue) for the variant tests, as bytes.
fn tiny_png() -> Vec<u8> {
    let img =
        image::RgbImage::from_fn(2, 1, |x, _| if x == 0 { image::Rgb([255, 0, 0]) } else { image::Rgb([0, 0, 255]) });
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    bytes
}

/// The warnings that mention `what`.
fn warnings_about<'a>(l: &'a Loaded, what: &str) -> Vec<&'a String> {
    l.report.warnings.iter().filter(|w| w.contains(what)).collect()
}

#[test]
fn obj_material_on_faces_with_and_without_vt_gets_a_texture_less_variant() {
    let dir = scratch("obj-variants");
    std::fs::write(dir.join("tex.png"), tiny_png()).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl wood\nKd 0.5 0.5 0.5\nmap_Kd tex.png\n").unwrap();
    // One `usemtl`, four groups: two with vt, two without (with and without vn, which a base colour
    // texture does not use).
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nusemtl wood\n\
               g with_uv\nf 1/1 2/2 3/3\ng without_uv\nf 1 2 3\n\
               g with_uv_and_vn\nf 1/1/1 2/2/1 3/3/1\ng without_uv_with_vn\nf 1//1 2//1 3//1\n";
    std::fs::write(dir.join("variants.obj"), obj).unwrap();
    let l = load_ok(&dir.join("variants.obj"));
    let s = &l.scene;
    assert_eq!(s.materials.len(), 2, "{:?}", l.report.material_sources);
    let textured = mesh(s, "with_uv").material;
    let plain = mesh(s, "without_uv").material;
    assert_ne!(textured, plain);
    assert_eq!(mesh(s, "with_uv_and_vn").material, textured);
    assert_eq!(mesh(s, "without_uv_with_vn").material, plain);
    let (t, p) = (&s.materials[textured as usize], &s.materials[plain as usize]);
    assert_eq!((t.name.as_str(), p.name.as_str()), ("wood", "wood"));
    assert_eq!(t.base_color_texture.as_ref().map(|t| t.texture.name.as_str()), Some("tex.png"));
    assert!(p.base_color_texture.is_none());
    assert_eq!((t.base_color, p.base_color), (Color::splat(0.5), Color::splat(0.5)));
    assert_eq!(l.report.warnings.len(), 1, "{:?}", l.report.warnings);
    let w = &l.report.warnings[0];
    assert!(w.contains("material 'wood'") && w.contains("mesh 'without_uv'") && w.contains("(vt)"), "{w}");
    // `info`: one line per scene material; the variant says what it dropped.
    let src = &l.report.material_sources;
    assert!(!src[textured as usize].contains("variant"), "{}", src[textured as usize]);
    assert!(src[plain as usize].ends_with("; variant for meshes without texture coordinates (vt): map_Kd dropped"));
}

/// A 2×1 RGB PNG of a tangent-space normal map (both texels (128, 128, 255): straight up).
fn flat_normal_png() -> Vec<u8> {
    png_rgb(2, 1, |_, _| [128, 128, 255])
}

/// A `w`×`h` RGB PNG with texel (x, y) = `f(x, y)` (y = 0 the top row).
fn png_rgb(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> Vec<u8> {
    let img = image::RgbImage::from_fn(w, h, |x, y| image::Rgb(f(x, y)));
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    bytes
}

#[test]
fn obj_bump_maps_get_tangents_or_are_dropped_once_per_material() {
    let dir = scratch("obj-bump");
    std::fs::write(dir.join("bricks.png"), flat_normal_png()).unwrap();
    std::fs::write(dir.join("n.png"), flat_normal_png()).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl bumpy\nKd 0.5\nbump -bm 0.5 bricks.png\nnewmtl normy\nnorm n.png\n")
        .unwrap();
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nusemtl bumpy\n\
               g full\nf 1/1/1 2/2/1 3/3/1\ng no_vn\nf 1/1 2/2 3/3\ng no_vn_either\nf 1/3 2/2 3/1\n\
               usemtl normy\ng bare\nf 1 2 3\n";
    std::fs::write(dir.join("bump.obj"), obj).unwrap();
    let l = load_ok(&dir.join("bump.obj"));
    let w = &l.report.warnings;
    // `full` has vn and vt: MikkTSpace tangents (u along +x: t = +x, w = +1) and the map, -bm 0.5.
    let full = mesh(&l.scene, "full");
    assert!(full.tangents_generated, "{w:?}");
    assert!((full.tangents[0] - glam::Vec4::new(1.0, 0.0, 0.0, 1.0)).length() < 1e-6, "{}", full.tangents[0]);
    let normal = l.scene.materials[full.material as usize].maps.normal.as_ref().expect("the normal map");
    assert_eq!((normal.slot.texture.name.as_str(), normal.scale), ("bricks.png", 0.5));
    let dropped = warnings_about(&l, "dropped on mesh");
    assert_eq!(dropped.len(), 2, "{w:?}");
    assert!(dropped[0].starts_with("material 'bumpy': bump map 'bricks.png'") && dropped[0].contains("'no_vn'"));
    assert!(dropped[0].ends_with("it has no normals (vn) to generate MikkTSpace tangents from"), "{}", dropped[0]);
    assert!(dropped[1].starts_with("material 'normy': bump map 'n.png'") && dropped[1].contains("'bare'"));
    assert!(dropped[1].contains("no texture coordinates (vt)"), "{}", dropped[1]);
    // The variants: bumpy as written and for meshes without vn, normy only as the variant.
    assert_eq!(l.scene.materials.len(), 3, "{:?}", l.report.material_sources);
    assert_eq!(mesh(&l.scene, "no_vn").material, mesh(&l.scene, "no_vn_either").material);
    assert_ne!(mesh(&l.scene, "no_vn").material, mesh(&l.scene, "full").material);
    assert!(l.scene.materials[mesh(&l.scene, "no_vn").material as usize].maps.normal.is_none());
}

#[test]
fn gltf_material_on_primitives_with_and_without_its_texcoord_gets_a_texture_less_variant() {
    let dir = scratch("gltf-variants");
    let png = format!("data:image/png;base64,{}", base64_shim::encode(&tiny_png()));
    let positions: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let uvs: [f32; 6] = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0];
    let bin: Vec<u8> = positions.iter().chain(&uvs).flat_map(|v| v.to_le_bytes()).collect();
    let prim = |uv: bool, material: u32| {
        let mut a = serde_json::json!({"POSITION": 0});
        if uv {
            a["TEXCOORD_0"] = Value::from(1);
        }
        serde_json::json!({"attributes": a, "material": material})
    };
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "quad", "primitives": [
            prim(true, 0), prim(false, 0), prim(true, 0), prim(true, 1), prim(true, 2), prim(false, 2)
        ]}],
        "materials": [
            {"name": "tex", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "baseColorTexture": {"index": 0}}},
            {"name": "tex1", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}},
            {"name": "bumpy", "normalTexture": {"index": 0}}
        ],
        "textures": [{"source": 0}],
        "images": [{"uri": png}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}
        ],
    });
    let l = load_ok(&write_gltf(&dir, "variants.gltf", doc, &bin));
    let s = &l.scene;
    let m = |name: &str| mesh(s, name).material;
    // tex: quad/0 and quad/2 (TEXCOORD_0) share it, quad/1 gets the texture-less variant.
    assert_eq!(m("quad/0"), m("quad/2"));
    assert_ne!(m("quad/0"), m("quad/1"));
    assert!(s.materials[m("quad/0") as usize].base_color_texture.is_some());
    let plain = &s.materials[m("quad/1") as usize];
    assert_eq!(
        (plain.name.as_str(), plain.base_color, plain.base_color_texture.is_none()),
        ("tex", Color::splat(0.5), true)
    );
    let w = warnings_about(&l, "material 0 'tex'");
    assert_eq!(w.len(), 1, "{:?}", l.report.warnings);
    assert!(w[0].contains("baseColorTexture 'image 0' dropped on mesh 'quad/1'") && w[0].contains("no TEXCOORD_0"));
    // tex1 reads TEXCOORD_1, which quad/3 lacks though it has TEXCOORD_0.
    assert!(s.materials[m("quad/3") as usize].base_color_texture.is_none());
    let w = warnings_about(&l, "material 1 'tex1'");
    assert!(w.len() == 1 && w[0].contains("mesh 'quad/3'") && w[0].contains("no TEXCOORD_1"), "{w:?}");
    // bumpy: no primitive has NORMAL or TANGENT (so no tangents can be generated); quad/4 lacks
    // the frame, quad/5 also the uv set: two variants without the normal map, one warning each.
    assert_ne!(m("quad/4"), m("quad/5"));
    assert!(s.materials[m("quad/4") as usize].maps.normal.is_none());
    assert!(s.materials[m("quad/5") as usize].maps.normal.is_none());
    let w = warnings_about(&l, "material 2 'bumpy':");
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(w[0].contains("normalTexture 'image 0' dropped on mesh 'quad/4'"), "{}", w[0]);
    assert!(w[0].contains("no TANGENT, and no NORMAL to generate"), "{}", w[0]);
    assert!(w[1].contains("mesh 'quad/5'") && w[1].contains("no TEXCOORD_0"), "{}", w[1]);
    // One info line per scene material: tex, its variant, tex1's variant, bumpy's two variants.
    assert_eq!(s.materials.len(), 5);
    let src = &l.report.material_sources;
    assert_eq!(src.len(), 5);
    assert!(src[m("quad/1") as usize].ends_with("; variant for meshes without TEXCOORD_0: baseColorTexture dropped"));
    assert!(
        src[m("quad/4") as usize].ends_with("without TANGENT or NORMAL: normalTexture dropped"),
        "{}",
        src[m("quad/4") as usize]
    );
}

#[test]
fn shared_models_have_what_their_materials_use() {
    let Some(d) = shared_models() else { return };
    let files = [
        "Duck/Duck.glb",
        "Avocado/Avocado.gltf",
        "Cameras/Cameras.gltf",
        "khronos/EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb",
        "khronos/Fox/glTF-Binary/Fox.glb",
        "khronos/NormalTangentMirrorTest/glTF-Binary/NormalTangentMirrorTest.glb",
        "khronos/TextureTransformMultiTest/glTF-Binary/TextureTransformMultiTest.glb",
        "khronos/TextureTransformTest/glTF/TextureTransformTest.gltf",
        "khronos/ToyCar/glTF/ToyCar.gltf",
        "khronos/TransmissionRoughnessTest/glTF-Binary/TransmissionRoughnessTest.glb",
    ];
    for file in files {
        let p = d.join(file);
        if !p.is_file() {
            eprintln!("note: {file} is absent; skipped");
            continue;
        }
        let l = load_ok(&p);
        let w = &l.report.warnings;
        assert!(!w.iter().any(|w| w.contains("dropped on mesh") || w.contains("could not apply")), "{file}: {w:?}");
        assert!(!l.report.material_sources.iter().any(|s| s.contains("variant")), "{file}");
        assert_eq!(l.report.material_sources.len(), l.scene.materials.len(), "{file}");
    }
}

/// Base64 for building data URIs in tests (RFC 4648, with padding), written out here so the
/// test does not check the loader's decoder against itself.
mod base64_shim {
    pub fn encode(data: &[u8]) -> String {
        const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
        for c in data.chunks(3) {
            let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
            let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
            for k in 0..4 {
                if k <= c.len() {
                    s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
                } else {
                    s.push('=');
                }
            }
        }
        s
    }
}

/// Builds the binary buffer, buffer views and accessors of a synthetic glTF.
#[derive(Default)]
struct GltfData {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl GltfData {
    /// An accessor of `count` elements of `ty` made of `bytes` (component type `component`).
    fn accessor(&mut self, bytes: &[u8], component: u32, normalized: bool, count: usize, ty: &str) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        self.views.push(serde_json::json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        let mut a = serde_json::json!({"bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": ty});
        if normalized {
            a["normalized"] = Value::from(true);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn floats(&mut self, v: &[f32], ty: &str) -> usize {
        let n = match ty {
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
        self.accessor(&bytes, 5126, false, v.len() / n, ty)
    }

    /// The unit quad (0,0)–(1,1) in z = 0 facing +z, with glTF uvs (x, 1 − y) as TEXCOORD_0,
    /// two triangles (0, 1, 2) and (0, 2, 3): the attributes of a primitive.
    fn quad(&mut self) -> Value {
        let position = self.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        let normal = self.floats(&[0.0, 0.0, 1.0].repeat(4), "VEC3");
        let uv = self.floats(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "VEC2");
        serde_json::json!({"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv})
    }

    fn indices(&mut self) -> usize {
        let idx: [u16; 6] = [0, 1, 2, 0, 2, 3];
        let bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        self.accessor(&bytes, 5123, false, 6, "SCALAR")
    }

    /// A document with one node per primitive (node k at x = 2k, each its own mesh `names[k]`).
    fn doc(&self, prims: Vec<(&str, Value)>, materials: Value, textures: Value, images: Value) -> Value {
        let nodes: Vec<Value> = (0..prims.len())
            .map(|k| serde_json::json!({"mesh": k, "translation": [2.0 * k as f32, 0.0, 0.0]}))
            .collect();
        let meshes: Vec<Value> =
            prims.into_iter().map(|(name, p)| serde_json::json!({"name": name, "primitives": [p]})).collect();
        serde_json::json!({
            "asset": {"version": "2.0"},
            "extensionsUsed": ["KHR_texture_transform", "KHR_materials_unlit"],
            "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "textures": textures,
            "images": images,
            "samplers": [{"magFilter": 9728, "minFilter": 9728}],
            "bufferViews": self.views,
            "accessors": self.accessors,
        })
    }
}

/// A PNG data URI of a `w`×`h` RGB image.
fn png_uri(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> String {
    format!("data:image/png;base64,{}", base64_shim::encode(&png_rgb(w, h, f)))
}

/// The 2×2 quadrant image: red top left, green top right, blue bottom left, white bottom right.
fn quadrants(x: u32, y: u32) -> [u8; 3] {
    [[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]][y as usize][x as usize]
}

/// The intersection of the ray straight down −z onto the quad of node `k` at its point (x, y).
fn hit_quad(s: &prtracer::PreparedScene, k: usize, x: f32, y: f32) -> prtracer::Intersection<'_> {
    let ray = Ray::new(Vec3A::new(2.0 * k as f32 + x, y, 5.0), -Vec3A::Z);
    s.intersect(&ray).unwrap_or_else(|| panic!("the ray at ({x}, {y}) misses quad {k}"))
}

fn close(a: Color, b: Color, tol: f32) -> bool {
    (a.r - b.r).abs() < tol && (a.g - b.g).abs() < tol && (a.b - b.b).abs() < tol
}

/// sRGB → linear (IEC 61966-2-1), written out here rather than taken from the crate.
fn srgb(byte: u8) -> f32 {
    let c = byte as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[test]
fn gltf_vertex_colours_multiply_the_base_colour() {
    // VertexColorTest's design: the test half (vertex colours) must look like the pass half (the
    // same colour from a texture). Quads: 0 u8 RGBA, 1 float RGB, 2 u16 RGB (equal to the sRGB
    // texel (188, 64, 32) of quad 3, decoded), 3 textured, 4 u8 RGBA per-vertex gradient, 5 the
    // gradient on an unlit material.
    let dir = scratch("vertex-colours");
    let mut d = GltfData::default();
    let idx = d.indices();
    let prim = |d: &mut GltfData, colour: Option<usize>, material: u32| {
        let mut a = d.quad();
        if let Some(c) = colour {
            a["COLOR_0"] = Value::from(c);
        }
        serde_json::json!({"attributes": a, "indices": idx, "material": material})
    };
    let u8_rgba = d.accessor(&[255, 128, 0, 64].repeat(4), 5121, true, 4, "VEC4");
    let f_rgb = d.floats(&[0.25, 0.5, 1.0].repeat(4), "VEC3");
    let texel = [188u8, 64, 32];
    let lin = texel.map(srgb);
    let u16s: Vec<u8> =
        lin.iter().flat_map(|&c| ((c * 65535.0).round() as u16).to_le_bytes()).collect::<Vec<_>>().repeat(4);
    let u16_rgb = d.accessor(&u16s, 5123, true, 4, "VEC3");
    // Corner colours: vertex 0 red, 2 blue, 1 and 3 green (alpha 255 except vertex 2: 0).
    let grad = d.accessor(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 0, 0, 255, 0, 255], 5121, true, 4, "VEC4");
    let prims = vec![
        ("u8", prim(&mut d, Some(u8_rgba), 0)),
        ("float", prim(&mut d, Some(f_rgb), 0)),
        ("u16", prim(&mut d, Some(u16_rgb), 1)),
        ("textured", prim(&mut d, None, 2)),
        ("gradient", prim(&mut d, Some(grad), 1)),
        ("unlit", prim(&mut d, Some(grad), 3)),
    ];
    let materials = serde_json::json!([
        {"name": "half", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 1.0, 1.0, 0.5]}},
        {"name": "white"},
        {"name": "texture", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
        {"name": "unlit", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0]}, "extensions": {"KHR_materials_unlit": {}}}
    ]);
    let doc = d.doc(
        prims,
        materials,
        serde_json::json!([{"source": 0}]),
        serde_json::json!([{"uri": png_uri(1, 1, |_, _| texel)}]),
    );
    let l = load_ok(&write_gltf(&dir, "colours.gltf", doc, &d.bin));
    assert!(l.report.warnings.is_empty(), "{:?}", l.report.warnings);
    assert_eq!(mesh(&l.scene, "u8").colors.len(), 4);
    let s = l.scene.prepare(&AccelConfig::default()).unwrap();
    let seen = |k: usize, x: f32, y: f32| {
        let is = hit_quad(&s, k, x, y);
        let p = is.point();
        (is.material.evaluate(&p), is.material.alpha_at(&p))
    };
    // u8 normalized: c/255; factor (0.5, 1, 1, 0.5).
    let (u8s, a) = seen(0, 0.5, 0.5);
    assert!(close(u8s.base_color, Color::new(0.5, 128.0 / 255.0, 0.0), 1e-6), "{}", u8s.base_color);
    assert!((a - 0.5 * 64.0 / 255.0).abs() < 1e-6, "{a}");
    let (f, a) = seen(1, 0.5, 0.5);
    assert!(close(f.base_color, Color::new(0.125, 0.5, 1.0), 1e-6) && a == 0.5, "{} {a}", f.base_color);
    // The test half (u16 vertex colour) matches the pass half (the texture).
    let (test, _) = seen(2, 0.5, 0.5);
    let (pass, _) = seen(3, 0.5, 0.5);
    assert!(close(test.base_color, Color::new(lin[0], lin[1], lin[2]), 1e-4), "{}", test.base_color);
    assert!(close(test.base_color, pass.base_color, 1e-4), "{} vs {}", test.base_color, pass.base_color);
    // The gradient at (0.25, 0.25) of triangle (0, 1, 2) = 0.75·vertex 0 + 0.25·vertex 2
    // (barycentrics: p = (u + v, v) for v1 = (1, 0), v2 = (1, 1)): (0.75, 0, 0.25), alpha 0.75.
    let (g, a) = seen(4, 0.25 + 0.0, 0.25);
    assert!(close(g.base_color, Color::new(0.75, 0.0, 0.25), 1e-5) && (a - 0.75).abs() < 1e-5, "{} {a}", g.base_color);
    // Unlit: base colour factor × vertex colour is emitted, nothing is lit.
    let is = hit_quad(&s, 5, 0.25, 0.25);
    let u = is.material.evaluate(&is.point());
    assert!(is.material.unlit && close(u.emission, Color::new(0.375, 0.0, 0.125), 1e-5), "{}", u.emission);
    assert_eq!(is.material.direct_weight(&u), 0.0);
}

#[test]
fn gltf_slots_read_their_own_set_through_their_own_transform() {
    // TextureTransformTest/MultiTest logic on one quad. TEXCOORD_1 mirrors u: uv1 = (1 − u, v).
    // At the quad point (0.25, 0.75): glTF uv0 = (0.25, 0.25), uv1 = (0.75, 0.25).
    // baseColorTexture, texCoord 1, offset (0.5, 0): (1.25, 0.25) → wraps to (0.25, 0.25): red
    //   (without the transform green, through set 0 green as well).
    // emissiveTexture, texCoord 0 overridden to 1 by the transform, rotation 90°, offset (0.5, 1):
    //   R·(0.75, 0.25) = (c·x + s·y, −s·x + c·y) = (0.25, −0.75), + offset = (0.75, 0.25): green
    //   (no rotation: red; rotated the other way: blue; no override, set 0: white).
    // occlusionTexture reads TEXCOORD_2: warned and absent.
    let dir = scratch("uv-sets");
    let mut d = GltfData::default();
    let idx = d.indices();
    let mut a = d.quad();
    a["TEXCOORD_1"] = Value::from(d.floats(&[1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0], "VEC2"));
    let prim = serde_json::json!({"attributes": a, "indices": idx, "material": 0});
    let mut b = d.quad();
    b.as_object_mut().unwrap().remove("TEXCOORD_1");
    let bare = serde_json::json!({"attributes": b, "indices": idx, "material": 0});
    let materials = serde_json::json!([{
        "name": "sets",
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}}}},
        "emissiveFactor": [1.0, 1.0, 1.0],
        "emissiveTexture": {"index": 0, "texCoord": 0,
            "extensions": {"KHR_texture_transform": {"texCoord": 1, "rotation": std::f32::consts::FRAC_PI_2, "offset": [0.5, 1.0]}}},
        "occlusionTexture": {"index": 0, "texCoord": 2}
    }]);
    let doc = d.doc(
        vec![("two sets", prim), ("one set", bare)],
        materials,
        serde_json::json!([{"source": 0, "sampler": 0}]),
        serde_json::json!([{"uri": png_uri(2, 2, quadrants)}]),
    );
    let l = load_ok(&write_gltf(&dir, "sets.gltf", doc, &d.bin));
    let w = &l.report.warnings;
    assert!(w.iter().any(|w| w.contains("TEXCOORD_2") && w.contains("occlusionTexture (texCoord 2)")), "{w:?}");
    assert_eq!(mesh(&l.scene, "two sets").uvs1.len(), 4);
    let dropped: Vec<String> = warnings_about(&l, "dropped on mesh 'one set'").into_iter().cloned().collect();
    let w = w.clone();
    let s = l.scene.prepare(&AccelConfig::default()).unwrap();
    let is = hit_quad(&s, 0, 0.25, 0.75);
    assert!(is.material.maps.occlusion.is_none());
    let e = is.material.evaluate(&is.point());
    assert!(close(e.base_color, RED, 1e-6), "base colour {}", e.base_color);
    assert!(close(e.emission, GREEN, 1e-6), "emission {}", e.emission);
    // The quad without TEXCOORD_1 gets the variant without both slots, with one warning.
    let is = hit_quad(&s, 1, 0.25, 0.75);
    assert!(is.material.base_color_texture.is_none() && is.material.maps.emission.is_none());
    assert_eq!(dropped.len(), 1, "{w:?}");
    assert!(dropped[0].contains("baseColorTexture 'image 0' and emissiveTexture 'image 0'"), "{}", dropped[0]);
}

#[test]
fn gltf_metallic_roughness_is_linear_b_and_g_at_texel_centres() {
    // A 2×2 metallicRoughness texture (R, G, B): top left (0, 51, 255), top right (0, 255, 0),
    // bottom left (0, 102, 153), bottom right (0, 204, 51), read as data (no sRGB decoding):
    // metallic = 0.5 × B/255, roughness = 0.8 × G/255 (glTF 2.0 §3.9.2).
    let dir = scratch("metal-rough");
    let texels = [[[0, 51, 255], [0, 255, 0]], [[0, 102, 153], [0, 204, 51]]];
    let mut d = GltfData::default();
    let idx = d.indices();
    let a = d.quad();
    let prim = serde_json::json!({"attributes": a, "indices": idx, "material": 0});
    let materials = serde_json::json!([{"name": "mr", "pbrMetallicRoughness": {
        "metallicFactor": 0.5, "roughnessFactor": 0.8, "metallicRoughnessTexture": {"index": 0}}}]);
    let doc = d.doc(
        vec![("quad", prim)],
        materials,
        serde_json::json!([{"source": 0, "sampler": 0}]),
        serde_json::json!([{"uri": png_uri(2, 2, |x, y| texels[y as usize][x as usize])}]),
    );
    let s = load_ok(&write_gltf(&dir, "mr.gltf", doc, &d.bin)).scene.prepare(&AccelConfig::default()).unwrap();
    // Texel (x, y) (y = 0 the top row) has its centre at glTF uv (0.25 + x/2, 0.25 + y/2), i.e. at
    // the quad point (0.25 + x/2, 0.75 − y/2).
    for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let [_, g, b] = texels[y][x];
        let is = hit_quad(&s, 0, 0.25 + 0.5 * x as f32, 0.75 - 0.5 * y as f32);
        let e = is.material.evaluate(&is.point());
        assert!((e.metallic - 0.5 * b as f32 / 255.0).abs() < 1e-6, "texel ({x}, {y}): metallic {}", e.metallic);
        assert!((e.roughness - 0.8 * g as f32 / 255.0).abs() < 1e-6, "texel ({x}, {y}): roughness {}", e.roughness);
    }
}

#[test]
fn gltf_normal_map_with_supplied_tangents_and_their_handedness() {
    // A constant normal map texel (128, 160, 255): tangent-space n = (2·128/255 − 1, 2·160/255 − 1,
    // 1) = (1, 65, 255)/255. Quads facing +z with NORMAL +z and TANGENT (1, 0, 0, w): the
    // bitangent is w·(n × t) = w·(+y), so the shading normal is (1, 65w, 255)/|·| (glTF 2.0
    // §3.9.3): w = +1 tilts it towards +y, w = −1 (a mirrored uv layout) towards −y.
    let dir = scratch("normal-map");
    let mut d = GltfData::default();
    let idx = d.indices();
    let mut prims = Vec::new();
    for (name, w) in [("right-handed", 1.0f32), ("mirrored", -1.0)] {
        let mut a = d.quad();
        a["TANGENT"] = Value::from(d.floats(&[1.0, 0.0, 0.0, w].repeat(4), "VEC4"));
        prims.push((name, serde_json::json!({"attributes": a, "indices": idx, "material": 0})));
    }
    // And one without TANGENT: MikkTSpace gives t along +u (+x), bitangent along +v (up: +y).
    let a = d.quad();
    prims.push(("generated", serde_json::json!({"attributes": a, "indices": idx, "material": 0})));
    let materials = serde_json::json!([{"name": "bumpy", "normalTexture": {"index": 0}}]);
    let doc = d.doc(
        prims,
        materials,
        serde_json::json!([{"source": 0, "sampler": 0}]),
        serde_json::json!([{"uri": png_uri(1, 1, |_, _| [128, 160, 255])}]),
    );
    let l = load_ok(&write_gltf(&dir, "normal.gltf", doc, &d.bin));
    let g = mesh(&l.scene, "generated");
    assert!(g.tangents_generated && !mesh(&l.scene, "mirrored").tangents_generated);
    for t in &g.tangents {
        assert!((*t - glam::Vec4::new(1.0, 0.0, 0.0, 1.0)).length() < 1e-6, "MikkTSpace tangent {t}");
    }
    let s = l.scene.prepare(&AccelConfig::default()).unwrap();
    for (k, w) in [(0, 1.0f32), (1, -1.0), (2, 1.0)] {
        let mut is = hit_quad(&s, k, 0.5, 0.5);
        is.evaluate();
        let want = Vec3A::new(1.0, 65.0 * w, 255.0).normalize();
        assert!((is.shading_normal - want).length() < 1e-5, "quad {k}: {} vs {want}", is.shading_normal);
        assert_eq!(is.geometric_normal, Vec3A::Z, "the geometric normal does not bend");
    }
}

#[test]
fn gltf_alpha_modes_and_sides_are_parsed() {
    let dir = scratch("alpha");
    let mut d = GltfData::default();
    let idx = d.indices();
    let names = ["opaque", "mask", "mask 0.3", "blend", "two-sided"];
    let prims: Vec<(&str, Value)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let a = d.quad();
            (*n, serde_json::json!({"attributes": a, "indices": idx, "material": i}))
        })
        .collect();
    let materials = serde_json::json!([
        {"name": "opaque", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.25]}},
        {"name": "mask", "alphaMode": "MASK"},
        {"name": "mask 0.3", "alphaMode": "MASK", "alphaCutoff": 0.3},
        {"name": "blend", "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.5]}},
        {"name": "two-sided", "doubleSided": true}
    ]);
    let doc = d.doc(prims, materials, serde_json::json!([]), serde_json::json!([]));
    let l = load_ok(&write_gltf(&dir, "alpha.gltf", doc, &d.bin));
    use prtracer::material::AlphaMode;
    let m = |n: &str| material(&l.scene, n);
    // OPAQUE keeps the factor (ignored by the mode); the default cutoff is 0.5 (glTF 2.0 §5.19).
    assert_eq!((m("opaque").alpha_mode, m("opaque").alpha), (AlphaMode::Opaque, 0.25));
    assert_eq!(m("mask").alpha_mode, AlphaMode::Mask { cutoff: 0.5 });
    assert_eq!(m("mask 0.3").alpha_mode, AlphaMode::Mask { cutoff: 0.3 });
    assert_eq!((m("blend").alpha_mode, m("blend").alpha), (AlphaMode::Blend, 0.5));
    // doubleSided defaults to false.
    assert_eq!(names.map(|n| m(n).double_sided), [false, false, false, false, true]);
    let src = &l.report.material_sources;
    assert!(src.iter().any(|s| s.contains("MASK (cutoff 0.3), single-sided")), "{src:?}");
}

#[test]
fn obj_mtl_maps_options_vertex_colours_and_dissolve() {
    let dir = scratch("mtl-maps");
    let write = |name: &str, bytes: Vec<u8>| std::fs::write(dir.join(name), bytes).unwrap();
    write("kd.png", png_rgb(2, 2, quadrants));
    write("ks.png", png_rgb(1, 1, |_, _| [255, 255, 255]));
    write("ns.png", png_rgb(1, 1, |_, _| [128, 128, 128]));
    // Binary in R (0 or 255), partial in G.
    write("d.png", png_rgb(2, 1, |x, _| if x == 0 { [0, 100, 0] } else { [255, 200, 0] }));
    write("n.png", flat_normal_png());
    write("height.png", png_rgb(2, 1, |x, _| [x as u8 * 200; 3]));
    std::fs::write(
        dir.join("m.mtl"),
        "newmtl all\nKd 1 1 1\nKs 0.5 0.5 0.5\nmap_Kd -o 0.5 0 -s 2 1 kd.png\nmap_Ks -clamp on ks.png\n\
         map_Ns ns.png\nmap_d -imfchan r d.png\nmap_Ke kd.png\nnorm -bm 0.3 n.png\nmap_Ka kd.png\n\
         newmtl partial\nmap_d -imfchan g d.png\n\
         newmtl pbr\nPr 0.5\nmap_Pr ns.png\nmap_Pm -imfchan g d.png\nbump height.png\n\
         newmtl faded\nTr 0.25\n",
    )
    .unwrap();
    let obj = "mtllib m.mtl\nv 0 0 0 1 0.5 0\nv 1 0 0 1 0.5 0\nv 0 1 0 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n\
               usemtl all\ng all\nf 1/1/1 2/2/1 3/3/1\nusemtl partial\ng partial\nf 1/1/1 2/2/1 3/3/1\n\
               usemtl pbr\ng pbr\nf 1/1/1 2/2/1 3/3/1\nusemtl faded\ng faded\nf 1/1/1 2/2/1 3/3/1\n";
    std::fs::write(dir.join("maps.obj"), obj).unwrap();
    let l = load_ok(&dir.join("maps.obj"));
    let w = &l.report.warnings;
    use prtracer::material::{AlphaMode, Channel, UvTransform, WrapMode};
    let all = material(&l.scene, "all");
    let kd = all.base_color_texture.as_ref().unwrap();
    // -o 0.5 0 -s 2 1: uv' = uv·(2, 1) + (0.5, 0) (MTL spec).
    assert_eq!(kd.transform, Some(UvTransform::mtl(glam::Vec2::new(0.5, 0.0), glam::Vec2::new(2.0, 1.0))));
    assert_eq!(kd.transform.unwrap().apply(glam::Vec2::new(0.25, 0.5)), glam::Vec2::new(1.0, 0.5));
    assert_eq!(all.maps.specular.as_ref().map(|s| s.texture.wrap_u), Some(WrapMode::ClampToEdge));
    // map_Ns is data: 128/255, not sRGB-decoded.
    let ns = all.maps.shininess.as_ref().unwrap();
    assert!((ns.slot.texture.texel(0, 0).x - 128.0 / 255.0).abs() < 1e-6);
    assert!(all.maps.emission.is_some() && all.emission == Color::WHITE, "map_Ke without Ke multiplies 1");
    assert_eq!(all.maps.normal.as_ref().map(|n| n.scale), Some(0.3));
    // map_d on r (binary) with d = 1: MASK at 0.5; on g (partial): BLEND.
    assert_eq!(all.maps.alpha.as_ref().map(|a| a.channel), Some(Channel::R));
    assert_eq!(all.alpha_mode, AlphaMode::Mask { cutoff: 0.5 });
    assert_eq!(material(&l.scene, "partial").alpha_mode, AlphaMode::Blend);
    // Tr 0.25: coverage 0.75, blended; not a dielectric.
    let faded = material(&l.scene, "faded");
    assert_eq!((faded.alpha, faded.alpha_mode, faded.transparency), (0.75, AlphaMode::Blend, 0.0));
    // PBR maps: roughness from R, metallic from G (-imfchan g), multiplying Pr and Pm (1).
    let pbr = material(&l.scene, "pbr");
    assert_eq!(pbr.maps.roughness.as_ref().map(|m| m.channel), Some(Channel::R));
    assert_eq!(pbr.maps.metallic.as_ref().map(|m| m.channel), Some(Channel::G));
    assert_eq!(pbr.brdf.metallic_roughness(), (1.0, 0.5));
    // A greyscale bump map is a height map: refused with a warning; map_Ka is warned about.
    assert!(pbr.maps.normal.is_none());
    assert!(w.iter().any(|w| w.contains("bump map 'height.png' is greyscale")), "{w:?}");
    assert!(w.iter().any(|w| w.contains("map_Ka ignored")), "{w:?}");
    // Vertex colours `v x y z r g b`, alpha 1; the normal map got MikkTSpace tangents.
    let m = mesh(&l.scene, "all");
    assert_eq!(
        m.colors,
        vec![
            glam::Vec4::new(1.0, 0.5, 0.0, 1.0),
            glam::Vec4::new(1.0, 0.5, 0.0, 1.0),
            glam::Vec4::new(0.0, 0.0, 1.0, 1.0)
        ]
    );
    assert!(m.tangents_generated);
}

/// The evaluated inputs at the front-facing hit straight down −z at (x, y): base colour,
/// emission, metallic, roughness, occlusion and the shading normal after the normal map.
fn inputs_at(s: &prtracer::PreparedScene, x: f32, y: f32) -> Option<(String, [f32; 12])> {
    let mut is = s.intersect(&Ray::new(Vec3A::new(x, y, 5.0), -Vec3A::Z))?;
    let e = is.evaluate();
    let n = is.shading_normal;
    let (b, em) = (e.base_color, e.emission);
    let v = [b.r, b.g, b.b, em.r, em.g, em.b, e.metallic, e.roughness, e.occlusion, n.x, n.y, n.z];
    Some((is.material.name.clone(), v))
}

#[test]
fn khronos_texture_transform_multi_test_tiles_of_a_row_match() {
    // TextureTransformMultiTest: in each row the "UV 0" tile (TEXCOORD_0 + transform) and the
    // "UV 1" tile (TEXCOORD_1 + transform) must look like the "Sample" tile (untransformed).
    // Each input is evaluated at a 32×32 grid of points inside the tiles. The transformed tiles
    // magnify another region of the texture, so the checkmark's edges fall a little apart: the
    // inputs must agree at most points, and the normal map's tilts, averaged over 4×4 blocks
    // (the bevels are steep), must be alike.
    let Some(d) = shared_models() else { return };
    let p = d.join("khronos/TextureTransformMultiTest/glTF-Binary/TextureTransformMultiTest.glb");
    if !p.is_file() {
        return eprintln!("note: {} is absent; skipped", p.display());
    }
    let scene = load_ok(&p).scene;
    let bounds = |name: &str| {
        let v = world_vertices(mesh(&scene, name));
        let lo = v.iter().fold(Vec3::splat(f32::MAX), |a, b| a.min(*b));
        let hi = v.iter().fold(Vec3::splat(f32::MIN), |a, b| a.max(*b));
        (lo, hi)
    };
    let rows = ["BaseColor", "Emission", "Normal", "MetalRough", "Occlusion", "Unlit"];
    let tiles: Vec<[(Vec3, Vec3); 3]> =
        rows.iter().map(|r| ["UV0", "UV1", "Sample"].map(|c| bounds(&format!("{r}{c}")))).collect();
    let s = scene.prepare(&AccelConfig::default()).unwrap();
    let (n, block) = (32, 4);
    for (row, tiles) in rows.iter().zip(&tiles) {
        // Points where UV 0 and UV 1 differ, and where each differs from the sample tile.
        let mut differ = [0usize; 3];
        // Block sums of the normals' tilts (x, y) of UV 0, UV 1 and the sample.
        let mut tilts = vec![[Vec2::ZERO; 3]; (n / block) * (n / block)];
        for i in 0..n {
            for j in 0..n {
                let t = (Vec2::new(i as f32, j as f32) + 0.5) / n as f32 * 0.9 + Vec2::splat(0.05);
                let at = |(lo, hi): (Vec3, Vec3)| {
                    inputs_at(&s, lo.x + t.x * (hi.x - lo.x), lo.y + t.y * (hi.y - lo.y)).expect("the tile is hit")
                };
                let hits = tiles.map(at);
                for ((name, _), col) in hits.iter().zip(["0", "1", "Sample"]) {
                    assert!(name.starts_with(row) && name.contains(col), "{row}: the UV {col} tile hit {name}");
                }
                let [(_, uv0), (_, uv1), (_, sample)] = &hits;
                let far = |a: &[f32; 12], b: &[f32; 12]| a.iter().zip(b).any(|(a, b)| (a - b).abs() > 0.05);
                for (k, (a, b)) in [(uv0, uv1), (uv0, sample), (uv1, sample)].into_iter().enumerate() {
                    differ[k] += far(a, b) as usize;
                }
                let b = &mut tilts[(j / block) * (n / block) + i / block];
                for (k, (_, v)) in hits.iter().enumerate() {
                    b[k] += Vec2::new(v[9], v[10]);
                }
            }
        }
        // The cosine similarity of the block tilts of UV k and the sample.
        let similarity = [0, 1].map(|k| {
            let (ab, aa, bb) = tilts.iter().fold((0.0f32, 0.0f32, 0.0f32), |(ab, aa, bb), t| {
                (ab + t[k].dot(t[2]), aa + t[k].length_squared(), bb + t[2].length_squared())
            });
            if aa * bb > 0.0 {
                ab / (aa * bb).sqrt()
            } else {
                1.0
            }
        });
        // UV 0 and UV 1 read the same texels through the same transform: (nearly) identical.
        assert!(differ[0] * 50 <= n * n, "{row}: UV 0 and UV 1 differ at {} of {} points", differ[0], n * n);
        for k in 0..2 {
            if *row == "Normal" {
                assert!(similarity[k] > 0.8, "{row}: UV {k}'s normal tilts are unlike the sample's: {}", similarity[k]);
            } else {
                let d = differ[1 + k];
                assert!(d * 5 <= n * n, "{row}: the UV {k} tile differs from the sample at {d} of {} points", n * n);
            }
        }
    }
}

#[test]
fn khronos_normal_tangent_mirror_test_cells_match_the_geometry() {
    // NormalTangentMirrorTest: in each row, the normal-mapped cells ("Normal", "V Mirror",
    // "U Mirror", the last two with mirrored uvs and tangents of handedness −1) must shade like
    // the real dome of the "Geometry" cell. Cell centres (from the file's vertices): x = −1.275,
    // −0.955, −0.629, −0.291 (left panel) and 0.3, 0.62, 0.9525, 1.264 (right panel), y = 0.8,
    // 0.4, 0, −0.4, −0.8. At 0.05 from a centre towards ±x and ±y, each cell's shading normal
    // must tilt the same way as the dome's.
    let Some(d) = shared_models() else { return };
    let p = d.join("khronos/NormalTangentMirrorTest/glTF-Binary/NormalTangentMirrorTest.glb");
    if !p.is_file() {
        return eprintln!("note: {} is absent; skipped", p.display());
    }
    let s = load_ok(&p).scene.prepare(&AccelConfig::default()).unwrap();
    let normal = |x: f32, y: f32| {
        let mut is = s.intersect(&Ray::new(Vec3A::new(x, y, 5.0), -Vec3A::Z)).expect("the panel is hit");
        is.evaluate();
        is.shading_normal
    };
    let mut worst = 0.0f32;
    for xs in [[-1.275, -0.955, -0.629, -0.291], [0.3, 0.62, 0.9525, 1.264]] {
        for y in [0.8, 0.4, 0.0, -0.4, -0.8] {
            for (dx, dy) in [(0.05, 0.0), (-0.05, 0.0), (0.0, 0.05), (0.0, -0.05)] {
                let dome = normal(xs[0] + dx, y + dy);
                // The dome's normal tilts away from its centre.
                assert!((dome.x * dx + dome.y * dy) / 0.05 > 0.1, "geometry cell at ({}, {y}): {dome}", xs[0]);
                for &x in &xs[1..] {
                    let n = normal(x + dx, y + dy);
                    let angle = n.dot(dome).clamp(-1.0, 1.0).acos().to_degrees();
                    worst = worst.max(angle);
                    assert!(angle < 12.0, "cell at ({x}, {y}) offset ({dx}, {dy}): {n} vs the dome's {dome}: {angle}°");
                }
            }
        }
    }
    eprintln!("largest angle between a normal-mapped cell and the dome: {worst}°");
}

#[test]
fn gpu_instancing_draws_the_mesh_once_per_instance_under_the_nodes_transform() {
    // EXT_mesh_gpu_instancing: instance i is drawn with node world × T_i·R_i·S_i. Node translation
    // (0, 0, 5); instances: identity; T (10, 0, 0); R 90° about z (q = (0, 0, sin 45°, cos 45°)) with
    // S 2. The triangle's vertex (1, 0, 0) lands at (1, 0, 5), (11, 0, 5) and R·(2, 0, 0) = (0, 2, 0)
    // → (0, 2, 5).
    let dir = scratch("instancing");
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let h = std::f32::consts::FRAC_1_SQRT_2;
    let mut bin = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    bin.extend(f32s(&[0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    bin.extend(f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, h, h]));
    bin.extend(f32s(&[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0]));
    let mut doc = triangle_doc(5126, false, 36, None);
    doc["extensionsUsed"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
    doc["extensionsRequired"] = serde_json::json!(["EXT_mesh_gpu_instancing"]);
    doc["nodes"][0]["translation"] = serde_json::json!([0.0, 0.0, 5.0]);
    doc["nodes"][0]["extensions"] =
        serde_json::json!({"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 1, "ROTATION": 2, "SCALE": 3}}});
    for (offset, len, ty) in [(36, 36, "VEC3"), (72, 48, "VEC4"), (120, 36, "VEC3")] {
        let view = doc["bufferViews"].as_array().unwrap().len();
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"buffer": 0, "byteOffset": offset, "byteLength": len}));
        doc["accessors"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"bufferView": view, "componentType": 5126, "count": 3, "type": ty}));
    }
    let p = write_gltf(&dir, "instanced.gltf", doc.clone(), &bin);
    let want = [Vec3::new(1.0, 0.0, 5.0), Vec3::new(11.0, 0.0, 5.0), Vec3::new(0.0, 2.0, 5.0)];
    // Stored once, drawn by three instances.
    let s = load_ok(&p).scene;
    assert_eq!((s.meshes.len(), s.prototypes.len(), s.instances.len()), (0, 1, 3));
    let got: Vec<Vec3> = s.instances.iter().map(|i| i.transform.transform_point3(Vec3::X)).collect();
    for (g, w) in got.iter().zip(want) {
        assert!((*g - w).length() < 1e-5, "{got:?} vs {want:?}");
    }
    // --flatten-instances: copied three times.
    let s = load(&p, &LoadOptions { flatten_instances: true, ..Default::default() }).unwrap().scene;
    assert_eq!(s.meshes.len(), 3);
    let got: Vec<Vec3> = s.meshes.iter().map(|m| m.transform.transform_point3(Vec3::X)).collect();
    for (g, w) in got.iter().zip(want) {
        assert!((*g - w).length() < 1e-5, "{got:?} vs {want:?}");
    }
    // The instance cap, checked before the transforms are made: 3 instances pass 3, not 2.
    let cap = |n| LoadOptions {
        limits: prtracer::load::limits::LoadLimits { max_instances: n, ..Default::default() },
        ..Default::default()
    };
    assert_eq!(load(&p, &cap(3)).unwrap().scene.instances.len(), 3);
    let Err(e) = load(&p, &cap(2)) else { panic!("3 instances over a cap of 2 must be refused") };
    let e = e.to_string();
    assert!(e.contains("node 0: EXT_mesh_gpu_instancing: 3 mesh instances, more than the limit of 2"), "{e}");
    assert!(e.contains("instanced.gltf"), "the error names the file: {e}");
    // Attributes of different counts are an error naming the node and the extension.
    doc["accessors"][3]["count"] = Value::from(2);
    let e = load_err(&write_gltf(&dir, "mismatched.gltf", doc, &bin));
    assert!(e.contains("node 0: EXT_mesh_gpu_instancing") && e.contains("different counts"), "{e}");
}
