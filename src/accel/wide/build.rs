//! Building the wide tree: obvhs's BVH2 (the same pipeline as [`crate::accel::BvhAccelerator`]'s
//! `bvh2` layout), collapsed into `W`-wide nodes.
//!
//! The collapse is the usual greedy one (e.g. Wald, Benthin, Boulos 2008, "Getting rid of packets",
//! sec. 3; Ylitie, Karras, Laine 2017 use an SAH-optimal variant): a wide node starts with the two
//! children of a BVH2 node and repeatedly replaces its inner child of largest surface area by that
//! child's two children, until it has `W` children or only leaves. Leaves stay obvhs's SAH-collapsed
//! leaves (contiguous slot ranges), so the primitive order is the BVH2's.

use crate::accel::bvh::build_obvhs_tree;
pub use crate::accel::bvh::Bvh2Build;
use obvhs::bvh2::node::Bvh2Node;

use crate::accel::BvhQuality;
use crate::geometry::Geometry;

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

/// The collapsed BVH2 the wide layout is converted from: the same tree `BvhAccelerator` builds for
/// the `bvh2` layout (one builder for both, [`build_obvhs_tree`]).
pub fn build_bvh2(geometry: &Geometry, quality: BvhQuality) -> Bvh2Build {
    build_obvhs_tree(geometry, quality, true)
}

fn child_ref(n: &Bvh2Node, inner_index: u32) -> Result<ChildRef, WideBuildError> {
    if n.prim_count == 0 {
        return Ok(ChildRef(inner_index));
    }
    if n.prim_count > MAX_LEAF || n.first_index + n.prim_count > MAX_SLOTS {
        return Err(WideBuildError::TooLarge);
    }
    Ok(ChildRef::leaf(n.first_index, n.prim_count))
}

/// Collapses `nodes` (a BVH2, `nodes[0]` the root) into `W`-wide nodes in depth-first order,
/// `result[0]` the root. A BVH2 that is a single leaf becomes a root with one child. Returns the
/// nodes and the depth of the wide tree (root = 1).
pub fn collapse<const W: usize>(nodes: &[Bvh2Node]) -> Result<(Vec<WideNode<W>>, usize), WideBuildError> {
    assert!((2..=8).contains(&W));
    let Some(root) = nodes.first() else { return Ok((Vec::new(), 0)) };
    let mut out: Vec<WideNode<W>> = Vec::with_capacity(nodes.len() / (W - 1) + 1);
    out.push(WideNode::EMPTY);
    if root.prim_count != 0 {
        let mut n = WideNode::EMPTY;
        set_lane(&mut n, 0, root, child_ref(root, 0)?);
        out[0] = n;
        return Ok((out, 1));
    }
    let mut max_depth = 1;
    // (BVH2 inner node, wide slot to fill, depth)
    let mut todo = vec![(0usize, 0usize, 1usize)];
    while let Some((b, slot, depth)) = todo.pop() {
        max_depth = max_depth.max(depth);
        let first = nodes[b].first_index as usize;
        let mut kids: Vec<usize> = vec![first, first + 1];
        while kids.len() < W {
            // The inner child of largest surface area (first in order on ties: deterministic).
            let mut best: Option<(usize, f32)> = None;
            for (i, &k) in kids.iter().enumerate() {
                let n = &nodes[k];
                if n.prim_count == 0 {
                    let a = n.aabb.half_area();
                    if best.is_none_or(|(_, ba)| a > ba) {
                        best = Some((i, a));
                    }
                }
            }
            let Some((i, _)) = best else { break };
            let k = kids.remove(i);
            let f = nodes[k].first_index as usize;
            kids.insert(i, f + 1);
            kids.insert(i, f);
        }
        let mut node = WideNode::EMPTY;
        for (lane, &k) in kids.iter().enumerate() {
            let n = &nodes[k];
            let r = if n.prim_count == 0 {
                out.push(WideNode::EMPTY);
                let idx = out.len() - 1;
                todo.push((k, idx, depth + 1));
                child_ref(n, idx as u32)?
            } else {
                child_ref(n, 0)?
            };
            set_lane(&mut node, lane, n, r);
        }
        out[slot] = node;
    }
    Ok((out, max_depth))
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
    fn child_refs_round_trip() {
        for (first, count) in [(0, 1), (5, 16), (MAX_SLOTS - 1, 3)] {
            let r = ChildRef::leaf(first, count);
            assert!(r.is_leaf());
            assert_eq!(r.slots(), (first, count));
        }
        assert!(!ChildRef(12345).is_leaf());
    }

    /// Every slot of the BVH2's leaves appears exactly once in the wide tree's leaves, and every
    /// wide node is reachable exactly once.
    #[test]
    fn collapse_keeps_every_leaf_once() {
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
            let (nodes, depth) = collapse::<W>(&b.bvh2.nodes).unwrap();
            assert!(depth >= 2);
            let mut seen = vec![0u32; b.bvh2.primitive_indices.len()];
            let mut todo = vec![0usize];
            let mut inner = 0;
            while let Some(i) = todo.pop() {
                inner += 1;
                for lane in 0..W {
                    let r = ChildRef(nodes[i].child[lane]);
                    if nodes[i].bounds[0][lane] == f32::INFINITY {
                        continue;
                    }
                    if r.is_leaf() {
                        let (first, count) = r.slots();
                        for s in first..first + count {
                            seen[s as usize] += 1;
                        }
                    } else {
                        todo.push(r.0 as usize);
                    }
                }
            }
            assert_eq!(inner, nodes.len(), "every node reachable once");
            assert!(seen.iter().all(|&c| c == 1), "every slot once");
        }
        check::<4>(&b);
        check::<8>(&b);
    }
}
