//! The obvhs build pipeline: the hittable primitives' boxes, the degenerate-input guards, PLOC
//! (over single primitives or over leaf clusters) and reinsertion; and, for the BVH2 layout,
//! obvhs's SAH leaf collapse.

use std::time::{Duration, Instant};

use obvhs::aabb::Aabb;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::bvh2::{leaf_collapser, Bvh2};
use obvhs::ploc::PlocBuilder;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use super::cluster::LeafClusters;
use super::dedup::{
    aabb_of_triangle, distinct_hittable_triangles, separate_identical_boxes, DistinctTriangles,
    MAX_GROUP_FOR_REINSERTION, MAX_GROUP_WITHOUT_STAND_INS,
};
use super::keys::{box_key, duplicate_groups};
use super::sah::binned_sah;
use crate::accel::config::{BvhQuality, LeafCluster, SceneSpread, LARGE_BOX_FACTOR};
use crate::accel::report::BuildStages;
use crate::geometry::Geometry;
use crate::intersect::BLOCK_LANES;

/// obvhs's BVH2 over a geometry's hittable primitives: what every obvhs-based layout is built
/// from ([`crate::accel::BvhAccelerator`], [`crate::accel::WideBvh`]).
pub struct Bvh2Build {
    /// The tree (`nodes[0]` the root; empty when nothing is hittable). Leaf primitives are
    /// build-primitive indices (`primitive_indices`): `k < tri_ids.len()` is triangle
    /// `tri_ids[k]`, the next ones the spheres `sphere_ids`.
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
    /// The stages so far.
    pub stages: BuildStages,
    /// The build used: the one asked for, or what `auto` resolved to for this scene.
    pub quality: BvhQuality,
    /// The factor (0 or 1) the reinsertion's batch ratio was scaled by ([`ploc_reinserted`]);
    /// the leaf collapse's second reinsertion takes the same.
    reinsertion_scale: f32,
}

/// obvhs's parameters of a preset.
pub fn preset_params(quality: BvhQuality) -> BvhBuildParams {
    match quality {
        BvhQuality::Fastest => BvhBuildParams::fastest_build(),
        BvhQuality::Fast => BvhBuildParams::fast_build(),
        BvhQuality::Slow => BvhBuildParams::slow_build(),
        // The binned SAH trees share medium's leaf collapse and reinsertion (BVH2 layout).
        BvhQuality::Sah | BvhQuality::Medium | BvhQuality::Auto => BvhBuildParams::medium_build(),
        BvhQuality::SahSplit => BvhBuildParams { pre_split: true, ..BvhBuildParams::medium_build() },
    }
}

/// Builds obvhs's BVH2 with `quality`'s preset, one primitive per leaf: PLOC over the primitive
/// boxes (triangles, then spheres, then pre-split pieces — obvhs's PLOC stores `indices[i]` in leaf
/// i and later stages read `primitive_indices[leaf.first_index]`, which is only consistent when
/// every original primitive k sits at position k), then reinsertion. The degenerate-input guards
/// ([`distinct_hittable_triangles`], [`separate_identical_boxes`]) live here, once, for every
/// layout built on the tree.
///
/// With leaf clusters (`leaf_cluster` resolving to a size > 1, and no pre-splits): PLOC and the
/// reinsertion run over [`LeafClusters`] of at most that many primitives instead of single
/// primitives, and each cluster's leaf is then replaced by an SAH-split subtree with leaves of
/// ≤ [`BLOCK_LANES`] primitives ([`LeafClusters::expand_leaves`]; obvhs's cached parent links are
/// stale after that, which the wide collapse does not read, so [`collapse_leaves`] refuses such a
/// tree).
pub fn build_bvh2(geometry: &Geometry, quality: BvhQuality, leaf_cluster: LeafCluster, max_leaf: usize) -> Bvh2Build {
    let mut stages = BuildStages::default();
    let clock = Instant::now();
    let DistinctTriangles { tri_ids, mut aabbs, box_groups, mut morton } = distinct_hittable_triangles(geometry);
    stages.boxes = clock.elapsed();
    let sphere_ids: Vec<u32> = (0..geometry.spheres.len())
        .filter(|&j| geometry.spheres[j].is_valid())
        .map(|j| geometry.sphere_prim(j))
        .collect();
    let (n_tri, n_spheres) = (tri_ids.len(), sphere_ids.len());
    let first_sphere = geometry.triangles.len() as u32;
    let mut indices: Vec<u32> = (0..n_tri as u32).collect();
    let start = Instant::now();
    let quality = match quality {
        BvhQuality::Auto => quality.resolve(scene_spread(&aabbs, n_spheres)),
        q => q,
    };
    let params = preset_params(quality);
    if params.pre_split && n_tri > 0 {
        // obvhs's spatial pre-splits (`build_*_from_tris` does the same): large triangles get
        // several clipped boxes, all mapping back to the one triangle.
        let tris: Vec<Triangle> = tri_ids
            .iter()
            .map(|&i| {
                let [v0, v1, v2] = geometry.triangles.at(i as usize);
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
    let done = |tri_ids, bvh2, leaf_cluster, stages, reinsertion_scale| Bvh2Build {
        bvh2,
        tri_ids,
        sphere_ids,
        magnitude,
        core_build: start.elapsed(),
        leaf_cluster,
        stages,
        quality,
        reinsertion_scale,
    };
    if aabbs.is_empty() {
        return done(tri_ids, Bvh2::default(), 1, stages, 1.0);
    }
    if quality.is_binned_sah() {
        // No stand-ins for identical boxes: equal centres are halved by count (`sah.rs`).
        drop((box_groups, morton));
        let clock = Instant::now();
        let mut bvh2 = binned_sah(aabbs, indices, max_leaf, BLOCK_LANES as u32);
        bvh2.uses_spatial_splits = params.pre_split;
        stages.ploc = clock.elapsed();
        return done(tri_ids, bvh2, 1, stages, 1.0);
    }
    let leaf_cluster = leaf_cluster.size_for(aabbs.len());
    if leaf_cluster > 1 && !params.pre_split && aabbs.len() > leaf_cluster {
        let clock = Instant::now();
        morton.insert(&aabbs[n_tri..], n_tri as u32);
        // The triangles' boxes (and the identity order) are freed before the clusters are made:
        // they recompute the boxes where they need them, so that no array of a box per
        // triangle (the build's largest temporary) is alive while the tree is built.
        let other_boxes = aabbs.split_off(n_tri);
        drop((aabbs, indices));
        let box_of = |k: u32| match (k as usize).checked_sub(n_tri) {
            None => aabb_of_triangle(&geometry.triangles.at(tri_ids[k as usize] as usize)),
            Some(j) => other_boxes[j],
        };
        let clusters = LeafClusters::new(box_of, morton, leaf_cluster);
        let m = clusters.boxes.len();
        let groups = duplicate_groups(m, |c| box_key(&clusters.boxes[c]));
        stages.clusters = clock.elapsed();
        let clock = Instant::now();
        let (mut bvh2, scale) = ploc_reinserted(clusters.boxes.clone(), (0..m as u32).collect(), Some(groups), &params);
        stages.ploc = clock.elapsed();
        let clock = Instant::now();
        clusters.expand_leaves(&mut bvh2, BLOCK_LANES as u32, box_of);
        stages.expand = clock.elapsed();
        return done(tri_ids, bvh2, leaf_cluster, stages, scale);
    }
    // Without pre-splits, leaf i holds primitive i, so builder boxes can be swapped for
    // stand-ins and the true ones put back before anything reads them.
    let groups = (!params.pre_split).then(|| {
        // Triangle groups from above; sphere groups (few spheres: only the built-in scenes have any)
        // among themselves, at their positions after the triangles.
        let sphere_groups = duplicate_groups(n_spheres, |j| box_key(&aabbs[n_tri + j]));
        let mut groups = box_groups;
        groups.extend(sphere_groups.into_iter().map(|g| g.into_iter().map(|j| j + n_tri as u32).collect()));
        groups
    });
    let clock = Instant::now();
    let (mut bvh2, scale) = ploc_reinserted(aabbs, indices, groups, &params);
    stages.ploc = clock.elapsed();
    bvh2.uses_spatial_splits = params.pre_split;
    done(tri_ids, bvh2, 1, stages, scale)
}

/// What `auto` decides from ([`SceneSpread`]): the primitive count (the triangles' boxes
/// `aabbs` and `n_spheres` spheres) and the share of the triangle boxes' summed area in boxes
/// larger than [`LARGE_BOX_FACTOR`] times the mean (half areas throughout; two passes).
fn scene_spread(aabbs: &[Aabb], n_spheres: usize) -> SceneSpread {
    use rayon::prelude::*;
    let sum: f64 = aabbs.par_iter().map(|b| b.half_area() as f64).sum();
    let large = if aabbs.is_empty() || !(sum > 0.0 && sum.is_finite()) {
        0.0
    } else {
        let cut = LARGE_BOX_FACTOR as f64 * sum / aabbs.len() as f64;
        let large: f64 = aabbs.par_iter().map(|b| b.half_area() as f64).filter(|&a| a > cut).sum();
        (large / sum) as f32
    };
    SceneSpread { primitives: aabbs.len() + n_spheres, large_box_share: large }
}

/// obvhs's SAH leaf collapse of a tree from [`build_bvh2`] without leaf clusters (up to the
/// preset's leaf size), a second reinsertion and depth-first reordering: the BVH2 layout's tree.
/// (The CWBVH conversion and the wide BVH start from the uncollapsed tree.)
pub fn collapse_leaves(tree: &mut Bvh2Build) {
    assert_eq!(tree.leaf_cluster, 1, "the leaf collapse needs obvhs's parent links, which leaf clusters leave stale");
    if tree.bvh2.nodes.is_empty() {
        return;
    }
    let params = preset_params(tree.quality);
    let clock = Instant::now();
    let bvh2 = &mut tree.bvh2;
    leaf_collapser::collapse(bvh2, params.max_prims_per_leaf.clamp(1, 255), params.collapse_traversal_cost);
    ReinsertionOptimizer::default().run(
        bvh2,
        params.reinsertion_batch_ratio
            * params.post_collapse_reinsertion_batch_ratio_multiplier
            * tree.reinsertion_scale,
        None,
    );
    if std::env::var_os("PRT_NO_REORDER").is_none() {
        bvh2.reorder_in_stack_traversal_order();
    }
    tree.stages.collapse = clock.elapsed();
    tree.core_build += tree.stages.collapse;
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
            // neighbours and merge at once. Leaving them (e.g. the pairs of halves of axis-aligned
            // quads) also spares the refit of the whole tree.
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
    let reinsertion_scale = if largest_group > MAX_GROUP_FOR_REINSERTION { 0.0 } else { 1.0 };
    ReinsertionOptimizer::default().run(&mut bvh2, params.reinsertion_batch_ratio * reinsertion_scale, None);
    (bvh2, reinsertion_scale)
}
