//! Ray accelerators: the closest-hit and any-hit queries over a scene's primitives.
//!
//! [`RayAccelerator`] is the seam every structure answers through; [`AccelStructure`] is how
//! each is built and described. The structures: [`ListAccelerator`] tests every primitive (the
//! baseline and the reference); [`BvhAccelerator`] lays out an obvhs tree as BVH2 pair nodes or
//! CWBVH and walks it with our own conservative loops; [`ObvhsTraversal`] walks the same tree with
//! obvhs's own traversal (for comparison); [`WideBvh`] collapses it into 4/8-wide SIMD nodes (the
//! default). With the same intersector every structure but obvhs's returns bitwise the list's
//! hits. [`Accelerator`] holds the structure × intersector chosen for a render, from one table
//! (`dispatch.rs`), so a query costs one predictable branch per ray and the triangle test inside
//! is statically dispatched.
//!
//! | file | what |
//! |---|---|
//! | `config.rs` | what to build: [`AccelKind`], [`AccelConfig`], [`BvhOptions`] and the defaults |
//! | `report.rs` | what a structure reports: [`BvhStats`], [`AccelInfo`], [`AccelBuildError`] |
//! | `dispatch.rs` | the structure × intersector table: [`Accelerator`] |
//! | `list.rs` | [`ListAccelerator`] |
//! | `instanced.rs` | [`Instanced`]: the two-level structure of a scene with instances |
//! | `slab.rs` | the conservative slab test every tree traversal shares |
//! | `build/` | obvhs's tree over the scene, knowing no layout |
//! | `bvh2/` | the BVH2 and CWBVH layouts and their traversal; obvhs's traversal |
//! | `wide/` | the wide SIMD BVH |
//! | `huge_pages.rs` | tree arrays on transparent huge pages |

pub mod build;
mod bvh2;
mod config;
mod confirm;
mod dispatch;
pub mod huge_pages;
mod instanced;
mod list;
mod report;
mod slab;
pub mod wide;

pub use bvh2::{BvhAccelerator, ObvhsTraversal};
pub use config::{
    AccelConfig, AccelKind, BvhLayout, BvhOptions, BvhQuality, LeafCluster, AUTO_LEAF_CLUSTER,
    AUTO_LEAF_CLUSTER_MIN_PRIMS, AUTO_LIST_MAX_PRIMITIVES, AUTO_PLOC_MIN_LARGE_SHARE, AUTO_SAH_MAX_PRIMS,
    LARGE_BOX_FACTOR, MAX_LEAF_CLUSTER, WIDE_DEFAULT_QUALITY,
};
pub use dispatch::Accelerator;
pub use instanced::Instanced;
pub use list::ListAccelerator;
pub use report::{AccelBuildError, AccelInfo, BuildStages, BvhStats, TreeMemory};
pub use wide::{WideBvh, WideIsa};

use crate::geometry::Geometry;
use crate::ray::{Hit, Ray};

/// Most rays [`RayAccelerator::closest_hits`] traces together as one packet: the wide BVH's
/// packet path takes runs of up to this many rays, and the tracer and the bench feed it tiles of
/// at most this many camera rays.
pub const PACKET: usize = 64;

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
    /// Accelerators with a packet path ([`WideBvh`]) trace coherent runs of up to [`PACKET`] rays
    /// together, and other batches interleaved; the answers are the same as one by one.
    fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len());
        for (r, h) in rays.iter().zip(hits) {
            *h = self.closest_hit(r);
        }
    }
    /// `occluded[i] = self.occluded(&rays[i])` for every ray (`occluded.len() == rays.len()`):
    /// the shadow rays of one shading point towards an area light or the environment. Accelerators
    /// with a packet path ([`WideBvh`]) walk the top of the tree once for batches of 8 to
    /// [`PACKET`] rays that share their origin; the answers are the same as one by one.
    fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        assert_eq!(rays.len(), occluded.len());
        for (r, o) in rays.iter().zip(occluded) {
            *o = self.occluded(r);
        }
    }
}

/// A structure of the accelerator table: built from a scene's primitives by an [`AccelConfig`]
/// (its `kind` is the table's to choose; the structure reads the options that apply to it), and
/// describing itself for reports.
pub trait AccelStructure: RayAccelerator + Sized {
    /// Builds over `geometry`'s hittable primitives (defective triangles and invalid spheres are
    /// left out and keep their indices), on rayon's current pool.
    fn build_from(geometry: &Geometry, config: &AccelConfig) -> Result<Self, AccelBuildError>;
    /// What was built.
    fn info(&self) -> AccelInfo;
    /// The memory of the tree, where the structure measures it.
    fn tree_memory(&self) -> Option<TreeMemory> {
        None
    }
}
