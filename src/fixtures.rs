//! One generator of test and benchmark inputs, shared by the unit tests, `tests/`, `benches/` and
//! the stress suite (obvhs's `test_util.rs` is the model): meshes of known shape, random meshes
//! of the kinds that break traversals and intersectors, hard ray sets, and where the shared
//! models live. Every random generator takes a seeded [`Rng`], so a failure reproduces from its
//! seed. The benchmark ray sets with the Embree reference tool's conventions are
//! [`crate::tools::raysets`].

use std::path::PathBuf;

use glam::Vec3A;

use crate::geometry::{AlphaSource, Geometry, HitFilter, Sphere};
use crate::ray::Ray;
use crate::rng::Rng;
use crate::texture::{Texels, Texture};

/// An indexed triangle mesh in world space, with what the watertightness tests need to know.
#[derive(Clone, Debug, Default)]
pub struct TestMesh {
    /// Name for reports.
    pub name: String,
    /// Vertex positions.
    pub positions: Vec<Vec3A>,
    /// Triangles.
    pub indices: Vec<[u32; 3]>,
    /// True when the mesh is closed and star-shaped around `centre`: rays from near the centre
    /// must hit, and must hit nothing before the surface point they are aimed at.
    pub star_shaped: bool,
    /// The centre for `star_shaped` meshes.
    pub centre: Vec3A,
}

impl TestMesh {
    /// A closed latitude–longitude sphere of `stacks × slices` around the origin with every
    /// vertex's radius `1 ± perturb` (uniform), consistently wound outwards (pbrt-v4's
    /// `Triangle.Watertight` mesh). Shared vertices: watertight in exact arithmetic.
    pub fn perturbed_sphere(rng: &mut Rng, stacks: u32, slices: u32, perturb: f32) -> TestMesh {
        assert!(stacks >= 2 && slices >= 3, "a sphere needs at least 2 stacks and 3 slices");
        let mut r = || 1.0 + perturb * (2.0 * rng.f32() - 1.0);
        let mut positions = vec![Vec3A::Y * r()];
        for i in 1..stacks {
            let theta = std::f32::consts::PI * i as f32 / stacks as f32;
            for j in 0..slices {
                let phi = std::f32::consts::TAU * j as f32 / slices as f32;
                let d = Vec3A::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                positions.push(d * r());
            }
        }
        positions.push(-Vec3A::Y * r());
        let ring = |i: u32, j: u32| 1 + (i - 1) * slices + j % slices;
        let bottom = positions.len() as u32 - 1;
        let mut indices = Vec::new();
        for j in 0..slices {
            indices.push([0, ring(1, j + 1), ring(1, j)]);
            indices.push([bottom, ring(stacks - 1, j), ring(stacks - 1, j + 1)]);
        }
        for i in 1..stacks - 1 {
            for j in 0..slices {
                let (a, b, c, d) = (ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1));
                indices.push([a, b, d]);
                indices.push([a, d, c]);
            }
        }
        TestMesh { name: "sphere".into(), positions, indices, star_shaped: true, centre: Vec3A::ZERO }
    }

    /// The cube [−1, 1]³ as 12 triangles sharing 8 vertices, wound outwards.
    pub fn cube() -> TestMesh {
        let positions = (0..8)
            .map(|i| {
                Vec3A::new(
                    if i & 1 == 0 { -1.0 } else { 1.0 },
                    if i & 2 == 0 { -1.0 } else { 1.0 },
                    if i & 4 == 0 { -1.0 } else { 1.0 },
                )
            })
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let indices = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        TestMesh { name: "cube".into(), positions, indices, star_shaped: true, centre: Vec3A::ZERO }
    }

    /// The vertices of triangle `t`.
    pub fn triangle(&self, t: usize) -> [Vec3A; 3] {
        self.indices[t].map(|k| self.positions[k as usize])
    }

    /// Every triangle, in order.
    pub fn triangles(&self) -> Vec<[Vec3A; 3]> {
        (0..self.indices.len()).map(|t| self.triangle(t)).collect()
    }

    /// The flat primitive list of the mesh (no spheres).
    pub fn geometry(&self) -> Geometry {
        Geometry { triangles: self.triangles().into(), spheres: Vec::new(), filter: None }
    }
}

/// `n` random triangles: centres uniform in [−1, 1]³, each vertex at a random direction from the
/// centre at a distance log-uniform in `[min_size, max_size]` — slivers, needles and overlaps
/// included.
pub fn triangle_soup(rng: &mut Rng, n: usize, min_size: f32, max_size: f32) -> Vec<[Vec3A; 3]> {
    let (lo, hi) = (min_size.log10(), max_size.log10());
    (0..n)
        .map(|_| {
            let c = rng.point_in(Vec3A::splat(-1.0), Vec3A::ONE);
            let mut vertex = || c + rng.direction() * 10f32.powf(rng.range(lo, hi));
            [vertex(), vertex(), vertex()]
        })
        .collect()
}

/// A height field of about `n` triangles over the unit square on an integer grid of heights
/// 0, 0.25 … 1 (a third of them 0): shared axis-aligned edges, flat axis-aligned patches, and
/// needle and sliver triangles at steep steps — where traversals slip past shared faces.
pub fn height_field(rng: &mut Rng, n: usize) -> Vec<[Vec3A; 3]> {
    let k = ((n as f32 / 2.0).sqrt().ceil() as usize).clamp(1, 24);
    let h: Vec<f32> =
        (0..(k + 1) * (k + 1)).map(|_| if rng.below(3) == 0 { 0.0 } else { rng.below(5) as f32 * 0.25 }).collect();
    let p = |i: usize, j: usize| Vec3A::new(i as f32 / k as f32, h[i * (k + 1) + j], j as f32 / k as f32);
    let mut tris = Vec::with_capacity(2 * k * k);
    for i in 0..k {
        for j in 0..k {
            tris.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            tris.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    tris
}

/// `n` spheres with centres uniform in [−1, 1]³ and radii uniform in `[min_radius, max_radius)`,
/// of material 0.
pub fn random_spheres(rng: &mut Rng, n: usize, min_radius: f32, max_radius: f32) -> Vec<Sphere> {
    (0..n)
        .map(|_| {
            let c = rng.point_in(Vec3A::splat(-1.0), Vec3A::ONE);
            Sphere::new(c, rng.range(min_radius, max_radius), 0)
        })
        .collect()
}

/// The bumpy (p, q) = (3, 7) torus-knot tube of the Embree reference tool's `gen_knot.py`,
/// re-implemented (f64 like numpy, then f32): `2·segments·sides` triangles, quads fanned as
/// (v00, v10, v11), (v00, v11, v01). Its density varies: the tube radius has bumps and the knot's
/// curvature packs segments tightly on the inside of bends. `torus_knot(2000, 250)` is the
/// benchmarks' 1 M-triangle knot.
pub fn torus_knot(segments: usize, sides: usize) -> Vec<[Vec3A; 3]> {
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
    triangles
}

/// `count` rays of every hard kind for `g`, drawn in turn: random rays; rays aimed exactly at
/// vertices (unnormalised direction, the vertex at t = 1) and at points of edges; rays from
/// inside the bounds; axis-parallel rays from origins sharing a vertex's other coordinates (so
/// they run along shared axis-aligned edges and faces), with ±0.0 components; generic
/// directions with components forced to ±0.0; and bounded, shadow-ray-like ranges, some starting
/// past t = 0. Origins lie in the bounds grown by half their extent.
pub fn hard_rays(rng: &mut Rng, g: &Geometry, count: usize) -> Vec<Ray> {
    let b = g.bounds();
    let (lo, hi) = (b.min, b.max);
    let ext = (hi - lo).max(Vec3A::splat(1e-6));
    let centre = b.center();
    let verts: Vec<Vec3A> = g.triangles.iter().flatten().filter(|p| p.is_finite()).collect();
    let axis_dirs = [
        Vec3A::X,
        -Vec3A::X,
        Vec3A::Y,
        -Vec3A::Y,
        Vec3A::Z,
        -Vec3A::Z,
        Vec3A::new(-0.0, -1.0, -0.0),
        Vec3A::new(-0.0, 1.0, 0.0),
        Vec3A::new(1.0, -0.0, -0.0),
        Vec3A::new(-0.0, -0.0, -1.0),
    ];
    let mut rays = Vec::with_capacity(count);
    while rays.len() < count {
        let o = rng.point_in(lo - ext * 0.5, hi + ext * 0.5);
        let r = match rng.below(8) {
            0 => Ray::new(o, rng.direction()),
            1 if !verts.is_empty() => Ray::new(o, verts[rng.below(verts.len())] - o),
            2 if !g.triangles.is_empty() => {
                let t = g.triangles.at(rng.below(g.triangles.len()));
                let k = rng.below(3);
                let s = if rng.coin() { 0.5 } else { rng.f32() };
                let p = t[k] + (t[(k + 1) % 3] - t[k]) * s;
                Ray::new(o, (p - o).normalize_or_zero())
            }
            3 => Ray::new(if rng.coin() { centre } else { rng.point_in(lo, hi) }, rng.direction()),
            4 | 5 if !verts.is_empty() => {
                let d = axis_dirs[rng.below(axis_dirs.len())];
                let v = verts[rng.below(verts.len())];
                let mut o = o;
                for a in 0..3 {
                    if d[a] == 0.0 && rng.below(4) != 0 {
                        o[a] = v[a];
                    }
                }
                Ray::new(o, d)
            }
            6 => {
                let mut d = rng.direction();
                d[rng.below(3)] = if rng.coin() { -0.0 } else { 0.0 };
                if rng.coin() {
                    d[rng.below(3)] = -0.0;
                }
                Ray::new(o, if d == Vec3A::ZERO { Vec3A::X } else { d })
            }
            _ => {
                let t_min = if rng.coin() { 0.0 } else { rng.range(0.0, 0.5) * ext.length() };
                Ray::with_range(o, rng.direction(), t_min, t_min + rng.range(0.0, 1.5) * ext.length())
            }
        };
        // A zero direction (a vertex or edge point at the origin) is not a ray.
        if r.dir != Vec3A::ZERO {
            rays.push(r);
        }
    }
    rays
}

/// Four packets of `packet` rays from one origin each, as the wide BVH's packet path takes them
/// (`packet` = [`crate::accel::PACKET`]): towards points near one vertex of the mesh (directions of one sign, so the
/// interval test runs; two spreads), towards random directions (mixed signs: the packet falls
/// back to single rays), and an axis-grazing packet with a −0.0 component in every ray.
pub fn ray_packets(rng: &mut Rng, g: &Geometry, packet: usize) -> Vec<Ray> {
    let b = g.bounds();
    let ext = (b.max - b.min).max(Vec3A::splat(1e-6));
    let mut rays = Vec::with_capacity(4 * packet);
    for k in 0..4 {
        let o = b.center() + rng.point_in(Vec3A::splat(-1.5), Vec3A::splat(1.5)) * ext;
        let target = if g.triangles.is_empty() { b.center() } else { g.triangles.at(rng.below(g.triangles.len()))[0] };
        for _ in 0..packet {
            let d = match k {
                0 | 1 => (target + rng.direction() * ext * 0.05 * (k + 1) as f32 - o).normalize_or_zero(),
                2 => rng.direction(),
                _ => Vec3A::new(rng.range(0.01, 0.2), -1.0, -0.0),
            };
            rays.push(Ray::new(o, if d == Vec3A::ZERO { Vec3A::X } else { d }));
        }
    }
    rays
}

/// A hit filter for `triangles` triangles: about a third of them alpha-masked (by an 8×8 texture of
/// random alphas with a random cutoff, read at random texture coordinates in [−1, 2]² so every
/// wrap of the texture is used and with random vertex alphas, or by vertex alpha and factor
/// alone), about a third single-sided, some both.
pub fn random_hit_filter(rng: &mut Rng, triangles: usize) -> HitFilter {
    let texels = (0..64).map(|_| [255, 255, 255, rng.below(256) as u8]).collect();
    let texture =
        std::sync::Arc::new(Texture::from_texels("random alpha", 8, 8, Texels::Linear8(texels)).expect("8×8"));
    let mut f = HitFilter::new(triangles);
    let textured =
        f.add_source(AlphaSource { factor: 1.0, cutoff: rng.range(0.2, 0.8), texture: Some(texture), channel: 3 });
    let plain = f.add_source(AlphaSource { factor: rng.range(0.5, 1.0), cutoff: 0.5, texture: None, channel: 3 });
    for prim in 0..triangles as u32 {
        if rng.below(3) == 0 {
            let uv = [(); 3].map(|_| glam::Vec2::new(rng.range(-1.0, 2.0), rng.range(-1.0, 2.0)));
            let alpha = [(); 3].map(|_| rng.range(0.5, 1.0));
            f.mask(prim, if rng.coin() { textured } else { plain }, uv, alpha);
        }
        if rng.below(3) == 0 {
            f.single_sided(prim);
        }
    }
    f
}

/// The shared models folder (`../shared/models` beside the crate), found through the
/// `CARGO_MANIFEST_DIR` that cargo sets when it runs tests and benches, or
/// `PRTRACER_MODELS`; `None` when neither points at an existing folder.
pub fn shared_models_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("PRTRACER_MODELS") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR")?).join("../shared/models"),
    };
    dir.is_dir().then_some(dir)
}

/// The shared model at `relative` (e.g. `stanford-bunny/stanford-bunny.obj`), or `None` with a
/// note on stderr saying it is skipped, so tests that need it skip cleanly on a machine without
/// the models.
pub fn shared_model(relative: &str) -> Option<PathBuf> {
    let path = shared_models_dir().map(|d| d.join(relative)).filter(|p| p.exists());
    if path.is_none() {
        diag!("note: shared model {relative} not found; skipping");
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn signed_volume(m: &TestMesh) -> f32 {
        (0..m.indices.len())
            .map(|t| {
                let [a, b, c] = m.triangle(t);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn test_meshes_are_closed_two_manifolds_wound_outwards() {
        for m in [TestMesh::perturbed_sphere(&mut Rng::new(1), 8, 16, 0.05), TestMesh::cube()] {
            let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
            for t in &m.indices {
                for k in 0..3 {
                    // Directed edges: a consistently wound closed mesh has each edge once each way.
                    *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
                }
            }
            for (&(a, b), &c) in &edges {
                assert_eq!(c, 1, "{}: edge {a}-{b} used {c} times one way", m.name);
                assert_eq!(edges.get(&(b, a)), Some(&1), "{}: edge {a}-{b} has no twin", m.name);
            }
            // Outward winding: the signed volume (divergence theorem) is positive.
            assert!(signed_volume(&m) > 0.0, "{}", m.name);
        }
        assert_eq!(TestMesh::cube().indices.len(), 12);
        let sphere = TestMesh::perturbed_sphere(&mut Rng::new(1), 8, 16, 0.0);
        assert_eq!(sphere.indices.len(), 2 * 16 + 2 * 16 * 6);
        assert!(sphere.positions.iter().all(|p| (p.length() - 1.0).abs() < 1e-6));
    }

    #[test]
    fn cube_volume_is_eight() {
        assert!((signed_volume(&TestMesh::cube()) - 8.0).abs() < 1e-5);
    }

    #[test]
    fn knot_has_the_stated_size_and_no_defects() {
        let t = torus_knot(40, 10);
        assert_eq!(t.len(), 2 * 40 * 10);
        assert!(t.iter().all(|t| crate::geometry::triangle_defect(t).is_none()));
    }

    #[test]
    fn generators_are_seeded() {
        let g = Geometry {
            triangles: triangle_soup(&mut Rng::new(3), 50, 0.01, 0.1).into(),
            spheres: vec![],
            filter: None,
        };
        let again = Geometry {
            triangles: triangle_soup(&mut Rng::new(3), 50, 0.01, 0.1).into(),
            spheres: vec![],
            filter: None,
        };
        assert_eq!(g.triangles, again.triangles);
        let rays = hard_rays(&mut Rng::new(4), &g, 200);
        assert_eq!(rays.len(), 200);
        assert!(rays.iter().all(|r| r.dir != Vec3A::ZERO));
        assert_eq!(ray_packets(&mut Rng::new(4), &g, 64).len(), 4 * 64);
        let field = height_field(&mut Rng::new(5), 100);
        assert!(field.iter().flatten().all(|p| (0.0..=1.0).contains(&p.y)));
    }
}
