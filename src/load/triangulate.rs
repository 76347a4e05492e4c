//! Polygon triangulation for OBJ faces: a fan for convex polygons, ear clipping for concave ones.
//!
//! tobj's own triangulation is a fan from the first vertex, which is only correct for convex
//! polygons: a fan over an L-shape or a dart covers area outside the polygon. So faces are loaded
//! untriangulated and split here. The polygon is projected onto the coordinate plane most
//! parallel to it (dropping the largest component of Newell's normal, Newell 1972 as given in
//! Sutherland, Sproull & Schumacker 1974) and clipped in 2D (Meisters 1975's two-ears theorem;
//! the O(n²) cyclic scan of Eberly, "Triangulation by Ear Clipping", 2002). All arithmetic is f64.

use glam::{DVec2, DVec3, Vec3};

/// What the triangulation found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolygonKind {
    /// Convex (or a triangle): fan from the first vertex.
    Convex,
    /// Concave: ear clipping.
    Concave,
    /// Zero area (all vertices collinear or coincident): fanned, the triangles have zero area.
    Degenerate,
    /// Self-intersecting, or too large for exact clipping: ear clipping where it could, the rest
    /// fanned (may cover area outside the polygon).
    Invalid,
}

/// Concave polygons with more vertices than this are fanned (ear clipping is O(n²) to O(n³)).
pub const MAX_EAR_CLIP_VERTICES: usize = 512;

/// Triangulates the polygon `points` (in order, either winding) into `n − 2` triangles of local
/// vertex indices with the polygon's own winding. Fewer than 3 points give no triangles.
pub fn triangulate_polygon(points: &[Vec3]) -> (Vec<[usize; 3]>, PolygonKind) {
    let mut out = Vec::new();
    let kind = triangulate_polygon_into(points, &mut out);
    (out, kind)
}

/// Polygons of up to this many vertices are triangulated without allocating.
const SMALL: usize = 8;

/// [`triangulate_polygon`], appending the triangles to `out` (which is not cleared); polygons of
/// up to [`SMALL`] vertices that need no ear clipping allocate nothing.
pub fn triangulate_polygon_into(points: &[Vec3], out: &mut Vec<[usize; 3]>) -> PolygonKind {
    let n = points.len();
    if n < 3 {
        return PolygonKind::Degenerate;
    }
    let mut fan = |kind| {
        out.extend((1..n - 1).map(|i| [0, i, i + 1]));
        kind
    };
    if n == 3 {
        return fan(PolygonKind::Convex);
    }
    let (mut p_small, mut p_large) = ([DVec3::ZERO; SMALL], Vec::new());
    let p: &[DVec3] = if n <= SMALL {
        for (d, v) in p_small.iter_mut().zip(points) {
            *d = v.as_dvec3();
        }
        &p_small[..n]
    } else {
        p_large.extend(points.iter().map(|v| v.as_dvec3()));
        &p_large
    };
    if !p.iter().all(|v| v.is_finite()) {
        return fan(PolygonKind::Degenerate);
    }
    // Newell's normal: robust for non-planar polygons, its length is twice the area.
    let mut normal = DVec3::ZERO;
    for i in 0..n {
        let (a, b) = (p[i], p[(i + 1) % n]);
        normal += DVec3::new((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x), (a.x - b.x) * (a.y + b.y));
    }
    let abs = normal.abs();
    if abs.max_element().is_nan() || abs.max_element() <= 0.0 {
        return fan(PolygonKind::Degenerate);
    }
    // Project by dropping the dominant axis; order the remaining two so that the projected
    // polygon is counter-clockwise exactly when the 3D normal's dominant component is positive.
    let project: fn(DVec3) -> DVec2 = if abs.x >= abs.y && abs.x >= abs.z {
        |v| DVec2::new(v.y, v.z)
    } else if abs.y >= abs.z {
        |v| DVec2::new(v.z, v.x)
    } else {
        |v| DVec2::new(v.x, v.y)
    };
    let (mut q_small, mut q_large) = ([DVec2::ZERO; SMALL], Vec::new());
    let q: &[DVec2] = if n <= SMALL {
        for (d, &v) in q_small.iter_mut().zip(p) {
            *d = project(v);
        }
        &q_small[..n]
    } else {
        q_large.extend(p.iter().map(|&v| project(v)));
        &q_large
    };
    let area2: f64 = (0..n).map(|i| q[i].perp_dot(q[(i + 1) % n])).sum();
    if area2 == 0.0 {
        return fan(PolygonKind::Degenerate);
    }
    let s = area2.signum();
    let turn = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - b) * s;
    // Tolerance relative to the polygon's size, so collinear vertices count as convex.
    let eps = area2.abs() * 1e-12;
    let convex = (0..n).all(|i| turn(q[(i + n - 1) % n], q[i], q[(i + 1) % n]) >= -eps);
    if convex {
        return fan(PolygonKind::Convex);
    }
    if n > MAX_EAR_CLIP_VERTICES {
        return fan(PolygonKind::Invalid);
    }
    let (tris, kind) = ear_clip(q, s);
    out.extend(tris);
    kind
}

fn ear_clip(q: &[DVec2], s: f64) -> (Vec<[usize; 3]>, PolygonKind) {
    let n = q.len();
    let cross = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - a) * s;
    let mut v: Vec<usize> = (0..n).collect();
    let mut tris = Vec::with_capacity(n - 2);
    let mut kind = PolygonKind::Concave;
    let mut i = 0;
    let mut misses = 0;
    while v.len() > 3 {
        let m = v.len();
        let (ia, ib, ic) = (v[(i + m - 1) % m], v[i % m], v[(i + 1) % m]);
        let (a, b, c) = (q[ia], q[ib], q[ic]);
        let is_ear = cross(a, b, c) > 0.0
            && !v.iter().any(|&k| {
                let p = q[k];
                k != ia
                    && k != ib
                    && k != ic
                    && p != a
                    && p != b
                    && p != c
                    && cross(a, b, p) >= 0.0
                    && cross(b, c, p) >= 0.0
                    && cross(c, a, p) >= 0.0
            });
        if is_ear {
            tris.push([ia, ib, ic]);
            v.remove(i % m);
            i = (i + m - 2) % (m - 1);
            misses = 0;
        } else {
            i = (i + 1) % m;
            misses += 1;
            if misses >= m {
                // No ear in a full turn: the polygon intersects itself. Fan what is left.
                kind = PolygonKind::Invalid;
                for k in 1..v.len() - 1 {
                    tris.push([v[0], v[k], v[k + 1]]);
                }
                return (tris, kind);
            }
        }
    }
    tris.push([v[0], v[1], v[2]]);
    (tris, kind)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn shoelace(p: &[(f64, f64)]) -> f64 {
        (0..p.len()).map(|i| p[i].0 * p[(i + 1) % p.len()].1 - p[(i + 1) % p.len()].0 * p[i].1).sum::<f64>() * 0.5
    }

    fn tri_area(p: &[(f64, f64)], t: [usize; 3]) -> f64 {
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        0.5 * ((b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1))
    }

    /// Even-odd point-in-polygon, independent of the clipper.
    fn inside(p: &[(f64, f64)], x: f64, y: f64) -> bool {
        let mut c = false;
        for i in 0..p.len() {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            if (a.1 > y) != (b.1 > y) && x < (b.0 - a.0) * (y - a.1) / (b.1 - a.1) + a.0 {
                c = !c;
            }
        }
        c
    }

    fn check(p: &[(f64, f64)], expect: PolygonKind) {
        let pts: Vec<Vec3> = p.iter().map(|&(x, y)| Vec3::new(x as f32, y as f32, 0.0)).collect();
        let (tris, kind) = triangulate_polygon(&pts);
        assert_eq!(kind, expect);
        assert_eq!(tris.len(), p.len() - 2);
        let total = shoelace(p);
        let sum: f64 = tris.iter().map(|&t| tri_area(p, t)).sum();
        assert!((sum - total).abs() < 1e-9 * total.abs().max(1.0), "area {sum} vs {total}");
        for &t in &tris {
            let a = tri_area(p, t);
            assert!(a * total.signum() >= 0.0, "triangle {t:?} has the wrong winding");
            if a.abs() > 1e-12 {
                let cx = (p[t[0]].0 + p[t[1]].0 + p[t[2]].0) / 3.0;
                let cy = (p[t[0]].1 + p[t[1]].1 + p[t[2]].1) / 3.0;
                assert!(inside(p, cx, cy), "triangle {t:?} lies outside the polygon");
            }
        }
    }

    #[test]
    fn convex_polygons_are_fanned() {
        check(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], PolygonKind::Convex);
        check(&[(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)], PolygonKind::Convex);
        // A collinear midpoint is still convex.
        check(&[(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], PolygonKind::Convex);
    }

    #[test]
    fn concave_polygons_are_ear_clipped() {
        // An L-shape whose first vertex is reflex: a fan from it would cover the missing corner.
        check(&[(1.0, 1.0), (1.0, 2.0), (0.0, 2.0), (0.0, 0.0), (2.0, 0.0), (2.0, 1.0)], PolygonKind::Concave);
        // A dart (concave quad) with the reflex vertex first, both windings.
        check(&[(0.5, 0.3), (0.0, 1.0), (0.5, 0.0), (1.0, 1.0)], PolygonKind::Concave);
        check(&[(0.5, 0.3), (1.0, 1.0), (0.5, 0.0), (0.0, 1.0)], PolygonKind::Concave);
        // A comb.
        check(
            &[
                (0.0, 0.0),
                (5.0, 0.0),
                (5.0, 3.0),
                (4.0, 3.0),
                (4.0, 1.0),
                (3.0, 1.0),
                (3.0, 3.0),
                (2.0, 3.0),
                (2.0, 1.0),
                (1.0, 1.0),
                (1.0, 3.0),
                (0.0, 3.0),
            ],
            PolygonKind::Concave,
        );
    }

    #[test]
    fn tilted_planes_and_degenerates() {
        // The L-shape in the x = y + z plane family (dominant axis x).
        let l = [(1.0, 1.0), (1.0, 2.0), (0.0, 2.0), (0.0, 0.0), (2.0, 0.0), (2.0, 1.0)];
        let pts: Vec<Vec3> = l.iter().map(|&(a, b)| Vec3::new(0.1 * a as f32 + 3.0, a as f32, b as f32)).collect();
        let (tris, kind) = triangulate_polygon(&pts);
        assert_eq!((tris.len(), kind), (4, PolygonKind::Concave));
        assert!(!tris.iter().any(|t| t.contains(&0) && t.contains(&3) && t.contains(&4)), "{tris:?}");
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::X * 3.0];
        assert_eq!(triangulate_polygon(&line).1, PolygonKind::Degenerate);
        assert_eq!(triangulate_polygon(&line[..2]).0.len(), 0);
        let nan = [Vec3::ZERO, Vec3::X, Vec3::NAN, Vec3::Y];
        assert_eq!(triangulate_polygon(&nan), (vec![[0, 1, 2], [0, 2, 3]], PolygonKind::Degenerate));
    }

    #[test]
    fn self_intersecting_bow_tie_does_not_hang() {
        let bow = [
            Vec3::ZERO,
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.5, -1.0, 0.0),
        ];
        let (tris, _) = triangulate_polygon(&bow);
        assert_eq!(tris.len(), 3);
    }

    proptest! {
        /// Star-shaped polygons (random radii at increasing angles) are simple and usually
        /// concave: the triangles must tile them exactly.
        #[test]
        fn star_polygons_are_tiled(radii in proptest::collection::vec(0.2f64..2.0, 4..40), ccw in any::<bool>()) {
            let n = radii.len();
            let mut p: Vec<(f64, f64)> = radii.iter().enumerate().map(|(i, r)| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                // Round to f32 so the test's exact arithmetic sees the clipper's input.
                ((r * t.cos()) as f32 as f64, (r * t.sin()) as f32 as f64)
            }).collect();
            if !ccw { p.reverse(); }
            let pts: Vec<Vec3> = p.iter().map(|&(x, y)| Vec3::new(x as f32, y as f32, 0.0)).collect();
            let (tris, kind) = triangulate_polygon(&pts);
            prop_assert!(kind == PolygonKind::Convex || kind == PolygonKind::Concave);
            prop_assert_eq!(tris.len(), n - 2);
            let total = shoelace(&p);
            let sum: f64 = tris.iter().map(|&t| tri_area(&p, t)).sum();
            prop_assert!((sum - total).abs() < 1e-9 * total.abs());
            for &t in &tris {
                prop_assert!(tri_area(&p, t) * total.signum() >= -1e-12);
            }
        }
    }
}
