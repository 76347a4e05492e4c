//! What an accelerator must check about a triangle hit before it accepts it: an alpha-masked
//! texel is a hole (glTF `alphaMode: MASK`), and a single-sided surface (glTF
//! `doubleSided: false`) is invisible from behind to rays that cull back faces.
//!
//! Every accelerator applies the same [`HitFilter`] to every candidate its intersector confirms,
//! during traversal (Embree's "intersection filter"): a rejected candidate is not a hit, so the
//! traversal goes on behind it. The filter is a function of the triangle, the barycentrics and the
//! ray's culling flag only — all bitwise equal across accelerators — so the identical-hits
//! contract holds with it. Scenes without masked or single-sided triangles have no filter and pay
//! one predictable branch per confirmed candidate.
//!
//! The alpha test samples the base-colour texture at level 0 (bilinear): it must not depend on
//! the ray's footprint, or two rays through the same point could disagree about a hole.

use std::sync::Arc;

use glam::Vec2;

use crate::texture::Texture;

/// A triangle flag: its material is alpha-masked.
const MASKED: u8 = 1;
/// A triangle flag: its material is single-sided.
const SINGLE_SIDED: u8 = 2;
/// `HitFilter::masked` of a triangle that is not masked.
const NOT_MASKED: u32 = u32::MAX;

/// The alpha of a masked material: `factor × vertex alpha × texture alpha`, compared with
/// `cutoff` (glTF 2.0 §3.9.4: opaque where alpha ≥ cutoff, fully transparent elsewhere).
#[derive(Clone, Debug)]
pub struct AlphaSource {
    /// The base-colour factor's alpha.
    pub factor: f32,
    /// The cutoff (glTF `alphaCutoff`, default 0.5).
    pub cutoff: f32,
    /// The texture whose channel `channel` (0..=3: R, G, B, A) multiplies the factor, if any:
    /// the base colour texture's alpha, or an alpha map's channel (MTL `map_d`).
    pub texture: Option<Arc<Texture>>,
    /// Which channel of `texture` is the alpha.
    pub channel: usize,
}

/// A masked triangle's per-vertex inputs of the alpha test: the texture coordinates the alpha
/// texture is read with (after the slot's texture transform: an affine map commutes with
/// barycentric interpolation, so transforming the vertices is exact) and the vertex alphas.
#[derive(Clone, Copy, Debug)]
struct MaskedTriangle {
    uv: [Vec2; 3],
    alpha: [f32; 3],
    source: u32,
}

/// The per-triangle checks of a geometry's hits (see the module docs).
#[derive(Clone, Debug, Default)]
pub struct HitFilter {
    /// Per triangle of the geometry: `MASKED | SINGLE_SIDED` bits.
    flags: Vec<u8>,
    /// Per triangle: its index in `tests`, or `NOT_MASKED` (empty when nothing is masked).
    masked: Vec<u32>,
    tests: Vec<MaskedTriangle>,
    sources: Vec<AlphaSource>,
}

impl HitFilter {
    /// A filter for `triangles` triangles that accepts every hit until told otherwise.
    pub fn new(triangles: usize) -> Self {
        HitFilter { flags: vec![0; triangles], ..Default::default() }
    }

    /// Adds an alpha source; returns its index for [`Self::mask`].
    pub fn add_source(&mut self, source: AlphaSource) -> u32 {
        self.sources.push(source);
        (self.sources.len() - 1) as u32
    }

    /// Marks triangle `prim` single-sided: culled for rays that cull back faces.
    pub fn single_sided(&mut self, prim: u32) {
        self.flags[prim as usize] |= SINGLE_SIDED;
    }

    /// Marks triangle `prim` alpha-masked by `source`, with its vertices' texture coordinates
    /// (transformed) and alphas.
    pub fn mask(&mut self, prim: u32, source: u32, uv: [Vec2; 3], alpha: [f32; 3]) {
        if self.masked.is_empty() {
            self.masked = vec![NOT_MASKED; self.flags.len()];
        }
        self.flags[prim as usize] |= MASKED;
        self.masked[prim as usize] = self.tests.len() as u32;
        self.tests.push(MaskedTriangle { uv, alpha, source });
    }

    /// True when no triangle is flagged: the filter can be dropped.
    pub fn is_empty(&self) -> bool {
        self.flags.iter().all(|&f| f == 0)
    }

    /// True when some triangle is alpha-masked.
    pub fn has_masks(&self) -> bool {
        !self.tests.is_empty()
    }

    /// Whether a confirmed hit on triangle `prim` at barycentrics `(u, v)` stands: false for a
    /// cut-out texel of a masked triangle, and for a single-sided triangle seen from behind when
    /// `cull_back_faces` (then `back_face()` — the triangle's winding normal against the ray — is
    /// asked; it is not computed for any other hit).
    #[inline(always)]
    pub fn accepts(&self, prim: u32, u: f32, v: f32, cull_back_faces: bool, back_face: impl FnOnce() -> bool) -> bool {
        // Triangles beyond the flags (a sphere's primitive index) are never filtered.
        let Some(&f) = self.flags.get(prim as usize) else { return true };
        if f == 0 {
            return true;
        }
        if f & SINGLE_SIDED != 0 && cull_back_faces && back_face() {
            return false;
        }
        f & MASKED == 0 || self.alpha_passes(prim, u, v)
    }

    /// The alpha test of masked triangle `prim` at `(u, v)`.
    #[cold]
    fn alpha_passes(&self, prim: u32, u: f32, v: f32) -> bool {
        let t = &self.tests[self.masked[prim as usize] as usize];
        let s = &self.sources[t.source as usize];
        let w = 1.0 - u - v;
        let mut alpha = s.factor * (t.alpha[0] * w + t.alpha[1] * u + t.alpha[2] * v);
        if let Some(tex) = &s.texture {
            alpha *= tex.sample(t.uv[0] * w + t.uv[1] * u + t.uv[2] * v)[s.channel.min(3)];
        }
        alpha >= s.cutoff
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Texels;

    /// A 2×1 texture: left texel transparent, right opaque.
    fn half_transparent() -> Arc<Texture> {
        Arc::new(
            Texture::from_texels("a", 2, 1, Texels::Linear8(vec![[255, 255, 255, 0], [255, 255, 255, 255]])).unwrap(),
        )
    }

    #[test]
    fn unflagged_hits_stand_and_spheres_are_never_filtered() {
        let f = HitFilter::new(3);
        assert!(f.is_empty());
        assert!(f.accepts(1, 0.2, 0.2, true, || panic!("no back-face test for unflagged triangles")));
        assert!(f.accepts(7, 0.2, 0.2, true, || true), "a primitive past the triangles");
    }

    #[test]
    fn single_sided_triangles_are_culled_from_behind_only_when_the_ray_culls() {
        let mut f = HitFilter::new(2);
        f.single_sided(0);
        assert!(!f.accepts(0, 0.1, 0.1, true, || true), "back face, culling ray");
        assert!(f.accepts(0, 0.1, 0.1, true, || false), "front face");
        assert!(f.accepts(0, 0.1, 0.1, false, || true), "back face, ray that does not cull");
        assert!(f.accepts(1, 0.1, 0.1, true, || true), "another triangle");
    }

    #[test]
    fn masked_texels_are_holes_by_factor_vertex_alpha_and_texture() {
        let mut f = HitFilter::new(1);
        let s = f.add_source(AlphaSource { factor: 1.0, cutoff: 0.5, texture: Some(half_transparent()), channel: 3 });
        // u runs along the texture: vertex 0 at u = 0, vertex 1 at u = 1, vertex 2 at u = 0.
        f.mask(0, s, [Vec2::new(0.0, 0.5), Vec2::new(1.0, 0.5), Vec2::new(0.0, 0.5)], [1.0; 3]);
        assert!(f.has_masks() && !f.is_empty());
        // Barycentric u = 0.1 → texture u = 0.1, inside the transparent texel: a hole.
        assert!(!f.accepts(0, 0.1, 0.0, false, || false));
        // u = 0.9 → the opaque texel: a hit.
        assert!(f.accepts(0, 0.9, 0.0, false, || false));
        // Half-way the bilinear alpha is exactly 0.5: at the cutoff, opaque (alpha ≥ cutoff).
        assert!(f.accepts(0, 0.5, 0.0, false, || false));
        // Factor, vertex alpha and texture multiply: at vertex 1 (texture u = 1, the repeat's seam,
        // texture alpha 0.5) 0.5 · 0.9 · 0.5 = 0.225 < 0.5.
        let mut g = HitFilter::new(1);
        let s = g.add_source(AlphaSource { factor: 0.5, cutoff: 0.5, texture: Some(half_transparent()), channel: 3 });
        g.mask(0, s, [Vec2::new(0.0, 0.5), Vec2::new(1.0, 0.5), Vec2::new(0.0, 0.5)], [1.0, 0.9, 1.0]);
        assert!(!g.accepts(0, 1.0, 0.0, false, || false));
        // Without a texture, the factor and vertex alpha alone.
        let mut h = HitFilter::new(1);
        let s = h.add_source(AlphaSource { factor: 1.0, cutoff: 0.5, texture: None, channel: 3 });
        h.mask(0, s, [Vec2::ZERO; 3], [0.0, 1.0, 1.0]);
        assert!(!h.accepts(0, 0.2, 0.2, false, || false), "alpha 0.4");
        assert!(h.accepts(0, 0.4, 0.4, false, || false), "alpha 0.8");
    }
}
