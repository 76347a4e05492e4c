//! A top-down binned SAH build of the BVH2 (Wald 2007, "On fast construction of SAH-based
//! bounding volume hierarchies"; the builder Embree uses for its medium-quality BVHs): every node
//! bins its references' box centres into [`BINS`] slabs per axis and takes the plane of least
//! surface-area cost, counted in SIMD blocks of leaf primitives as the wide collapse counts them.
//!
//! A reference is a box and a build-primitive index: one per primitive, or several when large
//! triangles were pre-split (`build/tree.rs`), in which case one primitive can sit in several
//! leaves. Leaves are made only when a node holds at most `max_leaf` references; above, nodes
//! are always split (the wide collapse then chooses the leaves by the SAH, and obvhs's leaf
//! collapse does for the BVH2 layout).
//!
//! The output is an obvhs [`Bvh2`] whose leaves index `primitive_indices`, children after their
//! parents. Subtrees are built as rayon tasks, and the binning of large nodes is parallel.

use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::Bvh2;
use rayon::prelude::*;

/// Most slabs per axis (Embree's object binning uses up to 32).
const BINS: usize = 32;

/// Slabs per axis for a node of `m` references: Embree's `min(BINS, 4 + 0.05 m)`, so that the
/// many small nodes near the leaves do not pay for 32 slabs each.
fn slab_count(m: usize) -> usize {
    (4 + m / 20).min(BINS)
}

/// Nodes of at least this many references build their two subtrees as parallel tasks.
const PARALLEL_TASK_MIN: usize = 2048;

/// Nodes of at least this many references bin them in parallel chunks of this size.
const PARALLEL_BINNING_CHUNK: usize = 32 * 1024;

/// Below this depth, every split is the SAH's; from it on, a node is halved by count (its
/// references' order), so that no input, however hostile, makes the tree deeper than this plus
/// log₂ of the references (the traversal stacks are bounded).
const MAX_SAH_DEPTH: u32 = 40;

/// The SAH's cost of a side with `n` references: its SIMD blocks of `block` primitives (a
/// block costs about the same for 1 to `block` triangles).
#[inline]
fn blocks(n: u32, block: u32) -> f32 {
    n.div_ceil(block) as f32
}

#[inline]
fn centroid(b: &Aabb) -> Vec3A {
    // Halves first: the sum of two coordinates near f32::MAX overflows.
    b.min * 0.5 + b.max * 0.5
}

/// Per axis, the union of the boxes and the count of the references whose centre falls in each
/// slab.
#[derive(Clone)]
struct Bins {
    bounds: [[Aabb; BINS]; 3],
    counts: [[u32; BINS]; 3],
}

impl Bins {
    fn empty() -> Self {
        Bins { bounds: [[Aabb::empty(); BINS]; 3], counts: [[0; BINS]; 3] }
    }

    fn add(&mut self, map: &SlabMap, boxes: &[Aabb]) {
        for b in boxes {
            let k = map.slabs(centroid(b));
            for (a, &k) in k.iter().enumerate() {
                let slot = &mut self.bounds[a][k];
                slot.min = slot.min.min(b.min);
                slot.max = slot.max.max(b.max);
                self.counts[a][k] += 1;
            }
        }
    }

    fn merge(mut self, other: Bins) -> Bins {
        for a in 0..3 {
            for k in 0..BINS {
                self.bounds[a][k] = self.bounds[a][k].union(&other.bounds[a][k]);
                self.counts[a][k] += other.counts[a][k];
            }
        }
        self
    }
}

/// Centre coordinate → slab, per axis, over a node's centre bounds.
struct SlabMap {
    /// Slabs per axis (≤ [`BINS`]).
    n: usize,
    origin: Vec3A,
    /// Slabs per unit length; 0 on an axis the centres do not spread along (or whose extent is
    /// not finite): every centre then falls in slab 0 and the axis offers no split.
    scale: Vec3A,
}

impl SlabMap {
    fn new(centres: &Aabb, n: usize) -> Self {
        let extent = centres.max - centres.min;
        let scale = Vec3A::from_array(std::array::from_fn(|a| {
            let e = extent[a];
            if e > 0.0 && e.is_finite() {
                // Just below n: the largest centre maps into the last slab, not past it.
                n as f32 * (1.0 - 1e-6) / e
            } else {
                0.0
            }
        }));
        SlabMap { n, origin: centres.min, scale }
    }

    /// The slab coordinates of centre `c`, clamped to `0..=n − 1` (NaN to 0: `max` then `min`
    /// return their second operand when the first is NaN).
    #[inline]
    fn position(&self, c: Vec3A) -> Vec3A {
        ((c - self.origin) * self.scale).max(Vec3A::ZERO).min(Vec3A::splat((self.n - 1) as f32))
    }

    #[inline]
    fn slabs(&self, c: Vec3A) -> [usize; 3] {
        let f = self.position(c);
        // SAFETY: `position` is finite and within 0..=n − 1 (n ≤ BINS), so the casts are exact.
        unsafe {
            [
                f.x.to_int_unchecked::<u32>() as usize,
                f.y.to_int_unchecked::<u32>() as usize,
                f.z.to_int_unchecked::<u32>() as usize,
            ]
        }
    }

    #[inline]
    fn slab(&self, c: Vec3A, axis: usize) -> usize {
        let f = self.position(c);
        let x = match axis {
            0 => f.x,
            1 => f.y,
            _ => f.z,
        };
        // SAFETY: as in `slabs`.
        unsafe { x.to_int_unchecked::<u32>() as usize }
    }
}

/// The best SAH plane over `bins` (`n` slabs per axis): `(axis, first slab of the right side)`,
/// or `None` when no axis separates the references (all in one slab on every axis) or no cost is
/// finite.
fn best_plane(bins: &Bins, n_slabs: usize, block: u32) -> Option<(usize, usize)> {
    let mut best: Option<(f32, usize, usize)> = None;
    for a in 0..3 {
        // right[k]: union and count of slabs k.. (k ≥ 1).
        let mut right_area = [0f32; BINS];
        let mut right_count = [0u32; BINS];
        let (mut acc, mut n) = (Aabb::empty(), 0u32);
        for k in (1..n_slabs).rev() {
            acc = acc.union(&bins.bounds[a][k]);
            n += bins.counts[a][k];
            right_area[k] = if n > 0 { acc.half_area() } else { 0.0 };
            right_count[k] = n;
        }
        let (mut acc, mut n) = (Aabb::empty(), 0u32);
        for k in 1..n_slabs {
            acc = acc.union(&bins.bounds[a][k - 1]);
            n += bins.counts[a][k - 1];
            if n == 0 || right_count[k] == 0 {
                continue;
            }
            let cost = acc.half_area() * blocks(n, block) + right_area[k] * blocks(right_count[k], block);
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, a, k));
            }
        }
    }
    best.filter(|b| b.0.is_finite()).map(|(_, a, k)| (a, k))
}

/// The union of `boxes` and of their centres.
fn bounds_of(boxes: &[Aabb]) -> (Aabb, Aabb) {
    let (mut b, mut c) = (Aabb::empty(), Aabb::empty());
    for x in boxes {
        b = b.union(x);
        c.extend(centroid(x));
    }
    (b, c)
}

/// What a subtree is built from: its references (boxes and build-primitive indices, moved
/// together), their position in the whole array, and the nodes below its root.
struct Task<'a> {
    boxes: &'a mut [Aabb],
    ids: &'a mut [u32],
    first: u32,
    /// The subtree's nodes below its root: `2m − 2` for `m` references (a full binary tree);
    /// `below[0]` has index `below_base` in the whole node array.
    below: &'a mut [Bvh2Node],
    below_base: u32,
}

/// Builds the subtree over `t`'s references (bounds `bounds`, centre bounds `centres`) and
/// returns its root.
fn build(t: Task, bounds: Aabb, centres: Aabb, depth: u32, max_leaf: usize, block: u32) -> Bvh2Node {
    let m = t.boxes.len();
    if m <= max_leaf {
        return Bvh2Node::new(bounds, m as u32, t.first);
    }
    let map = SlabMap::new(&centres, slab_count(m));
    let plane = if depth < MAX_SAH_DEPTH {
        let bins = if m >= 2 * PARALLEL_BINNING_CHUNK {
            t.boxes
                .par_chunks(PARALLEL_BINNING_CHUNK)
                .map(|c| {
                    let mut bins = Bins::empty();
                    bins.add(&map, c);
                    bins
                })
                .reduce(Bins::empty, Bins::merge)
        } else {
            let mut bins = Bins::empty();
            bins.add(&map, t.boxes);
            bins
        };
        best_plane(&bins, map.n, block)
    } else {
        None
    };
    let (k, lb, lc, rb, rc) = match plane {
        Some((axis, slab)) => {
            // Partition in place: references left of the plane first, with both sides' bounds.
            let (mut lb, mut lc, mut rb, mut rc) = (Aabb::empty(), Aabb::empty(), Aabb::empty(), Aabb::empty());
            let (mut i, mut j) = (0, m);
            while i < j {
                let c = centroid(&t.boxes[i]);
                if map.slab(c, axis) < slab {
                    lb = lb.union(&t.boxes[i]);
                    lc.extend(c);
                    i += 1;
                } else {
                    j -= 1;
                    t.boxes.swap(i, j);
                    t.ids.swap(i, j);
                    rb = rb.union(&t.boxes[j]);
                    rc.extend(c);
                }
            }
            (i, lb, lc, rb, rc)
        }
        None => {
            // No plane separates the references (equal centres), or too deep: halves by count.
            let k = m / 2;
            let (l, r) = (bounds_of(&t.boxes[..k]), bounds_of(&t.boxes[k..]));
            (k, l.0, l.1, r.0, r.1)
        }
    };
    let Task { boxes, ids, first, below, below_base } = t;
    let (pair, rest) = below.split_at_mut(2);
    let (l_below, r_below) = rest.split_at_mut(2 * k - 2);
    let (l_boxes, r_boxes) = boxes.split_at_mut(k);
    let (l_ids, r_ids) = ids.split_at_mut(k);
    let left = Task { boxes: l_boxes, ids: l_ids, first, below: l_below, below_base: below_base + 2 };
    let right = Task {
        boxes: r_boxes,
        ids: r_ids,
        first: first + k as u32,
        below: r_below,
        below_base: below_base + 2 * k as u32,
    };
    let (l, r) = if m >= PARALLEL_TASK_MIN {
        rayon::join(
            || build(left, lb, lc, depth + 1, max_leaf, block),
            || build(right, rb, rc, depth + 1, max_leaf, block),
        )
    } else {
        (build(left, lb, lc, depth + 1, max_leaf, block), build(right, rb, rc, depth + 1, max_leaf, block))
    };
    pair[0] = l;
    pair[1] = r;
    Bvh2Node::new(bounds, 0, below_base)
}

/// The binned SAH tree over the references `boxes[i]` → `ids[i]` (consumed; `ids` becomes the
/// tree's `primitive_indices`), with leaves of at most `max_leaf` references and the SAH's leaf
/// cost counted in blocks of `block` primitives. Nodes in depth-first order, each pair of
/// children after its parent.
pub(crate) fn binned_sah(mut boxes: Vec<Aabb>, mut ids: Vec<u32>, max_leaf: usize, block: u32) -> Bvh2 {
    assert_eq!(boxes.len(), ids.len());
    assert!(max_leaf >= 1 && block >= 1);
    let m = boxes.len();
    if m == 0 {
        return Bvh2::default();
    }
    let (bounds, centres) = if m >= 2 * PARALLEL_BINNING_CHUNK {
        boxes
            .par_chunks(PARALLEL_BINNING_CHUNK)
            .map(bounds_of)
            .reduce(|| (Aabb::empty(), Aabb::empty()), |a, b| (a.0.union(&b.0), a.1.union(&b.1)))
    } else {
        bounds_of(&boxes)
    };
    // Room for a full binary tree; nodes whose subtree became a leaf early leave gaps, which
    // the depth-first copy below drops.
    let mut sparse = vec![Bvh2Node::default(); 2 * m - 1];
    let (root, below) = sparse.split_at_mut(1);
    let task = Task { boxes: &mut boxes, ids: &mut ids, first: 0, below, below_base: 1 };
    root[0] = build(task, bounds, centres, 0, max_leaf, block);
    drop(boxes);
    // Depth-first copy without the gaps: (index in `nodes`, index in `sparse`).
    let mut nodes = Vec::with_capacity(m);
    nodes.push(sparse[0]);
    let mut todo = vec![(0usize, 0usize)];
    while let Some((at, from)) = todo.pop() {
        let n = sparse[from];
        if n.prim_count != 0 {
            continue;
        }
        let pair = nodes.len();
        let c = n.first_index as usize;
        nodes.extend([sparse[c], sparse[c + 1]]);
        nodes[at].first_index = pair as u32;
        todo.extend([(pair + 1, c + 1), (pair, c)]);
    }
    Bvh2 { nodes, primitive_indices: ids, children_are_ordered_after_parents: true, ..Bvh2::default() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(x: f32, y: f32, z: f32) -> Aabb {
        Aabb::new(Vec3A::new(x, y, z), Vec3A::new(x + 1.0, y + 1.0, z + 1.0))
    }

    /// Checks the tree's structure and returns, per leaf, its sorted ids (depth-first order) and
    /// the tree's depth.
    fn check(bvh: &Bvh2, boxes: &[Aabb], max_leaf: usize) -> (Vec<Vec<u32>>, usize) {
        let mut leaves = Vec::new();
        let mut seen = vec![0u32; boxes.len()];
        let (mut todo, mut depth) = (vec![(0usize, 1usize)], 0);
        let mut visited = 0;
        while let Some((i, d)) = todo.pop() {
            visited += 1;
            depth = depth.max(d);
            let n = &bvh.nodes[i];
            if n.prim_count != 0 {
                assert!(n.prim_count as usize <= max_leaf, "leaf of {} > {max_leaf}", n.prim_count);
                let f = n.first_index as usize;
                let mut ids: Vec<u32> = bvh.primitive_indices[f..f + n.prim_count as usize].to_vec();
                for &id in &ids {
                    seen[id as usize] += 1;
                    let b = boxes[id as usize];
                    assert!(
                        n.aabb.min.cmple(b.min).all() && n.aabb.max.cmpge(b.max).all(),
                        "leaf box bounds its boxes"
                    );
                }
                ids.sort_unstable();
                leaves.push(ids);
            } else {
                let c = n.first_index as usize;
                assert!(c > i, "children after their parent");
                for k in [c, c + 1] {
                    let b = bvh.nodes[k].aabb;
                    assert!(
                        n.aabb.min.cmple(b.min).all() && n.aabb.max.cmpge(b.max).all(),
                        "node box bounds its children"
                    );
                }
                todo.extend([(c + 1, d + 1), (c, d + 1)]);
            }
        }
        assert_eq!(visited, bvh.nodes.len(), "no unreachable nodes");
        assert!(seen.iter().all(|&s| s == 1), "every reference in exactly one leaf");
        (leaves, depth)
    }

    /// Two groups of four unit boxes far apart along x (y offsets 0, 0.1, 0.2, 0.3): the plane
    /// between the groups costs 2 × 3.6 (each side's box 1 × 1.3 × 1 has half area 1.3 + 1.3 + 1,
    /// one block); any other has a side spanning x = 0..11, half area ≥ 11·1.3 + 1.3 + 11 = 26.6.
    /// So the root separates them, and each group is one leaf of four.
    #[test]
    fn the_sah_plane_separates_two_distant_groups() {
        // Ids 0..3 get the boxes at x = 0, ids 4..7 those at x = 10.
        let boxes_by_id: Vec<Aabb> =
            (0..8).map(|k| unit_box(10.0 * (k / 4) as f32, 0.1 * (k % 4) as f32, 0.0)).collect();
        // Interleaved, so that the partition has to move them.
        let ids: Vec<u32> = vec![0, 4, 1, 5, 2, 6, 3, 7];
        let boxes: Vec<Aabb> = ids.iter().map(|&i| boxes_by_id[i as usize]).collect();
        let bvh = binned_sah(boxes, ids, 4, 4);
        let (leaves, depth) = check(&bvh, &boxes_by_id, 4);
        assert_eq!(depth, 2);
        let mut leaves = leaves;
        leaves.sort();
        let at_zero: Vec<u32> = vec![0, 1, 2, 3];
        let at_ten: Vec<u32> = vec![4, 5, 6, 7];
        assert_eq!(leaves, vec![at_zero, at_ten]);
    }

    /// A thousand identical boxes (no plane separates them): halved by count, so the tree is
    /// balanced — depth ⌈log₂(1000 / 4)⌉ + 1 = 9 with leaves of at most four.
    #[test]
    fn identical_boxes_make_a_balanced_tree() {
        let boxes = vec![unit_box(0.0, 0.0, 0.0); 1000];
        let bvh = binned_sah(boxes.clone(), (0..1000).collect(), 4, 4);
        let (leaves, depth) = check(&bvh, &boxes, 4);
        assert_eq!(depth, 9);
        assert_eq!(leaves.len(), 256, "1000 = 232 leaves of 4 and 24 of 3 at depth 9");
    }

    /// Boxes whose sizes grow geometrically (each SAH split peels off a few): the depth stays
    /// within MAX_SAH_DEPTH + log₂(n) + 1 however the SAH would go on.
    #[test]
    fn the_depth_is_bounded_on_hostile_sizes() {
        let n = 3000;
        let boxes: Vec<Aabb> = (0..n)
            .map(|k| {
                let s = 1.01f32.powi(k);
                Aabb::new(Vec3A::splat(s), Vec3A::splat(2.0 * s))
            })
            .collect();
        let bvh = binned_sah(boxes.clone(), (0..n as u32).collect(), 1, 1);
        let (_, depth) = check(&bvh, &boxes, 1);
        assert!(depth <= MAX_SAH_DEPTH as usize + 13, "depth {depth}");
    }

    /// Random boxes, large enough to cover the parallel paths (tasks and chunked binning): a
    /// valid tree with every reference once.
    #[test]
    fn random_boxes_make_a_valid_tree() {
        let mut rng = crate::rng::Rng::new(3);
        let n = 2 * PARALLEL_BINNING_CHUNK + 1234;
        let boxes: Vec<Aabb> = (0..n)
            .map(|_| {
                let c = Vec3A::new(rng.f32(), rng.f32(), rng.f32()) * 100.0;
                let h = Vec3A::new(rng.f32(), rng.f32(), rng.f32());
                Aabb::new(c - h, c + h)
            })
            .collect();
        for max_leaf in [1, 4] {
            let bvh = binned_sah(boxes.clone(), (0..n as u32).collect(), max_leaf, 4);
            let (_, depth) = check(&bvh, &boxes, max_leaf);
            assert!(depth < 40, "depth {depth}");
        }
    }
}
