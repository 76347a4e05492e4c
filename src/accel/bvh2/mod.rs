//! The BVH2 and CWBVH layouts of an obvhs tree ([`BvhAccelerator`], `--accel bvh`), traversed by
//! our own conservative loops with our own intersectors; and the same tree queried through
//! obvhs's own traversal for comparison ([`ObvhsTraversal`], `--accel bvh-obvhs`).

mod obvhs_traversal;
mod slots;
mod traverse;

pub use obvhs_traversal::ObvhsTraversal;

use std::time::Duration;

use glam::Vec3A;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::cwbvh::node::CwBvhNode;

use self::slots::PrimitiveSlots;
use self::traverse::{traverse_cwbvh, traverse_pairs, CwRay, Link, PairNode, SlabRay, MAX_DEPTH};
use super::build::{build_bvh2, collapse_leaves, preset_params, Bvh2Build};
use super::config::{AccelConfig, BvhLayout, BvhOptions, LeafCluster};
use super::report::{AccelBuildError, AccelInfo, BvhStats};
use super::slab::traceable;
use super::{AccelStructure, RayAccelerator};
use crate::geometry::Geometry;
use crate::intersect::TriangleIntersector;
use crate::ray::{Hit, Ray};

enum Nodes {
    /// obvhs's tree (kept for `--accel bvh-obvhs`) and our cache-line pair layout of it.
    Bvh2(Bvh2, Vec<PairNode>, Link),
    Cwbvh(obvhs::cwbvh::CwBvh),
}

/// A BVH over all primitives (triangles and spheres), built by obvhs.
///
/// Primitive data is reordered once into the tree's slot order (`slots[slot]`, with the
/// intersector's precomputed per-triangle data), so a leaf reads contiguous memory. Traversal is
/// ours (`traverse.rs`, with the conservative slab test of [`super::slab`]): conservative boxes,
/// inclusive culling, and the one ordering rule [`Hit::is_closer_than`] — so it returns bitwise
/// the hits of [`super::ListAccelerator`] with the same intersector, for every ray.
pub struct BvhAccelerator<I: TriangleIntersector> {
    nodes: Nodes,
    /// Per slot (tree order): the intersector's data and the primitive index.
    prims: PrimitiveSlots<I>,
    /// Largest coordinate magnitude of all primitive boxes (the `B` of the slab enlargement).
    magnitude: f32,
    options: BvhOptions,
    stats: BvhStats,
}

fn root_box(b: &Bvh2) -> (Vec3A, Vec3A) {
    b.nodes.first().map_or((Vec3A::ZERO, Vec3A::ZERO), |n| (n.aabb.min, n.aabb.max))
}

/// Depth of a BVH2 (iterative: degenerate trees can be very deep).
fn bvh2_depth(nodes: &[Bvh2Node]) -> usize {
    let mut max = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        max = max.max(d);
        let n = &nodes[i];
        if n.prim_count == 0 {
            todo.push((n.first_index as usize, d + 1));
            todo.push((n.first_index as usize + 1, d + 1));
        }
    }
    max
}

fn cwbvh_depth(nodes: &[CwBvhNode]) -> usize {
    let mut max = 0;
    let mut todo = vec![(0usize, 1usize)];
    while let Some((i, d)) = todo.pop() {
        max = max.max(d);
        let n = &nodes[i];
        for c in 0..8 {
            if !n.is_leaf(c) {
                todo.push((n.child_node_index(c) as usize, d + 1));
            }
        }
    }
    max
}

impl<I: TriangleIntersector> BvhAccelerator<I> {
    /// Builds the tree over `geometry`'s hittable primitives (defective triangles and invalid
    /// spheres are left out and keep their indices, as in the list) with `options`' preset and
    /// layout (leaf clusters do not apply). Uses rayon's current pool.
    pub fn build(geometry: &Geometry, options: BvhOptions) -> Result<Self, AccelBuildError> {
        let mut tree = build_bvh2(geometry, options.quality, LeafCluster::Off, 1);
        if options.layout == BvhLayout::Bvh2 {
            collapse_leaves(&mut tree);
        }
        Self::from_tree(geometry, tree, options)
    }

    /// Lays out `tree` — obvhs's tree over `geometry` from [`build_bvh2`], leaf-collapsed for the
    /// BVH2 layout ([`collapse_leaves`]), uncollapsed for CWBVH — for `options.layout`.
    pub fn from_tree(geometry: &Geometry, tree: Bvh2Build, options: BvhOptions) -> Result<Self, AccelBuildError> {
        let Bvh2Build { bvh2, tri_ids, sphere_ids, magnitude, mut core_build, mut stages, quality, .. } = tree;
        let clock = std::time::Instant::now();
        let (nodes, primitive_indices, depth) = if bvh2.nodes.is_empty() {
            (Nodes::Bvh2(Bvh2::default(), Vec::new(), Link::default()), Vec::new(), 0)
        } else {
            match options.layout {
                BvhLayout::Bvh2 => {
                    let depth = bvh2_depth(&bvh2.nodes);
                    let slots = bvh2.primitive_indices.clone();
                    let (pairs, root) = PairNode::from_bvh2(&bvh2.nodes);
                    (Nodes::Bvh2(bvh2, pairs, root), slots, depth)
                }
                BvhLayout::Cwbvh => {
                    let start = std::time::Instant::now();
                    let params = preset_params(quality);
                    let cw = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
                    stages.collapse = start.elapsed();
                    core_build += stages.collapse;
                    let depth = cwbvh_depth(&cw.nodes);
                    let slots = cw.primitive_indices.clone();
                    (Nodes::Cwbvh(cw), slots, depth)
                }
            }
        };
        if depth > MAX_DEPTH {
            return Err(AccelBuildError::TooDeep { what: "BVH", depth, limit: MAX_DEPTH });
        }
        let prims = PrimitiveSlots::new(geometry, &primitive_indices, &tri_ids, &sphere_ids);
        let leaf_count = match &nodes {
            Nodes::Bvh2(b, _, _) => b.nodes.iter().filter(|n| n.is_leaf()).count(),
            Nodes::Cwbvh(b) => {
                b.nodes.iter().map(|n| (0..8).filter(|&c| !n.is_child_empty(c) && n.is_leaf(c)).count()).sum()
            }
        };
        let node_count = match &nodes {
            Nodes::Bvh2(b, _, _) => b.nodes.len(),
            Nodes::Cwbvh(b) => b.nodes.len(),
        };
        // (CWBVH: less its conversion, timed as the collapse: obvhs converts the uncollapsed tree.)
        stages.layout = clock.elapsed().saturating_sub(match options.layout {
            BvhLayout::Cwbvh => stages.collapse,
            BvhLayout::Bvh2 => Duration::ZERO,
        });
        let stats = BvhStats {
            nodes: node_count,
            slots: prims.len(),
            depth,
            leaves: leaf_count,
            sah: None,
            core_build,
            stages,
        };
        Ok(BvhAccelerator { nodes, prims, magnitude, options: BvhOptions { quality, ..options }, stats })
    }

    /// What was built.
    pub fn options(&self) -> BvhOptions {
        self.options
    }

    /// Build figures.
    pub fn stats(&self) -> BvhStats {
        self.stats
    }

    /// Tests slot `slot` against `ray` up to `t_max`.
    #[inline(always)]
    pub(crate) fn test_slot(&self, slot: u32, ray: &Ray, rd: &I::RayData, t_max: f32) -> Option<Hit> {
        self.prims.test(slot, ray, rd, t_max)
    }

    /// Closest hit by `Hit::is_closer_than` among the slots offered, lowering `t_best`.
    #[inline(always)]
    fn offer(&self, slot: u32, ray: &Ray, rd: &I::RayData, best: &mut Option<Hit>, t_best: &mut f32) {
        if let Some(h) = self.test_slot(slot, ray, rd, *t_best) {
            if best.is_none_or(|b| h.is_closer_than(&b)) {
                *best = Some(h);
                *t_best = h.t;
            }
        }
    }
}

impl<I: TriangleIntersector> RayAccelerator for BvhAccelerator<I> {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if !traceable(ray) {
            return None;
        }
        let rd = I::prepare_ray(ray);
        let slab = SlabRay::new(ray, self.magnitude);
        let mut best = None;
        match &self.nodes {
            Nodes::Bvh2(b, pairs, root) => {
                traverse_pairs(pairs, *root, root_box(b), &slab, ray.t_max, |first, count, t_best| {
                    for slot in first..first + count {
                        self.offer(slot, ray, &rd, &mut best, t_best);
                    }
                    false
                })
            }
            Nodes::Cwbvh(b) => traverse_cwbvh(&b.nodes, &CwRay::new(&slab), ray.t_max, |slot, t_best| {
                self.offer(slot, ray, &rd, &mut best, t_best);
                false
            }),
        }
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !traceable(ray) {
            return false;
        }
        let rd = I::prepare_ray(ray);
        let slab = SlabRay::new(ray, self.magnitude);
        let mut hit = false;
        match &self.nodes {
            Nodes::Bvh2(b, pairs, root) => {
                traverse_pairs(pairs, *root, root_box(b), &slab, ray.t_max, |first, count, _| {
                    hit = (first..first + count).any(|slot| self.test_slot(slot, ray, &rd, ray.t_max).is_some());
                    hit
                })
            }
            Nodes::Cwbvh(b) => traverse_cwbvh(&b.nodes, &CwRay::new(&slab), ray.t_max, |slot, _| {
                hit = self.test_slot(slot, ray, &rd, ray.t_max).is_some();
                hit
            }),
        }
        hit
    }
}

impl<I: TriangleIntersector> AccelStructure for BvhAccelerator<I> {
    fn build_from(geometry: &Geometry, config: &AccelConfig) -> Result<Self, AccelBuildError> {
        Self::build(geometry, config.bvh)
    }

    fn info(&self) -> AccelInfo {
        AccelInfo {
            kind: super::config::AccelKind::Bvh,
            layout: Some(self.options.layout.name()),
            quality: Some(self.options.quality),
            leaf_cluster: 1,
            stats: Some(self.stats),
        }
    }
}
