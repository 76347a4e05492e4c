//! PLY meshes through the public loader: one quad written by the test in ASCII, binary
//! little-endian and binary big-endian must load to the same mesh, with the values the file
//! holds; bad files fail with the file's name and the problem.

use glam::{Vec2, Vec3, Vec4};
use prtracer::load::{load, LoadOptions};
use std::path::PathBuf;

/// A vertex: position, normal, uv, colour (uchar).
type Vertex = ([f32; 3], [f32; 3], [f32; 2], [u8; 4]);

/// The quad's vertices.
const VERTICES: [Vertex; 4] = [
    ([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0], [255, 0, 0, 255]),
    ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0], [0, 255, 0, 128]),
    ([1.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0], [0, 0, 255, 255]),
    ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0], [188, 188, 188, 0]),
];

fn header(format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment written by tests/ply.rs\nelement vertex 4\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float s\nproperty float t\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
}

fn ascii() -> Vec<u8> {
    let mut s = header("ascii");
    for (p, n, uv, c) in VERTICES {
        s += &format!(
            "{} {} {} {} {} {} {} {} {} {} {} {}\n",
            p[0], p[1], p[2], n[0], n[1], n[2], uv[0], uv[1], c[0], c[1], c[2], c[3]
        );
    }
    s += "4 0 1 2 3\n";
    s.into_bytes()
}

fn binary(big_endian: bool) -> Vec<u8> {
    let mut b = header(if big_endian { "binary_big_endian" } else { "binary_little_endian" }).into_bytes();
    let f = |b: &mut Vec<u8>, v: f32| b.extend(if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
    for (p, n, uv, c) in VERTICES {
        p.iter().chain(&n).chain(&uv).for_each(|&v| f(&mut b, v));
        b.extend(c);
    }
    b.push(4);
    for i in 0..4i32 {
        b.extend(if big_endian { i.to_be_bytes() } else { i.to_le_bytes() });
    }
    b
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("prtracer-ply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// sRGB decoding of an 8-bit value (IEC 61966-2-1), written out here independently.
fn srgb(v: u8) -> f32 {
    let c = v as f64 / 255.0;
    (if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }) as f32
}

#[test]
fn ascii_and_both_binary_byte_orders_load_the_same_quad() {
    for (name, bytes) in [("a.ply", ascii()), ("le.ply", binary(false)), ("be.ply", binary(true))] {
        let path = write(name, &bytes);
        let l = load(&path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(l.scene.meshes.len(), 1, "{name}");
        let m = &l.scene.meshes[0];
        assert_eq!(m.positions, VERTICES.map(|v| Vec3::from(v.0)).to_vec(), "{name}");
        assert_eq!(m.normals, vec![Vec3::Z; 4], "{name}");
        assert_eq!(m.uvs, VERTICES.map(|v| Vec2::from(v.2)).to_vec(), "{name}");
        // The quad 0 1 2 3 becomes two triangles of the same winding (normal +Z).
        assert_eq!(m.indices.len(), 2, "{name}");
        for t in &m.indices {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            assert!((b - a).cross(c - a).z > 0.0, "{name}: winding of {t:?}");
        }
        // Colours: uchar RGB sRGB-decoded, alpha linear (/255).
        assert_eq!(m.colors.len(), 4, "{name}");
        for (got, (_, _, _, c)) in m.colors.iter().zip(VERTICES) {
            let want = Vec4::new(srgb(c[0]), srgb(c[1]), srgb(c[2]), c[3] as f32 / 255.0);
            assert!((*got - want).abs().max_element() < 1e-6, "{name}: {got} vs {want}");
        }
        assert!(l.report.warnings.is_empty(), "{name}: {:?}", l.report.warnings);
    }
}

#[test]
fn bad_files_name_the_file_and_the_problem() {
    let cases: [(&str, Vec<u8>, &str); 6] = [
        ("wide.ply", b"ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nend_header\n".to_vec(), "more than 32-bit indices can address"),
        ("huge.ply", b"ply\nformat ascii 1.0\nelement vertex 3000000000\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n".to_vec(), "3000000000"),
        ("truncated.ply", binary(false)[..binary(false).len() - 6].to_vec(), "truncated"),
        ("index.ply", String::from_utf8(ascii()).unwrap().replace("4 0 1 2 3", "3 0 1 9").into_bytes(), "vertex index 9 out of range"),
        ("points.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n".to_vec(), "no faces"),
        ("noheader.ply", b"ply\nformat ascii 1.0\nelement vertex 1\n".to_vec(), "end_header"),
    ];
    for (name, bytes, needle) in cases {
        let path = write(name, &bytes);
        let e = load(&path, &LoadOptions::default()).err().unwrap_or_else(|| panic!("{name} must fail")).to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: expected '{needle}' in: {e}");
    }
}

#[test]
fn the_cli_renders_a_ply_file() {
    let path = write("cli.ply", &binary(false));
    let out = path.with_extension("pfm");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_prtracer"))
        .args(["render", "--size", "16x12", "-q", "-o"])
        .arg(&out)
        .arg(&path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::metadata(&out).unwrap().len() > 16 * 12 * 12);
}
