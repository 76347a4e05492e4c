//! Loading a 1 M-triangle OBJ: the parallel front end (`load/obj/fast.rs`) against the serial
//! sanitiser + tobj path (`PRT_OBJ_SERIAL=1`), in one interleaved sitting; and the same mesh as
//! a GLB, its accessors decoded on all threads against one (a one-thread rayon pool).
//!
//! The files are written once into the temporary folder from the benchmarks' torus knot
//! (`fixtures::torus_knot(2000, 250)`, its 500 k vertices shared): `v` + `f a b c`, and the same
//! with a `vn` per vertex and `f a//a b//b c//c` corners, as scans are exported; the GLB holds
//! the same vertices (POSITION, f32) and triangles (u32 indices).

mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

fn write_knot(normals: bool) -> PathBuf {
    let path = std::env::temp_dir().join(format!(
        "prt-bench-load-{}{}.obj",
        std::process::id(),
        ["", "-vn"][normals as usize]
    ));
    let mut index: HashMap<[u32; 3], usize> = HashMap::new();
    let (mut verts, mut faces) = (String::new(), String::new());
    for tri in prtracer::fixtures::torus_knot(2000, 250) {
        let ids = tri.map(|p| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            let next = index.len() + 1;
            *index.entry(key).or_insert_with(|| {
                let _ = writeln!(verts, "v {} {} {}", p.x, p.y, p.z);
                if normals {
                    let n = p.normalize_or_zero();
                    let _ = writeln!(verts, "vn {} {} {}", n.x, n.y, n.z);
                }
                next
            })
        });
        if normals {
            let _ = writeln!(faces, "f {0}//{0} {1}//{1} {2}//{2}", ids[0], ids[1], ids[2]);
        } else {
            let _ = writeln!(faces, "f {} {} {}", ids[0], ids[1], ids[2]);
        }
    }
    std::fs::write(&path, verts + &faces).expect("write the bench OBJ");
    path
}

/// The knot as a GLB (glTF 2.0 §4.4): one primitive, POSITION and u32 indices.
fn write_knot_glb() -> PathBuf {
    let path = std::env::temp_dir().join(format!("prt-bench-load-{}.glb", std::process::id()));
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    for tri in prtracer::fixtures::torus_knot(2000, 250) {
        for p in tri {
            let next = index.len() as u32;
            let id = *index.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert_with(|| {
                positions.extend(p.to_array());
                next
            });
            indices.push(id);
        }
    }
    let (n, pos_bytes) = (positions.len() / 3, positions.len() * 4);
    let (lo, hi) = (0..3).fold(([f32::MAX; 3], [f32::MIN; 3]), |(mut lo, mut hi), a| {
        for p in positions.chunks_exact(3) {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
        (lo, hi)
    });
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],"buffers":[{{"byteLength":{}}}],"bufferViews":[{{"buffer":0,"byteLength":{pos_bytes}}},{{"buffer":0,"byteOffset":{pos_bytes},"byteLength":{}}}],"accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{lo:?},"max":{hi:?}}},{{"bufferView":1,"componentType":5125,"count":{},"type":"SCALAR"}}]}}"#,
        pos_bytes + indices.len() * 4,
        indices.len() * 4,
        indices.len()
    );
    let mut json = json.into_bytes();
    json.resize(json.len().div_ceil(4) * 4, b' ');
    let mut bin: Vec<u8> = positions.iter().flat_map(|x| x.to_le_bytes()).collect();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let mut glb = Vec::new();
    let total = 12 + 8 + json.len() + 8 + bin.len();
    for w in [0x4654_6C67u32, 2, total as u32, json.len() as u32, 0x4E4F_534A] {
        glb.extend(w.to_le_bytes());
    }
    glb.extend(&json);
    for w in [bin.len() as u32, 0x004E_4942] {
        glb.extend(w.to_le_bytes());
    }
    glb.extend(&bin);
    std::fs::write(&path, glb).expect("write the bench GLB");
    path
}

fn bench(c: &mut Criterion) {
    let files = [("knot1m", write_knot(false)), ("knot1m-vn", write_knot(true))];
    let opts = prtracer::load::LoadOptions::default();
    let mut group = c.benchmark_group("load");
    for (name, path) in &files {
        for (path_name, serial) in [("fast", false), ("serial", true)] {
            group.bench_function(format!("{name}/{path_name}"), |b| {
                // Set per variant; criterion runs the variants one after another within a group.
                if serial {
                    std::env::set_var("PRT_OBJ_SERIAL", "1");
                } else {
                    std::env::remove_var("PRT_OBJ_SERIAL");
                }
                b.iter(|| prtracer::load::load(path, &opts).expect("loads").scene.meshes.len())
            });
        }
    }
    let glb = write_knot_glb();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    group.bench_function("knot1m-glb/parallel", |b| {
        b.iter(|| prtracer::load::load(&glb, &opts).expect("loads").scene.meshes.len())
    });
    group.bench_function("knot1m-glb/one-thread", |b| {
        b.iter(|| one.install(|| prtracer::load::load(&glb, &opts).expect("loads").scene.meshes.len()))
    });
    group.finish();
    for p in files.iter().map(|f| &f.1).chain([&glb]) {
        let _ = std::fs::remove_file(p);
    }
}

criterion_group! {
    name = benches;
    config = common::criterion(10, Duration::from_secs(1), Duration::from_secs(8));
    targets = bench
}
criterion_main!(benches);
