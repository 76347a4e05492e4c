//! Ray accelerators: the closest-hit and any-hit queries over a scene's primitives.
//!
//! [`RayAccelerator`] is the seam; [`ListAccelerator`] tests every primitive (the baseline).
//! [`Accelerator`] holds the one chosen for a render as a concrete type behind an enum, so a query
//! costs one predictable branch per ray and the triangle test inside is statically dispatched.

mod list;

pub use list::ListAccelerator;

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
}

/// Which accelerator structure to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AccelKind {
    /// Test every primitive.
    List,
    /// Decide from the scene's size (see [`AccelKind::resolve`]).
    #[default]
    Auto,
}

impl AccelKind {
    /// Every concrete structure (not `Auto`), for tests and stress runs that cover them all.
    pub const ALL: &'static [AccelKind] = &[AccelKind::List];

    /// The concrete structure for a scene of `primitives` primitives: `auto` picks the list
    /// for tiny scenes.
    pub fn resolve(self, _primitives: usize) -> AccelKind {
        match self {
            AccelKind::Auto => AccelKind::List,
            k => k,
        }
    }

    /// The `--accel` name.
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::List => "list",
            AccelKind::Auto => "auto",
        }
    }
}

impl std::str::FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "list" => Ok(AccelKind::List),
            "auto" => Ok(AccelKind::Auto),
            _ => Err(format!("unknown accelerator '{s}' (expected list or auto)")),
        }
    }
}

/// How to build the accelerator of a render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AccelConfig {
    /// The structure.
    pub kind: AccelKind,
    /// The triangle test.
    pub intersector: IntersectorKind,
}

/// One accelerator for one intersector.
pub enum AccelFor<I: TriangleIntersector> {
    /// [`ListAccelerator`].
    List(ListAccelerator<I>),
}

impl<I: TriangleIntersector> AccelFor<I> {
    fn build(geometry: &Geometry, kind: AccelKind) -> Self {
        match kind.resolve(geometry.len()) {
            AccelKind::List | AccelKind::Auto => AccelFor::List(ListAccelerator::build(geometry)),
        }
    }

    fn kind(&self) -> AccelKind {
        match self {
            AccelFor::List(_) => AccelKind::List,
        }
    }
}

impl<I: TriangleIntersector> RayAccelerator for AccelFor<I> {
    #[inline]
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        match self {
            AccelFor::List(a) => a.closest_hit(ray),
        }
    }
    #[inline]
    fn occluded(&self, ray: &Ray) -> bool {
        match self {
            AccelFor::List(a) => a.occluded(ray),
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
            IntersectorKind::Plane => Accelerator::Plane(AccelFor::build(geometry, config.kind)),
            IntersectorKind::Moller => Accelerator::Moller(AccelFor::build(geometry, config.kind)),
            IntersectorKind::Watertight => Accelerator::Watertight(AccelFor::build(geometry, config.kind)),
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
    fn occluded(&self, ray: &Ray) -> bool {
        match self {
            Accelerator::Plane(a) => a.occluded(ray),
            Accelerator::Moller(a) => a.occluded(ray),
            Accelerator::Watertight(a) => a.occluded(ray),
        }
    }
}
