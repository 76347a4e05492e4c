//! The BVH accelerator: trees built by obvhs, traversed by our own conservative loops with our
//! own intersectors.

use std::time::Duration;

use glam::Vec3A;
use obvhs::aabb::Aabb;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::bvh2::{leaf_collapser, Bvh2};
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::cwbvh::node::CwBvhNode;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::{Ray as ObvhsRay, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use super::cluster::LeafClusters;
use super::morton::MortonKeys;
use super::slots::PrimitiveSlots;
use super::traverse::{traverse_cwbvh, traverse_pairs, Link, PairNode, SlabRay, WideRay, STACK_SIZE};
use super::RayAccelerator;
use crate::geometry::Geometry;
use crate::intersect::TriangleIntersector;
use crate::ray::{Hit, Ray};

/// The node layout of a [`BvhAccelerator`].
///
/// The default is BVH2, the measured fastest on primary rays (BENCHMARKS.md, "Layout and preset";
/// `prtracer bench`, 1 thread, best of 3 interleaved runs, primary / shadow / incoherent Mrays/s):
/// knot1m BVH2 2.83 / 0.50 / 0.21 vs CWBVH 2.33 / 0.54 / 0.25; bunny 5.06 / 0.80 / 0.74 vs
/// 4.48 / 0.95 / 0.83. CWBVH is 10–20 % faster on shadow and incoherent rays, BVH2 15–20 % faster on
/// camera rays (the rays a render shoots most) and builds faster on the small models.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BvhLayout {
    /// obvhs's binary BVH (48-byte nodes, SAH leaf collapse, up to 8 primitives per leaf).
    #[default]
    Bvh2,
    /// obvhs's compressed 8-wide BVH (Ylitie, Karras, Laine 2017; 80-byte nodes with 8-bit child
    /// boxes, up to 3 primitives per leaf).
    Cwbvh,
}

impl BvhLayout {
    /// Every layout.
    pub const ALL: [BvhLayout; 2] = [BvhLayout::Bvh2, BvhLayout::Cwbvh];

    /// The `--bvh-layout` name.
    pub fn name(self) -> &'static str {
        match self {
            BvhLayout::Bvh2 => "bvh2",
            BvhLayout::Cwbvh => "cwbvh",
        }
    }
}

impl std::str::FromStr for BvhLayout {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BvhLayout::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown BVH layout '{s}' (expected bvh2 or cwbvh)"))
    }
}

/// obvhs's build presets (`BvhBuildParams::*_build`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BvhQuality {
    /// PLOC with search distance 1, no reinsertion; BVH2 leaves hold one primitive.
    Fastest,
    /// PLOC search 6, 2 % reinsertion.
    Fast,
    /// PLOC search 14, 5 % reinsertion (+10 % after the collapse): obvhs's "around Embree's build time".
    #[default]
    Medium,
    /// PLOC search 24, 20 % reinsertion, 128-bit Morton codes, spatial pre-splits of large triangles.
    Slow,
}

impl BvhQuality {
    /// Every preset, fastest build first.
    pub const ALL: [BvhQuality; 4] = [BvhQuality::Fastest, BvhQuality::Fast, BvhQuality::Medium, BvhQuality::Slow];

    /// The `--bvh-quality` name.
    pub fn name(self) -> &'static str {
        match self {
            BvhQuality::Fastest => "fastest",
            BvhQuality::Fast => "fast",
            BvhQuality::Medium => "medium",
            BvhQuality::Slow => "slow",
        }
    }

    /// obvhs's parameters.
    pub fn params(self) -> BvhBuildParams {
        match self {
            BvhQuality::Fastest => BvhBuildParams::fastest_build(),
            BvhQuality::Fast => BvhBuildParams::fast_build(),
            BvhQuality::Medium => BvhBuildParams::medium_build(),
            BvhQuality::Slow => BvhBuildParams::slow_build(),
        }
    }
}

impl std::str::FromStr for BvhQuality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BvhQuality::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown BVH quality '{s}' (expected fastest, fast, medium or slow)"))
    }
}

/// How to build a [`BvhAccelerator`]. Default: BVH2 with obvhs's medium preset — `fast` and `slow`
/// traced within ±10 % of it (noise level) while `slow` builds 2.2× longer, and `fastest` traces
/// 10–20 % slower (BENCHMARKS.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct BvhOptions {
    /// Node layout.
    pub layout: BvhLayout,
    /// Build preset.
    pub quality: BvhQuality,
    /// The wide BVH only: PLOC over Morton-order clusters of at most this many primitives
    /// (`accel/cluster.rs`), each split by the SAH below; 1 = over single primitives; 0 (the
    /// default) = [`crate::accel::wide::AUTO_LEAF_CLUSTER`] for scenes of at least
    /// [`crate::accel::wide::AUTO_LEAF_CLUSTER_MIN_PRIMS`] primitives, else none.
    pub leaf_cluster: u32,
}

impl std::fmt::Display for BvhOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.layout.name(), self.quality.name())
    }
}

/// Why a BVH could not be used.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BvhBuildError {
    /// The tree is deeper than the traversal's fixed stack (degenerate input, e.g. many primitives
    /// with one centroid).
    TooDeep {
        /// Depth of the built tree.
        depth: usize,
    },
}

impl std::fmt::Display for BvhBuildError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BvhBuildError::TooDeep { depth } => {
                write!(f, "BVH depth {depth} exceeds the traversal stack ({STACK_SIZE})")
            }
        }
    }
}

impl std::error::Error for BvhBuildError {}

enum Nodes {
    /// obvhs's tree (kept for `--accel bvh-obvhs`) and our cache-line pair layout of it.
    Bvh2(Bvh2, Vec<PairNode>, Link),
    Cwbvh(obvhs::cwbvh::CwBvh),
}

/// Build figures of a [`BvhAccelerator`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct BvhStats {
    /// Nodes of the tree.
    pub nodes: usize,
    /// Primitive slots (more than primitives when pre-splits put one triangle in several leaves).
    pub slots: usize,
    /// Depth of the tree (root = 1).
    pub depth: usize,
    /// Leaves of the tree (primitive slots / leaves = the mean leaf size).
    pub leaves: usize,
    /// SAH cost in Embree's convention, where computed (the wide BVH: [`super::wide::build::Collapsed::sah`]).
    pub sah: Option<f32>,
    /// obvhs's core build time (PLOC, reinsertion, collapse/conversion), without our data layout.
    pub core_build: Duration,
    /// Where the build's time went, stage by stage.
    pub stages: BuildStages,
}

/// Wall-clock time per build stage (zero for a stage a build does not have). `prtracer bench`
/// prints them, so that a build can be taken apart without temporary timers.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct BuildStages {
    /// The hittable triangles, their boxes, their Morton order and the duplicate removal
    /// (`distinct_hittable_triangles`).
    pub boxes: Duration,
    /// The leaf clusters: radix split of the Morton order, cluster boxes (`accel/cluster.rs`).
    pub clusters: Duration,
    /// obvhs's PLOC and reinsertion (over primitives, or over the clusters).
    pub ploc: Duration,
    /// The clusters' SAH subtrees built and put in the tree.
    pub expand: Duration,
    /// The collapse: obvhs's (BVH2: SAH leaf collapse, second reinsertion, reorder; CWBVH: its
    /// conversion) or ours (wide: the SAH-optimal plan, the emission of the nodes, their SAH
    /// statistic and their copy to huge pages).
    pub collapse: Duration,
    /// Our data layout: the leaf blocks (wide), or the primitive slots and node pairs.
    pub layout: Duration,
}

impl BuildStages {
    /// `(name, time)` of every stage, in build order.
    pub fn list(&self) -> [(&'static str, Duration); 6] {
        [
            ("boxes", self.boxes),
            ("clusters", self.clusters),
            ("ploc", self.ploc),
            ("expand", self.expand),
            ("collapse", self.collapse),
            ("layout", self.layout),
        ]
    }
}

/// A BVH over all primitives (triangles and spheres), built by obvhs.
///
/// Primitive data is reordered once into the tree's slot order (`slots[slot]`, with the
/// intersector's precomputed per-triangle data), so a leaf reads contiguous memory. Traversal is
/// ours ([`super::traverse`]): conservative boxes, inclusive culling, and the one ordering rule
/// [`Hit::is_closer_than`] — so it returns bitwise the hits of [`super::ListAccelerator`] with the
/// same intersector, for every ray.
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

fn aabb_of_triangle(v: &[glam::Vec3A; 3]) -> Aabb {
    Aabb::new(v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]))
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

/// Gives the boxes of each group (bitwise-identical boxes, from [`duplicate_groups`]) distinct
/// stand-ins for the PLOC build; returns the true boxes when it changed any (the caller restores
/// them in the leaves and refits).
///
/// PLOC (Meister, Bittner 2018) merges clusters that are each other's nearest neighbour by the
/// surface area of their union. Among many identical boxes — distinct triangles with one
/// bounding box, which a hostile file can hold by the million — every cost ties, obvhs's search
/// then picks the farthest candidate, only one pair per pass is mutual, and the build becomes
/// quadratic while the tree degenerates into a chain deeper than any traversal stack (measured in
/// BENCHMARKS.md, "Degenerate inputs"). The stand-ins are copies of the box laid out on a small
/// grid next to it, so PLOC sees distinct boxes with clearly different union areas and builds a
/// balanced subtree. The tree is correct whatever boxes shaped it, because every node box is
/// refitted from the true ones; only its quality near such a group can suffer, and there is
/// nothing to gain among identical boxes anyway.
pub(crate) fn separate_identical_boxes(aabbs: &mut [Aabb], groups: &[Vec<u32>]) -> Option<Vec<Aabb>> {
    if groups.is_empty() {
        return None;
    }
    let true_boxes = aabbs.to_vec();
    for members in groups {
        let b = true_boxes[members[0] as usize];
        // A cube of n³ ≥ G cells, each the box's size (a flat axis takes the largest extent):
        // neighbours' union areas then differ by whole boxes, not by rounding.
        let n = (members.len() as f64).cbrt().ceil() as usize;
        let d = b.diagonal();
        let cell = d.max(Vec3A::splat(d.max_element()));
        for (k, &i) in members.iter().enumerate() {
            let at = Vec3A::new((k % n) as f32, ((k / n) % n) as f32, (k / (n * n)) as f32);
            aabbs[i as usize] = Aabb::new(b.min + at * cell, b.min + at * cell + d);
        }
    }
    Some(true_boxes)
}

/// The groups of two or more indices in `0..n` whose keys are bitwise equal, each group in
/// increasing index order, the groups ordered by their smallest member.
///
/// Why not a `HashMap`: on a 1 M-triangle mesh the two hash-map passes this replaces (SipHash,
/// one `Vec` per entry) took ~1.5 s of a ~2 s build (perf, BENCHMARKS.md "Build"). Here: a
/// 64-bit hash of every key whose low bits are replaced by the index, a parallel sort of these,
/// then only runs of equal hash bits (rare; all of them in a hostile file of copies) are sorted
/// by their full key, so hash collisions cost time, never correctness. The result is a total
/// order of `(key, index)`: the same groups whatever the thread count. (The build's triangles
/// are grouped from their Morton order instead, [`MortonKeys::equal_box_groups`]; this serves
/// the cluster boxes and the spheres.)
pub(crate) fn duplicate_groups<const K: usize>(n: usize, key: impl Fn(usize) -> [u32; K] + Sync) -> Vec<Vec<u32>> {
    use rayon::prelude::*;
    let hash = |k: &[u32; K]| {
        // FNV-1a over the words, then the splitmix64 finaliser to spread the bits.
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        for &w in k {
            h = (h ^ w as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^ (h >> 31)
    };
    // The index in the low bits of each sort key: one u64 compare per step, which sorts 1 M keys
    // in ~16 ms at 2 threads against ~28 for (hash, index) pairs; the fewer hash bits only make
    // more runs to check by full key.
    let index_bits = super::morton::index_bits(n);
    let index_mask = (1u64 << index_bits) - 1;
    let mut keys: Vec<u64> = (0..n).into_par_iter().map(|i| hash(&key(i)) & !index_mask | i as u64).collect();
    keys.par_sort_unstable();
    groups_in_runs(&keys, index_bits, key)
}

/// The groups of [`duplicate_groups`] from sorted `keys` whose low `index_bits` hold an index
/// and whose high bits are equal for equal elements (a hash, a Morton code): each run of equal
/// high bits is sorted by the full `key` and split into its groups of equal keys.
pub(crate) fn groups_in_runs<const K: usize>(
    keys: &[u64],
    index_bits: u32,
    key: impl Fn(usize) -> [u32; K],
) -> Vec<Vec<u32>> {
    let index_mask = (1u64 << index_bits) - 1;
    let mut groups = Vec::new();
    for run in keys.chunk_by(|a, b| a >> index_bits == b >> index_bits).filter(|r| r.len() > 1) {
        let mut run: Vec<([u32; K], u32)> = run
            .iter()
            .map(|&k| {
                let i = (k & index_mask) as u32;
                (key(i as usize), i)
            })
            .collect();
        run.sort_unstable();
        for same in run.chunk_by(|a, b| a.0 == b.0).filter(|g| g.len() > 1) {
            groups.push(same.iter().map(|&(_, i)| i).collect::<Vec<u32>>());
        }
    }
    groups.sort_unstable_by_key(|g| g[0]);
    groups
}

/// Largest group of identical boxes left to PLOC as they are (see [`separate_identical_boxes`]).
pub(crate) const MAX_GROUP_WITHOUT_STAND_INS: usize = 4;

/// Largest group of identical boxes the reinsertion optimizer still runs on (see
/// [`separate_identical_boxes`]).
pub(crate) const MAX_GROUP_FOR_REINSERTION: usize = 64;

/// The hittable triangles an obvhs build is given, in order.
///
/// Exact duplicates (bitwise-equal vertices in the same order) are left out but the first:
/// they give bitwise-equal hits, and `Hit::is_closer_than` then prefers the smallest
/// primitive index, so only the first can ever be reported — by any accelerator. Without
/// this, a hostile file repeating one triangle a million times gives PLOC a million equal
/// boxes: every merge cost ties, one pair merges per pass, the build is quadratic and the
/// tree a chain too deep to traverse (measured in BENCHMARKS.md, "Degenerate inputs").
/// Shared by every obvhs-built accelerator (BVH2/CWBVH here, the wide BVH).
pub(crate) fn distinct_hittable_triangles(geometry: &Geometry) -> DistinctTriangles {
    use rayon::prelude::*;
    let hittable = geometry.hittable_triangles_par();
    let mut aabbs: Vec<Aabb> =
        hittable.par_iter().map(|&i| aabb_of_triangle(&geometry.triangles[i as usize])).collect();
    // Equal triangles have equal boxes: one grouping by box finds both the duplicates (within a
    // box group) and the identical boxes PLOC needs separated (see `separate_identical_boxes`).
    // Found from the Morton order the leaf clusters are cut from (room for the spheres' indices).
    let mut morton = MortonKeys::new(&aabbs, aabbs.len() + geometry.spheres.len());
    let box_groups = morton.equal_box_groups(&aabbs);
    let tri_key = |k: u32| -> [u32; 9] {
        let t = &geometry.triangles[hittable[k as usize] as usize];
        std::array::from_fn(|j| t[j / 3][j % 3].to_bits())
    };
    let mut keep = vec![true; hittable.len()];
    let mut any_removed = false;
    for g in &box_groups {
        let mut by_tri: Vec<([u32; 9], u32)> = g.iter().map(|&k| (tri_key(k), k)).collect();
        by_tri.sort_unstable();
        for same in by_tri.chunk_by(|a, b| a.0 == b.0) {
            for &(_, k) in &same[1..] {
                keep[k as usize] = false;
                any_removed = true;
            }
        }
    }
    if !any_removed {
        return DistinctTriangles { tri_ids: hittable, aabbs, box_groups, morton };
    }
    // Renumber: position among the kept triangles.
    let mut new_index = vec![u32::MAX; hittable.len()];
    let mut n = 0;
    for (k, &kept) in keep.iter().enumerate() {
        if kept {
            new_index[k] = n;
            n += 1;
        }
    }
    let box_groups = box_groups
        .iter()
        .map(|g| g.iter().filter(|&&k| keep[k as usize]).map(|&k| new_index[k as usize]).collect::<Vec<u32>>())
        .filter(|g| g.len() > 1)
        .collect();
    morton.retain_renumbered(&new_index);
    let tri_ids = hittable.iter().zip(&keep).filter_map(|(&i, &k)| k.then_some(i)).collect();
    let mut k = 0;
    aabbs.retain(|_| {
        k += 1;
        keep[k - 1]
    });
    DistinctTriangles { tri_ids, aabbs, box_groups, morton }
}

/// The bit pattern of a box, for [`duplicate_groups`].
pub(crate) fn box_key(b: &Aabb) -> [u32; 6] {
    [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(f32::to_bits)
}

/// The result of [`distinct_hittable_triangles`].
pub(crate) struct DistinctTriangles {
    /// Scene indices of the distinct hittable triangles, in order.
    pub(crate) tri_ids: Vec<u32>,
    /// Their boxes.
    pub(crate) aabbs: Vec<Aabb>,
    /// Groups (positions in `tri_ids`) of bitwise-equal boxes.
    pub(crate) box_groups: Vec<Vec<u32>>,
    /// The Morton order of the boxes (indices = positions in `tri_ids`; room for the spheres').
    pub(crate) morton: MortonKeys,
}

/// obvhs's BVH2 over a geometry's hittable primitives, as every obvhs-built accelerator starts
/// from (the BVH2/CWBVH layouts here and the wide BVH).
pub struct Bvh2Build {
    /// The tree (`nodes[0]` the root; empty when nothing is hittable).
    pub bvh2: Bvh2,
    /// Per build primitive `k < n_tri`: its scene triangle (distinct hittable triangles).
    pub tri_ids: Vec<u32>,
    /// Scene primitive indices of the valid spheres, build primitives `n_tri..`.
    pub sphere_ids: Vec<u32>,
    /// Largest coordinate magnitude of all primitive boxes.
    pub magnitude: f32,
    /// obvhs's core build time.
    pub core_build: Duration,
    /// The leaf-cluster size PLOC ran over (1: single primitives).
    pub leaf_cluster: usize,
    /// The stages so far (boxes, clusters, PLOC, expansion; BVH2: obvhs's collapse).
    pub stages: BuildStages,
}

/// Builds obvhs's BVH2 with `quality`'s preset: PLOC over the primitive boxes (triangles, then
/// spheres, then pre-split pieces — obvhs's PLOC stores `indices[i]` in leaf i and later stages read
/// `primitive_indices[leaf.first_index]`, which is only consistent when every original primitive k
/// sits at position k), then reinsertion; with `collapse` also the SAH leaf collapse, a second
/// reinsertion and depth-first reordering (the BVH2 and wide layouts; CWBVH converts the
/// uncollapsed tree). The degenerate-input guards (`distinct_hittable_triangles`,
/// `separate_identical_boxes`) live here, once, for every structure built on it.
///
/// `leaf_cluster` 0 picks [`crate::accel::wide::AUTO_LEAF_CLUSTER`] when there are at least
/// [`crate::accel::wide::AUTO_LEAF_CLUSTER_MIN_PRIMS`] hittable primitives, else 1.
/// `leaf_cluster > 1` (only without pre-splits and collapse, i.e. for the wide BVH): PLOC and the
/// reinsertion run over [`LeafClusters`] of at most that many primitives instead of single
/// primitives, and each cluster's leaf is then replaced by an SAH-split subtree with leaves of
/// ≤ 4 primitives ([`LeafClusters::expand_leaves`]; obvhs's cached parent links are stale after
/// that, which the wide collapse does not read).
pub(crate) fn build_obvhs_tree(
    geometry: &Geometry,
    quality: BvhQuality,
    collapse: bool,
    leaf_cluster: usize,
) -> Bvh2Build {
    let mut stages = BuildStages::default();
    let clock = std::time::Instant::now();
    let DistinctTriangles { tri_ids, mut aabbs, box_groups, mut morton } = distinct_hittable_triangles(geometry);
    stages.boxes = clock.elapsed();
    let sphere_ids: Vec<u32> = (0..geometry.spheres.len())
        .filter(|&j| geometry.spheres[j].is_valid())
        .map(|j| geometry.sphere_prim(j))
        .collect();
    let n_tri = tri_ids.len();
    let first_sphere = geometry.triangles.len() as u32;
    let mut indices: Vec<u32> = (0..n_tri as u32).collect();
    let params = quality.params();
    let start = std::time::Instant::now();
    if params.pre_split && n_tri > 0 {
        // obvhs's spatial pre-splits (`build_*_from_tris` does the same): large triangles get
        // several clipped boxes, all mapping back to the one triangle.
        let tris: Vec<Triangle> = tri_ids
            .iter()
            .map(|&i| {
                let [v0, v1, v2] = geometry.triangles[i as usize];
                Triangle { v0, v1, v2 }
            })
            .collect();
        let (mut largest, mut sum) = (0f32, 0f32);
        for b in &aabbs {
            largest = largest.max(b.half_area());
            sum += b.half_area();
        }
        obvhs::splits::split_aabbs_preset(&mut aabbs, &mut indices, &tris, sum / n_tri as f32, largest);
    }
    // The spheres go between the triangles and the split pieces (see above).
    let pieces_aabbs = aabbs.split_off(n_tri);
    let pieces_indices = indices.split_off(n_tri);
    for (j, &p) in sphere_ids.iter().enumerate() {
        let b = geometry.spheres[(p - first_sphere) as usize].bounds();
        aabbs.push(Aabb::new(b.min, b.max));
        indices.push((n_tri + j) as u32);
    }
    aabbs.extend(pieces_aabbs);
    indices.extend(pieces_indices);
    let magnitude = aabbs.iter().fold(0f32, |m, b| m.max(b.min.abs().max(b.max.abs()).max_element()));
    if aabbs.is_empty() {
        return Bvh2Build {
            bvh2: Bvh2::default(),
            tri_ids,
            sphere_ids,
            magnitude,
            core_build: start.elapsed(),
            leaf_cluster: 1,
            stages,
        };
    }
    let leaf_cluster = match leaf_cluster {
        0 if aabbs.len() >= crate::accel::wide::AUTO_LEAF_CLUSTER_MIN_PRIMS => {
            crate::accel::wide::AUTO_LEAF_CLUSTER as usize
        }
        0 => 1,
        c => c,
    };
    if leaf_cluster > 1 && !params.pre_split && !collapse && aabbs.len() > leaf_cluster {
        let clock = std::time::Instant::now();
        morton.insert(&aabbs[n_tri..], n_tri as u32);
        let clusters = LeafClusters::new(&aabbs, morton, leaf_cluster);
        let m = clusters.boxes.len();
        let groups = duplicate_groups(m, |c| box_key(&clusters.boxes[c]));
        stages.clusters = clock.elapsed();
        let clock = std::time::Instant::now();
        let (mut bvh2, _) = ploc_reinserted(clusters.boxes.clone(), (0..m as u32).collect(), Some(groups), &params);
        stages.ploc = clock.elapsed();
        let clock = std::time::Instant::now();
        clusters.expand_leaves(&mut bvh2, crate::intersect::BLOCK_LANES as u32);
        stages.expand = clock.elapsed();
        let core_build = start.elapsed();
        return Bvh2Build { bvh2, tri_ids, sphere_ids, magnitude, core_build, leaf_cluster, stages };
    }
    // Without pre-splits, leaf i holds primitive i, so builder boxes can be swapped for
    // stand-ins and the true ones put back before anything reads them.
    let groups = (!params.pre_split).then(|| {
        // Triangle groups from above; sphere groups (few spheres: only the built-in scenes have any)
        // among themselves, at their positions after the triangles.
        let n_s = sphere_ids.len();
        let sphere_groups = duplicate_groups(n_s, |j| box_key(&aabbs[n_tri + j]));
        let mut groups = box_groups;
        groups.extend(sphere_groups.into_iter().map(|g| g.into_iter().map(|j| j + n_tri as u32).collect()));
        groups
    });
    let clock = std::time::Instant::now();
    let (mut bvh2, reinsertion_ratio) = ploc_reinserted(aabbs, indices, groups, &params);
    stages.ploc = clock.elapsed();
    bvh2.uses_spatial_splits = params.pre_split;
    let clock = std::time::Instant::now();
    if collapse {
        leaf_collapser::collapse(&mut bvh2, params.max_prims_per_leaf.clamp(1, 255), params.collapse_traversal_cost);
        ReinsertionOptimizer::default().run(
            &mut bvh2,
            params.reinsertion_batch_ratio
                * params.post_collapse_reinsertion_batch_ratio_multiplier
                * reinsertion_ratio,
            None,
        );
        if std::env::var_os("PRT_NO_REORDER").is_none() {
            bvh2.reorder_in_stack_traversal_order();
        }
    }
    if collapse {
        stages.collapse = clock.elapsed();
    }
    Bvh2Build { bvh2, tri_ids, sphere_ids, magnitude, core_build: start.elapsed(), leaf_cluster: 1, stages }
}

/// obvhs's PLOC over `aabbs` (leaf `i` holding `indices[i]`), then its reinsertion. `groups`:
/// the groups of bitwise-identical boxes, given stand-ins for PLOC
/// ([`separate_identical_boxes`]; `None` with pre-splits, whose pieces are not at their
/// primitives' positions). Returns the tree and the factor (0 or 1) the reinsertion's batch ratio
/// was scaled by.
fn ploc_reinserted(
    mut aabbs: Vec<Aabb>,
    indices: Vec<u32>,
    groups: Option<Vec<Vec<u32>>>,
    params: &BvhBuildParams,
) -> (Bvh2, f32) {
    let (true_boxes, largest_group) = match groups {
        None => (None, 1),
        Some(mut groups) => {
            // Small groups need no stand-ins: two or a few equal boxes are each other's nearest
            // neighbours and merge at once. Leaving them (e.g. the ~1000 pairs of quad halves in the
            // 1 M-triangle knot) also spares the refit of the whole tree (~20 ms there).
            let largest = groups.iter().map(Vec::len).max().unwrap_or(1);
            groups.retain(|g| g.len() > MAX_GROUP_WITHOUT_STAND_INS);
            (separate_identical_boxes(&mut aabbs, &groups), largest)
        }
    };
    let mut bvh2: Bvh2 = PlocBuilder::with_capacity(aabbs.len()).build(
        params.ploc_search_distance,
        &aabbs,
        indices,
        params.sort_precision,
        params.search_depth_threshold,
    );
    if let Some(true_boxes) = true_boxes {
        for node in bvh2.nodes.iter_mut().filter(|n| n.is_leaf()) {
            node.set_aabb(true_boxes[node.first_index as usize]);
        }
        bvh2.refit_all();
    }
    // Reinsertion (Meister et al. 2021) cannot prune its search among overlapping equal
    // boxes: over a large group it is quadratic and can improve nothing (every position
    // costs the same), so it is skipped then. Groups of two (the halves of an
    // axis-aligned quad) are common and keep it.
    let reinsertion_ratio = if largest_group > MAX_GROUP_FOR_REINSERTION { 0.0 } else { 1.0 };
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio * reinsertion_ratio, None);
    (bvh2, reinsertion_ratio)
}

impl<I: TriangleIntersector> BvhAccelerator<I> {
    /// Builds the tree over `geometry`'s hittable primitives (defective triangles and invalid
    /// spheres are left out and keep their indices, as in the list). Uses rayon's current pool.
    pub fn build(geometry: &Geometry, options: BvhOptions) -> Result<Self, BvhBuildError> {
        let tree = build_obvhs_tree(geometry, options.quality, options.layout == BvhLayout::Bvh2, 1);
        let Bvh2Build { bvh2, tri_ids, sphere_ids, magnitude, mut core_build, mut stages, .. } = tree;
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
                    let params = options.quality.params();
                    let cw = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
                    stages.collapse = start.elapsed();
                    core_build += stages.collapse;
                    let depth = cwbvh_depth(&cw.nodes);
                    let slots = cw.primitive_indices.clone();
                    (Nodes::Cwbvh(cw), slots, depth)
                }
            }
        };
        if depth > STACK_SIZE {
            return Err(BvhBuildError::TooDeep { depth });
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
        Ok(BvhAccelerator { nodes, prims, magnitude, options, stats })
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
    fn test_slot(&self, slot: u32, ray: &Ray, rd: &I::RayData, t_max: f32) -> Option<Hit> {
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
        // Non-finite rays: every intersector (and the sphere test) misses them, so the list does too.
        if !(ray.origin.is_finite() && ray.dir.is_finite()) || ray.t_min.is_nan() || ray.t_max.is_nan() {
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
            Nodes::Cwbvh(b) => traverse_cwbvh(&b.nodes, &WideRay::new(&slab), ray.t_max, |slot, t_best| {
                self.offer(slot, ray, &rd, &mut best, t_best);
                false
            }),
        }
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !(ray.origin.is_finite() && ray.dir.is_finite()) || ray.t_min.is_nan() || ray.t_max.is_nan() {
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
            Nodes::Cwbvh(b) => traverse_cwbvh(&b.nodes, &WideRay::new(&slab), ray.t_max, |slot, _| {
                hit = self.test_slot(slot, ray, &rd, ray.t_max).is_some();
                hit
            }),
        }
        hit
    }
}

/// A [`BvhAccelerator`] queried through obvhs's own traversal (`ray_traverse`, `ray_traverse_miss`)
/// with our intersector in the callback — `--accel bvh-obvhs`, for comparison only.
///
/// It does **not** keep the identical-hits contract for every ray: obvhs's slab test clamps 1/0
/// (`safe_inverse`), so axis-parallel rays can be culled at shared axis-aligned faces; its CWBVH
/// node test picks planes by `d < 0` (−0.0 rays are lost, mended here by adding +0.0) and ignores
/// boxes entered before t = 1e-4; it accepts candidates only when `t < tmax` (the equal-t tie rule
/// is applied by our callback among the candidates it offers). Rendering uses [`BvhAccelerator`].
pub struct ObvhsTraversal<I: TriangleIntersector>(pub BvhAccelerator<I>);

impl<I: TriangleIntersector> ObvhsTraversal<I> {
    fn obvhs_ray(ray: &Ray) -> ObvhsRay {
        // "+ 0.0" turns −0.0 into +0.0 (the notes' gotcha G1); tmin is applied by our intersector.
        ObvhsRay::new(ray.origin, ray.dir + Vec3A::ZERO, ray.t_min, ray.t_max)
    }
}

impl<I: TriangleIntersector> RayAccelerator for ObvhsTraversal<I> {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if !(ray.origin.is_finite() && ray.dir.is_finite()) || ray.t_min.is_nan() || ray.t_max.is_nan() {
            return None;
        }
        let a = &self.0;
        let rd = I::prepare_ray(ray);
        let mut best: Option<Hit> = None;
        let mut callback = |r: &ObvhsRay, slot: usize| match a.test_slot(slot as u32, ray, &rd, r.tmax) {
            Some(h) => {
                if best.is_none_or(|b| h.is_closer_than(&b)) {
                    best = Some(h);
                }
                h.t
            }
            None => f32::INFINITY,
        };
        let mut hit = RayHit::none();
        match &a.nodes {
            Nodes::Bvh2(b, _, _) if !b.nodes.is_empty() => {
                b.ray_traverse(Self::obvhs_ray(ray), &mut hit, &mut callback);
            }
            Nodes::Cwbvh(b) if !b.nodes.is_empty() => {
                b.ray_traverse(Self::obvhs_ray(ray), &mut hit, &mut callback);
            }
            _ => {}
        }
        best
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !(ray.origin.is_finite() && ray.dir.is_finite()) || ray.t_min.is_nan() || ray.t_max.is_nan() {
            return false;
        }
        let a = &self.0;
        let rd = I::prepare_ray(ray);
        // ray_traverse_miss stops at the first candidate with t < tmax: our callback applies the
        // inclusive range itself and answers −inf on a hit, so a hit at exactly t_max stops it too.
        let callback = |_: &ObvhsRay, slot: usize| match a.test_slot(slot as u32, ray, &rd, ray.t_max) {
            Some(_) => f32::NEG_INFINITY,
            None => f32::INFINITY,
        };
        match &a.nodes {
            Nodes::Bvh2(b, _, _) if !b.nodes.is_empty() => !b.ray_traverse_miss(Self::obvhs_ray(ray), callback),
            Nodes::Cwbvh(b) if !b.nodes.is_empty() => !b.ray_traverse_miss(Self::obvhs_ray(ray), callback),
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::duplicate_groups;

    #[test]
    fn duplicate_groups_equal_a_brute_force_grouping() {
        // Keys drawn from a small alphabet so that most have several copies; one key repeated
        // 1000 times (the hostile-file case).
        let mut state = 7u64;
        let mut next = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let mut keys: Vec<[u32; 3]> = (0..5000).map(|_| [next() % 4, next() % 50, 7]).collect();
        keys.extend(std::iter::repeat_n([9, 9, 9], 1000));
        keys.push([1, 2, 3]);
        let got = duplicate_groups(keys.len(), |i| keys[i]);
        let mut want: Vec<Vec<u32>> = Vec::new();
        let mut seen = vec![false; keys.len()];
        for i in 0..keys.len() {
            if !seen[i] {
                let g: Vec<u32> = (i..keys.len()).filter(|&j| keys[j] == keys[i]).map(|j| j as u32).collect();
                g.iter().for_each(|&j| seen[j as usize] = true);
                if g.len() > 1 {
                    want.push(g);
                }
            }
        }
        assert_eq!(got, want);
        assert!(want.iter().any(|g| g.len() == 1000));
        assert!(duplicate_groups(3, |i| [i as u32]).is_empty());
    }
}
