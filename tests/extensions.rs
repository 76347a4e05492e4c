//! The glTF material extensions through the loader and the tracer, as small synthetic
//! equivalents of the Khronos sample models' designs (ClearCoatTest, SheenTest, SpecularTest,
//! AttenuationTest): a "test" material that must render like its "pass" material, and values
//! worked out on paper from the extensions' specifications.
//!
//! Every scene is a square facing +z at z = −2 (a slab adds its back face at z = −2 − t facing
//! −z), seen head-on by a 3×3 camera at the origin whose centre pixel's ray is −z; a point light
//! of intensity 1 W/sr sits at the camera, so n·v = n·l = n·h = 1 at the centre pixel.

use glam::{Vec3, Vec3A};
use prtracer::load::{load, LoadOptions, Loaded};
use prtracer::{AccelConfig, Camera, Color, Light, PointLight, RenderSettings, WhittedTracer};
use serde_json::{json, Value};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-extensions-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 1×1 PNG of `rgba`, as a data URI.
fn png(rgba: [u8; 4]) -> String {
    let mut bytes = Vec::new();
    image::RgbaImage::from_pixel(1, 1, image::Rgba(rgba))
        .write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .unwrap();
    format!("data:image/png;base64,{}", encode(&bytes))
}

fn encode(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            s.push(if k <= c.len() { A[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' });
        }
    }
    s
}

/// Writes a glTF of one square at z = −2 facing +z (normals, uvs, no tangents) drawn with
/// `material`; with `slab_thickness`, also the square's back face at z = −2 − t facing −z, same
/// material. `images`: the data URIs the material's textures (texture i = image i) use.
fn write(dir: &Path, name: &str, material: Value, images: &[String], slab_thickness: Option<f32>) -> PathBuf {
    let mut positions: Vec<f32> = vec![-10., -10., -2., 10., -10., -2., 10., 10., -2., -10., 10., -2.];
    let mut normals: Vec<f32> = [0., 0., 1.].repeat(4);
    let mut uvs: Vec<f32> = vec![0., 1., 1., 1., 1., 0., 0., 0.];
    let mut indices: Vec<u16> = vec![0, 1, 2, 0, 2, 3];
    if let Some(t) = slab_thickness {
        let z = -2.0 - t;
        positions.extend([-10., -10., z, -10., 10., z, 10., 10., z, 10., -10., z]);
        normals.extend([0., 0., -1.].repeat(4));
        uvs.extend([0., 1., 0., 0., 1., 0., 1., 1.]);
        indices.extend([4, 5, 6, 4, 6, 7]);
    }
    let n = positions.len() / 3;
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    for part in [&positions, &normals, &uvs] {
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": part.len() * 4}));
        bin.extend(part.iter().flat_map(|v| v.to_le_bytes()));
    }
    views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": indices.len() * 2}));
    bin.extend(indices.iter().flat_map(|v| v.to_le_bytes()));
    let used: Vec<&str> = material
        .get("extensions")
        .and_then(Value::as_object)
        .map(|o| o.keys().map(String::as_str).collect())
        .unwrap_or_default();
    let doc = json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": used,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [material],
        "images": images.iter().map(|u| json!({"uri": u})).collect::<Vec<_>>(),
        "textures": (0..images.len()).map(|i| json!({"source": i})).collect::<Vec<_>>(),
        "buffers": [{"uri": format!("data:application/octet-stream;base64,{}", encode(&bin)), "byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3",
             "min": [-10.0, -10.0, positions.iter().skip(2).step_by(3).fold(0f32, |a, &b| a.min(b))], "max": [10.0, 10.0, -2.0]},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": n, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": indices.len(), "type": "SCALAR"},
        ],
    });
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    p
}

fn load_ok(p: &Path) -> Loaded {
    load(p, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} should load: {e}", p.display()))
}

/// The centre pixel of `file` under the point light at the camera, black background (or
/// `background`), one sample at each pixel centre, up to `max_depth` bounces.
fn centre(file: &Path, background: Color, max_depth: u32) -> Color {
    let mut scene = load_ok(file).scene;
    scene.lights = vec![Light::Point(PointLight { position: Vec3A::ZERO, intensity: Color::WHITE })];
    scene.background = background;
    let prepared = scene.prepare(&AccelConfig::default()).unwrap();
    let camera = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 30.0).unwrap();
    let settings =
        RenderSettings { width: 3, height: 3, samples: 1, jitter: false, max_depth, ..RenderSettings::default() };
    WhittedTracer::new(&prepared, camera, settings).compute_image(None).0.get(1, 1)
}

/// `got` against the value on paper, each channel to 10⁻⁵ relative (f32 rounding of a few dozen
/// operations stays near 10⁻⁶; a wrong factor or weight is off by far more).
fn assert_paper(got: Color, want: [f64; 3], what: &str) {
    for (k, (g, w)) in [got.r, got.g, got.b].into_iter().zip(want).enumerate() {
        assert!((g as f64 - w).abs() <= 1e-5 * w.abs(), "{what}, channel {k}: rendered {g}, on paper {w}");
    }
}

/// A metallic-roughness material (metallic 0) of base colour `base`, roughness `roughness`,
/// double-sided, with the extensions `ext`.
fn material(base: [f32; 3], roughness: f32, ext: Value) -> Value {
    json!({
        "pbrMetallicRoughness": {"baseColorFactor": [base[0], base[1], base[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": roughness},
        "doubleSided": true,
        "extensions": ext,
    })
}

#[test]
fn a_clearcoat_on_paper_and_its_texture_times_factor_like_the_factor() {
    // KHR_materials_clearcoat, "Layering": f = f_base·(1 − c·Fc) + c·Fc·f_coat with
    // Fc = 0.04 + 0.96(1 − n_c·v)⁵ = 0.04 head-on, f_coat = D·G/(4 n·l n·v) at α_c = 0.5² = ¼:
    // GGX D(h = n) = 1/(π α_c²) = 16/π, G = 1 → f_coat = 4/π. The base (black, roughness 1:
    // α = 1) has no diffuse and the glTF dielectric specular F₀·D·G/4 = 0.04·(1/π)/4 = 0.01/π
    // (glTF 2.0 Appendix B). c = 1: f = 0.01/π·0.96 + 0.04·4/π = 0.1696/π; L = f·I/d² = f/4.
    let dir = scratch("clearcoat");
    let coat = |c: Value| material([0.0; 3], 1.0, json!({"KHR_materials_clearcoat": c}));
    let full =
        write(&dir, "full.gltf", coat(json!({"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.5})), &[], None);
    let l = 0.1696 / PI / 4.0;
    assert_paper(centre(&full, Color::BLACK, 1), [l; 3], "clearcoat 1, roughness 0.5");
    // ClearCoatTest's rows: factor × texture (R, white) must equal the factor alone; and the
    // roughness texture (G) likewise.
    let white = png([255, 255, 255, 255]);
    let half =
        write(&dir, "half.gltf", coat(json!({"clearcoatFactor": 0.5, "clearcoatRoughnessFactor": 0.5})), &[], None);
    let textured = write(
        &dir,
        "textured.gltf",
        coat(json!({"clearcoatFactor": 0.5, "clearcoatTexture": {"index": 0},
                     "clearcoatRoughnessFactor": 0.5, "clearcoatRoughnessTexture": {"index": 0}})),
        &[white],
        None,
    );
    let (h, t) = (centre(&half, Color::BLACK, 1), centre(&textured, Color::BLACK, 1));
    assert_eq!(h, t, "clearcoat 0.5 × white texture vs clearcoat 0.5");
    // c = ½: f = 0.01/π·(1 − 0.02) + 0.02·4/π = 0.0898/π.
    assert_paper(h, [0.0898 / PI / 4.0; 3], "clearcoat 0.5");
    // Clearcoat 0 is no coat, bit for bit.
    let none = write(&dir, "none.gltf", material([0.0; 3], 1.0, json!({})), &[], None);
    let zero =
        write(&dir, "zero.gltf", coat(json!({"clearcoatFactor": 0.0, "clearcoatRoughnessFactor": 0.5})), &[], None);
    assert_eq!(centre(&none, Color::BLACK, 1), centre(&zero, Color::BLACK, 1));
    assert_paper(centre(&none, Color::BLACK, 1), [0.01 / PI / 4.0; 3], "no coat");
}

#[test]
fn a_clearcoat_normal_map_gets_generated_tangents() {
    // The mesh has normals and uvs but no TANGENT: MikkTSpace tangents are generated for the coat
    // normal map alone (glTF 2.0 §3.7.2.1), and `info` lists the slot.
    let dir = scratch("coat-normal");
    let flat = png([128, 128, 255, 255]);
    let m = material(
        [0.5; 3],
        0.5,
        json!({"KHR_materials_clearcoat": {"clearcoatFactor": 1.0, "clearcoatNormalTexture": {"index": 0, "scale": 0.5}}}),
    );
    let loaded = load_ok(&write(&dir, "coat-normal.gltf", m, &[flat], None));
    let mesh = &loaded.scene.meshes[0];
    assert!(mesh.tangents_generated && mesh.tangents.len() == mesh.positions.len(), "tangents not generated");
    let mat = &loaded.scene.materials[mesh.material as usize];
    let slots: Vec<&str> = mat.texture_slots().iter().map(|(s, _, _)| *s).collect();
    assert!(slots.contains(&"clearcoatNormal"), "{slots:?}");
    let c = mat.ext.as_ref().and_then(|e| e.clearcoat.as_ref()).expect("clearcoat");
    assert_eq!(c.normal.as_ref().map(|n| n.scale), Some(0.5));
    // The coat normal bends the coat's lobe only: a map tilted by 45° about the tangent
    // (texel (0.5 + 0.5·sin 45°, 0.5, 0.5 + 0.5·cos 45°)) takes the head-on highlight off the
    // coat's peak, so the centre is darker than under the flat map; the base is the same.
    let coat = |texel: [u8; 4], name: &str| {
        let m = material(
            [0.0; 3],
            1.0,
            json!({"KHR_materials_clearcoat": {"clearcoatFactor": 1.0, "clearcoatRoughnessFactor": 0.3,
                   "clearcoatNormalTexture": {"index": 0}}}),
        );
        centre(&write(&dir, name, m, &[png(texel)], None), Color::BLACK, 1)
    };
    let flat = coat([128, 128, 255, 255], "flat.gltf");
    let tilted = coat([218, 128, 218, 255], "tilted.gltf");
    assert!(tilted.r < 0.5 * flat.r, "tilted coat normal {tilted} vs flat {flat}");
}

#[test]
fn sheen_black_is_no_sheen_and_its_texture_times_factor_like_the_factor() {
    // KHR_materials_sheen: sheenColorFactor 0 (the default) disables the lobe, bit for bit.
    let dir = scratch("sheen");
    let base = [0.5, 0.25, 0.125];
    let plain = write(&dir, "plain.gltf", material(base, 0.7, json!({})), &[], None);
    let black = write(
        &dir,
        "black.gltf",
        material(
            base,
            0.7,
            json!({"KHR_materials_sheen": {"sheenColorFactor": [0, 0, 0], "sheenRoughnessFactor": 0.5}}),
        ),
        &[],
        None,
    );
    assert_eq!(centre(&plain, Color::BLACK, 1), centre(&black, Color::BLACK, 1));
    // SheenTest's textured rows: colour × texture (RGB, white) and roughness × texture (A)
    // equal the factors.
    let sheen = json!({"sheenColorFactor": [1.0, 0.5, 0.25], "sheenRoughnessFactor": 0.5});
    let factor = write(&dir, "factor.gltf", material(base, 0.7, json!({"KHR_materials_sheen": sheen})), &[], None);
    let mut with_tex = sheen.clone();
    with_tex["sheenColorTexture"] = json!({"index": 0});
    with_tex["sheenRoughnessTexture"] = json!({"index": 0});
    let textured = write(
        &dir,
        "textured.gltf",
        material(base, 0.7, json!({"KHR_materials_sheen": with_tex})),
        &[png([255, 255, 255, 255])],
        None,
    );
    let (f, t) = (centre(&factor, Color::BLACK, 1), centre(&textured, Color::BLACK, 1));
    assert_eq!(f, t, "sheen × white textures vs the factors");
    // Head-on, the Charlie lobe is 0 (D ∝ sin^(1/α) θ_h, θ_h = 0): the sheen only scales the
    // base by 1 − max(sheenColor)·E < 1, so the sheened centre is darker than the plain one.
    let p = centre(&plain, Color::BLACK, 1);
    assert!(f.r < p.r && f.g < p.g && f.b < p.b, "sheen {f} vs plain {p}");
}

#[test]
fn specular_zero_leaves_the_diffuse_alone_on_paper() {
    // KHR_materials_specular, "Implementation": dielectric_f0 = min(f0·specularColor, 1)·specular,
    // F = f0 + (specular − f0)(1 − v·h)⁵, the diffuse weighted by 1 − max(F). Head-on (v·h = 1):
    // specular 0 → F = 0, so f = base/π and L = base/π·I/d² = base/(4π); specularColor black with
    // specular 1 → f0 = 0, F = 0 head-on as well.
    let dir = scratch("specular");
    let base = [0.8, 0.4, 0.2];
    let want = base.map(|b| b as f64 / PI / 4.0);
    let zero = write(
        &dir,
        "zero.gltf",
        material(base, 0.5, json!({"KHR_materials_specular": {"specularFactor": 0.0}})),
        &[],
        None,
    );
    assert_paper(centre(&zero, Color::BLACK, 1), want, "specularFactor 0");
    let black = write(
        &dir,
        "black.gltf",
        material(base, 0.5, json!({"KHR_materials_specular": {"specularColorFactor": [0, 0, 0]}})),
        &[],
        None,
    );
    assert_paper(centre(&black, Color::BLACK, 1), want, "specularColorFactor 0");
    // SpecularTest's textured rows: factor × texture (A, here ½ of 255 → 128/255) equals the
    // factor 128/255.
    let grey = png([255, 255, 255, 128]);
    let textured = write(
        &dir,
        "textured.gltf",
        material(
            base,
            0.5,
            json!({"KHR_materials_specular": {"specularFactor": 1.0, "specularTexture": {"index": 0}}}),
        ),
        &[grey],
        None,
    );
    let factor = write(
        &dir,
        "factor.gltf",
        material(base, 0.5, json!({"KHR_materials_specular": {"specularFactor": 128.0 / 255.0}})),
        &[],
        None,
    );
    assert_eq!(centre(&textured, Color::BLACK, 1), centre(&factor, Color::BLACK, 1));
}

#[test]
fn attenuation_depends_on_thickness_over_distance_and_is_beer_lambert() {
    // AttenuationTest's design: slabs whose thickness/attenuationDistance agree look alike. A glass
    // slab (transmission 1, ior 1.5, roughness 0) with KHR_materials_volume, head-on, one crossing
    // (max depth 2: in and out): L = T²·c^(t/d)·B + F·B, T = 1 − F = 0.96 (F₀ = 0.04 at η = 1.5);
    // F·B is the front face's mirror image of the background behind the camera (the echo inside
    // needs a third bounce). Slabs of t = 1, d = 1 and t = 2, d = 2: c¹ = (0.5, 0.25, 1).
    let dir = scratch("attenuation");
    let background = Color::new(0.2, 0.5, 0.8);
    let slab = |t: f32, d: f32| {
        let m = json!({
            "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.0},
            "doubleSided": true,
            "extensions": {
                "KHR_materials_transmission": {"transmissionFactor": 1.0},
                "KHR_materials_volume": {"thicknessFactor": t, "attenuationDistance": d, "attenuationColor": [0.5, 0.25, 1.0]},
            },
        });
        write(&dir, &format!("slab-{t}-{d}.gltf"), m, &[], Some(t))
    };
    let (one, two) = (centre(&slab(1.0, 1.0), background, 2), centre(&slab(2.0, 2.0), background, 2));
    let t2 = 0.96f64 * 0.96;
    let b = [0.2, 0.5, 0.8];
    let want = [t2 * 0.5 * b[0] + 0.04 * b[0], t2 * 0.25 * b[1] + 0.04 * b[1], t2 * b[2] + 0.04 * b[2]];
    assert_paper(one, want, "t = 1, d = 1");
    assert_paper(two, want, "t = 2, d = 2");
    // Twice the distance for the same thickness: c^½.
    let half = centre(&slab(1.0, 2.0), background, 2);
    let want = [(t2 * 0.5f64.sqrt() + 0.04) * b[0], (t2 * 0.5 + 0.04) * b[1], (t2 + 0.04) * b[2]];
    assert_paper(half, want, "t = 1, d = 2");
}

#[test]
fn required_material_extensions_load_and_are_listed() {
    // A file that requires all four extensions loads (they are supported, not refused), and each
    // is read into the material.
    let dir = scratch("required");
    let m = material(
        [0.5; 3],
        0.5,
        json!({
            "KHR_materials_clearcoat": {"clearcoatFactor": 0.25},
            "KHR_materials_sheen": {"sheenColorFactor": [0.5, 0.5, 0.5]},
            "KHR_materials_specular": {"specularFactor": 0.75},
            "KHR_materials_volume": {"thicknessFactor": 0.1, "attenuationDistance": 3.0},
        }),
    );
    let p = write(&dir, "required.gltf", m, &[], None);
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    doc["extensionsRequired"] = doc["extensionsUsed"].clone();
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    let loaded = load_ok(&p);
    let e = loaded.scene.materials[loaded.scene.meshes[0].material as usize].ext.as_ref().expect("extensions");
    assert_eq!(e.clearcoat.as_ref().map(|c| c.factor), Some(0.25));
    assert_eq!(e.sheen.as_ref().map(|s| s.color), Some(Color::splat(0.5)));
    assert_eq!(e.specular.as_ref().map(|s| s.factor), Some(0.75));
    assert_eq!(e.volume.as_ref().map(|v| v.attenuation_distance), Some(3.0));
    assert!(
        !loaded.report.warnings.iter().any(|w| w.contains("KHR_materials")),
        "no extension warned as unsupported: {:?}",
        loaded.report.warnings
    );
}

#[test]
fn extensions_on_an_unlit_material_are_warned_about() {
    let dir = scratch("unlit");
    let m = json!({
        "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]},
        "extensions": {"KHR_materials_unlit": {}, "KHR_materials_clearcoat": {"clearcoatFactor": 1.0}},
    });
    let loaded = load_ok(&write(&dir, "unlit.gltf", m, &[], None));
    assert!(loaded.scene.materials[0].ext.is_none());
    assert!(
        loaded.report.warnings.iter().any(|w| w.contains("KHR_materials_clearcoat ignored")),
        "{:?}",
        loaded.report.warnings
    );
}
