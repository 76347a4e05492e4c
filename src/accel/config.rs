//! What to build: the structure, the intersector and the BVH build options, with the defaults
//! each structure is built with unless one is asked for.

use crate::intersect::IntersectorKind;

/// Which accelerator structure to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AccelKind {
    /// Test every primitive ([`crate::accel::ListAccelerator`]).
    List,
    /// The BVH2 or CWBVH layout of an obvhs tree with our traversal
    /// ([`crate::accel::BvhAccelerator`]).
    Bvh,
    /// The same tree queried through obvhs's own traversal ([`crate::accel::ObvhsTraversal`]);
    /// for comparison only, it does not keep the identical-hits contract for every ray.
    BvhObvhs,
    /// The obvhs tree collapsed into 4/8-wide nodes with SIMD box tests
    /// ([`crate::accel::WideBvh`]).
    BvhWide,
    /// Decide from the scene's size ([`AccelKind::resolve`]).
    #[default]
    Auto,
}

/// `auto` uses the list up to this many primitives and the wide BVH above: the list wins only
/// while a ray's O(n) tests cost less than a tree's set-up and root test (BENCHMARKS.md, "Choice
/// of `auto`").
pub const AUTO_LIST_MAX_PRIMITIVES: usize = 2;

/// The build of the wide BVH unless one is asked for: with the SAH-optimal collapse `fast` traces
/// as fast as `medium` and builds faster; `auto` (the binned SAH on uniform meshes below 10⁶
/// primitives) traced 3–6 % faster on the bunny but built slower, so it is not the default
/// (BENCHMARKS.md, "Tuned constants").
pub const WIDE_DEFAULT_QUALITY: BvhQuality = BvhQuality::Fast;

/// The leaf-cluster size of [`LeafCluster::Auto`] for scenes of at least
/// [`AUTO_LEAF_CLUSTER_MIN_PRIMS`] primitives: a faster build that traces as fast on meshes of a
/// million triangles and slower on smaller ones (BENCHMARKS.md, "Tuned constants").
pub const AUTO_LEAF_CLUSTER: u32 = 16;

/// Smallest scene (hittable primitives) that [`LeafCluster::Auto`] builds over leaf clusters.
pub const AUTO_LEAF_CLUSTER_MIN_PRIMS: usize = 1_000_000;

/// Largest leaf-cluster size.
pub const MAX_LEAF_CLUSTER: u32 = 64;

impl AccelKind {
    /// Every concrete structure (not `Auto`), for tests and stress runs that cover them all.
    pub const ALL: &'static [AccelKind] = &[AccelKind::List, AccelKind::Bvh, AccelKind::BvhWide];

    /// The concrete structure for a scene of `primitives` primitives: `auto` picks the list up to
    /// [`AUTO_LIST_MAX_PRIMITIVES`], else the wide BVH; any other kind is itself.
    pub fn resolve(self, primitives: usize) -> AccelKind {
        match self {
            AccelKind::Auto if primitives <= AUTO_LIST_MAX_PRIMITIVES => AccelKind::List,
            AccelKind::Auto => AccelKind::BvhWide,
            k => k,
        }
    }

    /// The build this structure uses unless one is asked for: the wide BVH's
    /// [`WIDE_DEFAULT_QUALITY`] (for `auto` too, which picks it for any scene a BVH serves),
    /// otherwise [`BvhOptions::default`]'s.
    pub fn default_quality(self) -> BvhQuality {
        match self {
            AccelKind::BvhWide | AccelKind::Auto => WIDE_DEFAULT_QUALITY,
            AccelKind::List | AccelKind::Bvh | AccelKind::BvhObvhs => BvhOptions::default().quality,
        }
    }

    /// The `--accel` name.
    pub fn name(self) -> &'static str {
        match self {
            AccelKind::List => "list",
            AccelKind::Bvh => "bvh",
            AccelKind::BvhObvhs => "bvh-obvhs",
            AccelKind::BvhWide => "bvh-wide",
            AccelKind::Auto => "auto",
        }
    }
}

impl std::str::FromStr for AccelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "list" => Ok(AccelKind::List),
            "bvh" => Ok(AccelKind::Bvh),
            "bvh-obvhs" => Ok(AccelKind::BvhObvhs),
            "bvh-wide" => Ok(AccelKind::BvhWide),
            "auto" => Ok(AccelKind::Auto),
            _ => Err(format!("unknown accelerator '{s}' (expected list, bvh, bvh-obvhs, bvh-wide or auto)")),
        }
    }
}

/// The node layout of a [`crate::accel::BvhAccelerator`]. BVH2 is the default: faster on camera
/// rays, the rays a render shoots most, and builds faster; CWBVH was faster on the shadow and
/// incoherent rays of the scanned meshes only (BENCHMARKS.md, "Layout and preset").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BvhLayout {
    /// obvhs's binary BVH (SAH leaf collapse, up to 8 primitives per leaf) in 64-byte pair nodes.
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

/// The BVH build: obvhs's presets (`BvhBuildParams::*_build`: PLOC and reinsertion), our binned
/// SAH build (`accel/build/sah.rs`) with or without spatial pre-splits, or a choice between them
/// from the scene ([`BvhQuality::resolve`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BvhQuality {
    /// PLOC with search distance 1, no reinsertion.
    Fastest,
    /// PLOC search 6, 2 % reinsertion.
    Fast,
    /// PLOC search 14, 5 % reinsertion (+10 % after the leaf collapse).
    #[default]
    Medium,
    /// PLOC search 24, 20 % reinsertion, 128-bit Morton codes, spatial pre-splits of large triangles.
    Slow,
    /// Top-down binned SAH (Wald 2007), one reference per primitive.
    Sah,
    /// The binned SAH over spatially pre-split references: the boxes of large triangles clipped
    /// into pieces (obvhs's `split_aabbs_preset`; Karras, Aila 2013 sec. 4.1).
    SahSplit,
    /// Decided per scene ([`BvhQuality::resolve`]).
    Auto,
}

/// Scenes of at least this many hittable primitives: `auto` builds obvhs's `fast` PLOC tree (over
/// leaf clusters by default), which builds faster there and traces as fast on the scanned meshes
/// such scenes mostly are (BENCHMARKS.md, "Tuned constants").
pub const AUTO_SAH_MAX_PRIMS: usize = 1_000_000;

/// `auto` keeps obvhs's `fast` PLOC tree when at least this share of the triangles' summed box
/// area is in boxes larger than [`LARGE_BOX_FACTOR`] times the mean
/// ([`SceneSpread::large_box_share`]): a few large triangles among many small ones
/// (architecture), where PLOC with reinsertion gave the better tree than the binned SAH, with or
/// without pre-splits; below it (uniformly tessellated meshes, next to 0) the binned SAH's tree
/// was the better one (BENCHMARKS.md, "Tuned constants").
pub const AUTO_PLOC_MIN_LARGE_SHARE: f32 = 0.25;

/// A triangle box is "large" for [`SceneSpread::large_box_share`] above this many times the mean
/// box area — the size from which obvhs's pre-splits (`split_aabbs_preset`) consider splitting.
pub const LARGE_BOX_FACTOR: f32 = 3.0;

/// The cheap scene statistics `auto` decides from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSpread {
    /// Hittable primitives.
    pub primitives: usize,
    /// The share (0..=1) of the triangles' summed box surface area held by boxes larger than
    /// [`LARGE_BOX_FACTOR`] times the mean: how much of the scene the triangle size spread puts
    /// in large triangles. Independent of the tessellation density of a uniform mesh (0 there).
    pub large_box_share: f32,
}

impl BvhQuality {
    /// Every concrete build, fastest first (not `auto`).
    pub const ALL: [BvhQuality; 6] = [
        BvhQuality::Fastest,
        BvhQuality::Fast,
        BvhQuality::Medium,
        BvhQuality::Slow,
        BvhQuality::Sah,
        BvhQuality::SahSplit,
    ];

    /// The `--bvh-quality` name.
    pub fn name(self) -> &'static str {
        match self {
            BvhQuality::Fastest => "fastest",
            BvhQuality::Fast => "fast",
            BvhQuality::Medium => "medium",
            BvhQuality::Slow => "slow",
            BvhQuality::Sah => "sah",
            BvhQuality::SahSplit => "sah-split",
            BvhQuality::Auto => "auto",
        }
    }

    /// The concrete build for a scene: `auto` takes obvhs's `fast` from [`AUTO_SAH_MAX_PRIMS`]
    /// primitives on and when the large boxes' share is at least [`AUTO_PLOC_MIN_LARGE_SHARE`],
    /// else the binned SAH (`sah-split` is never chosen: it traced no faster where measured);
    /// any other is itself.
    pub fn resolve(self, scene: SceneSpread) -> BvhQuality {
        match self {
            BvhQuality::Auto if scene.primitives >= AUTO_SAH_MAX_PRIMS => BvhQuality::Fast,
            BvhQuality::Auto if scene.large_box_share >= AUTO_PLOC_MIN_LARGE_SHARE => BvhQuality::Fast,
            BvhQuality::Auto => BvhQuality::Sah,
            q => q,
        }
    }

    /// Whether this is our binned SAH build.
    pub fn is_binned_sah(self) -> bool {
        matches!(self, BvhQuality::Sah | BvhQuality::SahSplit)
    }
}

impl std::str::FromStr for BvhQuality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        BvhQuality::ALL.into_iter().chain([BvhQuality::Auto]).find(|k| k.name() == s).ok_or_else(|| {
            format!("unknown BVH quality '{s}' (expected fastest, fast, medium, slow, sah, sah-split or auto)")
        })
    }
}

/// Whether the wide BVH's PLOC build runs over leaf clusters: small groups of primitives close
/// on a Morton curve, each split by the SAH below (`accel/build/cluster.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LeafCluster {
    /// [`AUTO_LEAF_CLUSTER`] for scenes of at least [`AUTO_LEAF_CLUSTER_MIN_PRIMS`] primitives,
    /// else none.
    #[default]
    Auto,
    /// PLOC over single primitives.
    Off,
    /// Clusters of at most this many primitives (2..=[`MAX_LEAF_CLUSTER`]).
    Size(u32),
}

impl LeafCluster {
    /// From the `--bvh-leaf-cluster` value: 1 = none, 2..=64 a size.
    pub fn from_size(n: u32) -> Result<LeafCluster, String> {
        match n {
            1 => Ok(LeafCluster::Off),
            2..=MAX_LEAF_CLUSTER => Ok(LeafCluster::Size(n)),
            _ => Err(format!("leaf-cluster size {n} is out of range (1 = none, 2..={MAX_LEAF_CLUSTER})")),
        }
    }

    /// The cluster size for a build over `primitives` primitives (1: none; a size beyond
    /// [`MAX_LEAF_CLUSTER`] is taken as that).
    pub fn size_for(self, primitives: usize) -> usize {
        match self {
            LeafCluster::Auto if primitives >= AUTO_LEAF_CLUSTER_MIN_PRIMS => AUTO_LEAF_CLUSTER as usize,
            LeafCluster::Auto | LeafCluster::Off => 1,
            LeafCluster::Size(n) => n.clamp(1, MAX_LEAF_CLUSTER) as usize,
        }
    }
}

/// How to build a BVH. Default: BVH2 with obvhs's medium preset, leaf clusters by the default
/// policy; the wide BVH's own default preset is [`WIDE_DEFAULT_QUALITY`]
/// ([`AccelKind::default_quality`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize)]
pub struct BvhOptions {
    /// Node layout ([`crate::accel::BvhAccelerator`] only).
    pub layout: BvhLayout,
    /// Build preset.
    pub quality: BvhQuality,
    /// Leaf clusters ([`crate::accel::WideBvh`] only).
    pub leaf_cluster: LeafCluster,
}

impl std::fmt::Display for BvhOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.layout.name(), self.quality.name())
    }
}

/// How to build the accelerator of a render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelConfig {
    /// The structure.
    pub kind: AccelKind,
    /// The triangle test.
    pub intersector: IntersectorKind,
    /// Layout and build options when the structure is a BVH.
    pub bvh: BvhOptions,
}

impl Default for AccelConfig {
    /// `auto` (the wide BVH for any scene a BVH serves) with its preset,
    /// [`AccelKind::default_quality`].
    fn default() -> Self {
        let kind = AccelKind::default();
        AccelConfig {
            kind,
            intersector: IntersectorKind::default(),
            bvh: BvhOptions { quality: kind.default_quality(), ..BvhOptions::default() },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaf_cluster_sizes() {
        assert_eq!(LeafCluster::from_size(1), Ok(LeafCluster::Off));
        assert_eq!(LeafCluster::from_size(16), Ok(LeafCluster::Size(16)));
        assert!(LeafCluster::from_size(0).is_err() && LeafCluster::from_size(65).is_err());
        assert_eq!(LeafCluster::Auto.size_for(AUTO_LEAF_CLUSTER_MIN_PRIMS - 1), 1);
        assert_eq!(LeafCluster::Auto.size_for(AUTO_LEAF_CLUSTER_MIN_PRIMS), AUTO_LEAF_CLUSTER as usize);
        assert_eq!(LeafCluster::Off.size_for(usize::MAX), 1);
        assert_eq!(LeafCluster::Size(5).size_for(3), 5);
    }

    /// `auto`'s choices on the statistics of the scenes it was tuned on (worked out from the
    /// files independently of the renderer: Sponza 66,454 triangles, large-box share 0.795; the
    /// bunny 69,451, 0.015; the knot 1,000,000, 0.000) and at the thresholds.
    #[test]
    fn auto_quality_by_scene_statistics() {
        let q = |primitives, large_box_share| BvhQuality::Auto.resolve(SceneSpread { primitives, large_box_share });
        assert_eq!(q(66_454, 0.795), BvhQuality::Fast);
        assert_eq!(q(69_451, 0.015), BvhQuality::Sah);
        assert_eq!(q(1_000_000, 0.0), BvhQuality::Fast);
        assert_eq!(q(1_000_000, 0.9), BvhQuality::Fast, "from AUTO_SAH_MAX_PRIMS on, whatever the spread");
        assert_eq!(q(999_999, AUTO_PLOC_MIN_LARGE_SHARE), BvhQuality::Fast);
        assert_eq!(q(999_999, 0.249), BvhQuality::Sah);
        assert_eq!(BvhQuality::Sah.resolve(SceneSpread { primitives: 5, large_box_share: 1.0 }), BvhQuality::Sah);
        assert_eq!("auto".parse::<BvhQuality>(), Ok(BvhQuality::Auto));
        assert_eq!("sah-split".parse::<BvhQuality>(), Ok(BvhQuality::SahSplit));
        assert!(!BvhQuality::ALL.contains(&BvhQuality::Auto));
    }

    #[test]
    fn auto_resolves_by_size() {
        assert_eq!(AccelKind::Auto.resolve(AUTO_LIST_MAX_PRIMITIVES), AccelKind::List);
        assert_eq!(AccelKind::Auto.resolve(AUTO_LIST_MAX_PRIMITIVES + 1), AccelKind::BvhWide);
        assert_eq!(AccelKind::Bvh.resolve(1), AccelKind::Bvh);
    }
}
