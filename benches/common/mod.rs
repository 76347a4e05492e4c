//! Meshes shared by the benches: a procedural ≥1M-triangle torus knot and the shared models.

#![allow(dead_code)]

use glam::Vec3A;
use prtracer::{Camera, Geometry};

/// The bumpy (p, q) = (3, 7) torus-knot tube of ../shared/tools/embree_ref/gen_knot.py, re-implemented
/// (f64 like numpy, then f32): `2·segments·sides` triangles, quads fanned as (v00,v10,v11),
/// (v00,v11,v01). Its density varies: the tube radius has bumps and the knot's curvature packs
/// segments tightly on the inside of bends.
pub fn torus_knot(segments: usize, sides: usize) -> Geometry {
    let (p, q) = (3.0f64, 7.0f64);
    let curve = |t: f64| {
        let r = 2.0 + (q * t).cos();
        [r * (p * t).cos(), r * (p * t).sin(), -(q * t).sin()]
    };
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let norm = |a: [f64; 3]| {
        let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let cross =
        |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let mut pts = Vec::with_capacity(segments * sides);
    for i in 0..segments {
        let t = i as f64 * (2.0 * std::f64::consts::PI / segments as f64);
        let c = curve(t);
        let tan = norm(sub(curve(t + 1e-4), curve(t - 1e-4)));
        let nrm = norm(cross(tan, [0.0, 0.0, 1.0]));
        let bin = cross(tan, nrm);
        for j in 0..sides {
            let s = j as f64 * (2.0 * std::f64::consts::PI / sides as f64);
            let rad = 0.42 + 0.05 * (17.0 * t).sin() * (9.0 * s).cos() + 0.02 * (61.0 * t + 23.0 * s).sin();
            let k = |a: usize| c[a] + rad * (s.cos() * nrm[a] + s.sin() * bin[a]);
            pts.push(Vec3A::new(k(0) as f32, k(1) as f32, k(2) as f32));
        }
    }
    let mut triangles = Vec::with_capacity(2 * segments * sides);
    for i in 0..segments {
        for j in 0..sides {
            let v00 = pts[i * sides + j];
            let v10 = pts[((i + 1) % segments) * sides + j];
            let v11 = pts[((i + 1) % segments) * sides + (j + 1) % sides];
            let v01 = pts[i * sides + (j + 1) % sides];
            triangles.push([v00, v10, v11]);
            triangles.push([v00, v11, v01]);
        }
    }
    Geometry { triangles, spheres: Vec::new() }
}

/// The embree_ref `--auto-camera` framing (the scene's framing camera).
pub fn framing_camera(g: &Geometry) -> Camera {
    let b = g.bounds();
    let c = glam::Vec3::from(b.center());
    Camera::look_at(c + glam::Vec3::new(0.6, 0.4, 1.0) * (b.diagonal() * 1.2), c, glam::Vec3::Y, 45.0)
        .expect("non-degenerate bounds")
}

/// embree_ref's `--auto-light` position.
pub fn framing_light(g: &Geometry) -> Vec3A {
    let b = g.bounds();
    b.center() + Vec3A::new(-0.5, 1.5, 0.5) * b.diagonal()
}

/// The procedural knot and each shared model that is present, as (name, world-space geometry).
pub fn meshes() -> Vec<(String, Geometry)> {
    let mut v = vec![("knot1m".to_string(), torus_knot(2000, 250))];
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/models");
    for (name, rel) in [("bunny", "stanford-bunny/stanford-bunny.obj"), ("sponza", "sponza-dabrovic/sponza.obj")] {
        let path = root.join(rel);
        if !path.exists() {
            eprintln!("note: {} not found; skipping", path.display());
            continue;
        }
        match prtracer::load::load_scene(&path, &Default::default()) {
            Ok(scene) => {
                let cfg = prtracer::AccelConfig { kind: prtracer::AccelKind::List, ..Default::default() };
                match scene.prepare(&cfg) {
                    Ok(p) => v.push((name.to_string(), p.geometry)),
                    Err(e) => eprintln!("note: {}: {e}; skipping", path.display()),
                }
            }
            Err(e) => eprintln!("note: {}: {e}; skipping", path.display()),
        }
    }
    v
}
