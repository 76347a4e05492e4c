//! A wide BVH: obvhs's BVH2 collapsed into 4- or 8-wide nodes with SoA child boxes, traversed
//! with one SIMD slab test per node (`--accel bvh-wide`).
//!
//! Why: a BVH2 step tests two boxes and touches one or two cache lines for one level of the tree;
//! a wide node tests 4 or 8 boxes in the same few instructions and skips one or two levels
//! (Wald, Benthin, Boulos 2008, "Getting rid of packets"; Embree's BVH4/BVH8). The tree itself is
//! still obvhs's ([`build::build_bvh2`]); the collapse, the leaves, the layout and the traversal
//! are ours: an SAH-optimal collapse ([`build::collapse`]), leaves of one or two SoA blocks of 4
//! triangles tested together (`leaves.rs`), node and leaf arrays on huge pages
//! ([`super::huge_pages`]), closest-hit queries visiting hit children nearest first, any-hit
//! queries in lane order after the subtree of this thread's last occluder (a shadow cache), and packets
//! of camera rays (up to [`PACKET`] rays from one origin, [`RayAccelerator::closest_hits`])
//! walking the top of the tree together; a batch of rays that is not a packet (incoherent rays)
//! is walked [`INTERLEAVED`] rays at a time, one node of each in turn, so that one ray's memory
//! latency overlaps the others' work ([`traverse::Walk`]; knot, 2 threads: +34 %).
//!
//! `PRT_WIDE_ISA=scalar4|scalar8|sse4|avx8`, `PRT_NO_PACKETS=1`, `PRT_NO_SHADOW_CACHE=1` and
//! `PRT_NO_INTERLEAVE=1` (environment, for benchmarking) force an instruction set, turn the packet
//! path off, turn the shadow cache off and walk every ray of a batch alone.
//!
//! The identical-hits contract holds as for [`super::BvhAccelerator`]: the node test is the
//! BVH2 traversal's conservative slab test lane by lane ([`simd`]), culling is inclusive, a leaf's
//! SIMD test only rejects lanes the scalar intersector would reject and every candidate is
//! confirmed by that scalar test on the same triangle data, and the closest hit is chosen by
//! [`Hit::is_closer_than`] — so the visiting order (and the SIMD width) cannot change a result.
//!
//! The instruction set is chosen once per build ([`WideIsa::detect`]) and stored, so a query costs
//! one predictable branch; a binary built anywhere runs anywhere (AVX is used only when detected).

pub mod build;
mod leaves;
pub mod simd;
mod traverse;

use self::build::{build_bvh2, collapse, ChildRef, WideBuildError, WideNode};
use self::leaves::LeafBlocks;
use self::simd::{NodeRay, PacketRay, Scalar};
use super::huge_pages::HugePageArray;
use super::{BvhQuality, BvhStats, RayAccelerator};
use crate::geometry::Geometry;
use crate::intersect::TriangleIntersector;
use crate::intersect::BLOCK_LANES;
use crate::ray::{Hit, Ray};

/// The obvhs preset used unless one is asked for: `fast` (PLOC search distance 6, 2 %
/// reinsertion). With the SAH-optimal collapse it traces as fast as `medium` on the knot,
/// the bunny and Sponza (3 alternating rounds, within ±4 %) and builds 16–28 % faster;
/// `fastest` traces 27 % slower on Sponza (BENCHMARKS.md, issue 7, "Build time against trace
/// time per obvhs preset").
pub const DEFAULT_QUALITY: BvhQuality = BvhQuality::Fast;

/// The leaf-cluster size the wide BVH builds over by default, for scenes of at least
/// [`AUTO_LEAF_CLUSTER_MIN_PRIMS`] primitives (`--bvh-leaf-cluster` overrides it). Measured
/// (BENCHMARKS.md, issue 7, step 20): on the two meshes of ≥ 1 M triangles (the knot and Sponza
/// subdivided to 1.06 M) clusters of 16 build 24 % faster and trace as fast; on meshes of 66–266 k
/// triangles they traced up to 24 % slower on some ray sets, so smaller scenes build without.
pub const AUTO_LEAF_CLUSTER: u32 = 16;

/// Smallest scene (hittable primitives) built over leaf clusters by default.
pub const AUTO_LEAF_CLUSTER_MIN_PRIMS: usize = 1_000_000;

/// Most rays traced together by [`RayAccelerator::closest_hits`].
pub const PACKET: usize = 64;
/// Levels of the tree a packet walks together (one interval box test per node for all its rays)
/// before each of its rays continues alone from the subtrees the packet reached. Measured on the
/// knot's camera rays in 8×8 tiles, 2 threads, 3 rounds (BENCHMARKS.md, issue 7): 2 levels
/// 19.4, 3 levels 19.8, 4 levels 21.5 [15.8, 22.0], 5 levels 17.2 Mrays/s, against 15.1 one by one.
const PACKET_LEVELS: u8 = 3;

/// Rays a thread walks interleaved when a batch is not a packet ([`traverse::Walk`]). Measured on
/// the knot's incoherent rays, 2 threads, 3 alternating rounds (BENCHMARKS.md, issue 7): 2 walks
/// 3.13, 4 walks 3.84, 8 walks 3.36 Mrays/s, against 2.72 one by one.
const INTERLEAVED: usize = 4;

/// Entries of the traversal's fixed stack: a tree is accepted when depth × (W − 1) fits.
pub const STACK_SIZE: usize = 256;

/// Node width and box-test instruction set of a [`WideBvh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum WideIsa {
    /// 4-wide nodes, portable scalar box test.
    Scalar4,
    /// 8-wide nodes, portable scalar box test.
    Scalar8,
    /// 4-wide nodes, SSE box test (x86-64 only).
    Sse4,
    /// 8-wide nodes, AVX box test (x86-64 with AVX only).
    Avx8,
}

impl WideIsa {
    /// Every variant.
    pub const ALL: [WideIsa; 4] = [WideIsa::Scalar4, WideIsa::Scalar8, WideIsa::Sse4, WideIsa::Avx8];

    /// The name used by `PRT_WIDE_ISA` and in reports.
    pub fn name(self) -> &'static str {
        match self {
            WideIsa::Scalar4 => "scalar4",
            WideIsa::Scalar8 => "scalar8",
            WideIsa::Sse4 => "sse4",
            WideIsa::Avx8 => "avx8",
        }
    }

    /// True when this machine can run it.
    pub fn is_available(self) -> bool {
        match self {
            WideIsa::Scalar4 | WideIsa::Scalar8 => true,
            #[cfg(target_arch = "x86_64")]
            WideIsa::Sse4 => true,
            #[cfg(target_arch = "x86_64")]
            WideIsa::Avx8 => std::is_x86_feature_detected!("avx"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The variant for this machine: `PRT_WIDE_ISA` (one of [`WideIsa::name`], for benchmarking)
    /// when set and available, else the preferred one that is available.
    pub fn detect() -> WideIsa {
        if let Some(v) = std::env::var_os("PRT_WIDE_ISA") {
            match WideIsa::ALL.into_iter().find(|k| v == k.name()) {
                Some(k) if k.is_available() => return k,
                _ => diag!("warning: PRT_WIDE_ISA={v:?} is unknown or unavailable here; ignored"),
            }
        }
        [WideIsa::Avx8, WideIsa::Sse4, WideIsa::Scalar4]
            .into_iter()
            .find(|k| k.is_available())
            .unwrap_or(WideIsa::Scalar4)
    }

    fn width(self) -> usize {
        match self {
            WideIsa::Scalar4 | WideIsa::Sse4 => 4,
            WideIsa::Scalar8 | WideIsa::Avx8 => 8,
        }
    }
}

/// Bytes of a wide BVH's nodes and leaf blocks ([`WideBvh::memory`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TreeMemory {
    /// The wide nodes.
    pub node_bytes: usize,
    /// The leaf blocks.
    pub leaf_bytes: usize,
    /// Of the mappings holding both, the bytes on transparent huge pages (`None`: not known here).
    pub huge_page_bytes: Option<usize>,
}

thread_local! {
    /// This thread's last occluder: (the tree's [`WideBvh::id`], the index of the inner node its
    /// leaf hangs from). A `Cell` of plain integers per thread: no lock, no allocation per ray.
    static LAST_OCCLUDER: std::cell::Cell<(u64, u32)> = const { std::cell::Cell::new((u64::MAX, 0)) };
}

/// Source of [`WideBvh::id`]: a tree's id is never reused, so a thread's cached node cannot be
/// taken for a node of another tree.
static NEXT_TREE_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

enum Tree {
    W4(HugePageArray<WideNode<4>>),
    W8(HugePageArray<WideNode<8>>),
}

/// The wide BVH accelerator (see the module docs).
pub struct WideBvh<I: TriangleIntersector> {
    tree: Tree,
    isa: WideIsa,
    leaves: LeafBlocks<I>,
    /// Largest coordinate magnitude of all primitive boxes (the `B` of the slab enlargement).
    magnitude: f32,
    quality: BvhQuality,
    stats: BvhStats,
    /// Unique per build (keys [`LAST_OCCLUDER`]).
    id: u64,
    /// Whether occluded queries search the last occluder's subtree first (`PRT_NO_SHADOW_CACHE`
    /// turns it off, for benchmarking).
    shadow_cache: bool,
    /// See [`Self::leaf_cluster`].
    leaf_cluster: u32,
    /// Whether batches that are not packets walk several rays interleaved (`PRT_NO_INTERLEAVE=1`
    /// turns it off, for benchmarking).
    interleave: bool,
}

impl<I: TriangleIntersector> WideBvh<I> {
    /// Builds over `geometry` with obvhs preset `quality` and the instruction set of this machine.
    /// Leaf clusters by the default policy ([`AUTO_LEAF_CLUSTER`]).
    pub fn build(geometry: &Geometry, quality: BvhQuality) -> Result<Self, WideBuildError> {
        Self::build_clustered(geometry, quality, 0)
    }

    /// Builds with PLOC over leaf clusters of at most `leaf_cluster` primitives (1: none, 0: the
    /// default policy; [`crate::accel::BvhOptions::leaf_cluster`]).
    pub fn build_clustered(
        geometry: &Geometry,
        quality: BvhQuality,
        leaf_cluster: u32,
    ) -> Result<Self, WideBuildError> {
        Self::build_full(geometry, quality, leaf_cluster, WideIsa::detect())
    }

    /// Builds with a given instruction set (falls back to the scalar loop of the same width when
    /// `isa` is not available here), without leaf clusters.
    pub fn build_with(geometry: &Geometry, quality: BvhQuality, isa: WideIsa) -> Result<Self, WideBuildError> {
        Self::build_full(geometry, quality, 1, isa)
    }

    fn build_full(
        geometry: &Geometry,
        quality: BvhQuality,
        leaf_cluster: u32,
        isa: WideIsa,
    ) -> Result<Self, WideBuildError> {
        let isa = match isa {
            k if k.is_available() => k,
            k if k.width() == 8 => WideIsa::Scalar8,
            _ => WideIsa::Scalar4,
        };
        let b = build_bvh2(geometry, quality, leaf_cluster);
        let mut stages = b.stages;
        let clock = std::time::Instant::now();
        let (tree, depth, nodes, leaf_count, sah, leaf_prims, blocks) = match isa.width() {
            4 => {
                let c = collapse::<4>(&b.bvh2.nodes, &b.bvh2.primitive_indices)?;
                let (len, leaves, sah) = (c.nodes.len(), c.leaf_count(), c.sah());
                (Tree::W4(HugePageArray::from_slice(&c.nodes)), c.depth, len, leaves, sah, c.leaf_prims, c.blocks)
            }
            _ => {
                let c = collapse::<8>(&b.bvh2.nodes, &b.bvh2.primitive_indices)?;
                let (len, leaves, sah) = (c.nodes.len(), c.leaf_count(), c.sah());
                (Tree::W8(HugePageArray::from_slice(&c.nodes)), c.depth, len, leaves, sah, c.leaf_prims, c.blocks)
            }
        };
        stages.collapse = clock.elapsed();
        if depth * (isa.width() - 1) + 1 > STACK_SIZE {
            return Err(WideBuildError::TooDeep { depth });
        }
        let clock = std::time::Instant::now();
        let leaves = LeafBlocks::new(geometry, &leaf_prims, &blocks, &b.tri_ids, &b.sphere_ids);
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
        let id = NEXT_TREE_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let shadow_cache = std::env::var_os("PRT_NO_SHADOW_CACHE").is_none();
        let interleave = std::env::var_os("PRT_NO_INTERLEAVE").is_none();
        let leaf_cluster = b.leaf_cluster as u32;
        Ok(WideBvh {
            tree,
            isa,
            leaves,
            magnitude: b.magnitude,
            quality,
            leaf_cluster,
            stats,
            id,
            shadow_cache,
            interleave,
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
            huge_page_bytes: super::huge_pages::huge_page_bytes(
                &[nodes, blocks].into_iter().flatten().collect::<Vec<_>>(),
            ),
        }
    }

    /// Starts loading child `c` (a node's first lines, or a leaf's first slots) into the cache.
    #[inline(always)]
    fn prefetch<const W: usize>(&self, nodes: &[WideNode<W>], c: ChildRef) {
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

    /// The closest hit with box test `T` over the tree of width `W`.
    #[inline(always)]
    fn closest_with<const W: usize, T: simd::BoxTest<W>>(&self, nodes: &[WideNode<W>], ray: &Ray) -> Option<Hit> {
        let rd = I::prepare_ray(ray);
        let nr = NodeRay::new(ray, self.magnitude);
        let mut best: Option<Hit> = None;
        traverse::traverse::<W, T>(
            nodes,
            ChildRef(0),
            &nr,
            ray.t_max,
            #[inline(always)]
            |first, count, t_best| {
                self.leaves.closest(first, count.div_ceil(BLOCK_LANES as u32), ray, &rd, t_best, &mut best)
            },
            #[inline(always)]
            |c| self.prefetch(nodes, c),
        );
        best
    }

    /// Any hit in `[t_min, t_max]`. The subtree of the node whose leaf answered this thread's last
    /// occluded query on this tree is searched first ([`LAST_OCCLUDER`]): consecutive shadow rays
    /// towards one light from neighbouring points are mostly blocked by nearby triangles (the
    /// "shadow cache" of Haines and Greenberg 1986, "The light buffer"), and one node's subtree is
    /// much cheaper to search than the tree from its root. The answer is the same either way: a
    /// hit there is a hit of the ray, found by the same exact test, and a miss falls through to the
    /// full query. Why the leaf's parent node: caching the leaf alone gained 14 % on the bunny's
    /// shadow rays and nothing on the knot, whose triangles are smaller than a pixel's footprint;
    /// the parent (up to 8 leaves) gains on both, the grandparent less (BENCHMARKS.md, issue 7).
    #[inline(always)]
    fn occluded_with<const W: usize, T: simd::BoxTest<W>>(&self, nodes: &[WideNode<W>], ray: &Ray) -> bool {
        let rd = I::prepare_ray(ray);
        let nr = NodeRay::new(ray, self.magnitude);
        let (tree, last) = LAST_OCCLUDER.get();
        if tree == self.id && self.shadow_cache {
            let hit = traverse::traverse_any::<W, T>(
                nodes,
                ChildRef(last),
                &nr,
                ray.t_max,
                #[inline(always)]
                |first, count, _| self.leaves.any(first, count.div_ceil(BLOCK_LANES as u32), ray, &rd),
                #[inline(always)]
                |c| self.prefetch(nodes, c),
            );
            if hit {
                return true;
            }
        }
        traverse::traverse_any::<W, T>(
            nodes,
            ChildRef(0),
            &nr,
            ray.t_max,
            #[inline(always)]
            |first, count, parent| {
                let hit = self.leaves.any(first, count.div_ceil(BLOCK_LANES as u32), ray, &rd);
                if hit && self.shadow_cache {
                    LAST_OCCLUDER.set((self.id, parent));
                }
                hit
            },
            #[inline(always)]
            |c| self.prefetch(nodes, c),
        )
    }

    /// The closest hits of `rays`, [`INTERLEAVED`] walks at a time, one step of each in turn
    /// ([`traverse::Walk`]); each ray's answer is its [`Self::closest_with`]'s.
    #[inline(always)]
    fn closest_interleaved<const W: usize, T: simd::BoxTest<W>>(
        &self,
        nodes: &[WideNode<W>],
        rays: &[Ray],
        hits: &mut [Option<Hit>],
    ) {
        hits.fill(None);
        if nodes.is_empty() {
            return;
        }
        // Per slot: its ray (`None`: idle) with its set-up, and a walk reused in place (a walk
        // is 2 KiB; a new one per ray would be copied).
        struct Slot<R> {
            ray: usize,
            nr: NodeRay,
            rd: R,
        }
        let mut slots: [Option<Slot<I::RayData>>; INTERLEAVED] = std::array::from_fn(|_| None);
        let mut walks: [traverse::Walk; INTERLEAVED] =
            std::array::from_fn(|_| traverse::Walk::new(ChildRef(0), f32::NEG_INFINITY));
        let mut next = 0;
        loop {
            let mut busy = false;
            for (slot, walk) in slots.iter_mut().zip(walks.iter_mut()) {
                if slot.is_none() {
                    if next == rays.len() {
                        continue;
                    }
                    let r = &rays[next];
                    *slot =
                        Some(Slot { ray: next, nr: NodeRay::new(r, self.magnitude), rd: I::prepare_ray_incoherent(r) });
                    walk.restart(ChildRef(0), r.t_max);
                    next += 1;
                }
                busy = true;
                let Some(s) = slot else { continue };
                let (ray, rd, hit) = (&rays[s.ray], &s.rd, &mut hits[s.ray]);
                let more = walk.step::<W, T>(
                    nodes,
                    &s.nr,
                    #[inline(always)]
                    |first, count, t_best| {
                        self.leaves.closest(first, count.div_ceil(BLOCK_LANES as u32), ray, rd, t_best, hit)
                    },
                    #[inline(always)]
                    |c| self.prefetch(nodes, c),
                );
                if !more {
                    *slot = None;
                }
            }
            if !busy {
                return;
            }
        }
    }

    /// Closest hits of up to [`PACKET`] valid rays: the top [`PACKET_LEVELS`] levels walked once
    /// for the packet with the interval test of [`PacketRay`] (a packet of camera rays that misses
    /// the model's boxes costs one or a few node tests instead of one traversal per ray), then
    /// every ray alone from each reached subtree, nearest subtree first, with its own `t_best`.
    /// Rays that are not a packet (different origins or direction signs) go alone, several walked
    /// interleaved ([`Self::closest_interleaved`]). The
    /// answers are each ray's `closest_with`: every subtree that holds a hit of a ray is visited
    /// for it (the interval test is conservative for each ray, culling is inclusive), and the
    /// closest hit is chosen by [`Hit::is_closer_than`], whatever the order.
    #[inline(always)]
    fn closest_packet_with<const W: usize, T: simd::BoxTest<W>>(
        &self,
        nodes: &[WideNode<W>],
        rays: &[Ray],
        hits: &mut [Option<Hit>],
    ) {
        let n = rays.len();
        debug_assert!((1..=PACKET).contains(&n) && hits.len() == n);
        let mut nr = [NodeRay::new(&rays[0], self.magnitude); PACKET];
        let (o, t_min) = (rays[0].origin, rays[0].t_min);
        // Different origins (e.g. incoherent rays) are told apart before the per-ray set-up.
        let packet = if rays.iter().all(|r| r.origin == o && r.t_min == t_min) {
            for (k, r) in rays.iter().enumerate().skip(1) {
                nr[k] = NodeRay::new(r, self.magnitude);
            }
            PacketRay::new(&nr[..n])
        } else {
            None
        };
        let Some(packet) = packet else {
            // Not a packet: each ray alone, several walked interleaved.
            if self.interleave {
                self.closest_interleaved::<W, T>(nodes, rays, hits);
            } else {
                for (h, r) in hits.iter_mut().zip(rays) {
                    *h = self.closest_with::<W, T>(nodes, r);
                }
            }
            return;
        };
        hits.fill(None);
        let mut t_best = [0f32; PACKET];
        for (t, r) in t_best.iter_mut().zip(rays) {
            *t = r.t_max;
        }
        let mut rd: [Option<I::RayData>; PACKET] = [None; PACKET];
        // (subtree, lower bound of its entry distance for every ray, level); depth-first, each
        // level pops one entry and pushes at most W.
        let mut stack = [(ChildRef(0), f32::NEG_INFINITY, 0u8); PACKET_LEVELS as usize * 8 + 1];
        let mut sp = 1;
        let mut t_lo = [0f32; W];
        while sp > 0 {
            sp -= 1;
            let (c, entry, level) = stack[sp];
            let t_max_all = t_best[..n].iter().fold(f32::NEG_INFINITY, |m, &t| m.max(t));
            if entry > t_max_all {
                continue;
            }
            if c.is_leaf() || level == PACKET_LEVELS {
                for k in 0..n {
                    if entry > t_best[k] {
                        continue;
                    }
                    let (ray, hit) = (&rays[k], &mut hits[k]);
                    let rdk = rd[k].get_or_insert_with(|| I::prepare_ray(ray));
                    traverse::traverse::<W, T>(
                        nodes,
                        c,
                        &nr[k],
                        t_best[k],
                        #[inline(always)]
                        |first, count, tb| {
                            self.leaves.closest(first, count.div_ceil(BLOCK_LANES as u32), ray, rdk, tb, hit)
                        },
                        #[inline(always)]
                        |ch| self.prefetch(nodes, ch),
                    );
                    if let Some(h) = hit {
                        t_best[k] = h.t;
                    }
                }
                continue;
            }
            let node = &nodes[c.0 as usize];
            let mut m = packet.test(node, t_max_all, &mut t_lo);
            // Push by decreasing entry bound (stable), so the nearest subtree is popped first.
            let base = sp;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let e = (ChildRef(node.child[i]), t_lo[i], level + 1);
                let mut j = sp;
                while j > base && stack[j - 1].1 < e.1 {
                    stack[j] = stack[j - 1];
                    j -= 1;
                }
                stack[j] = e;
                sp += 1;
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn closest_packet_avx(&self, nodes: &[WideNode<8>], rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.closest_packet_with::<8, simd::Avx>(nodes, rays, hits)
    }

    /// The AVX path: the whole traversal (box tests and triangle tests) is compiled with AVX
    /// enabled, so the box test inlines. No FMA is enabled, and Rust never contracts `a*b + c`,
    /// so the intersector's results are bitwise those of the baseline build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn closest_avx(&self, nodes: &[WideNode<8>], ray: &Ray) -> Option<Hit> {
        self.closest_with::<8, simd::Avx>(nodes, ray)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn occluded_avx(&self, nodes: &[WideNode<8>], ray: &Ray) -> bool {
        self.occluded_with::<8, simd::Avx>(nodes, ray)
    }
}

#[inline(always)]
fn ray_is_valid(ray: &Ray) -> bool {
    // Non-finite rays: every intersector (and the sphere test) misses them, so the list does too.
    ray.origin.is_finite() && ray.dir.is_finite() && !ray.t_min.is_nan() && !ray.t_max.is_nan()
}

impl<I: TriangleIntersector> RayAccelerator for WideBvh<I> {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if !ray_is_valid(ray) {
            return None;
        }
        match (&self.tree, self.isa) {
            #[cfg(target_arch = "x86_64")]
            (Tree::W4(n), WideIsa::Sse4) => self.closest_with::<4, simd::Sse>(n, ray),
            // SAFETY: `Avx8` is only stored when AVX was detected (`build_with`).
            #[cfg(target_arch = "x86_64")]
            (Tree::W8(n), WideIsa::Avx8) => unsafe { self.closest_avx(n, ray) },
            (Tree::W4(n), _) => self.closest_with::<4, Scalar>(n, ray),
            (Tree::W8(n), _) => self.closest_with::<8, Scalar>(n, ray),
        }
    }

    fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), hits.len());
        // PRT_NO_PACKETS (for benchmarking): every ray alone.
        static ONE_BY_ONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        let np = *ONE_BY_ONE.get_or_init(|| std::env::var_os("PRT_NO_PACKETS").is_some());
        for (rays, hits) in rays.chunks(PACKET).zip(hits.chunks_mut(PACKET)) {
            if np || !rays.iter().all(ray_is_valid) {
                for (h, r) in hits.iter_mut().zip(rays) {
                    *h = self.closest_hit(r);
                }
                continue;
            }
            match (&self.tree, self.isa) {
                #[cfg(target_arch = "x86_64")]
                (Tree::W4(n), WideIsa::Sse4) => self.closest_packet_with::<4, simd::Sse>(n, rays, hits),
                // SAFETY: as in `closest_hit`.
                #[cfg(target_arch = "x86_64")]
                (Tree::W8(n), WideIsa::Avx8) => unsafe { self.closest_packet_avx(n, rays, hits) },
                (Tree::W4(n), _) => self.closest_packet_with::<4, Scalar>(n, rays, hits),
                (Tree::W8(n), _) => self.closest_packet_with::<8, Scalar>(n, rays, hits),
            }
        }
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !ray_is_valid(ray) {
            return false;
        }
        match (&self.tree, self.isa) {
            #[cfg(target_arch = "x86_64")]
            (Tree::W4(n), WideIsa::Sse4) => self.occluded_with::<4, simd::Sse>(n, ray),
            // SAFETY: as in `closest_hit`.
            #[cfg(target_arch = "x86_64")]
            (Tree::W8(n), WideIsa::Avx8) => unsafe { self.occluded_avx(n, ray) },
            (Tree::W4(n), _) => self.occluded_with::<4, Scalar>(n, ray),
            (Tree::W8(n), _) => self.occluded_with::<8, Scalar>(n, ray),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::ListAccelerator;
    use crate::intersect::{MollerTrumbore, Watertight};
    use glam::Vec3A;

    /// A ground of 2×2-unit quads and, above it, a sparse grid of small occluders; shadow rays from
    /// a raster of ground points towards a light, in row order (as the tracer and the bench send
    /// them), with every other ray repeated and some rays aimed past the occluders.
    fn shadow_scene() -> (Geometry, Vec<Ray>) {
        let mut triangles = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (x, z) = (i as f32 * 2.0 - 20.0, j as f32 * 2.0 - 20.0);
                let [a, b, c, d] = [
                    Vec3A::new(x, 0.0, z),
                    Vec3A::new(x + 2.0, 0.0, z),
                    Vec3A::new(x + 2.0, 0.0, z + 2.0),
                    Vec3A::new(x, 0.0, z + 2.0),
                ];
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
                if (i + j) % 2 == 0 {
                    let y = 3.0 + (i % 4) as f32;
                    triangles.push([Vec3A::new(x, y, z), Vec3A::new(x + 2.5, y, z), Vec3A::new(x, y + 0.2, z + 2.5)]);
                }
            }
        }
        let light = Vec3A::new(1.0, 30.0, -2.0);
        let mut rays = Vec::new();
        for j in 0..60 {
            for i in 0..60 {
                let p = Vec3A::new(i as f32 * 0.66 - 19.7, 1e-3, j as f32 * 0.66 - 19.7);
                let d = light - p;
                let r = Ray::with_range(p, d.normalize(), 0.0, d.length());
                rays.push(r);
                if i % 2 == 0 {
                    rays.push(r);
                }
            }
        }
        (Geometry { triangles, spheres: Vec::new() }, rays)
    }

    fn shadow_cache_answers_equal_the_list<I: TriangleIntersector>() {
        let (geometry, rays) = shadow_scene();
        let list = ListAccelerator::<I>::build(&geometry);
        for isa in WideIsa::ALL {
            let mut cached = WideBvh::<I>::build_with(&geometry, BvhQuality::Fast, isa).unwrap();
            cached.shadow_cache = true;
            let mut plain = WideBvh::<I>::build_with(&geometry, BvhQuality::Fast, isa).unwrap();
            plain.shadow_cache = false;
            let want: Vec<bool> = rays.iter().map(|r| list.occluded(r)).collect();
            for (r, &w) in rays.iter().zip(&want) {
                assert_eq!(plain.occluded(r), w, "{isa:?} {r}");
            }
            assert_ne!(LAST_OCCLUDER.get().0, plain.id, "a tree without the cache must not fill it");
            for (r, &w) in rays.iter().zip(&want) {
                assert_eq!(cached.occluded(r), w, "{isa:?} {r}");
                if w {
                    assert_eq!(LAST_OCCLUDER.get().0, cached.id, "{isa:?} {r}: the occluder was not cached");
                }
            }
            let occluded = want.iter().filter(|&&w| w).count();
            assert!(occluded > rays.len() / 10 && occluded < rays.len() * 9 / 10, "{occluded} of {}", rays.len());
        }
    }

    /// The last-occluder cache changes no answer: shadow rays in raster order, each repeated ray
    /// answered from the cache, and unoccluded rays after occluded ones (the cached leaf misses and
    /// the query falls through), for two intersectors and every instruction set.
    #[test]
    fn shadow_cache_answers_equal_the_list_answers() {
        shadow_cache_answers_equal_the_list::<Watertight>();
        shadow_cache_answers_equal_the_list::<MollerTrumbore>();
    }
}
