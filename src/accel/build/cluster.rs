//! Leaf clusters: PLOC over small groups of primitives close on a Morton curve, instead of over
//! single primitives — the wide BVH's faster build (`LeafCluster` in `accel/config.rs`: by
//! default for scenes of a million primitives or more).
//!
//! PLOC's cost (and its reinsertion's) grows with the number of boxes it starts from, and its
//! first passes over single triangles mostly merge neighbours along the Morton curve it sorts
//! them by. Here the primitives, in the Morton order of their box centres (the build's one sort,
//! `morton.rs`), are grouped into the nodes of the codes' radix tree of at most `N` primitives
//! (Karras 2012), so no cluster straddles a cell of the curve; PLOC and the reinsertion then run
//! over the cluster boxes (the "leaf-first" clustering of Morton builders: Lauterbach et al.
//! 2009, "Fast BVH construction on GPUs"; Garanzha, Pantaleoni, McAllister 2011). Below each
//! cluster a small top-down SAH sweep splits it down to subtrees of ≤ 4 primitives, so that the
//! wide collapse still chooses every leaf by the SAH (it never splits a subtree of ≤ 4 anyway).
//!
//! The tree is exact whatever the clusters (every node box bounds its primitives), so hits are
//! unchanged (tests/identical_hits.rs); what changes is the tree's quality, which the SAH the wide
//! build reports measures, and the ray rates (BENCHMARKS.md, "Tuned constants").

use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;

use super::morton::MortonKeys;

/// Primitives in Morton order, grouped into clusters of at most `size` consecutive ones.
pub(crate) struct LeafClusters {
    /// Build-primitive indices in Morton order of their box centres (ties by index).
    pub(crate) order: Vec<u32>,
    /// Per cluster, its `(first, count)` in `order`.
    pub(crate) spans: Vec<(u32, u32)>,
    /// Per cluster, the union of its primitives' boxes.
    pub(crate) boxes: Vec<Aabb>,
}

/// Largest cluster size.
pub(crate) const MAX_CLUSTER: usize = crate::accel::config::MAX_LEAF_CLUSTER as usize;

impl LeafClusters {
    /// Clusters of at most `size` (≥ 1) primitives over the boxes `box_of(0..)`, given their
    /// Morton order `morton` (one key per box). The boxes are asked for in Morton order (here
    /// and again in [`Self::expand_leaves`]), so the caller can free its own array of them and
    /// compute them on demand: no array of a box per primitive is alive while the tree is built
    /// (such an array is the largest of the build's temporaries).
    ///
    /// A cluster is a node of the Morton codes' radix tree (Karras 2012, "Maximizing parallelism
    /// in the construction of BVHs, octrees, and k-d trees"): the sorted range is split at its
    /// highest differing bit until a range holds at most `size` primitives, so a cluster never
    /// straddles the boundary of a Morton cell. (Cutting the order into fixed runs of `size`
    /// instead straddles one in most runs, and the tree's SAH suffers.)
    pub(crate) fn new(box_of: impl Fn(u32) -> Aabb + Sync, morton: MortonKeys, size: usize) -> Self {
        use rayon::prelude::*;
        assert!((1..=MAX_CLUSTER).contains(&size));
        let spans = split(&morton.keys, morton.index_bits, 0, size);
        let order: Vec<u32> = morton.keys.par_iter().map(|&k| morton.index(k)).collect();
        // The keys are done with: freed before the boxes are gathered (the build's peak memory).
        drop(morton);
        let boxes = spans
            .par_iter()
            .map(|&(first, count)| {
                order[first as usize..(first + count) as usize]
                    .iter()
                    .fold(Aabb::empty(), |acc, &i| acc.union(&box_of(i)))
            })
            .collect();
        LeafClusters { order, spans, boxes }
    }

    /// Turns every leaf of `bvh2` — a BVH2 built over [`Self::boxes`], leaf `i` holding cluster
    /// `primitive_indices[i]` — into a subtree over its cluster, split by the SAH down to leaves of
    /// at most `leaf_size` primitives (so that the wide collapse can still choose every larger
    /// leaf by the SAH, also inside a cluster; it never splits a subtree of `leaf_size` or fewer
    /// anyway), and makes the clusters' primitives, in leaf order, the tree's primitive order.
    ///
    /// In parallel over runs of [`EXPAND_CHUNK`] consecutive clusters, each into its own nodes
    /// and its own range of the order; the runs' nodes are then copied, renumbered, into one new
    /// node array in parallel. Cluster subtrees come after the PLOC tree's nodes, in cluster
    /// order.
    ///
    /// `box_of` gives a primitive's box, as for [`Self::new`]; each run gathers its primitives'
    /// boxes once, in Morton order (contiguous per cluster: reading them by primitive index
    /// missed the cache on every first touch).
    pub(crate) fn expand_leaves(
        self,
        bvh2: &mut obvhs::bvh2::Bvh2,
        leaf_size: u32,
        box_of: impl Fn(u32) -> Aabb + Sync,
    ) {
        use rayon::prelude::*;
        let LeafClusters { mut order, spans, .. } = self;
        // The PLOC tree's leaf of each cluster.
        let mut leaf_of = vec![0u32; spans.len()];
        for (k, n) in bvh2.nodes.iter().enumerate().filter(|(_, n)| n.is_leaf()) {
            leaf_of[bvh2.primitive_indices[n.first_index as usize] as usize] = k as u32;
        }
        // Each run of clusters owns the contiguous range of `order` its spans cover.
        let mut ranges: Vec<&mut [u32]> = Vec::with_capacity(spans.len().div_ceil(EXPAND_CHUNK));
        let mut rest: &mut [u32] = &mut order;
        for run in spans.chunks(EXPAND_CHUNK) {
            let len = run.iter().map(|s| s.1 as usize).sum();
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(len);
            ranges.push(head);
            rest = tail;
        }
        let leaf_size = leaf_size.max(1);
        // Per run: its nodes below the cluster roots (local indices) and each cluster's root.
        let runs: Vec<(Vec<Bvh2Node>, Vec<Bvh2Node>)> = spans
            .par_chunks(EXPAND_CHUNK)
            .zip(ranges.into_par_iter())
            .map(|(run, range)| {
                let total: u32 = run.iter().map(|s| s.1).sum();
                let mut nodes = Vec::with_capacity(2 * total as usize);
                let mut roots = Vec::with_capacity(run.len());
                let range_first = run[0].0;
                // The run's boxes in Morton order (before the loop reorders `range`).
                let sorted: Vec<Aabb> = range.iter().map(|&i| box_of(i)).collect();
                for &(first, count) in run {
                    // Positions in the run's Morton order.
                    let start = first - range_first;
                    let mut positions = [0u32; MAX_CLUSTER];
                    let positions = &mut positions[..count as usize];
                    positions.iter_mut().zip(start..).for_each(|(p, i)| *p = i);
                    roots.push(emit_sah(positions, first, &mut nodes, &sorted, leaf_size));
                    // The cluster's primitives in leaf order.
                    let local = &mut range[start as usize..(start + count) as usize];
                    let morton: [u32; MAX_CLUSTER] = std::array::from_fn(|i| local.get(i).copied().unwrap_or(0));
                    for (slot, &p) in local.iter_mut().zip(positions.iter()) {
                        *slot = morton[(p - start) as usize];
                    }
                }
                (nodes, roots)
            })
            .collect();
        // Run r's local node j goes to base[r] + j.
        let mut base = Vec::with_capacity(runs.len() + 1);
        base.push(bvh2.nodes.len());
        for (nodes, _) in &runs {
            base.push(base.last().unwrap() + nodes.len());
        }
        let renumber = |mut n: Bvh2Node, r: usize| {
            if n.prim_count == 0 {
                n.first_index += base[r] as u32;
            }
            n
        };
        let old = std::mem::take(&mut bvh2.nodes);
        let total = *base.last().unwrap();
        let (run_nodes, run_roots): (Vec<Vec<Bvh2Node>>, Vec<Vec<Bvh2Node>>) = runs.into_iter().unzip();
        // Each run's nodes are copied into their range of the new array and freed at once, so
        // that the two copies of the nodes are never all alive together (the build's peak).
        let mut nodes: Vec<Bvh2Node> = Vec::with_capacity(total);
        {
            let (head, mut rest) = nodes.spare_capacity_mut()[..total].split_at_mut(old.len());
            head.par_iter_mut().zip(old.par_iter()).for_each(|(d, &n)| {
                d.write(n);
            });
            let mut ranges = Vec::with_capacity(run_nodes.len());
            for run in &run_nodes {
                let (range, tail) = std::mem::take(&mut rest).split_at_mut(run.len());
                ranges.push(range);
                rest = tail;
            }
            run_nodes.into_par_iter().zip(ranges).enumerate().for_each(|(r, (run, range))| {
                for (d, &n) in range.iter_mut().zip(&run) {
                    d.write(renumber(n, r));
                }
            });
        }
        // SAFETY: the ranges above cover `0..total` (the old nodes, then every run's, of the
        // lengths `base` sums), each element written once.
        unsafe { nodes.set_len(total) };
        drop(old);
        for (r, roots) in run_roots.iter().enumerate() {
            for (c, &root) in roots.iter().enumerate() {
                nodes[leaf_of[r * EXPAND_CHUNK + c] as usize] = renumber(root, r);
            }
        }
        bvh2.nodes = nodes;
        bvh2.primitive_indices = order;
    }
}

/// Clusters per parallel task of [`LeafClusters::expand_leaves`].
const EXPAND_CHUNK: usize = 256;

/// Returns the node of a subtree over `run` (positions in the Morton order, to be placed at
/// `base..` of the final primitive order; `sorted[pos]` is a position's box), split at the
/// cheapest SAH position along the centres' widest axis (a full sweep: a cluster is small), its
/// inner nodes pushed to `nodes` (children side by side); reorders `run` into leaf order.
fn emit_sah(run: &mut [u32], base: u32, nodes: &mut Vec<Bvh2Node>, sorted: &[Aabb], leaf_size: u32) -> Bvh2Node {
    let aabbs = sorted;
    let n = run.len();
    if n as u32 <= leaf_size {
        let b = run.iter().fold(Aabb::empty(), |acc, &i| acc.union(&aabbs[i as usize]));
        return Bvh2Node::new(b, n as u32, base);
    }
    let centre = |i: u32, a: usize| {
        let b = &aabbs[i as usize];
        b.min[a] + b.max[a]
    };
    // One axis, the centres' widest: one sort per level instead of three, for a tree of nearly
    // the same SAH.
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for &p in run.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(centre(p, a));
            hi[a] = hi[a].max(centre(p, a));
        }
    }
    let axis = (0..3).fold(0, |best, a| if hi[a] - lo[a] > hi[best] - lo[best] { a } else { best });
    run.sort_unstable_by(|&x, &y| centre(x, axis).total_cmp(&centre(y, axis)).then(x.cmp(&y)));
    let mut right_area = [0f32; MAX_CLUSTER];
    let mut acc = Aabb::empty();
    for i in (1..n).rev() {
        acc = acc.union(&aabbs[run[i] as usize]);
        right_area[i] = acc.half_area();
    }
    // Primitives counted in whole leaf blocks, as Embree's SAH builders count them (their
    // `logBlockSize`): a block costs the same for 1 to 4 triangles, so the splits fall on
    // multiples of 4 where the areas allow, and the leaves below fill their blocks.
    let blocks = |k: usize| k.div_ceil(crate::intersect::BLOCK_LANES) as f32;
    let (mut best, mut mid) = (f32::INFINITY, n / 2);
    let mut left = Aabb::empty();
    for i in 1..n {
        left = left.union(&aabbs[run[i - 1] as usize]);
        let cost = left.half_area() * blocks(i) + right_area[i] * blocks(n - i);
        if cost < best {
            (best, mid) = (cost, i);
        }
    }
    let left = nodes.len();
    nodes.extend([Bvh2Node::new(Aabb::empty(), 1, 0); 2]);
    let (l, r) = run.split_at_mut(mid);
    nodes[left] = emit_sah(l, base, nodes, sorted, leaf_size);
    nodes[left + 1] = emit_sah(r, base + mid as u32, nodes, sorted, leaf_size);
    Bvh2Node::new(nodes[left].aabb.union(&nodes[left + 1].aabb), 0, left as u32)
}

/// The clusters of `keys` (sorted Morton codes above `index_bits`, starting at position `first`
/// of the whole order) as `(first, count)` spans in order; the halves of large ranges in parallel.
fn split(keys: &[u64], index_bits: u32, first: u32, size: usize) -> Vec<(u32, u32)> {
    if keys.len() < 1 << 16 {
        let mut out = Vec::with_capacity(keys.len() / size + 1);
        split_serial(keys, index_bits, first, size, &mut out);
        return out;
    }
    let mid = split_point(keys, index_bits);
    let (mut left, right) = rayon::join(
        || split(&keys[..mid], index_bits, first, size),
        || split(&keys[mid..], index_bits, first + mid as u32, size),
    );
    left.extend(right);
    left
}

fn split_serial(keys: &[u64], index_bits: u32, first: u32, size: usize, out: &mut Vec<(u32, u32)>) {
    if keys.len() <= size {
        out.push((first, keys.len() as u32));
        return;
    }
    let mid = split_point(keys, index_bits);
    split_serial(&keys[..mid], index_bits, first, size, out);
    split_serial(&keys[mid..], index_bits, first + mid as u32, size, out);
}

/// Where a sorted range of more than one key splits: at the highest bit in which its codes
/// differ (sorted: compare the ends), or in half when all codes are equal.
fn split_point(keys: &[u64], index_bits: u32) -> usize {
    let diff = (keys[0] ^ keys[keys.len() - 1]) >> index_bits;
    if diff == 0 {
        return keys.len() / 2;
    }
    let bit = index_bits + 63 - diff.leading_zeros();
    keys.partition_point(|k| k >> bit & 1 == 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn clusters_partition_the_primitives_into_close_runs() {
        // A 16 × 16 × 1 grid of unit boxes given in a scrambled order.
        let mut boxes = Vec::new();
        for k in 0..256u32 {
            let j = (k * 97) % 256;
            let p = Vec3A::new((j % 16) as f32, (j / 16) as f32, 0.0);
            boxes.push(Aabb::new(p, p + Vec3A::new(1.0, 1.0, 0.0)));
        }
        let c = LeafClusters::new(|i| boxes[i as usize], MortonKeys::new(&boxes, boxes.len()), 4);
        let mut seen = c.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..256).collect::<Vec<u32>>(), "every primitive in exactly one cluster");
        assert_eq!(c.boxes.len(), 64);
        for (ci, b) in c.boxes.iter().enumerate() {
            let (first, count) = c.spans[ci];
            assert_eq!(count, 4);
            let run = &c.order[first as usize..(first + count) as usize];
            for &i in run {
                assert!(b.contains_point(boxes[i as usize].min) && b.contains_point(boxes[i as usize].max));
            }
            // Four consecutive cells of a Morton curve over a grid: a 2 × 2 square.
            assert_eq!(b.diagonal(), Vec3A::new(2.0, 2.0, 0.0), "cluster {ci} is not a 2 × 2 block");
        }
        // Ten boxes, clusters of at most 4: consecutive spans covering the order, none straddling
        // a cell of the curve.
        let c = LeafClusters::new(|i| boxes[i as usize], MortonKeys::new(&boxes[..10], 10), 4);
        let mut next = 0;
        for &(first, count) in &c.spans {
            assert!(first == next && (1..=4).contains(&count));
            next += count;
        }
        assert_eq!(next, 10);
    }

    #[test]
    fn cluster_splits_fill_leaf_blocks() {
        // Twelve unit boxes in a row: counted per primitive, the SAH splits 6 | 6 and then 3 | 3
        // (four leaves of 3: four blocks); counted per block of 4, 4 | 8 and 4 | 4 (three full
        // blocks, the cheaper tree in the cost the collapse minimises).
        let sorted: Vec<Aabb> =
            (0..12).map(|i| Aabb::new(Vec3A::new(i as f32, 0.0, 0.0), Vec3A::new(i as f32 + 1.0, 1.0, 1.0))).collect();
        let mut run: Vec<u32> = (0..12).collect();
        let mut nodes = Vec::new();
        let root = emit_sah(&mut run, 0, &mut nodes, &sorted, 4);
        let mut leaves = Vec::new();
        let mut todo = vec![root];
        while let Some(n) = todo.pop() {
            if n.prim_count > 0 {
                leaves.push(n.prim_count);
            } else {
                todo.extend([nodes[n.first_index as usize], nodes[n.first_index as usize + 1]]);
            }
        }
        leaves.sort_unstable();
        assert_eq!(leaves, [4, 4, 4]);
        let mut seen = run.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..12).collect::<Vec<u32>>(), "every primitive once");
    }

    #[test]
    fn parallel_split_equals_the_serial_one() {
        // 300 000 sorted keys (above the parallel threshold) with runs of equal codes.
        let index_bits = super::super::keys::index_bits(300_000);
        let mut rng = crate::rng::Rng::new(3);
        let mut keys: Vec<u64> = (0..300_000u64).map(|i| (rng.below(50_000) as u64) << index_bits | i).collect();
        keys.sort_unstable();
        for size in [1, 16, 64] {
            let mut serial = Vec::new();
            split_serial(&keys, index_bits, 0, size, &mut serial);
            let parallel = split(&keys, index_bits, 0, size);
            assert_eq!(parallel, serial, "size {size}");
            assert!(serial.iter().all(|s| (1..=size as u32).contains(&s.1)));
            assert_eq!(serial.iter().map(|s| s.1).sum::<u32>(), 300_000);
        }
    }
}
