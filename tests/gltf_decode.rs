//! The parallel glTF decode: primitives and large accessors decoded on several threads give the
//! meshes a one-thread load gives and the values the file holds (worked out from how the file
//! below is written, glTF 2.0 §3.6 and §3.7.2.1); images are read only for the materials the
//! scene draws with.

use glam::{Vec2, Vec3};
use prtracer::load::{load, LoadOptions, Loaded};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-gltf-decode-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load_with_threads(p: &Path, threads: usize) -> Result<Loaded, String> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| load(p, &LoadOptions::default())).map_err(|e| e.to_string())
}

/// Everything a mesh holds, as bits (so that -0.0 and NaN payloads count).
fn mesh_bits(m: &prtracer::Mesh) -> Vec<u32> {
    let mut v = vec![m.material, m.positions.len() as u32, m.indices.len() as u32];
    v.extend(m.positions.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.normals.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.uvs.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.uvs1.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.colors.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.tangents.iter().flat_map(|p| p.to_array()).map(f32::to_bits));
    v.extend(m.indices.iter().flatten());
    v.extend(m.transform.to_cols_array().map(f32::to_bits));
    v
}

fn assert_same_load(a: &Loaded, b: &Loaded, what: &str) {
    let (sa, sb) = (&a.scene, &b.scene);
    assert_eq!(sa.meshes.len(), sb.meshes.len(), "{what}: meshes");
    for (ma, mb) in sa.meshes.iter().zip(&sb.meshes) {
        assert_eq!(ma.name, mb.name, "{what}");
        assert!(mesh_bits(ma) == mesh_bits(mb), "{what}: mesh '{}' differs", ma.name);
    }
    assert_eq!(sa.prototypes.len(), sb.prototypes.len(), "{what}: prototypes");
    for (pa, pb) in sa.prototypes.iter().zip(&sb.prototypes) {
        for (ma, mb) in pa.meshes.iter().zip(&pb.meshes) {
            assert!(mesh_bits(ma) == mesh_bits(mb), "{what}: prototype mesh '{}' differs", ma.name);
        }
    }
    assert_eq!(sa.materials.len(), sb.materials.len(), "{what}: materials");
    assert_eq!(a.report.warnings, b.report.warnings, "{what}: warnings");
    assert_eq!(a.report.material_sources, b.report.material_sources, "{what}: material sources");
    assert_eq!(a.report.images_decoded, b.report.images_decoded, "{what}: images");
}

/// Vertices of the large interleaved primitive: more than one parallel task's worth.
const BIG: usize = 40_000;

/// A mesh of three primitives: (0) `BIG` vertices interleaved POSITION/NORMAL/TEXCOORD_0 (stride
/// 32) with u32 indices (k, k+1, k+2) for every k; (1) a 5-vertex strip with u16 indices;
/// (2) positions without a bufferView, two of the three set by a sparse accessor.
fn multi_primitive_gltf(dir: &Path) -> PathBuf {
    let mut bin: Vec<u8> = Vec::new();
    for k in 0..BIG {
        let k = k as f32;
        for x in [k, 2.0 * k, -k, 0.0, 0.0, 1.0, k / 65536.0, 0.25] {
            bin.extend(x.to_le_bytes());
        }
    }
    let idx0 = bin.len();
    for k in 0..(BIG as u32 - 2) {
        for i in [k, k + 1, k + 2] {
            bin.extend(i.to_le_bytes());
        }
    }
    let strip_pos = bin.len();
    for p in [[0.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]] {
        for x in p {
            bin.extend(x.to_le_bytes());
        }
    }
    let strip_idx = bin.len();
    for i in [0u16, 1, 2, 3, 4, 0] {
        bin.extend(i.to_le_bytes());
    }
    let sparse_idx = bin.len();
    for i in [1u8, 2, 0, 0] {
        bin.push(i);
    }
    let sparse_val = bin.len();
    for x in [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend(x.to_le_bytes());
    }
    let n_idx0 = 3 * (BIG - 2);
    let doc = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "multi", "primitives": [
            {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3},
            {"attributes": {"POSITION": 4}, "indices": 5, "mode": 5},
            {"attributes": {"POSITION": 6}}
        ]}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": idx0, "byteStride": 32},
            {"buffer": 0, "byteOffset": idx0, "byteLength": 4 * n_idx0},
            {"buffer": 0, "byteOffset": strip_pos, "byteLength": 60},
            {"buffer": 0, "byteOffset": strip_idx, "byteLength": 10},
            {"buffer": 0, "byteOffset": sparse_idx, "byteLength": 2},
            {"buffer": 0, "byteOffset": sparse_val, "byteLength": 24}
        ],
        "accessors": [
            {"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": BIG, "type": "VEC3"},
            {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": BIG, "type": "VEC3"},
            {"bufferView": 0, "byteOffset": 24, "componentType": 5126, "count": BIG, "type": "VEC2"},
            {"bufferView": 1, "componentType": 5125, "count": n_idx0, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5126, "count": 5, "type": "VEC3"},
            {"bufferView": 3, "componentType": 5123, "count": 5, "type": "SCALAR"},
            {"componentType": 5126, "count": 3, "type": "VEC3", "sparse": {"count": 2,
                "indices": {"bufferView": 4, "componentType": 5121},
                "values": {"bufferView": 5}}}
        ],
        "buffers": [{"uri": "multi.bin", "byteLength": bin.len()}]
    });
    std::fs::write(dir.join("multi.bin"), &bin).unwrap();
    let p = dir.join("multi.gltf");
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    p
}

#[test]
fn multi_primitive_file_decodes_to_the_values_it_holds_on_any_number_of_threads() {
    let dir = scratch("multi");
    let p = multi_primitive_gltf(&dir);
    let one = load_with_threads(&p, 1).unwrap();
    let four = load_with_threads(&p, 4).unwrap();
    assert_same_load(&one, &four, "multi.gltf, 1 and 4 threads");
    let s = &four.scene;
    let names: Vec<&str> = s.meshes.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["multi/0", "multi/1", "multi/2"]);

    let big = &s.meshes[0];
    assert_eq!(big.positions.len(), BIG);
    assert_eq!(big.indices.len(), BIG - 2);
    for k in [0, 1, 16_383, 16_384, 16_385, 32_768, BIG - 1] {
        let f = k as f32;
        assert_eq!(big.positions[k], Vec3::new(f, 2.0 * f, -f), "position {k}");
        assert_eq!(big.normals[k], Vec3::Z, "normal {k}");
        // v flipped to the bottom-left origin: 1 − 0.25.
        assert_eq!(big.uvs[k], Vec2::new(f / 65536.0, 0.75), "uv {k}");
    }
    assert!(big.positions.iter().enumerate().all(|(k, p)| p.x == k as f32 && p.y == 2.0 * k as f32));
    assert!(big.indices.iter().enumerate().all(|(k, t)| *t == [k as u32, k as u32 + 1, k as u32 + 2]));

    // Strip triangle i is (i, i+1+i%2, i+2−i%2) (glTF 2.0 §3.7.2.1).
    let strip = &s.meshes[1];
    assert_eq!(strip.indices, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
    assert_eq!(strip.positions[3], Vec3::new(1.0, 1.0, 0.0));

    // No bufferView: zeros, then elements 1 and 2 replaced by the sparse values.
    let sparse = &s.meshes[2];
    assert_eq!(sparse.positions, vec![Vec3::ZERO, Vec3::X, Vec3::Y]);
    assert_eq!(sparse.indices, vec![[0, 1, 2]]);
    assert!(sparse.normals.is_empty() && sparse.uvs.is_empty());
}

#[test]
fn an_index_out_of_range_in_a_large_accessor_is_found_first_in_order() {
    let dir = scratch("bad-index");
    let p = multi_primitive_gltf(&dir);
    // Two bad indices in different parallel chunks: the error names the first.
    let mut bin = std::fs::read(dir.join("multi.bin")).unwrap();
    let idx0 = BIG * 32;
    for (k, v) in [(20_000usize, BIG as u32 + 7), (40_000, BIG as u32 + 9)] {
        bin[idx0 + 4 * k..idx0 + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join("multi.bin"), &bin).unwrap();
    for threads in [1, 4] {
        let e = load_with_threads(&p, threads).unwrap_err();
        assert!(
            e.contains("multi.gltf") && e.contains(&format!("index 20000 is {}", BIG + 7)),
            "{threads} threads: {e}"
        );
    }
}

#[test]
fn khronos_models_load_the_same_on_one_and_on_four_threads() {
    let Some(dir) = prtracer::fixtures::shared_model("khronos") else {
        eprintln!("note: the shared Khronos models are absent; skipping");
        return;
    };
    let mut files = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "gltf" || x == "glb") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(!files.is_empty());
    for f in &files {
        let one = load_with_threads(f, 1).unwrap();
        let four = load_with_threads(f, 4).unwrap();
        assert_same_load(&one, &four, &f.display().to_string());
    }
}

/// A 2×1 RGB PNG.
fn tiny_png() -> Vec<u8> {
    let img = image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 0, 0, 255]).unwrap();
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

/// A one-triangle glTF whose primitive uses material `used`: material 0 has `good.png` as its
/// base colour, material 1 `broken.png` (not an image), and texture 2 (`spare.png`, also broken)
/// is used by no material.
fn two_image_gltf(dir: &Path, used: usize) -> PathBuf {
    std::fs::write(dir.join("good.png"), tiny_png()).unwrap();
    std::fs::write(dir.join("broken.png"), b"this is not a PNG").unwrap();
    std::fs::write(dir.join("spare.png"), b"nor is this").unwrap();
    let mut bin = Vec::new();
    for x in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend(x.to_le_bytes());
    }
    let doc: Value = json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": used}]}],
        "materials": [
            {"name": "good", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
            {"name": "broken", "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}}
        ],
        "textures": [{"source": 0}, {"source": 1}, {"source": 2}],
        "images": [{"uri": "good.png"}, {"uri": "broken.png"}, {"uri": "spare.png"}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}
        ],
        "buffers": [{"uri": "tri.bin", "byteLength": bin.len()}]
    });
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let p = dir.join(format!("tri{used}.gltf"));
    std::fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    p
}

#[test]
fn only_the_images_of_used_materials_are_read() {
    let dir = scratch("images");
    let p = two_image_gltf(&dir, 0);
    let l = load_with_threads(&p, 2).unwrap_or_else(|e| panic!("the broken images are not used: {e}"));
    assert_eq!(l.report.images_decoded, 1, "only good.png is read");
    let t = l.scene.materials[0].base_color_texture.as_ref().expect("material 'good' keeps its texture");
    assert_eq!((t.texture.width, t.texture.height), (2, 1));
    let w: Vec<&String> = l.report.warnings.iter().filter(|w| w.contains("images used by no material")).collect();
    assert_eq!(w.len(), 1, "{:?}", l.report.warnings);
    assert!(
        w[0].starts_with("2 × images used by no material of the scene, not read (first: image 1 (broken.png))"),
        "{}",
        w[0]
    );

    // The same file drawing with the material whose image is broken: an error naming both files.
    let p = two_image_gltf(&dir, 1);
    let e = load_with_threads(&p, 2).unwrap_err();
    assert!(e.contains("tri1.gltf") && e.contains("broken.png") && e.contains("baseColorTexture"), "{e}");
}
