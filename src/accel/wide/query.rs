//! The wide BVH's queries: closest hit and any hit of one ray, packets of camera rays walking the
//! top of the tree together, batches of unrelated rays walked interleaved, and the shadow cache.

use super::bvh::{Tree, WideBvh};
use super::isa::WideIsa;
use super::node::{ChildRef, WideNode};
use super::simd::{self, NodeRay, PacketRay, Scalar};
use super::traverse;
use crate::accel::slab::traceable;
use crate::accel::{RayAccelerator, PACKET};
use crate::intersect::{TriangleIntersector, BLOCK_LANES};
use crate::ray::{Hit, Ray};

/// Levels of the tree a packet walks together (one interval box test per node for all its rays)
/// before each of its rays continues alone from the subtrees the packet reached: chosen from 2–5
/// levels measured on camera rays, 4 as fast with a wider spread
/// (BENCHMARKS.md, "Tuned constants").
const PACKET_LEVELS: u8 = 3;

/// Fewest shadow rays of one origin [`RayAccelerator::occluded_many`] walks as a packet; smaller
/// batches go one by one (with the shadow cache). Measured on area-light shadow rays (instruction
/// counts, BENCHMARKS.md "Area lights and the environment"): 4 rays of a point cost more as a
/// packet than alone (Sponza +5.6 %), 16 less (Sponza −8.1 %, −9.5 % at 64).
const SHADOW_PACKET_MIN: usize = 8;

/// Most subtrees a packet of shadow rays of different origins may hand its rays over at
/// ([`WideBvh::occluded_group`]); a packet that reaches more is loose (its union spans far more
/// of the tree than each ray would visit alone) and its rays go one by one. 4: most of 8's gain
/// on Sponza's interior at half its cost on the scanned meshes (BENCHMARKS.md, "Tuned constants").
const SHADOW_HANDOVER_MAX: usize = 4;

/// Most subtrees a packet can reach in [`PACKET_LEVELS`] levels of 8-wide nodes.
const HANDOVER_ALL: usize = 8usize.pow(PACKET_LEVELS as u32);

/// `0, 1, …, PACKET − 1`: every ray of a batch as the members of one packet.
const ALL_MEMBERS: [u8; PACKET] = {
    let mut m = [0u8; PACKET];
    let mut i = 0;
    while i < PACKET {
        m[i] = i as u8;
        i += 1;
    }
    m
};

/// Rays a thread walks interleaved when a batch is not a packet ([`traverse::Walk`]): the
/// measured best on incoherent rays (BENCHMARKS.md, "Tuned constants").
const INTERLEAVED: usize = 4;

thread_local! {
    /// This thread's last occluder: (the tree's id, the index of the inner node its leaf hangs
    /// from). A `Cell` of plain integers per thread: no lock, no allocation per ray.
    static LAST_OCCLUDER: std::cell::Cell<(u64, u32)> = const { std::cell::Cell::new((u64::MAX, 0)) };
}

impl<I: TriangleIntersector> WideBvh<I> {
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
    /// full query. Why the leaf's parent node: the parent (up to 8 leaves) gained on the scanned
    /// meshes, the leaf alone and the grandparent less (BENCHMARKS.md, "Tuned constants").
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
        // Per lane of the interleaving: its ray (`None`: idle) with its set-up, and a walk reused
        // in place (a walk is 2 KiB; a new one per ray would be copied).
        struct InFlight<R> {
            ray: usize,
            nr: NodeRay,
            rd: R,
        }
        let mut lanes: [Option<InFlight<I::RayData>>; INTERLEAVED] = std::array::from_fn(|_| None);
        let mut walks: [traverse::Walk; INTERLEAVED] =
            std::array::from_fn(|_| traverse::Walk::new(ChildRef(0), f32::NEG_INFINITY));
        let mut next = 0;
        loop {
            let mut busy = false;
            for (lane, walk) in lanes.iter_mut().zip(walks.iter_mut()) {
                if lane.is_none() {
                    if next == rays.len() {
                        continue;
                    }
                    let r = &rays[next];
                    *lane = Some(InFlight {
                        ray: next,
                        nr: NodeRay::new(r, self.magnitude),
                        rd: I::prepare_ray_incoherent(r),
                    });
                    walk.restart(ChildRef(0), r.t_max);
                    next += 1;
                }
                busy = true;
                let Some(s) = lane else { continue };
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
                    *lane = None;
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
            PacketRay::new(&nr[..n], &ALL_MEMBERS[..n])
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

    /// Any-hit answers of up to [`PACKET`] valid rays of any origins: the rays are grouped by the
    /// octant of their direction ([`simd::NodeRay::octant`]); a group of at least
    /// [`SHADOW_PACKET_MIN`] rays is a packet ([`Self::occluded_group`]), the others go one by one
    /// through [`Self::occluded_with`] (with its shadow cache). Each answer is the ray's own.
    #[inline(always)]
    fn occluded_packet_with<const W: usize, T: simd::BoxTest<W>>(
        &self,
        nodes: &[WideNode<W>],
        rays: &[Ray],
        occluded: &mut [bool],
    ) {
        let n = rays.len();
        debug_assert!((1..=PACKET).contains(&n) && occluded.len() == n);
        let mut nr = [NodeRay::new(&rays[0], self.magnitude); PACKET];
        let octant0 = nr[0].octant();
        let (o, t_min) = (rays[0].origin, rays[0].t_min);
        let (mut one_octant, mut shared_origin) = (true, true);
        for (k, r) in rays.iter().enumerate().skip(1) {
            nr[k] = NodeRay::new(r, self.magnitude);
            one_octant &= nr[k].octant() == octant0;
            shared_origin &= r.origin == o && r.t_min == t_min;
        }
        if one_octant {
            self.occluded_group::<W, T>(nodes, rays, &nr, &ALL_MEMBERS[..n], shared_origin, occluded);
            return;
        }
        // Counting sort of the rays by octant (stable, so each group keeps the batch's order).
        let mut count = [0u8; 9];
        for r in &nr[..n] {
            count[r.octant() + 1] += 1;
        }
        for o in 0..8 {
            count[o + 1] += count[o];
        }
        let mut members = [0u8; PACKET];
        let mut fill = count;
        for (k, r) in nr[..n].iter().enumerate() {
            let o = r.octant();
            members[fill[o] as usize] = k as u8;
            fill[o] += 1;
        }
        for o in 0..8 {
            let group = &members[count[o] as usize..count[o + 1] as usize];
            if group.len() >= SHADOW_PACKET_MIN {
                self.occluded_group::<W, T>(nodes, rays, &nr, group, shared_origin, occluded);
            } else {
                for &k in group {
                    occluded[k as usize] = self.occluded_with::<W, T>(nodes, &rays[k as usize]);
                }
            }
        }
    }

    /// Any-hit answers of the rays `rays[k]`, `k` in `members` (one octant; `nr` their set-ups),
    /// written to `occluded[k]`: the top [`PACKET_LEVELS`] levels walked once for all of them with
    /// the interval test of [`PacketRay`] (conservative over their origins and directions), then
    /// every ray alone ([`traverse::traverse_any`]) from each reached subtree in turn, after the
    /// shadow cache (rays of different origins); a ray stops at its first hit. Rays of different
    /// origins whose packet reaches more than [`SHADOW_HANDOVER_MAX`] subtrees go one by one
    /// ([`Self::occluded_with`]). Each answer is the ray's own: every subtree that holds a hit of
    /// a ray is visited for it while it has none, and any hit found is a hit of that ray.
    #[inline(always)]
    fn occluded_group<const W: usize, T: simd::BoxTest<W>>(
        &self,
        nodes: &[WideNode<W>],
        rays: &[Ray],
        nr: &[NodeRay; PACKET],
        members: &[u8],
        shared_origin: bool,
        occluded: &mut [bool],
    ) {
        for &k in members {
            occluded[k as usize] = false;
        }
        if nodes.is_empty() {
            return;
        }
        let Some(packet) = PacketRay::new(nr, members) else { unreachable!("a group shares its octant") };
        let t_max_all = members.iter().fold(f32::NEG_INFINITY, |m, &k| m.max(rays[k as usize].t_max));
        // The subtrees the packet reaches, in depth-first order; more than `limit` (rays of
        // different origins whose union reaches far more subtrees than each ray alone would
        // visit): every ray alone from the root instead.
        let limit = if shared_origin { HANDOVER_ALL } else { SHADOW_HANDOVER_MAX };
        let mut handover = [const { std::mem::MaybeUninit::<ChildRef>::uninit() }; HANDOVER_ALL];
        let (mut reached, mut overflow) = (0, false);
        // (subtree, level); depth-first, each level pops one entry and pushes at most W.
        let mut stack = [(ChildRef(0), 0u8); PACKET_LEVELS as usize * 8 + 1];
        let mut sp = 1;
        let mut t_lo = [0f32; W];
        while sp > 0 {
            sp -= 1;
            let (c, level) = stack[sp];
            if c.is_leaf() || level == PACKET_LEVELS {
                if reached == limit {
                    overflow = true;
                    break;
                }
                handover[reached].write(c);
                reached += 1;
                continue;
            }
            let node = &nodes[c.0 as usize];
            let mut m = T::packet_test(&packet, node, t_max_all, &mut t_lo);
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                stack[sp] = (ChildRef(node.child[i]), level + 1);
                sp += 1;
            }
        }
        if overflow {
            for &k in members {
                occluded[k as usize] = self.occluded_with::<W, T>(nodes, &rays[k as usize]);
            }
            return;
        }
        for &k in members {
            let k = k as usize;
            let ray = &rays[k];
            let rd = I::prepare_ray(ray);
            // Rays of different origins try the shadow cache first, as one ray alone does
            // ([`Self::occluded_with`]): neighbouring points are mostly blocked by the same
            // triangles. (Rays of one origin towards an area light never did.)
            let (tree, last) = LAST_OCCLUDER.get();
            if !shared_origin && tree == self.id && self.shadow_cache {
                let hit = traverse::traverse_any::<W, T>(
                    nodes,
                    ChildRef(last),
                    &nr[k],
                    ray.t_max,
                    #[inline(always)]
                    |first, count, _| self.leaves.any(first, count.div_ceil(BLOCK_LANES as u32), ray, &rd),
                    #[inline(always)]
                    |ch| self.prefetch(nodes, ch),
                );
                if hit {
                    occluded[k] = true;
                    continue;
                }
            }
            for c in &handover[..reached] {
                // SAFETY: entries below `reached` were written above.
                let c = unsafe { c.assume_init() };
                let hit = traverse::traverse_any::<W, T>(
                    nodes,
                    c,
                    &nr[k],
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
                    |ch| self.prefetch(nodes, ch),
                );
                if hit {
                    occluded[k] = true;
                    break;
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn occluded_packet_avx(&self, nodes: &[WideNode<8>], rays: &[Ray], occluded: &mut [bool]) {
        self.occluded_packet_with::<8, simd::Avx>(nodes, rays, occluded)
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

impl<I: TriangleIntersector> RayAccelerator for WideBvh<I> {
    fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        if !traceable(ray) {
            return None;
        }
        match (&self.tree, self.isa) {
            #[cfg(target_arch = "x86_64")]
            (Tree::W4(n), WideIsa::Sse4) => self.closest_with::<4, simd::Sse>(n, ray),
            // SAFETY: `Avx8` is only stored when AVX was detected (`WideIsa::or_scalar`).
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
            if np || !rays.iter().all(traceable) {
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

    fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        assert_eq!(rays.len(), occluded.len());
        // PRT_NO_PACKETS or PRT_NO_SHADOW_PACKETS (for benchmarking): every ray alone.
        static ONE_BY_ONE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        let np = *ONE_BY_ONE.get_or_init(|| {
            std::env::var_os("PRT_NO_PACKETS").is_some() || std::env::var_os("PRT_NO_SHADOW_PACKETS").is_some()
        });
        for (rays, occluded) in rays.chunks(PACKET).zip(occluded.chunks_mut(PACKET)) {
            if np || rays.len() < SHADOW_PACKET_MIN || !rays.iter().all(traceable) {
                for (o, r) in occluded.iter_mut().zip(rays) {
                    *o = self.occluded(r);
                }
                continue;
            }
            match (&self.tree, self.isa) {
                #[cfg(target_arch = "x86_64")]
                (Tree::W4(n), WideIsa::Sse4) => self.occluded_packet_with::<4, simd::Sse>(n, rays, occluded),
                // SAFETY: as in `closest_hit`.
                #[cfg(target_arch = "x86_64")]
                (Tree::W8(n), WideIsa::Avx8) => unsafe { self.occluded_packet_avx(n, rays, occluded) },
                (Tree::W4(n), _) => self.occluded_packet_with::<4, Scalar>(n, rays, occluded),
                (Tree::W8(n), _) => self.occluded_packet_with::<8, Scalar>(n, rays, occluded),
            }
        }
    }

    fn occluded(&self, ray: &Ray) -> bool {
        if !traceable(ray) {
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
    use crate::accel::config::{BvhQuality, LeafCluster};
    use crate::accel::ListAccelerator;
    use crate::geometry::Geometry;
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
        (Geometry { triangles: triangles.into(), spheres: Vec::new(), filter: None }, rays)
    }

    fn shadow_cache_answers_equal_the_list<I: TriangleIntersector>() {
        let (geometry, rays) = shadow_scene();
        let list = ListAccelerator::<I>::build(&geometry);
        for isa in WideIsa::ALL {
            let mut cached = WideBvh::<I>::build(&geometry, BvhQuality::Fast, LeafCluster::Off, isa).unwrap();
            cached.shadow_cache = true;
            let mut plain = WideBvh::<I>::build(&geometry, BvhQuality::Fast, LeafCluster::Off, isa).unwrap();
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

    /// Batched any-hit answers equal the list's one by one: shadow rays from each of a raster of
    /// ground points towards the 16 corners of a grid over an area light (one packet per point,
    /// sharing the origin), for two intersectors and every instruction set; and rays of
    /// different origins in one batch.
    #[test]
    fn occluded_many_equals_the_list_answers() {
        let (geometry, rays) = shadow_scene();
        let list = ListAccelerator::<Watertight>::build(&geometry);
        let mut batches = Vec::new();
        for j in 0..12 {
            for i in 0..12 {
                let p = Vec3A::new(i as f32 * 3.3 - 19.7, 1e-3, j as f32 * 3.3 - 19.7);
                let batch: Vec<Ray> = (0..16)
                    .map(|k| {
                        let q = Vec3A::new(-4.0 + (k % 4) as f32 * 2.5, 30.0, -4.0 + (k / 4) as f32 * 2.5);
                        let d = q - p;
                        Ray::with_range(p, d.normalize(), 0.0, d.length())
                    })
                    .collect();
                batches.push(batch);
            }
        }
        batches.push(rays[..100].to_vec());
        for isa in WideIsa::ALL {
            let wide = WideBvh::<Watertight>::build(&geometry, BvhQuality::Fast, LeafCluster::Off, isa).unwrap();
            let (mut some, mut all) = (0, 0);
            for b in &batches {
                let want: Vec<bool> = b.iter().map(|r| list.occluded(r)).collect();
                let mut got = vec![false; b.len()];
                wide.occluded_many(b, &mut got);
                assert_eq!(got, want, "{isa:?}");
                some += want.iter().any(|&w| w) as usize;
                all += want.iter().all(|&w| w) as usize;
            }
            assert!(some > all && some > 10, "the batches must mix occluded and free rays ({some}, {all})");
        }
    }

    /// Batches of shadow rays of different origins (the wavefront tracer's: neighbouring surface
    /// points towards one point light) answer as each ray alone and as the list: origins in a
    /// patch, directions converging on the light, `t_max` just short of it or ending inside
    /// boxes; and the degenerate batches — the light above the patch (mixed direction signs),
    /// origins level with the light on an axis (±0.0 components), `t_min` differing, origins far
    /// apart, sizes 1 to [`PACKET`] — on three scenes, two intersectors and every instruction set.
    #[test]
    fn occluded_many_of_different_origins_equals_each_ray_alone() {
        use crate::fixtures::{height_field, triangle_soup};
        use crate::rng::Rng;
        let mut rng = Rng::new(2112);
        let soup =
            Geometry { triangles: triangle_soup(&mut rng, 3000, 0.01, 0.2).into(), spheres: Vec::new(), filter: None };
        let field = Geometry { triangles: height_field(&mut rng, 800).into(), spheres: Vec::new(), filter: None };
        for (name, geometry) in [("shadow scene", shadow_scene().0), ("soup", soup), ("height field", field)] {
            let b = geometry.bounds();
            let ext = b.max - b.min;
            let mut batches: Vec<Vec<Ray>> = Vec::new();
            for n in 0..400 {
                let kind = n % 6;
                // The patch: a box of origins, small (a tile's hits) or the whole scene.
                let size = if kind == 4 { 1.0 } else { rng.range(0.002, 0.2) };
                let centre = rng.point_in(b.min, b.max);
                let lo = centre - ext * size * 0.5;
                let light = if kind == 1 {
                    // Above the patch's centre: the rays' directions take both signs.
                    centre + Vec3A::new(0.0, ext.y.max(1.0) * rng.range(0.3, 2.0), 0.0)
                } else {
                    rng.point_in(b.min - ext * 0.5, b.max + ext * 0.5)
                };
                let len = if n % 7 == 0 { 1 + rng.below(8) } else { 1 + rng.below(PACKET) };
                let t_min = if rng.coin() { 0.0 } else { 1e-4 };
                let batch = (0..len)
                    .map(|_| {
                        let mut o = rng.point_in(lo, lo + ext * size);
                        if kind == 2 {
                            // Level with the light along an axis: a zero direction component.
                            let a = rng.below(3);
                            o[a] = light[a];
                        }
                        let mut d = light - o;
                        if kind == 2 && rng.coin() {
                            d[rng.below(3)] = -0.0;
                        }
                        if d == Vec3A::ZERO {
                            d = Vec3A::Y;
                        }
                        let dist = d.length();
                        let t_max = match kind {
                            // Ending anywhere, inside boxes too.
                            3 => dist * rng.f32(),
                            _ => dist * (1.0 - 1e-4),
                        };
                        let t_min = if kind == 5 { rng.range(0.0, 0.3) * dist } else { t_min };
                        Ray::with_range(o, d.normalize(), t_min, t_max)
                    })
                    .collect();
                batches.push(batch);
            }
            let list = ListAccelerator::<Watertight>::build(&geometry);
            let list_mt = ListAccelerator::<MollerTrumbore>::build(&geometry);
            let (mut some, mut all) = (0, 0);
            for isa in WideIsa::ALL {
                let wide = WideBvh::<Watertight>::build(&geometry, BvhQuality::Fast, LeafCluster::Off, isa).unwrap();
                let wide_mt =
                    WideBvh::<MollerTrumbore>::build(&geometry, BvhQuality::Fast, LeafCluster::Off, isa).unwrap();
                for batch in &batches {
                    let want: Vec<bool> = batch.iter().map(|r| list.occluded(r)).collect();
                    let alone: Vec<bool> = batch.iter().map(|r| wide.occluded(r)).collect();
                    assert_eq!(alone, want, "{name} {isa:?}: alone");
                    let mut got = vec![true; batch.len()];
                    wide.occluded_many(batch, &mut got);
                    assert_eq!(got, want, "{name} {isa:?}: {batch:?}");
                    let want: Vec<bool> = batch.iter().map(|r| list_mt.occluded(r)).collect();
                    let mut got = vec![true; batch.len()];
                    wide_mt.occluded_many(batch, &mut got);
                    assert_eq!(got, want, "{name} {isa:?} (Möller–Trumbore)");
                    some += want.iter().any(|&w| w) as usize;
                    all += want.iter().all(|&w| w) as usize;
                }
            }
            assert!(some > all + 100 && some > 200, "{name}: batches must mix occluded and free rays ({some}, {all})");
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
