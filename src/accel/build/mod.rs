//! Everything that makes an obvhs tree over a scene's primitives, knowing no layout: exact keys
//! and duplicate removal, the one Morton sort, leaf clusters, PLOC and reinsertion. The layouts
//! (`bvh2/`, `wide/`) are built *from* a finished [`Bvh2Build`] and never call back in here.

mod cluster;
mod dedup;
mod keys;
mod morton;
mod sah;
mod tree;

pub use tree::{build_bvh2, collapse_leaves, preset_params, Bvh2Build};
