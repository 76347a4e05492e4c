//! Building the wide tree: obvhs's BVH2 (PLOC + reinsertion, the same pipeline as
//! [`crate::accel::BvhAccelerator`]'s, stopped before obvhs's leaf collapse), collapsed into
//! `W`-wide nodes with leaves of at most one SIMD block of primitives.
//!
//! The collapse is the usual greedy one (e.g. Wald, Benthin, Boulos 2008, "Getting rid of packets",
//! sec. 3; Ylitie, Karras, Laine 2017 use an SAH-optimal variant): a wide node starts with the two
//! children of a BVH2 node and repeatedly replaces its inner child of largest surface area by that
//! child's two children, until it has `W` children or only leaves. A leaf is any subtree of at
//! most [`LEAF_PRIMS`] primitives ([`LEAF_PRIMS`] says why); its primitives are gathered into
//! consecutive SoA blocks in depth-first order, so neighbouring leaves sit side by side in memory.

use crate::accel::bvh::build_obvhs_tree;
pub use crate::accel::bvh::Bvh2Build;
use obvhs::bvh2::node::Bvh2Node;

use crate::accel::BvhQuality;
use crate::geometry::Geometry;
use crate::intersect::BLOCK_LANES;

/// A `W`-wide node: the children's boxes in SoA form (`bounds[2a]` = min along axis `a`,
/// `bounds[2a + 1]` = max, one lane per child) and one reference per child ([`ChildRef`]).
/// Unused lanes hold the empty box (`min = +inf`, `max = −inf`), which every slab test misses
/// (see [`super::simd`]), so no lane mask is needed.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct WideNode<const W: usize> {
    /// `[min_x, max_x, min_y, max_y, min_z, max_z]`, each with one lane per child.
    pub bounds: [[f32; W]; 6],
    /// Per child: a [`ChildRef`] (raw bits).
    pub child: [u32; W],
}

impl<const W: usize> WideNode<W> {
    const EMPTY: WideNode<W> = {
        let (lo, hi) = ([f32::INFINITY; W], [f32::NEG_INFINITY; W]);
        WideNode { bounds: [lo, hi, lo, hi, lo, hi], child: [0; W] }
    };
}

/// A child reference packed in 32 bits: bit 31 set = a leaf with `count − 1` in bits 27..31 and
/// its first slot in bits 0..27; clear = the index of an inner node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChildRef(pub u32);

/// Most primitives a leaf can hold in a [`ChildRef`].
pub const MAX_LEAF: u32 = 16;
/// Most slots a [`ChildRef`] can address.
pub const MAX_SLOTS: u32 = 1 << 27;

impl ChildRef {
    const LEAF: u32 = 1 << 31;

    /// A leaf of `count` (1..=[`MAX_LEAF`]) slots from `first`.
    pub fn leaf(first: u32, count: u32) -> ChildRef {
        debug_assert!((1..=MAX_LEAF).contains(&count) && first < MAX_SLOTS);
        ChildRef(Self::LEAF | ((count - 1) << 27) | first)
    }

    /// True for a leaf.
    #[inline(always)]
    pub fn is_leaf(self) -> bool {
        self.0 & Self::LEAF != 0
    }

    /// `(first slot, count)` of a leaf.
    #[inline(always)]
    pub fn slots(self) -> (u32, u32) {
        (self.0 & (MAX_SLOTS - 1), ((self.0 >> 27) & 0xf) + 1)
    }
}

/// Why a wide tree could not be built.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WideBuildError {
    /// The tree is deeper than the traversal stack allows.
    TooDeep {
        /// Depth of the wide tree.
        depth: usize,
    },
    /// A leaf holds more primitives, or the scene more slots, than a [`ChildRef`] encodes.
    TooLarge,
}

impl std::fmt::Display for WideBuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WideBuildError::TooDeep { depth } => {
                write!(f, "wide BVH depth {depth} exceeds the traversal stack ({})", super::STACK_SIZE)
            }
            WideBuildError::TooLarge => {
                write!(f, "wide BVH: leaf larger than {MAX_LEAF} or more than {MAX_SLOTS} slots")
            }
        }
    }
}

impl std::error::Error for WideBuildError {}

/// The BVH2 the wide layout is converted from: obvhs's PLOC + reinsertion tree *before* its leaf
/// collapse (`accel::bvh::build_obvhs_tree` with `collapse = false`, one primitive per leaf). The wide
/// conversion forms its own leaves ([`collapse`]), so obvhs's SAH collapse, its second
/// reinsertion and its reordering — ~25 % of a medium build on the 1 M-triangle knot — are not run.
pub fn build_bvh2(geometry: &Geometry, quality: BvhQuality) -> Bvh2Build {
    build_obvhs_tree(geometry, quality, false)
}

/// Most primitives of a wide-BVH leaf: one SIMD block ([`BLOCK_LANES`]).
///
/// Why this rule and not obvhs's SAH collapse: testing a block costs about the same for 1 to 4
/// triangles, so with the SAH's leaf cost ∝ blocks rather than primitives, any subtree of at
/// most 4 primitives is cheapest as one leaf (splitting it costs at least two blocks plus a box
/// test), and a larger one needs two blocks anyway — the wide node's lanes test those boxes
/// for free.
pub const LEAF_PRIMS: u32 = BLOCK_LANES as u32;

/// A wide tree with its leaves: `leaf_prims` holds build-primitive indices leaf after leaf,
/// and `blocks[b] = (start, len)` is block `b`'s run of it (`len` ≤ [`BLOCK_LANES`]); a leaf
/// [`ChildRef`] names its first block and its primitive count.
pub struct Collapsed<const W: usize> {
    /// Nodes in depth-first order, `nodes[0]` the root.
    pub nodes: Vec<WideNode<W>>,
    /// Depth (root = 1).
    pub depth: usize,
    /// Build-primitive indices, in leaf order.
    pub leaf_prims: Vec<u32>,
    /// Per block, its `(start, len)` in `leaf_prims`.
    pub blocks: Vec<(u32, u32)>,
}

/// Primitives below each node of a BVH2.
///
/// PLOC writes every parent before its children (children at higher indices), so one reverse
/// sweep suffices; reinsertion can break that order, and then an iterative post-order (degenerate
/// trees can be deep) does the same job. Checking which case holds is one pass over the nodes.
fn subtree_counts(nodes: &[Bvh2Node]) -> Vec<u32> {
    let mut count = vec![0u32; nodes.len()];
    let parents_first = nodes.iter().enumerate().all(|(i, n)| n.prim_count != 0 || n.first_index as usize > i);
    if parents_first {
        for i in (0..nodes.len()).rev() {
            let n = &nodes[i];
            count[i] = if n.prim_count != 0 {
                n.prim_count
            } else {
                count[n.first_index as usize] + count[n.first_index as usize + 1]
            };
        }
        return count;
    }
    let mut todo = vec![(0usize, false)];
    while let Some((i, children_done)) = todo.pop() {
        let n = &nodes[i];
        if n.prim_count != 0 {
            count[i] = n.prim_count;
        } else if children_done {
            let f = n.first_index as usize;
            count[i] = count[f] + count[f + 1];
        } else {
            todo.push((i, true));
            todo.push((n.first_index as usize, false));
            todo.push((n.first_index as usize + 1, false));
        }
    }
    count
}

/// Collapses an uncollapsed BVH2 (`nodes[0]` the root, leaf primitives in `primitive_indices`)
/// into `W`-wide nodes in depth-first order. Every subtree of at most [`LEAF_PRIMS`] primitives
/// becomes a leaf (its primitives gathered into consecutive blocks); larger ones are opened,
/// largest surface area first, until the node has `W` children. A tree of at most
/// [`LEAF_PRIMS`] primitives becomes a root with one leaf child.
pub fn collapse<const W: usize>(nodes: &[Bvh2Node], primitive_indices: &[u32]) -> Result<Collapsed<W>, WideBuildError> {
    assert!((2..=8).contains(&W));
    let mut c = Collapsed { nodes: Vec::new(), depth: 0, leaf_prims: Vec::new(), blocks: Vec::new() };
    if nodes.is_empty() {
        return Ok(c);
    }
    let count = subtree_counts(nodes);
    c.nodes.reserve(primitive_indices.len() / (LEAF_PRIMS as usize * (W - 1)) + 1);
    c.leaf_prims.reserve(primitive_indices.len());
    c.blocks.reserve(primitive_indices.len() / LEAF_PRIMS as usize + 1);
    let is_leaf = |k: usize| count[k] <= LEAF_PRIMS || nodes[k].prim_count != 0;
    // Gathers subtree `k`'s primitives into new blocks; returns its ChildRef.
    let mut todo_leaf: Vec<usize> = Vec::with_capacity(64);
    let mut gather = |c: &mut Collapsed<W>, k: usize| -> Result<ChildRef, WideBuildError> {
        let (start, first_block) = (c.leaf_prims.len(), c.blocks.len() as u32);
        let todo = &mut todo_leaf;
        todo.push(k);
        while let Some(i) = todo.pop() {
            let n = &nodes[i];
            if n.prim_count != 0 {
                let f = n.first_index as usize;
                c.leaf_prims.extend_from_slice(&primitive_indices[f..f + n.prim_count as usize]);
            } else {
                // Right pushed first: the left child's primitives come first.
                todo.push(n.first_index as usize + 1);
                todo.push(n.first_index as usize);
            }
        }
        let n = (c.leaf_prims.len() - start) as u32;
        if n > MAX_LEAF || first_block >= MAX_SLOTS {
            return Err(WideBuildError::TooLarge);
        }
        for b in (0..n).step_by(BLOCK_LANES) {
            c.blocks.push((start as u32 + b, (n - b).min(BLOCK_LANES as u32)));
        }
        Ok(ChildRef::leaf(first_block, n))
    };
    c.nodes.push(WideNode::EMPTY);
    c.depth = 1;
    if is_leaf(0) {
        let r = gather(&mut c, 0)?;
        set_lane(&mut c.nodes[0], 0, &nodes[0], r);
        return Ok(c);
    }
    // (BVH2 inner node, wide node to fill, depth)
    let mut todo = vec![(0usize, 0usize, 1usize)];
    let mut kids: Vec<usize> = Vec::with_capacity(W);
    while let Some((b, slot, depth)) = todo.pop() {
        c.depth = c.depth.max(depth);
        let first = nodes[b].first_index as usize;
        kids.clear();
        kids.extend([first, first + 1]);
        while kids.len() < W {
            // The openable child of largest surface area (first in order on ties: deterministic).
            let mut best: Option<(usize, f32)> = None;
            for (i, &k) in kids.iter().enumerate() {
                if !is_leaf(k) {
                    let a = nodes[k].aabb.half_area();
                    if best.is_none_or(|(_, ba)| a > ba) {
                        best = Some((i, a));
                    }
                }
            }
            let Some((i, _)) = best else { break };
            let f = nodes[kids[i]].first_index as usize;
            kids[i] = f;
            kids.insert(i + 1, f + 1);
        }
        let mut node = WideNode::EMPTY;
        for (lane, &k) in kids.iter().enumerate() {
            let r = if is_leaf(k) {
                gather(&mut c, k)?
            } else {
                c.nodes.push(WideNode::EMPTY);
                let idx = c.nodes.len() - 1;
                todo.push((k, idx, depth + 1));
                ChildRef(idx as u32)
            };
            set_lane(&mut node, lane, &nodes[k], r);
        }
        c.nodes[slot] = node;
    }
    Ok(c)
}

fn set_lane<const W: usize>(node: &mut WideNode<W>, lane: usize, n: &Bvh2Node, r: ChildRef) {
    let (lo, hi) = (n.aabb.min, n.aabb.max);
    for a in 0..3 {
        node.bounds[2 * a][lane] = lo[a];
        node.bounds[2 * a + 1][lane] = hi[a];
    }
    node.child[lane] = r.0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtree_counts_agree_in_either_node_order() {
        use obvhs::aabb::Aabb;
        let leaf = |first: u32, count: u32| Bvh2Node::new(Aabb::empty(), count, first);
        let inner = |first: u32| Bvh2Node::new(Aabb::empty(), 0, first);
        // Parents first: 0 -> (1, 2), 1 -> (3, 4); leaves hold 1, 2, 3 primitives.
        let a = [inner(1), inner(3), leaf(0, 3), leaf(3, 1), leaf(4, 2)];
        assert_eq!(subtree_counts(&a), vec![6, 3, 3, 1, 2]);
        // A child before its parent: 0 -> (3, 4), 3 inner -> (1, 2).
        let b = [inner(3), leaf(0, 1), leaf(1, 2), inner(1), leaf(3, 3)];
        assert_eq!(subtree_counts(&b), vec![6, 1, 2, 3, 3]);
    }

    #[test]
    fn child_refs_round_trip() {
        for (first, count) in [(0, 1), (5, 16), (MAX_SLOTS - 1, 3)] {
            let r = ChildRef::leaf(first, count);
            assert!(r.is_leaf());
            assert_eq!(r.slots(), (first, count));
        }
        assert!(!ChildRef(12345).is_leaf());
    }

    /// Every primitive of the BVH2 appears exactly once in the wide tree's leaves, every leaf
    /// holds at most `LEAF_PRIMS`, and every wide node is reachable exactly once.
    #[test]
    fn collapse_keeps_every_primitive_once() {
        let mut tris = Vec::new();
        let mut s = 1u64;
        let mut f = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..3000 {
            let c = glam::Vec3A::new(f(), f(), f());
            tris.push([c, c + glam::Vec3A::new(f(), f(), f()) * 0.02, c + glam::Vec3A::new(f(), f(), f()) * 0.02]);
        }
        let g = Geometry { triangles: tris, spheres: vec![] };
        let b = build_bvh2(&g, BvhQuality::Medium);
        fn check<const W: usize>(b: &Bvh2Build) {
            let c = collapse::<W>(&b.bvh2.nodes, &b.bvh2.primitive_indices).unwrap();
            assert!(c.depth >= 2);
            let mut seen = vec![0u32; b.bvh2.primitive_indices.len()];
            let mut todo = vec![0usize];
            let mut inner = 0;
            while let Some(i) = todo.pop() {
                inner += 1;
                for lane in 0..W {
                    let r = ChildRef(c.nodes[i].child[lane]);
                    if c.nodes[i].bounds[0][lane] == f32::INFINITY {
                        continue;
                    }
                    if r.is_leaf() {
                        let (first, count) = r.slots();
                        assert!(count <= LEAF_PRIMS);
                        let (start, len) = c.blocks[first as usize];
                        assert_eq!(len, count);
                        for &p in &c.leaf_prims[start as usize..(start + len) as usize] {
                            seen[p as usize] += 1;
                        }
                    } else {
                        todo.push(r.0 as usize);
                    }
                }
            }
            assert_eq!(inner, c.nodes.len(), "every node reachable once");
            assert!(seen.iter().all(|&c| c == 1), "every primitive once");
        }
        check::<4>(&b);
        check::<8>(&b);
    }
}
