//! OBJ models converted to meshes in parallel chunks of faces: the triangles a face-by-face
//! conversion gives (fans of convex quads, (a, b, c) and (a, c, d)), and its warnings with their
//! counts, first examples and order.

use prtracer::load::{load, LoadOptions, Loaded};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Grid quads: more than two parallel tasks' worth.
const COLS: usize = 200;
const ROWS: usize = 100;

fn load_with_threads(p: &Path, threads: usize) -> Loaded {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| load(p, &LoadOptions::default())).unwrap_or_else(|e| panic!("{e}"))
}

/// Object 'grid': `COLS × ROWS` unit quads, counter-clockwise, with three other faces among
/// them: at face 3 a 513-gon (a circle with one vertex pulled to its centre: concave and too
/// large for ear clipping, so fanned), at faces 9000 and 17000 a concave dart.
fn grid_obj(dir: &Path) -> PathBuf {
    let mut s = String::from("o grid\n");
    for y in 0..=ROWS {
        for x in 0..=COLS {
            let _ = writeln!(s, "v {x} {y} 0");
        }
    }
    let grid_vertices = (COLS + 1) * (ROWS + 1);
    let circle = grid_vertices + 1;
    let _ = writeln!(s, "v 0 0 10");
    for k in 1..513 {
        let a = std::f64::consts::TAU * k as f64 / 513.0;
        let _ = writeln!(s, "v {} {} 10", 100.0 * a.cos(), 100.0 * a.sin());
    }
    let dart = circle + 513;
    for (x, y) in [(0.5, 0.3), (0.0, 1.0), (0.5, 0.0), (1.0, 1.0)] {
        let _ = writeln!(s, "v {x} {y} 20");
    }
    let v = |x: usize, y: usize| y * (COLS + 1) + x + 1;
    let mut face = 0;
    for y in 0..ROWS {
        for x in 0..COLS {
            match face {
                3 => {
                    let corners: Vec<String> = (circle..circle + 513).map(|k| k.to_string()).collect();
                    let _ = writeln!(s, "f {}", corners.join(" "));
                    face += 1;
                }
                9000 | 17000 => {
                    let _ = writeln!(s, "f {} {} {} {}", dart, dart + 1, dart + 2, dart + 3);
                    face += 1;
                }
                _ => {}
            }
            let _ = writeln!(s, "f {} {} {} {}", v(x, y), v(x + 1, y), v(x + 1, y + 1), v(x, y + 1));
            face += 1;
        }
    }
    let dir = dir.join(format!("prtracer-obj-convert-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("grid.obj");
    std::fs::write(&p, s).unwrap();
    p
}

#[test]
fn faces_converted_in_parallel_chunks_give_the_face_by_face_triangles_and_warnings() {
    let p = grid_obj(&std::env::temp_dir());
    let four = load_with_threads(&p, 4);
    let one = load_with_threads(&p, 1);
    let m = &four.scene.meshes[0];
    assert_eq!(four.scene.meshes.len(), 1);
    assert_eq!(m.indices, one.scene.meshes[0].indices, "1 and 4 threads");
    // 20,000 quads of 2 triangles, the 513-gon's 511, two darts of 2.
    assert_eq!(m.indices.len(), 2 * COLS * ROWS + 511 + 4);
    // Mesh vertices are the distinct corners in order of first use: grid quad (x, y) before the
    // 513-gon uses (x, y), (x+1, y), then row y+1. The first quad is vertices 0, 1, 2, 3.
    assert_eq!(m.indices[0], [0, 1, 2]);
    assert_eq!(m.indices[1], [0, 2, 3]);
    // The quad after the 513-gon (face 4, grid quad 3) follows its 511 fan triangles, which all
    // start at the 513-gon's first corner.
    assert!(m.indices[6..6 + 511].iter().all(|t| t[0] == m.indices[6][0]));
    let w: Vec<&String> = four.report.warnings.iter().filter(|w| w.contains("polygons")).collect();
    assert_eq!(
        w,
        [
            "self-intersecting or huge concave polygons fan-triangulated: object 'grid', 513 vertices",
            "2 × concave polygons triangulated by ear clipping (first: object 'grid')",
        ],
        "{:?}",
        four.report.warnings
    );
    assert_eq!(four.report.warnings, one.report.warnings);
}
