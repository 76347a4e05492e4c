//! Ray–triangle intersection tests behind one small trait.
//!
//! An intersector is chosen once per render; accelerators are generic over it, so the inner loop
//! calls a concrete, inlinable function (no dynamic dispatch per triangle test).

mod lane_mask;
mod moller;
mod plane;
mod watertight;

pub use moller::MollerTrumbore;
pub use plane::PlaneBarycentric;
pub use watertight::Watertight;

use crate::ray::Ray;
use glam::Vec3A;

/// A ray–triangle test. Implementations may precompute per-triangle data at build time
/// ([`Self::Triangle`]) and per-ray data once per ray ([`Self::RayData`]).
///
/// Contract (all implementations, so that accelerators can be compared bit for bit):
/// a hit is reported iff `ray.t_min <= t <= t_max` and the barycentrics are inside the triangle;
/// `u`, `v` are the weights of vertices 1 and 2. Degenerate triangles, NaN rays and rays parallel
/// to the triangle's plane report a miss, never NaN.
pub trait TriangleIntersector: Copy + Send + Sync + 'static {
    /// Per-triangle data stored by accelerators.
    type Triangle: Copy + Send + Sync;
    /// Per-ray data computed once before traversal.
    type RayData: Copy;
    /// Which one it is (its `--intersector` name is [`IntersectorKind::name`]).
    const KIND: IntersectorKind;
    /// The name used by `--intersector`.
    const NAME: &'static str = Self::KIND.name();

    /// Precomputes the triangle `v`.
    fn prepare_triangle(v: &[Vec3A; 3]) -> Self::Triangle;
    /// Precomputes what the test needs of `ray`.
    fn prepare_ray(ray: &Ray) -> Self::RayData;
    /// [`Self::prepare_ray`] for rays of unrelated directions (a batch of incoherent rays): the
    /// same data, bit for bit, computed without data-dependent branches where the usual form has
    /// them (predicted well for coherent rays, and cheaper then).
    #[inline(always)]
    fn prepare_ray_incoherent(ray: &Ray) -> Self::RayData {
        Self::prepare_ray(ray)
    }
    /// The test: `(t, u, v)` on a hit within `[ray.t_min, t_max]`.
    fn intersect(tri: &Self::Triangle, ray: &Ray, rd: &Self::RayData, t_max: f32) -> Option<(f32, f32, f32)>;

    /// The triangle's winding normal `(v1 − v0) × (v2 − v0)` (unnormalised): the side it points to
    /// is the front. Only asked for single-sided triangles a ray has hit, to cull back faces.
    fn winding_normal(tri: &Self::Triangle) -> Vec3A;

    /// True when `ray` sees `tri` from behind (or edge-on): the winding normal does not face the
    /// ray (`n·d ≥ 0`; [`crate::Intersection::front_face`] is its complement).
    #[inline(always)]
    fn sees_back_face(tri: &Self::Triangle, ray: &Ray) -> bool {
        !(Self::winding_normal(tri).dot(ray.dir) < 0.0)
    }

    /// Up to [`BLOCK_LANES`] triangles laid out for a test of all of them at once (SoA: one array
    /// of lanes per coordinate), as the wide BVH stores its leaves.
    type Block: Copy + Send + Sync;

    /// Packs `tris` (1..=[`BLOCK_LANES`] triangles, as given to [`Self::prepare_triangle`]);
    /// unused lanes must never be candidates.
    fn prepare_block(tris: &[[Vec3A; 3]]) -> Self::Block;

    /// Lane `lane`'s triangle, exactly as [`Self::prepare_triangle`] makes it.
    fn block_triangle(block: &Self::Block, lane: usize) -> Self::Triangle;

    /// The mask of lanes (bit `k` = lane `k`) that [`Self::intersect`] may accept up to `t_max`:
    /// a superset of them, so that a leaf test is "reject in SIMD, confirm each candidate with
    /// [`Self::intersect`] on [`Self::block_triangle`]" and its hits are bitwise those of the
    /// one-by-one test by construction. An intersector without a block test returns every lane.
    fn block_candidates(block: &Self::Block, ray: &Ray, rd: &Self::RayData, t_max: f32) -> u32;
}

/// Triangles per SoA leaf block ([`TriangleIntersector::Block`]): 4, one SSE register per
/// coordinate (the x86-64 baseline; the lane loops are written so that the compiler emits packed
/// instructions, and they are exact IEEE operations whatever it emits).
pub const BLOCK_LANES: usize = 4;

/// Lanes of one coordinate of a block.
pub type Lanes = [f32; BLOCK_LANES];

/// `a − b` lane by lane, and other lane-wise helpers of the block tests. Each is one IEEE
/// operation per lane, the same one the scalar test performs, so a lane's value is bitwise the
/// scalar value (Rust never contracts `a*b + c` into an FMA).
#[inline(always)]
pub(crate) fn lanes(f: impl Fn(usize) -> f32) -> Lanes {
    // A plain loop: `std::array::from_fn` was left as out-of-line calls here (perf: `try_map` /
    // `call_mut` in the profile).
    let mut out = [0.0; BLOCK_LANES];
    for (k, o) in out.iter_mut().enumerate() {
        *o = f(k);
    }
    out
}

/// The three vertices of up to [`BLOCK_LANES`] triangles in SoA (`v[vertex][axis][lane]`); unused
/// lanes hold NaN.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
pub struct VertexBlock {
    /// `v[i][a][k]`: axis `a` of vertex `i` of lane `k`'s triangle.
    pub v: [[Lanes; 3]; 3],
}

impl VertexBlock {
    /// Packs `tris` (at most [`BLOCK_LANES`]), NaN in the unused lanes.
    pub fn new(tris: &[[Vec3A; 3]]) -> Self {
        assert!(tris.len() <= BLOCK_LANES);
        let mut v = [[[f32::NAN; BLOCK_LANES]; 3]; 3];
        for (k, t) in tris.iter().enumerate() {
            for i in 0..3 {
                for a in 0..3 {
                    v[i][a][k] = t[i][a];
                }
            }
        }
        VertexBlock { v }
    }

    /// Lane `k`'s vertices.
    #[inline(always)]
    pub fn triangle(&self, k: usize) -> [Vec3A; 3] {
        let p = |i: usize| Vec3A::new(self.v[i][0][k], self.v[i][1][k], self.v[i][2][k]);
        [p(0), p(1), p(2)]
    }
}

/// Relative tolerance of [`hit_is_plausible`]: 2⁻¹⁷ = 128 ε (ε = 2⁻²⁴).
pub const PLAUSIBLE_REL: f32 = 1.0 / 131072.0;

/// The one check every intersector applies to a hit before reporting it: the point `o + t·d`
/// must lie in the triangle's bounding box `[lo, hi]` enlarged by `2⁻¹⁷·(‖o‖∞ + ‖tri‖∞)`.
///
/// Why: an accurate hit point is within a few ε·(‖o‖ + ‖v‖) of the triangle, far inside that
/// tolerance (for the watertight test this holds for every ray: its `t` is a convex combination of
/// the sheared vertex depths, Woop et al. 2013, sec. 3.4). Möller–Trumbore and the plane test,
/// however, divide by `d·n`, so for nearly grazing rays their `t` error grows like 1/sin θ and a
/// "hit" can lie far from the triangle. Such a hit is numerical noise, and it is the only kind
/// that a conservative BVH could legitimately skip (its point is outside the leaf's box), so it is
/// dropped here, identically for every accelerator. This makes the BVH's identical-hits contract
/// hold by construction: the BVH traversal enlarges boxes by twice this tolerance
/// (see `accel::slab`). Costs a few operations per *accepted* hit only.
#[inline(always)]
pub fn hit_is_plausible(lo: Vec3A, hi: Vec3A, ray: &Ray, t: f32) -> bool {
    let p = ray.origin + ray.dir * t;
    let tol = PLAUSIBLE_REL * (ray.origin.abs().max_element() + lo.abs().max(hi.abs()).max_element());
    p.cmpge(lo - Vec3A::splat(tol)).all() && p.cmple(hi + Vec3A::splat(tol)).all()
}

/// Evaluates `$body` with the type alias `$I` bound to the intersector of `$kind` (an
/// [`IntersectorKind`]): the one place a run-time choice of intersector becomes a type, for code
/// that is generic over [`TriangleIntersector`] (tests, the stress suite, benches).
///
/// ```
/// use prtracer::{with_intersector, IntersectorKind, TriangleIntersector};
/// let name = with_intersector!(IntersectorKind::Moller, I => I::NAME);
/// assert_eq!(name, "moller");
/// ```
#[macro_export]
macro_rules! with_intersector {
    ($kind:expr, $I:ident => $body:expr) => {
        match $kind {
            $crate::intersect::IntersectorKind::Plane => {
                type $I = $crate::intersect::PlaneBarycentric;
                $body
            }
            $crate::intersect::IntersectorKind::Moller => {
                type $I = $crate::intersect::MollerTrumbore;
                $body
            }
            $crate::intersect::IntersectorKind::Watertight => {
                type $I = $crate::intersect::Watertight;
                $body
            }
        }
    };
}

/// Which intersector to use, as chosen on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IntersectorKind {
    /// [`PlaneBarycentric`].
    Plane,
    /// [`MollerTrumbore`].
    Moller,
    /// [`Watertight`].
    #[default]
    Watertight,
}

impl IntersectorKind {
    /// Every kind, in a fixed order.
    pub const ALL: [IntersectorKind; 3] =
        [IntersectorKind::Plane, IntersectorKind::Moller, IntersectorKind::Watertight];

    /// The `--intersector` name.
    pub const fn name(self) -> &'static str {
        match self {
            IntersectorKind::Plane => "plane",
            IntersectorKind::Moller => "moller",
            IntersectorKind::Watertight => "watertight",
        }
    }
}

impl std::str::FromStr for IntersectorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        IntersectorKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown intersector '{s}' (expected plane, moller or watertight)"))
    }
}

impl std::fmt::Display for IntersectorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check<I: TriangleIntersector>() {
        let tri =
            I::prepare_triangle(&[Vec3A::new(0.0, 0.0, -2.0), Vec3A::new(1.0, 0.0, -2.0), Vec3A::new(0.0, 1.0, -2.0)]);
        let hit = |o: Vec3A, d: Vec3A, tmax: f32| {
            let r = Ray::new(o, d);
            I::intersect(&tri, &r, &I::prepare_ray(&r), tmax)
        };
        let (t, u, v) = hit(Vec3A::new(0.25, 0.5, 0.0), -Vec3A::Z, f32::INFINITY).expect(I::NAME);
        assert_eq!(t, 2.0, "{}", I::NAME);
        assert!((u - 0.25).abs() < 1e-6 && (v - 0.5).abs() < 1e-6, "{}: {u} {v}", I::NAME);
        // Both sides are hit (no culling).
        assert!(hit(Vec3A::new(0.25, 0.25, -4.0), Vec3A::Z, f32::INFINITY).is_some(), "{}", I::NAME);
        // Outside the triangle, behind the ray, beyond t_max, parallel, NaN: misses.
        assert!(hit(Vec3A::new(0.75, 0.75, 0.0), -Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), -Vec3A::Z, 1.5).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, -2.0), Vec3A::X, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::NAN, -Vec3A::Z, f32::INFINITY).is_none(), "{}", I::NAME);
        assert!(hit(Vec3A::new(0.25, 0.25, 0.0), Vec3A::NAN, f32::INFINITY).is_none(), "{}", I::NAME);
        // Degenerate triangles are never hit.
        let deg = I::prepare_triangle(&[Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0]);
        let r = Ray::new(Vec3A::new(0.5, 0.0, 1.0), -Vec3A::Z);
        assert!(I::intersect(&deg, &r, &I::prepare_ray(&r), f32::INFINITY).is_none(), "{}", I::NAME);
    }

    #[test]
    fn every_intersector_hits_and_misses_correctly() {
        check::<PlaneBarycentric>();
        check::<MollerTrumbore>();
        check::<Watertight>();
    }

    /// The block test's contract: every lane the scalar test accepts is a candidate, lanes
    /// unpack to exactly the prepared triangle, and (for the SIMD tests) candidates that the
    /// scalar test then rejects are rare — the block test really filters.
    fn check_blocks<I: TriangleIntersector>(simd: bool) {
        let mut rng = crate::rng::Rng::new(99);
        let mut f = move || rng.range(-1.0, 1.0);
        let (mut hits, mut extra, mut lanes_tested) = (0, 0, 0);
        for n in 0..20000 {
            let len = 1 + n % BLOCK_LANES;
            let mut tris: Vec<[Vec3A; 3]> = (0..len)
                .map(|_| {
                    let c = Vec3A::new(f(), f(), f());
                    [c, c + Vec3A::new(f(), f(), f()) * 0.5, c + Vec3A::new(f(), f(), f()) * 0.5]
                })
                .collect();
            if n % 7 == 0 {
                tris[0] = [Vec3A::ZERO, Vec3A::X, Vec3A::X * 2.0]; // degenerate
            }
            let o = Vec3A::new(f(), f(), f()) * 3.0;
            // Aim at a vertex, an edge midpoint or at random, with t_max sometimes cutting.
            let d = match n % 3 {
                0 => tris[n % len][n % 3] - o,
                1 => (tris[n % len][0] + tris[n % len][1]) * 0.5 - o,
                _ => Vec3A::new(f(), f(), f()),
            };
            let ray = Ray::new(o, d);
            let rd = I::prepare_ray(&ray);
            let t_max = if n % 5 == 0 { 0.7 } else { f32::INFINITY };
            let block = I::prepare_block(&tris);
            let cand = I::block_candidates(&block, &ray, &rd, t_max);
            assert_eq!(cand >> len, 0, "{}: unused lanes are never candidates", I::NAME);
            for (k, t) in tris.iter().enumerate() {
                let scalar = I::intersect(&I::prepare_triangle(t), &ray, &rd, t_max);
                let lane = I::intersect(&I::block_triangle(&block, k), &ray, &rd, t_max);
                assert_eq!(format!("{scalar:?}"), format!("{lane:?}"), "{}: lane {k} unpacks exactly", I::NAME);
                let is_cand = cand & (1 << k) != 0;
                assert!(scalar.is_none() || is_cand, "{}: {ray} hits lane {k} but it is no candidate", I::NAME);
                hits += scalar.is_some() as usize;
                // Rays aimed at vertices and edges make exact-zero edge functions (confirmed in
                // scalar on purpose); count the filter's slack on the random rays only.
                if n % 3 == 2 {
                    extra += (is_cand && scalar.is_none()) as usize;
                    lanes_tested += 1;
                }
            }
        }
        assert!(hits > 5000, "{}: {hits}", I::NAME);
        if simd {
            assert!(extra * 100 < lanes_tested, "{}: {extra} of {lanes_tested} lanes needlessly confirmed", I::NAME);
        }
    }

    #[test]
    fn block_tests_keep_every_scalar_hit() {
        check_blocks::<Watertight>(true);
        check_blocks::<MollerTrumbore>(true);
        check_blocks::<PlaneBarycentric>(false);
    }

    #[test]
    fn names_round_trip() {
        for k in IntersectorKind::ALL {
            assert_eq!(k.name().parse::<IntersectorKind>().unwrap(), k);
        }
        assert!("fast".parse::<IntersectorKind>().is_err());
    }
}
