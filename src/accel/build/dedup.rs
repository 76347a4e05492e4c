//! The build's guards against degenerate input: exact duplicate triangles left out, and groups
//! of bitwise-identical boxes given distinct stand-ins for PLOC.

use glam::Vec3A;
use obvhs::aabb::Aabb;

use super::morton::MortonKeys;
use crate::geometry::Geometry;

/// Gives the boxes of each group (bitwise-identical boxes, from [`super::keys::duplicate_groups`]) distinct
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
        hittable.par_iter().map(|&i| aabb_of_triangle(&geometry.triangles.at(i as usize))).collect();
    // Equal triangles have equal boxes: one grouping by box finds both the duplicates (within a
    // box group) and the identical boxes PLOC needs separated (see `separate_identical_boxes`).
    // Found from the Morton order the leaf clusters are cut from (room for the spheres' indices).
    let mut morton = MortonKeys::new(&aabbs, aabbs.len() + geometry.spheres.len());
    let box_groups = morton.equal_box_groups(&aabbs);
    let tri_key = |k: u32| -> [u32; 9] {
        let t = geometry.triangles.at(hittable[k as usize] as usize);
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

pub(crate) fn aabb_of_triangle(v: &[Vec3A; 3]) -> Aabb {
    Aabb::new(v[0].min(v[1]).min(v[2]), v[0].max(v[1]).max(v[2]))
}
