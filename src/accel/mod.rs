//! Ray accelerators: the closest-hit and any-hit queries over a scene's primitives.
//!
//! [`RayAccelerator`] is the seam; [`ListAccelerator`] tests every primitive (the baseline);
//! [`BvhAccelerator`] walks a tree built by obvhs with our own conservative traversal
//! ([`traverse`]), returning bitwise the list's hits.
//! [`Accelerator`] holds the one chosen for a render as a concrete type behind an enum, so a query
//! costs one predictable branch per ray and the triangle test inside is statically dispatched.

mod bvh;
mod cluster;
pub mod huge_pages;
mod list;
mod morton;
pub mod raysets;
mod slots;
pub mod traverse;
pub mod wide;

pub use bvh::{
    BuildStages, BvhAccelerator, BvhBuildError, BvhLayout, BvhOptions, BvhQuality, BvhStats, ObvhsTraversal,
};
pub use list::ListAccelerator;
pub use wide::{WideBvh, WideIsa};

use crate::geometry::Geometry;
use crate::intersect::{IntersectorKind, MollerTrumbore, PlaneBarycentric, TriangleIntersector, Watertight};
use crate::ray::{Hit, Ray};

/// The two queries every accelerator answers.
///
/// Both honour `[ray.t_min, ray.t_max]` inclusively. `closest_hit` returns the hit that is closest
/// by [`Hit::is_closer_than`] (smaller `t`, then smaller primitive index) — the same rule in every
/// implementation, so that two accelerators with the same intersector return bitwise-equal hits.
/// `occluded` may stop at the first hit it finds (shadow rays).
pub trait RayAccelerator: Send + Sync {
    /// The closest hit, if any.
    fn closest_hit(&self, ray: &Ray) -> Option<Hit>;
    /// True when anything is hit.
    fn occluded(&self, ray: &Ray) -> bool;
    /// `hits[i] = self.closest_hit(&rays[i])` for every ray (`hits.len() == rays.len()`).
    /// Accelerators with a packet path ([`WideBvh`]) trace coherent runs of rays together; the
    /// answers are the same as one by one.
    fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len());
        for (r, h) in rays.iter().zip(hits) {
            *h = self.closest_hit(r);
        }
    }
}

/// Which accelerator structure to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AccelKind {
    /// Test every primitive.
    List,
    /// A [`BvhAccelerator`].
    Bvh,
    /// The same tree queried through obvhs's own traversal ([`ObvhsTraversal`]); for comparison
    /// only, it does not keep the identical-hits contract for every ray.
    BvhObvhs,
    /// A [`WideBvh`]: the same obvhs tree collapsed into 4/8-wide nodes with SIMD box tests.
    BvhWide,
    /// Decide from the scene's size (see [`AccelKind::resolve`]).
    #[default]
    Auto,
}

/// `auto` uses the list up to this many primitives and the BVH above.
///
/// Measured (`prtracer bench SOUP.obj --accel list|bvh --threads 1 --size 256x256 --incoherent
/// 100000 --min-time 0.2`, random triangle soups, watertight, Mrays/s primary / shadow / incoherent;
/// shared machine under load, ±30 %):
///
/// | triangles | list | bvh (bvh2 medium) |
/// |---:|---|---|
/// | 1 | 34.7 / 37.2 / 18.7 | 45.0 / 31.1 / 11.8 |
/// | 2 | 24.1 / 22.0 / 11.8 | 31.6 / 21.5 / 14.9 |
/// | 4 | 16.0 / 15.5 / 7.8 | 31.0 / 19.1 / 12.2 |
/// | 16 | 6.3 / 6.3 / 2.6 | 16.0 / 10.3 / 5.1 |
/// | 64 | 1.6 / 1.6 / 0.6 | 10.8 / 4.0 / 2.3 |
/// | 517 (built-in scene) | — / 0.3 / 0.25 | 16 / 16–24 / 6–8 |
///
/// The list wins only while a ray's O(n) tests cost less than the BVH's setup and root box test:
/// for one or two primitives. The BVH layout and preset `auto` uses are [`BvhOptions`]' defaults,
/// the measured fastest (BENCHMARKS.md).
pub const AUTO_LIST_MAX_PRIMITIVES: usize = 2;

impl AccelKind {
    /// Every concrete structure (not `Auto`), for tests and stress runs that cover them all.
    pub const ALL: &'static [AccelKind] = &[AccelKind::List, AccelKind::Bvh, AccelKind::BvhWide];

    /// The concrete structure for a scene of `primitives` primitives: `auto` picks the list
    /// up to [`AUTO_LIST_MAX_PRIMITIVES`], else the wide BVH ([`WideBvh`], with the configured
    /// preset; `--bvh-layout` applies to `--accel bvh` only). Measured in one sitting
    /// (BENCHMARKS.md, "Wide BVH (issue 7)", 1 M-triangle knot, 1 thread): 1.6× the BVH2 path's
    /// primary, 1.5× its shadow and 1.45× its incoherent rays; on the bunny 1.2× / 1.4× / 1.6×.
    pub fn resolve(self, primitives: usize) -> AccelKind {
        match self {
            AccelKind::Auto if primitives <= AUTO_LIST_MAX_PRIMITIVES => AccelKind::List,
            AccelKind::Auto => AccelKind::BvhWide,
            k => k,
        }
    }

    /// The obvhs preset this structure is built with unless one is asked for: the wide BVH's own
    /// ([`wide::DEFAULT_QUALITY`], for `auto` too, which picks it for any scene a BVH serves),
    /// otherwise [`BvhOptions::default`]'s.
    pub fn default_quality(self) -> BvhQuality {
        match self {
            AccelKind::BvhWide | AccelKind::Auto => wide::DEFAULT_QUALITY,
            AccelKind::List | AccelKind::Bvh | AccelKind::BvhObvhs => BvhOptions::default().quality,
        }
    }

    /// The `--accel` name.
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::List => "list",
            AccelKind::Bvh => "bvh",
            AccelKind::BvhObvhs => "bvh-obvhs",
            AccelKind::BvhWide => "bvh-wide",
            AccelKind::Auto => "auto",
        }
    }
}

impl std::str::FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "list" => Ok(AccelKind::List),
            "bvh" => Ok(AccelKind::Bvh),
            "bvh-obvhs" => Ok(AccelKind::BvhObvhs),
            "bvh-wide" => Ok(AccelKind::BvhWide),
            "auto" => Ok(AccelKind::Auto),
            _ => Err(format!("unknown accelerator '{s}' (expected list, bvh, bvh-obvhs, bvh-wide or auto)")),
        }
    }
}

/// How to build the accelerator of a render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelConfig {
    /// The structure.
    pub kind: AccelKind,
    /// The triangle test.
    pub intersector: IntersectorKind,
    /// Layout and build preset when the structure is a BVH.
    pub bvh: BvhOptions,
}

impl Default for AccelConfig {
    /// `auto` (the wide BVH for any scene a BVH serves) with its preset,
    /// [`AccelKind::default_quality`].
    fn default() -> Self {
        let kind = AccelKind::default();
        AccelConfig {
            kind,
            intersector: IntersectorKind::default(),
            bvh: BvhOptions { quality: kind.default_quality(), ..BvhOptions::default() },
        }
    }
}

/// One accelerator for one intersector.
pub enum AccelFor<I: TriangleIntersector> {
    /// [`ListAccelerator`].
    List(ListAccelerator<I>),
    /// [`BvhAccelerator`].
    Bvh(BvhAccelerator<I>),
    /// [`ObvhsTraversal`].
    BvhObvhs(ObvhsTraversal<I>),
    /// [`WideBvh`].
    Wide(WideBvh<I>),
}

impl<I: TriangleIntersector> AccelFor<I> {
    /// Builds the structure `config` asks for. A BVH that cannot be traversed (deeper than the
    /// fixed traversal stack, only on degenerate input) falls back to the list with a warning.
    pub fn build(geometry: &Geometry, config: &AccelConfig) -> Self {
        match config.kind.resolve(geometry.len()) {
            AccelKind::List | AccelKind::Auto => AccelFor::List(ListAccelerator::build(geometry)),
            AccelKind::BvhWide => match WideBvh::build_clustered(geometry, config.bvh.quality, config.bvh.leaf_cluster)
            {
                Ok(w) => AccelFor::Wide(w),
                Err(e) => {
                    diag!("warning: {e}; using the list accelerator");
                    AccelFor::List(ListAccelerator::build(geometry))
                }
            },
            kind @ (AccelKind::Bvh | AccelKind::BvhObvhs) => match BvhAccelerator::build(geometry, config.bvh) {
                Ok(b) if kind == AccelKind::Bvh => AccelFor::Bvh(b),
                Ok(b) => AccelFor::BvhObvhs(ObvhsTraversal(b)),
                Err(e) => {
                    diag!("warning: {e}; using the list accelerator");
                    AccelFor::List(ListAccelerator::build(geometry))
                }
            },
        }
    }

    /// The structure that was built (never `Auto`).
    pub fn kind(&self) -> AccelKind {
        match self {
            AccelFor::List(_) => AccelKind::List,
            AccelFor::Bvh(_) => AccelKind::Bvh,
            AccelFor::BvhObvhs(_) => AccelKind::BvhObvhs,
            AccelFor::Wide(_) => AccelKind::BvhWide,
        }
    }

    /// The wide BVH, when it is one.
    pub fn wide(&self) -> Option<&WideBvh<I>> {
        match self {
            AccelFor::Wide(w) => Some(w),
            _ => None,
        }
    }

    /// The BVH's options, when it is one.
    pub fn bvh(&self) -> Option<&BvhAccelerator<I>> {
        match self {
            AccelFor::List(_) | AccelFor::Wide(_) => None,
            AccelFor::Bvh(b) => Some(b),
            AccelFor::BvhObvhs(b) => Some(&b.0),
        }
    }
}

impl<I: TriangleIntersector> RayAccelerator for AccelFor<I> {
    #[inline]
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        match self {
            AccelFor::List(a) => a.closest_hit(ray),
            AccelFor::Bvh(a) => a.closest_hit(ray),
            AccelFor::BvhObvhs(a) => a.closest_hit(ray),
            AccelFor::Wide(a) => a.closest_hit(ray),
        }
    }
    #[inline]
    fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        match self {
            AccelFor::List(a) => a.closest_hits(rays, hits),
            AccelFor::Bvh(a) => a.closest_hits(rays, hits),
            AccelFor::BvhObvhs(a) => a.closest_hits(rays, hits),
            AccelFor::Wide(a) => a.closest_hits(rays, hits),
        }
    }
    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        match self {
            AccelFor::List(a) => a.occluded(ray),
            AccelFor::Bvh(a) => a.occluded(ray),
            AccelFor::BvhObvhs(a) => a.occluded(ray),
            AccelFor::Wide(a) => a.occluded(ray),
        }
    }
}

/// The accelerator of a prepared scene: a concrete structure and intersector chosen once.
pub enum Accelerator {
    /// With [`PlaneBarycentric`].
    Plane(AccelFor<PlaneBarycentric>),
    /// With [`MollerTrumbore`].
    Moller(AccelFor<MollerTrumbore>),
    /// With [`Watertight`].
    Watertight(AccelFor<Watertight>),
}

impl Accelerator {
    /// Builds the accelerator `config` asks for over `geometry`.
    pub fn build(geometry: &Geometry, config: &AccelConfig) -> Accelerator {
        match config.intersector {
            IntersectorKind::Plane => Accelerator::Plane(AccelFor::build(geometry, config)),
            IntersectorKind::Moller => Accelerator::Moller(AccelFor::build(geometry, config)),
            IntersectorKind::Watertight => Accelerator::Watertight(AccelFor::build(geometry, config)),
        }
    }

    /// The structure that was built (never `Auto`).
    pub fn kind(&self) -> AccelKind {
        match self {
            Accelerator::Plane(a) => a.kind(),
            Accelerator::Moller(a) => a.kind(),
            Accelerator::Watertight(a) => a.kind(),
        }
    }

    /// The BVH's options and build figures, when the structure is a BVH.
    pub fn bvh_info(&self) -> Option<(BvhOptions, BvhStats)> {
        match self {
            Accelerator::Plane(a) => a.bvh().map(|b| (b.options(), b.stats())),
            Accelerator::Moller(a) => a.bvh().map(|b| (b.options(), b.stats())),
            Accelerator::Watertight(a) => a.bvh().map(|b| (b.options(), b.stats())),
        }
    }

    /// The wide BVH's leaf-cluster size (1: none, or not a wide BVH).
    pub fn leaf_cluster(&self) -> u32 {
        match self {
            Accelerator::Plane(a) => a.wide().map_or(1, |w| w.leaf_cluster()),
            Accelerator::Moller(a) => a.wide().map_or(1, |w| w.leaf_cluster()),
            Accelerator::Watertight(a) => a.wide().map_or(1, |w| w.leaf_cluster()),
        }
    }

    /// The wide BVH's instruction set, preset and build figures, when the structure is one.
    pub fn wide_info(&self) -> Option<(WideIsa, BvhQuality, BvhStats)> {
        match self {
            Accelerator::Plane(a) => a.wide().map(|w| (w.isa(), w.quality(), w.stats())),
            Accelerator::Moller(a) => a.wide().map(|w| (w.isa(), w.quality(), w.stats())),
            Accelerator::Watertight(a) => a.wide().map(|w| (w.isa(), w.quality(), w.stats())),
        }
    }

    /// The wide BVH's memory ([`WideBvh::memory`]), when the structure is one.
    pub fn wide_memory(&self) -> Option<wide::TreeMemory> {
        match self {
            Accelerator::Plane(a) => a.wide().map(|w| w.memory()),
            Accelerator::Moller(a) => a.wide().map(|w| w.memory()),
            Accelerator::Watertight(a) => a.wide().map(|w| w.memory()),
        }
    }

    /// `list`, or `bvh` with its layout and preset (e.g. `bvh (bvh2 medium)`), or `bvh-wide` with
    /// its instruction set and preset (e.g. `bvh-wide (avx8 medium)`, `bvh-wide (avx8 fast,
    /// leaf clusters of 16)`).
    pub fn describe(&self) -> String {
        if let Some((isa, q, _)) = self.wide_info() {
            let cluster = match self.leaf_cluster() {
                c if c > 1 => format!(", leaf clusters of {c}"),
                _ => String::new(),
            };
            return format!("{} ({} {}{cluster})", self.kind().name(), isa.name(), q.name());
        }
        match self.bvh_info() {
            Some((o, _)) => format!("{} ({o})", self.kind().name()),
            None => self.kind().name().to_string(),
        }
    }

    /// The intersector in use.
    pub fn intersector(&self) -> IntersectorKind {
        match self {
            Accelerator::Plane(_) => IntersectorKind::Plane,
            Accelerator::Moller(_) => IntersectorKind::Moller,
            Accelerator::Watertight(_) => IntersectorKind::Watertight,
        }
    }
}

impl RayAccelerator for Accelerator {
    #[inline]
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        match self {
            Accelerator::Plane(a) => a.closest_hit(ray),
            Accelerator::Moller(a) => a.closest_hit(ray),
            Accelerator::Watertight(a) => a.closest_hit(ray),
        }
    }
    #[inline]
    fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        match self {
            Accelerator::Plane(a) => a.closest_hits(rays, hits),
            Accelerator::Moller(a) => a.closest_hits(rays, hits),
            Accelerator::Watertight(a) => a.closest_hits(rays, hits),
        }
    }
    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        match self {
            Accelerator::Plane(a) => a.occluded(ray),
            Accelerator::Moller(a) => a.occluded(ray),
            Accelerator::Watertight(a) => a.occluded(ray),
        }
    }
}
