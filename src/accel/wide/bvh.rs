//! The wide BVH: its data, its build from an obvhs tree, and what it reports about itself. Its
//! queries are in `query.rs`.

use std::sync::atomic::{AtomicU64, Ordering};

use super::collapse::collapse;
use super::isa::WideIsa;
use super::leaves::LeafBlocks;
use super::node::{ChildRef, WideNode, STACK_ENTRIES};
use crate::accel::build::{build_bvh2, Bvh2Build};
use crate::accel::config::{AccelConfig, AccelKind, BvhQuality, LeafCluster};
use crate::accel::huge_pages::{huge_page_bytes, HugePageArray};
use crate::accel::report::{AccelBuildError, AccelInfo, BvhStats, TreeMemory};
use crate::accel::AccelStructure;
use crate::geometry::Geometry;
use crate::intersect::{TriangleIntersector, BLOCK_LANES};

/// Source of [`WideBvh`]'s ids: a tree's id is never reused, so a thread's cached occluder node
/// (`query.rs`) cannot be taken for a node of another tree.
static NEXT_TREE_ID: AtomicU64 = AtomicU64::new(0);

/// The nodes, of the width the instruction set asks for.
pub(super) enum Tree {
    W4(HugePageArray<WideNode<4>>),
    W8(HugePageArray<WideNode<8>>),
}

/// The wide BVH accelerator (see the module docs of `accel/wide`).
pub struct WideBvh<I: TriangleIntersector> {
    pub(super) tree: Tree,
    pub(super) isa: WideIsa,
    pub(super) leaves: LeafBlocks<I>,
    /// Largest coordinate magnitude of all primitive boxes (the `B` of the slab enlargement).
    pub(super) magnitude: f32,
    quality: BvhQuality,
    stats: BvhStats,
    /// Unique per build (keys the shadow cache).
    pub(super) id: u64,
    /// Whether occluded queries search the last occluder's subtree first (`PRT_NO_SHADOW_CACHE`
    /// turns it off, for benchmarking).
    pub(super) shadow_cache: bool,
    /// See [`Self::leaf_cluster`].
    leaf_cluster: u32,
    /// Whether batches that are not packets walk several rays interleaved (`PRT_NO_INTERLEAVE=1`
    /// turns it off, for benchmarking).
    pub(super) interleave: bool,
}

impl<I: TriangleIntersector> WideBvh<I> {
    /// Builds over `geometry`: obvhs's tree with preset `quality` and `leaf_cluster`, collapsed for
    /// instruction set `isa` ([`WideIsa::detect`] for this machine's; one this machine lacks falls
    /// back to the portable loop of the same width, [`WideIsa::or_scalar`] — [`Self::isa`] says
    /// which was used).
    pub fn build(
        geometry: &Geometry,
        quality: BvhQuality,
        leaf_cluster: LeafCluster,
        isa: WideIsa,
    ) -> Result<Self, AccelBuildError> {
        let tree = build_bvh2(geometry, quality, leaf_cluster, BLOCK_LANES);
        let quality = tree.quality;
        Self::from_tree(geometry, tree, quality, isa)
    }

    /// Collapses `tree` — obvhs's uncollapsed tree over `geometry` ([`build_bvh2`], built with
    /// `quality`) — into nodes of `isa`'s width with their leaf blocks.
    pub fn from_tree(
        geometry: &Geometry,
        tree: Bvh2Build,
        quality: BvhQuality,
        isa: WideIsa,
    ) -> Result<Self, AccelBuildError> {
        let isa = isa.or_scalar();
        let mut b = tree;
        let mut stages = b.stages;
        let clock = std::time::Instant::now();
        // The BVH2 is freed as soon as it is collapsed: before the wide nodes and the leaf blocks
        // are laid out (the build's peak memory is the largest sum of what is alive at once).
        let mut bvh2 = std::mem::take(&mut b.bvh2);
        // Build primitives to scene primitives in place, so that the map is freed before the
        // collapse and the leaves name scene primitives (triangles below the first sphere's).
        let (tri_ids, sphere_ids) = (std::mem::take(&mut b.tri_ids), std::mem::take(&mut b.sphere_ids));
        {
            use rayon::prelude::*;
            let n_tri = tri_ids.len();
            bvh2.primitive_indices.par_iter_mut().for_each(|k| {
                *k = match (*k as usize).checked_sub(n_tri) {
                    None => tri_ids[*k as usize],
                    Some(j) => sphere_ids[j],
                }
            });
        }
        drop((tri_ids, sphere_ids));
        let (tree, depth, nodes, leaf_count, sah, leaf_prims, blocks) = match isa.width() {
            4 => {
                let c = collapse::<4>(&bvh2.nodes, &bvh2.primitive_indices, bvh2.uses_spatial_splits);
                drop(bvh2);
                let c = c?;
                let (len, leaves, sah) = (c.nodes.len(), c.leaf_count(), c.sah());
                (Tree::W4(HugePageArray::from_slice(&c.nodes)), c.depth, len, leaves, sah, c.leaf_prims, c.blocks)
            }
            _ => {
                let c = collapse::<8>(&bvh2.nodes, &bvh2.primitive_indices, bvh2.uses_spatial_splits);
                drop(bvh2);
                let c = c?;
                let (len, leaves, sah) = (c.nodes.len(), c.leaf_count(), c.sah());
                (Tree::W8(HugePageArray::from_slice(&c.nodes)), c.depth, len, leaves, sah, c.leaf_prims, c.blocks)
            }
        };
        stages.collapse = clock.elapsed();
        if depth * (isa.width() - 1) + 1 > STACK_ENTRIES {
            let limit = (STACK_ENTRIES - 1) / (isa.width() - 1);
            return Err(AccelBuildError::TooDeep { what: "wide BVH", depth, limit });
        }
        let clock = std::time::Instant::now();
        let leaves = LeafBlocks::new(geometry, &leaf_prims, &blocks);
        stages.layout = clock.elapsed();
        let stats = BvhStats {
            nodes,
            slots: leaf_prims.len(),
            depth,
            leaves: leaf_count,
            sah: Some(sah),
            core_build: b.core_build,
            stages,
        };
        Ok(WideBvh {
            tree,
            isa,
            leaves,
            magnitude: b.magnitude,
            quality,
            leaf_cluster: b.leaf_cluster as u32,
            stats,
            id: NEXT_TREE_ID.fetch_add(1, Ordering::Relaxed),
            shadow_cache: std::env::var_os("PRT_NO_SHADOW_CACHE").is_none(),
            interleave: std::env::var_os("PRT_NO_INTERLEAVE").is_none(),
        })
    }

    /// The instruction set in use.
    pub fn isa(&self) -> WideIsa {
        self.isa
    }

    /// The obvhs preset of the underlying BVH2.
    pub fn quality(&self) -> BvhQuality {
        self.quality
    }

    /// The leaf-cluster size the tree was built with (1: none).
    pub fn leaf_cluster(&self) -> u32 {
        self.leaf_cluster
    }

    /// Build figures (nodes and depth of the wide tree).
    pub fn stats(&self) -> BvhStats {
        self.stats
    }

    /// The memory of the nodes and leaf blocks, and how much of it the kernel backs with huge
    /// pages now (reads `/proc/self/smaps`: a diagnostic, not for a hot path).
    pub fn memory(&self) -> TreeMemory {
        let (nodes, node_bytes) = match &self.tree {
            Tree::W4(n) => (n.address_range(), std::mem::size_of_val(&n[..])),
            Tree::W8(n) => (n.address_range(), std::mem::size_of_val(&n[..])),
        };
        let blocks = self.leaves.blocks.address_range();
        TreeMemory {
            node_bytes,
            leaf_bytes: std::mem::size_of_val(&self.leaves.blocks[..]),
            huge_page_bytes: huge_page_bytes(&[nodes, blocks].into_iter().flatten().collect::<Vec<_>>()),
        }
    }

    /// Starts loading child `c` (a node's first lines, or a leaf's first slots) into the cache.
    #[inline(always)]
    pub(super) fn prefetch<const W: usize>(&self, nodes: &[WideNode<W>], c: ChildRef) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let (ptr, bytes) = if c.is_leaf() {
                let (first, count) = c.slots();
                self.leaves.span(first, count.div_ceil(BLOCK_LANES as u32))
            } else {
                (nodes.as_ptr().wrapping_add(c.0 as usize) as *const i8, size_of::<WideNode<W>>())
            };
            let mut off = 0;
            while off < bytes {
                // SAFETY: a prefetch is a hint; it never faults, whatever the address.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(ptr.wrapping_add(off)) };
                off += 64;
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (nodes, c);
    }
}

impl<I: TriangleIntersector> AccelStructure for WideBvh<I> {
    fn build_from(geometry: &Geometry, config: &AccelConfig) -> Result<Self, AccelBuildError> {
        Self::build(geometry, config.bvh.quality, config.bvh.leaf_cluster, WideIsa::detect())
    }

    fn info(&self) -> AccelInfo {
        AccelInfo {
            kind: AccelKind::BvhWide,
            layout: Some(self.isa.name()),
            quality: Some(self.quality),
            leaf_cluster: self.leaf_cluster,
            stats: Some(self.stats),
        }
    }

    fn tree_memory(&self) -> Option<TreeMemory> {
        Some(self.memory())
    }
}
