//! The wide tree from obvhs's BVH2: collapsed into `W`-wide nodes with leaves of one or two SIMD
//! blocks of primitives.
//!
//! The collapse is SAH-optimal over the cuts of the BVH2 (Ylitie, Karras, Laine 2017, sec. 4.1):
//! a dynamic program, children first, finds for every BVH2 subtree and every number of slots
//! `i ≤ W` the cheapest way to fill them — as one leaf, as one wide node, or by sharing the slots
//! between its two children — under an SAH whose leaf cost counts SIMD blocks (a block costs
//! about the same for 1 to 4 triangles), as Embree's BVH8 builder does. Subtrees of at most
//! [`BLOCK_LANES`] primitives are always leaves (Embree's `minLeafSize`); leaves hold at most
//! [`MAX_LEAF_PRIMS`]. A leaf's primitives are gathered into consecutive SoA blocks in
//! depth-first order, so neighbouring leaves sit side by side in memory. The program runs in
//! parallel over the top subtrees.

use obvhs::bvh2::node::Bvh2Node;
use std::sync::atomic::{AtomicU64, Ordering};

use super::node::{ChildRef, WideNode, MAX_LEAF, MAX_SLOTS};
use crate::accel::report::AccelBuildError;
use crate::intersect::BLOCK_LANES;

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

impl<const W: usize> Collapsed<W> {
    /// Leaf children over all nodes.
    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().map(|n| n.used_lanes().filter(|&i| ChildRef(n.child[i]).is_leaf()).count()).sum()
    }

    /// The tree's SAH cost in Embree's convention (its `verbose=2` statistics): every node's and
    /// leaf's surface area relative to the root's, times `NODE_COST` for a node and
    /// `BLOCK_COST` per block for a leaf.
    pub fn sah(&self) -> f32 {
        let area = |b: [[f32; 3]; 2]| {
            let d = [b[1][0] - b[0][0], b[1][1] - b[0][1], b[1][2] - b[0][2]];
            d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
        };
        let lane_box = |n: &WideNode<W>, i: usize| {
            [[n.bounds[0][i], n.bounds[2][i], n.bounds[4][i]], [n.bounds[1][i], n.bounds[3][i], n.bounds[5][i]]]
        };
        let node_box = |n: &WideNode<W>| {
            let mut b = [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]];
            for i in n.used_lanes() {
                let l = lane_box(n, i);
                for a in 0..3 {
                    b[0][a] = b[0][a].min(l[0][a]);
                    b[1][a] = b[1][a].max(l[1][a]);
                }
            }
            b
        };
        let Some(root) = self.nodes.first() else { return 0.0 };
        let root_area = area(node_box(root)) as f64;
        if root_area <= 0.0 {
            return 0.0;
        }
        let mut sum = 0f64;
        for n in &self.nodes {
            sum += area(node_box(n)) as f64 * NODE_COST as f64;
            for i in n.used_lanes() {
                let r = ChildRef(n.child[i]);
                if r.is_leaf() {
                    let blocks = r.slots().1.div_ceil(BLOCK_LANES as u32);
                    sum += area(lane_box(n, i)) as f64 * (BLOCK_COST * blocks as f32) as f64;
                }
            }
        }
        (sum / root_area) as f32
    }
}

/// SAH cost of testing one wide node (all its child boxes), relative to one block test — 1:1 as in
/// Embree's BVH8 builder; other ratios traced within the noise (BENCHMARKS.md, "Tuned constants").
const NODE_COST: f32 = 1.0;
/// SAH cost of testing one leaf block.
const BLOCK_COST: f32 = 1.0;

/// The value of the collapse's dynamic program (Ylitie, Karras, Laine 2017, "Efficient incoherent
/// ray traversal on GPUs through compressed wide BVHs", sec. 4.1) for one BVH2 subtree, with our
/// leaf model: `cost[i − 1]` is its least SAH cost when it may occupy at most `i` child slots of
/// the parent wide node.
#[derive(Clone, Copy)]
struct SlotCost<const W: usize> {
    count: u32,
    cost: [f32; W],
}

/// The decisions behind a [`SlotCost`], packed in 4 bits each so that parallel tasks can store
/// them in a shared `Vec<AtomicU64>` without locks (bits `4(i − 1)..4i`: the choice for `i` slots;
/// bits 32..36: the split of a wide node made from the subtree). Choice for 1 slot: [`AS_LEAF`]
/// or [`AS_NODE`]; for `i ≥ 2`: [`FEWER`] (the plan for `i − 1` slots) or `j ≥ 1`, the left child
/// gets `j` slots and the right child `i − j`.
#[derive(Clone, Copy)]
struct Decision(u64);

const AS_NODE: u8 = 0;
const AS_LEAF: u8 = 1;
const FEWER: u8 = 0;

impl Decision {
    fn choice(self, slots: usize) -> u8 {
        ((self.0 >> (4 * (slots - 1))) & 0xf) as u8
    }
    fn node_split(self) -> usize {
        ((self.0 >> 32) & 0xf) as usize
    }
}

/// Plans BVH2 node `n` from its children's values (`None` for a BVH2 leaf).
#[inline]
fn plan_node<const W: usize>(n: &Bvh2Node, children: Option<(&SlotCost<W>, &SlotCost<W>)>) -> (SlotCost<W>, Decision) {
    let area = n.aabb.half_area();
    let Some((l, r)) = children else {
        // A BVH2 leaf cannot be split: a wide leaf whatever the slots.
        let leaf_cost = area * BLOCK_COST * n.prim_count.div_ceil(BLOCK_LANES as u32) as f32;
        return (SlotCost { count: n.prim_count, cost: [leaf_cost; W] }, Decision(AS_LEAF as u64));
    };
    let count = l.count + r.count;
    let leaf_cost = area * BLOCK_COST * count.div_ceil(BLOCK_LANES as u32) as f32;
    if count <= MIN_LEAF_PRIMS {
        // Embree's minLeafSize: a block costs about the same for 1 to 4 triangles.
        return (SlotCost { count, cost: [leaf_cost; W] }, Decision(AS_LEAF as u64));
    }
    // dist[i − 1]: the best split of i slots between the two children. It starts from j = 1, so
    // that a valid split is chosen even when the costs are not finite (boxes whose area
    // overflows f32 give inf or NaN costs, and no comparison would ever succeed).
    let mut dist = [f32::INFINITY; W];
    let mut dist_j = [1u8; W];
    for i in 2..=W {
        dist[i - 1] = l.cost[0] + r.cost[i - 2];
        for j in 2..i {
            let c = l.cost[j - 1] + r.cost[i - j - 1];
            if c < dist[i - 1] {
                dist[i - 1] = c;
                dist_j[i - 1] = j as u8;
            }
        }
    }
    let node_cost = dist[W - 1] + area * NODE_COST;
    let mut v = SlotCost { count, cost: [0.0; W] };
    let mut bits = (dist_j[W - 1] as u64) << 32;
    let first =
        if count <= MAX_LEAF_PRIMS && leaf_cost <= node_cost { (leaf_cost, AS_LEAF) } else { (node_cost, AS_NODE) };
    v.cost[0] = first.0;
    bits |= first.1 as u64;
    for i in 2..=W {
        let (c, ch) = if dist[i - 1] < v.cost[i - 2] { (dist[i - 1], dist_j[i - 1]) } else { (v.cost[i - 2], FEWER) };
        v.cost[i - 1] = c;
        bits |= (ch as u64) << (4 * (i - 1));
    }
    (v, Decision(bits))
}

/// Tree levels below the root planned as parallel tasks (2⁶ subtrees).
const PARALLEL_LEVELS: usize = 6;

/// Plans subtree `k` (children first), storing every node's decision; returns its value. The top
/// [`PARALLEL_LEVELS`] levels fork; below, an iterative post-order with a value stack (degenerate
/// trees can be deep), so children's values never round-trip through memory.
fn plan_subtree<const W: usize>(nodes: &[Bvh2Node], k: usize, level: usize, out: &[AtomicU64]) -> SlotCost<W> {
    let n = &nodes[k];
    if n.prim_count == 0 && level < PARALLEL_LEVELS {
        let f = n.first_index as usize;
        let (l, r) = rayon::join(
            || plan_subtree::<W>(nodes, f, level + 1, out),
            || plan_subtree::<W>(nodes, f + 1, level + 1, out),
        );
        let (v, d) = plan_node(n, Some((&l, &r)));
        out[k].store(d.0, Ordering::Relaxed);
        return v;
    }
    let mut todo: Vec<(u32, bool)> = vec![(k as u32, false)];
    let mut values: Vec<SlotCost<W>> = Vec::with_capacity(64);
    while let Some((i, children_done)) = todo.pop() {
        let n = &nodes[i as usize];
        let (v, d) = if n.prim_count != 0 {
            plan_node(n, None)
        } else if children_done {
            let (r, l) = (values.pop().unwrap(), values.pop().unwrap());
            plan_node(n, Some((&l, &r)))
        } else {
            // Right pushed first: the left child is finished (and its value pushed) first.
            todo.extend([(i, true), (n.first_index + 1, false), (n.first_index, false)]);
            continue;
        };
        out[i as usize].store(d.0, Ordering::Relaxed);
        values.push(v);
    }
    values.pop().unwrap()
}

/// Subtrees of at most this many primitives are always leaves (one block).
const MIN_LEAF_PRIMS: u32 = BLOCK_LANES as u32;

/// Largest leaf the collapse forms: two blocks (one-block leaves were no faster; BENCHMARKS.md,
/// "Tuned constants").
pub const MAX_LEAF_PRIMS: u32 = 2 * BLOCK_LANES as u32;

/// Collapses an uncollapsed BVH2 (`nodes[0]` the root, leaf primitives in `primitive_indices`)
/// into `W`-wide nodes in depth-first order, choosing for every wide node the set of BVH2
/// descendants that minimises the SAH (`plan_subtree`): leaves of up to [`MAX_LEAF_PRIMS`]
/// primitives in blocks of [`BLOCK_LANES`], costed per block (a block costs about the same for 1
/// to 4 triangles). A root that is best as a leaf becomes a root with one leaf child.
///
/// `split`: the tree was built over spatially split references, so one primitive can appear in
/// several BVH2 leaves; a wide leaf then keeps each primitive once (first occurrence).
pub fn collapse<const W: usize>(
    nodes: &[Bvh2Node],
    primitive_indices: &[u32],
    split: bool,
) -> Result<Collapsed<W>, AccelBuildError> {
    assert!((2..=8).contains(&W));
    let mut c = Collapsed { nodes: Vec::new(), depth: 0, leaf_prims: Vec::new(), blocks: Vec::new() };
    if nodes.is_empty() {
        return Ok(c);
    }
    let plan: Vec<AtomicU64> = (0..nodes.len()).map(|_| AtomicU64::new(0)).collect();
    plan_subtree::<W>(nodes, 0, 0, &plan);
    let plan: Vec<Decision> = plan.into_iter().map(|d| Decision(d.into_inner())).collect();
    c.nodes.reserve(primitive_indices.len() / (BLOCK_LANES * (W - 1)) + 1);
    c.leaf_prims.reserve(primitive_indices.len());
    c.blocks.reserve(primitive_indices.len() / BLOCK_LANES + 1);
    // Gathers subtree `k`'s primitives into new blocks; returns its ChildRef.
    let mut todo_leaf: Vec<usize> = Vec::with_capacity(64);
    let mut gather = |c: &mut Collapsed<W>, k: usize| -> Result<ChildRef, AccelBuildError> {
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
        if split {
            // Few primitives (≤ MAX_LEAF_PRIMS references): a quadratic scan, order kept.
            let mut kept = start;
            for i in start..c.leaf_prims.len() {
                let p = c.leaf_prims[i];
                if !c.leaf_prims[start..kept].contains(&p) {
                    c.leaf_prims[kept] = p;
                    kept += 1;
                }
            }
            c.leaf_prims.truncate(kept);
        }
        let n = (c.leaf_prims.len() - start) as u32;
        if n > MAX_LEAF || first_block >= MAX_SLOTS {
            return Err(AccelBuildError::TooLarge {
                what: format!("wide BVH: a leaf larger than {MAX_LEAF} or more than {MAX_SLOTS} slots"),
            });
        }
        for b in (0..n).step_by(BLOCK_LANES) {
            c.blocks.push((start as u32 + b, (n - b).min(BLOCK_LANES as u32)));
        }
        Ok(ChildRef::leaf(first_block, n))
    };
    c.nodes.push(WideNode::EMPTY);
    c.depth = 1;
    if plan[0].choice(1) == AS_LEAF {
        let r = gather(&mut c, 0)?;
        set_lane(&mut c.nodes[0], 0, &nodes[0], r);
        return Ok(c);
    }
    // (BVH2 node, wide node to fill, depth)
    let mut todo = vec![(0usize, 0usize, 1usize)];
    let mut kids: Vec<usize> = Vec::with_capacity(W);
    let mut expand: Vec<(usize, usize)> = Vec::with_capacity(2 * W);
    while let Some((b, slot, depth)) = todo.pop() {
        c.depth = c.depth.max(depth);
        // The slots of this node: the plan's split of W between b's children, unfolded.
        let (first, j) = (nodes[b].first_index as usize, plan[b].node_split());
        kids.clear();
        expand.clear();
        expand.extend([(first + 1, W - j), (first, j)]);
        while let Some((k, i)) = expand.pop() {
            match (i, plan[k].choice(i)) {
                (1, _) => kids.push(k),
                (_, FEWER) => expand.push((k, i - 1)),
                (_, j) => {
                    let f = nodes[k].first_index as usize;
                    expand.extend([(f + 1, i - j as usize), (f, j as usize)]);
                }
            }
        }
        let mut node = WideNode::EMPTY;
        for (lane, &k) in kids.iter().enumerate() {
            let r = if plan[k].choice(1) == AS_LEAF {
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
    use crate::accel::build::{build_bvh2, Bvh2Build};
    use crate::accel::config::{BvhQuality, LeafCluster};
    use crate::fixtures::triangle_soup;
    use crate::geometry::Geometry;
    use crate::rng::Rng;

    #[test]
    fn planning_counts_primitives_in_either_node_order() {
        use obvhs::aabb::Aabb;
        let leaf = |first: u32, count: u32| Bvh2Node::new(Aabb::empty(), count, first);
        let inner = |first: u32| Bvh2Node::new(Aabb::empty(), 0, first);
        // Parents first: 0 -> (1, 2), 1 -> (3, 4); leaves hold 1, 2, 3 primitives.
        let a = [inner(1), inner(3), leaf(0, 3), leaf(3, 1), leaf(4, 2)];
        let plan = |nodes: &[Bvh2Node]| {
            let out: Vec<AtomicU64> = nodes.iter().map(|_| AtomicU64::new(u64::MAX)).collect();
            let root = plan_subtree::<8>(nodes, 0, 0, &out);
            assert!(out.iter().all(|d| d.load(Ordering::Relaxed) != u64::MAX), "every node planned");
            root.count
        };
        assert_eq!(plan(&a), 6);
        // A child before its parent: 0 -> (3, 4), 3 inner -> (1, 2).
        let b = [inner(3), leaf(0, 1), leaf(1, 2), inner(1), leaf(3, 3)];
        assert_eq!(plan(&b), 6);
    }

    /// Exhaustive check of the dynamic program: on small random BVH2s, the SAH of the built wide
    /// tree (measured on its nodes) equals the minimum over every wide tree whose nodes are cuts
    /// of the BVH2 — enumerated here set by set, independently of the program.
    #[test]
    fn collapse_is_sah_optimal_over_all_cuts() {
        let mut rng = Rng::new(7);
        for case in 0..40 {
            let n = 9 + case % 23;
            let g = Geometry { triangles: triangle_soup(&mut rng, n, 0.01, 0.3).into(), spheres: vec![], filter: None };
            let b = build_bvh2(&g, BvhQuality::Medium, LeafCluster::Off, 1);
            let nodes = &b.bvh2.nodes;
            let count = |k: usize| -> u32 {
                let mut todo = vec![k];
                let mut c = 0;
                while let Some(i) = todo.pop() {
                    if nodes[i].prim_count != 0 {
                        c += nodes[i].prim_count;
                    } else {
                        todo.extend([nodes[i].first_index as usize, nodes[i].first_index as usize + 1]);
                    }
                }
                c
            };
            // Every cut of subtree k with at most `w` members that keeps subtrees of at most
            // MIN_LEAF_PRIMS whole.
            fn cuts(nodes: &[Bvh2Node], k: usize, w: usize, count: &dyn Fn(usize) -> u32) -> Vec<Vec<usize>> {
                let mut out = vec![vec![k]];
                if nodes[k].prim_count == 0 && count(k) > MIN_LEAF_PRIMS {
                    let f = nodes[k].first_index as usize;
                    for a in cuts(nodes, f, w, count) {
                        for b in cuts(nodes, f + 1, w, count) {
                            if a.len() + b.len() <= w {
                                out.push([a.clone(), b].concat());
                            }
                        }
                    }
                }
                out
            }
            fn brute<const W: usize>(nodes: &[Bvh2Node], k: usize, count: &dyn Fn(usize) -> u32) -> f32 {
                let slot = |c: usize| {
                    let (p, a) = (count(c), nodes[c].aabb.half_area());
                    let leaf = a * BLOCK_COST * p.div_ceil(BLOCK_LANES as u32) as f32;
                    if nodes[c].prim_count != 0 || p <= MIN_LEAF_PRIMS {
                        leaf
                    } else if p <= MAX_LEAF_PRIMS {
                        leaf.min(brute::<W>(nodes, c, count))
                    } else {
                        brute::<W>(nodes, c, count)
                    }
                };
                let best = cuts(nodes, k, W, count)
                    .into_iter()
                    .filter(|c| c != &[k])
                    .map(|c| c.iter().map(|&x| slot(x)).sum::<f32>())
                    .fold(f32::INFINITY, f32::min);
                nodes[k].aabb.half_area() * NODE_COST + best
            }
            fn check<const W: usize>(b: &Bvh2Build, count: &dyn Fn(usize) -> u32) {
                let nodes = &b.bvh2.nodes;
                let c = collapse::<W>(nodes, &b.bvh2.primitive_indices, false).unwrap();
                let want = brute::<W>(nodes, 0, count) / nodes[0].aabb.half_area();
                let got = c.sah();
                assert!((got - want).abs() <= 1e-4 * want, "W={W}: built {got}, best {want}");
            }
            check::<4>(&b, &count);
            check::<8>(&b, &count);
        }
    }

    /// Boxes whose area overflows f32 (inf costs, and inf − inf = NaN in sums): the plan must
    /// still make a valid tree (found by tests/loader_fuzz.rs, where the collapse looped forever
    /// on a fuzzed OBJ; built here directly as a BVH2 of 64 leaves under such boxes).
    #[test]
    fn collapse_terminates_when_areas_overflow() {
        use obvhs::aabb::Aabb;
        let huge = Aabb::new(glam::Vec3A::splat(-3e38), glam::Vec3A::splat(3e38));
        let nan = Aabb::new(glam::Vec3A::splat(f32::NEG_INFINITY), glam::Vec3A::splat(f32::INFINITY));
        // A complete binary tree, parents first: node i has children 2i + 1, 2i + 2.
        let leaves = 64u32;
        let inner = leaves - 1;
        let nodes: Vec<Bvh2Node> = (0..inner + leaves)
            .map(|i| {
                let b = if i % 3 == 0 { nan } else { huge };
                if i < inner {
                    Bvh2Node::new(b, 0, 2 * i + 1)
                } else {
                    Bvh2Node::new(b, 1, i - inner)
                }
            })
            .collect();
        let prims: Vec<u32> = (0..leaves).collect();
        for c in [
            collapse::<8>(&nodes, &prims, false).map(|c| c.blocks),
            collapse::<4>(&nodes, &prims, false).map(|c| c.blocks),
        ] {
            let blocks = c.unwrap();
            assert_eq!(blocks.iter().map(|b| b.1).sum::<u32>(), leaves);
        }
    }

    /// Over pre-split references (long triangles alone on one side of the scene, small ones far
    /// away): every triangle is in some leaf, a split one in several, and no leaf holds a
    /// primitive twice. (obvhs's pieces of one triangle rarely share a leaf; the hand-made tree
    /// below makes them.)
    #[test]
    fn split_references_appear_once_per_leaf() {
        let mut rng = Rng::new(5);
        let mut tris = triangle_soup(&mut rng, 3000, 0.002, 0.01);
        for t in &mut tris {
            for p in t.iter_mut() {
                *p += glam::Vec3A::new(10.0, 0.0, 0.0);
            }
        }
        // Long thin triangles, axis-aligned and not.
        for k in 0..20 {
            let y = -1.0 + 0.1 * k as f32;
            tris.push([
                glam::Vec3A::new(-1.0, y, -1.0),
                glam::Vec3A::new(1.0, y, 1.0),
                glam::Vec3A::new(1.0, y + 0.01, 1.0),
            ]);
            tris.push([
                glam::Vec3A::new(-1.0, y, 0.3),
                glam::Vec3A::new(1.0, y, 0.3),
                glam::Vec3A::new(1.0, y + 0.02, 0.3),
            ]);
        }
        let n = tris.len();
        let g = Geometry { triangles: tris.into(), spheres: vec![], filter: None };
        let b = build_bvh2(&g, BvhQuality::SahSplit, LeafCluster::Off, BLOCK_LANES);
        assert!(b.bvh2.uses_spatial_splits);
        assert!(b.bvh2.primitive_indices.len() > n + 40, "the large triangles were split");
        // Per primitive, the leaves holding it; and whether a leaf held one twice.
        fn leaves<const W: usize>(b: &Bvh2Build, n: usize, split: bool) -> (Vec<u32>, bool) {
            let c = collapse::<W>(&b.bvh2.nodes, &b.bvh2.primitive_indices, split).unwrap();
            let (mut seen, mut twice) = (vec![0u32; n], false);
            let mut todo = vec![0usize];
            while let Some(i) = todo.pop() {
                for lane in c.nodes[i].used_lanes() {
                    let r = ChildRef(c.nodes[i].child[lane]);
                    if !r.is_leaf() {
                        todo.push(r.0 as usize);
                        continue;
                    }
                    let (first, count) = r.slots();
                    let blocks = &c.blocks[first as usize..(first + count.div_ceil(BLOCK_LANES as u32)) as usize];
                    let mut leaf: Vec<u32> =
                        blocks.iter().flat_map(|&(s, l)| c.leaf_prims[s as usize..(s + l) as usize].to_vec()).collect();
                    assert_eq!(leaf.len() as u32, count);
                    leaf.sort_unstable();
                    twice |= leaf.windows(2).any(|w| w[0] == w[1]);
                    leaf.dedup();
                    for p in leaf {
                        seen[p as usize] += 1;
                    }
                }
            }
            (seen, twice)
        }
        fn check<const W: usize>(b: &Bvh2Build, n: usize) {
            let (seen, twice) = leaves::<W>(b, n, true);
            assert!(!twice, "W={W}: a primitive twice in one leaf");
            assert!(seen.iter().all(|&s| s >= 1), "every triangle in some leaf");
            assert!(seen.iter().any(|&s| s > 1), "some split triangle in several leaves");
        }
        check::<4>(&b, n);
        check::<8>(&b, n);
    }

    /// A hand-made BVH2 whose two leaves share primitive 0 (as pieces of one split triangle
    /// can): four references, so one wide leaf (MIN_LEAF_PRIMS); with `split` it holds 0, 1, 2
    /// (first occurrences, in order), without it the four references as they are.
    #[test]
    fn a_split_primitive_is_kept_once_in_a_leaf() {
        use obvhs::aabb::Aabb;
        let b = Aabb::new(glam::Vec3A::ZERO, glam::Vec3A::ONE);
        let nodes = [Bvh2Node::new(b, 0, 1), Bvh2Node::new(b, 2, 0), Bvh2Node::new(b, 2, 2)];
        let prims = [0, 1, 0, 2];
        let c = collapse::<8>(&nodes, &prims, true).unwrap();
        assert_eq!(c.leaf_prims, vec![0, 1, 2]);
        assert_eq!(ChildRef(c.nodes[0].child[0]).slots().1, 3);
        let c = collapse::<4>(&nodes, &prims, false).unwrap();
        assert_eq!(c.leaf_prims, vec![0, 1, 0, 2]);
    }

    /// Every primitive of the BVH2 appears exactly once in the wide tree's leaves, every leaf
    /// holds at most `MAX_LEAF_PRIMS`, every wide node is reachable exactly once, and the depth is
    /// the one reported.
    #[test]
    fn collapse_keeps_every_primitive_once() {
        let g = Geometry {
            triangles: triangle_soup(&mut Rng::new(1), 3000, 0.005, 0.03).into(),
            spheres: vec![],
            filter: None,
        };
        let b = build_bvh2(&g, BvhQuality::Medium, LeafCluster::Off, 1);
        fn check<const W: usize>(b: &Bvh2Build) {
            let c = collapse::<W>(&b.bvh2.nodes, &b.bvh2.primitive_indices, false).unwrap();
            assert!(c.depth >= 2);
            let mut seen = vec![0u32; b.bvh2.primitive_indices.len()];
            let (mut todo, mut deepest) = (vec![(0usize, 1usize)], 0);
            let mut inner = 0;
            while let Some((i, depth)) = todo.pop() {
                inner += 1;
                assert!(inner <= c.nodes.len(), "a node reached twice");
                deepest = deepest.max(depth);
                for lane in 0..W {
                    let r = ChildRef(c.nodes[i].child[lane]);
                    if c.nodes[i].bounds[0][lane] == f32::INFINITY {
                        continue;
                    }
                    if r.is_leaf() {
                        let (first, count) = r.slots();
                        assert!(count <= MAX_LEAF_PRIMS);
                        let blocks = &c.blocks[first as usize..(first + count.div_ceil(BLOCK_LANES as u32)) as usize];
                        assert_eq!(blocks.iter().map(|b| b.1).sum::<u32>(), count);
                        for &(start, len) in blocks {
                            for &p in &c.leaf_prims[start as usize..(start + len) as usize] {
                                seen[p as usize] += 1;
                            }
                        }
                    } else {
                        todo.push((r.0 as usize, depth + 1));
                    }
                }
            }
            assert_eq!(inner, c.nodes.len(), "every node reachable once");
            assert_eq!(deepest, c.depth, "depth as reported");
            assert!(seen.iter().all(|&c| c == 1), "every primitive once");
        }
        check::<4>(&b);
        check::<8>(&b);
    }
}
