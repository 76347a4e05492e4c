//! Area lights: the emissive triangles of a scene's meshes, sampled for direct light.
//!
//! A triangle whose material emits (MTL `Ke` × `map_Ke`, glTF `emissiveFactor` ×
//! `emissiveTexture` × `KHR_materials_emissive_strength`) radiates `L_e` (W·m⁻²·sr⁻¹ per channel)
//! from its front face — the side its winding's geometric normal `(p1 − p0) × (p2 − p0)` points
//! to — and from both faces when the material is double-sided (glTF `doubleSided`; OBJ materials
//! are double-sided). Unlit materials (KHR_materials_unlit, MTL `illum 0`) show a colour but light
//! nothing: they are not area lights.
//!
//! **Estimator** (distribution ray tracing, Cook, Porter, Carpenter 1984; pbrt-v4 §12.2 and
//! §13.2's light sampling without MIS): every emissive triangle `k` is chosen with probability
//! `P_k ∝` its power `π·A_k·Y(L̄_e,k)` (× 2 when two-sided; `Y` the Rec. 709 luminance, `L̄_e` the
//! mean emission over the triangle), then a point `q` of it uniformly by area (Heitz 2019's map,
//! [`uniform_triangle`]), which is a direction `ω` from the shading point `p` with solid-angle
//! density `P_k · |q − p|² / (A_k·|cos θ_l|)` ([`area_to_solid_angle_pdf`]). One 2-D sample `u`
//! both chooses and places: `u.x` chooses the triangle and is remapped within its share of the
//! CDF, so `N × N` stratified samples of the unit square stay stratified over the whole light
//! set. `L_e` is read at `q`'s own texture coordinates.

use super::punctual::LightSample;
use crate::color::Color;
use crate::geometry::{triangle_defect, Bounds, Mesh};
use crate::material::{AlphaMode, Material, SurfacePoint};
use crate::sampling::{area_to_solid_angle_pdf, uniform_triangle, Distribution1D};
use glam::{Vec2, Vec3A, Vec4};

/// One emissive triangle, in world space.
#[derive(Clone, Debug)]
struct Emitter {
    /// First vertex and the edges to the other two: `q = p0 + b1·e1 + b2·e2`.
    p0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    /// Unit normal of the front face (the winding's).
    normal: Vec3A,
    /// Area.
    area: f32,
    /// Emits from both faces.
    two_sided: bool,
    /// The material's emission factor (× strength), times its constant coverage for BLEND.
    le: Color,
    /// The material when `L_e` varies over the triangle (an emission texture, or a texture that
    /// cuts out or blends it); `None` for a constant `le`.
    textured: Option<u32>,
    /// Both uv sets at the three vertices (zero where the mesh has none), for `textured`.
    uv: [[Vec2; 3]; 2],
}

/// The emissive triangles of a scene with their power-proportional selection distribution.
#[derive(Clone, Debug)]
pub struct AreaLights {
    emitters: Vec<Emitter>,
    select: Distribution1D,
    bounds: Bounds,
    all_one_sided: bool,
}

/// A direction towards an area light from a shading point: the [`LightSample`] whose `irradiance`
/// is the one-sample estimate `L_e / pdf` (so that `irradiance · f_r · cos θ` estimates the light's
/// reflected radiance), or why there is none.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaLightSample {
    /// A sample to trace a shadow ray for.
    Light(LightSample),
    /// The sampled point faces away from the shading point (one-sided emitter seen from behind,
    /// or seen edge-on), or emits nothing there: no shadow ray.
    Facing,
}

/// Points per axis of the grid the mean emission of a textured triangle is measured on.
const MEAN_GRID: u32 = 4;

/// The selection weight of a textured triangle is at least this fraction of what its factor alone
/// would give, so that emissive texels the mean's grid missed keep a non-zero probability.
const TEXTURED_FLOOR: f32 = 0.05;

impl AreaLights {
    /// The emitters of `meshes` (already in world space) with `materials`; `None` when no
    /// triangle emits. Triangles that cannot be hit (zero area, non-finite) are left out, as
    /// from the accelerator.
    pub fn gather(meshes: &[Mesh], materials: &[Material]) -> Option<AreaLights> {
        let mut emitters = Vec::new();
        let mut power = Vec::new();
        for mesh in meshes {
            let Some(m) = materials.get(mesh.material as usize) else { continue };
            if !is_emitter(m) {
                continue;
            }
            let textured = m.maps.emission.is_some() || varies_coverage(m);
            let coverage = match m.alpha_mode {
                AlphaMode::Blend if !textured => m.alpha,
                AlphaMode::Mask { cutoff } if !textured && m.alpha < cutoff => 0.0,
                _ => 1.0,
            };
            let le = m.emission * coverage;
            for (i, idx) in mesh.indices.iter().enumerate() {
                let tri = mesh.world_triangle(i);
                if triangle_defect(&tri).is_some() {
                    continue;
                }
                let [p0, p1, p2] = tri;
                let (e1, e2) = (p1 - p0, p2 - p0);
                let cross = e1.cross(e2);
                let area = 0.5 * cross.length();
                let uv_of = |set: &[Vec2]| {
                    if set.is_empty() {
                        [Vec2::ZERO; 3]
                    } else {
                        idx.map(|k| set[k as usize])
                    }
                };
                let e = Emitter {
                    p0,
                    e1,
                    e2,
                    normal: cross.normalize(),
                    area,
                    two_sided: m.double_sided,
                    le,
                    textured: textured.then_some(mesh.material),
                    uv: [uv_of(&mesh.uvs), uv_of(&mesh.uvs1)],
                };
                let mean = if textured { e.mean_emission(materials) } else { le };
                let mut y = mean.luminance();
                if textured {
                    y = y.max(TEXTURED_FLOOR * le.luminance());
                }
                if !(y > 0.0) || !(area > 0.0) || !area.is_finite() {
                    continue;
                }
                power.push(std::f32::consts::PI * area * y * if e.two_sided { 2.0 } else { 1.0 });
                emitters.push(e);
            }
        }
        if emitters.is_empty() {
            return None;
        }
        let mut bounds = Bounds::EMPTY;
        for e in &emitters {
            bounds.grow(e.p0);
            bounds.grow(e.p0 + e.e1);
            bounds.grow(e.p0 + e.e2);
        }
        let all_one_sided = emitters.iter().all(|e| !e.two_sided);
        Some(AreaLights { select: Distribution1D::new(&power), emitters, bounds, all_one_sided })
    }

    /// Emissive triangles.
    pub fn len(&self) -> usize {
        self.emitters.len()
    }

    /// Never: a light set has at least one triangle.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The total emitted power `Σ π·A·Y(L̄_e)` (× 2 for two-sided triangles), W (luminance).
    pub fn power(&self) -> f32 {
        (self.select.integral() * self.select.len() as f64) as f32
    }

    /// World bounds of every emissive triangle.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// True when nothing of the light set can reach a point at `p` whose surface (unit geometric
    /// normal `ng`, on the side light arrives from) is `ng`: every emitter lies on or below the
    /// surface's plane. Cheap (the eight corners of the set's bounds), conservative.
    #[inline]
    pub fn below_horizon(&self, p: Vec3A, ng: Vec3A) -> bool {
        let (lo, hi) = (self.bounds.min - p, self.bounds.max - p);
        // The corner of the box farthest along ng.
        let far = Vec3A::select(ng.cmpge(Vec3A::ZERO), hi, lo);
        far.dot(ng) <= 0.0
    }

    /// True when every emitter is one-sided.
    pub fn all_one_sided(&self) -> bool {
        self.all_one_sided
    }

    /// A direction from `p` towards the light set for `u` in [0, 1)² (see the module's
    /// estimator), reading textured emission through `materials`.
    #[inline]
    pub fn sample(&self, materials: &[Material], p: Vec3A, u: Vec2) -> AreaLightSample {
        let (k, rest) = self.select.sample_discrete(u.x);
        let pmf = self.select.pmf(k);
        let e = &self.emitters[k];
        let [_, b1, b2] = uniform_triangle(Vec2::new(rest, u.y));
        let q = e.p0 + e.e1 * b1 + e.e2 * b2;
        let d = q - p;
        let dist2 = d.length_squared();
        if !(dist2 > 0.0) {
            return AreaLightSample::Facing;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        // θ_l at the light: the front face looks back along −wi.
        let cos_light = -wi.dot(e.normal);
        if cos_light == 0.0 || (!e.two_sided && cos_light < 0.0) || !cos_light.is_finite() {
            return AreaLightSample::Facing;
        }
        let le = match e.textured {
            None => e.le,
            Some(mi) => e.emission_at(&materials[mi as usize], b1, b2),
        };
        if le.is_black() {
            return AreaLightSample::Facing;
        }
        let pdf = pmf * area_to_solid_angle_pdf(e.area, dist2, cos_light);
        AreaLightSample::Light(LightSample { wi, distance: dist, irradiance: le / pdf })
    }

    /// The solid-angle density with which [`Self::sample`] picks the point `q` of emitter `k` from
    /// `p` (for tests and diagnostics): `P_k · |q − p|² / (A_k·|cos θ_l|)`.
    pub fn pdf(&self, k: usize, p: Vec3A, q: Vec3A) -> f32 {
        let e = &self.emitters[k];
        let d = q - p;
        let cos = -d.normalize().dot(e.normal);
        self.select.pmf(k) * area_to_solid_angle_pdf(e.area, d.length_squared(), cos)
    }
}

impl Emitter {
    /// The texture point at barycentrics `(1 − b1 − b2, b1, b2)`.
    #[inline]
    fn point(&self, b1: f32, b2: f32) -> SurfacePoint {
        let b0 = 1.0 - b1 - b2;
        let at = |t: &[Vec2; 3]| t[0] * b0 + t[1] * b1 + t[2] * b2;
        SurfacePoint { uv: [at(&self.uv[0]), at(&self.uv[1])], color: Vec4::ONE, lod: [f32::NEG_INFINITY; 2] }
    }

    /// `L_e` of a textured emitter at barycentrics `(1 − b1 − b2, b1, b2)`.
    #[inline]
    fn emission_at(&self, m: &Material, b1: f32, b2: f32) -> Color {
        emitted(m, &self.point(b1, b2))
    }

    /// The mean emission over the triangle: the mean of `L_e` at the centres of a
    /// [`MEAN_GRID`]² grid of equal-area cells (the square's strata through Heitz's map).
    fn mean_emission(&self, materials: &[Material]) -> Color {
        let Some(mi) = self.textured else { return self.le };
        let m = &materials[mi as usize];
        let mut sum = Color::BLACK;
        let n = MEAN_GRID;
        for j in 0..n {
            for i in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                let [_, b1, b2] = uniform_triangle(u);
                sum += self.emission_at(m, b1, b2);
            }
        }
        sum / (n * n) as f32
    }
}

/// True when `m` makes its triangles area lights: a non-black emission factor, and lit.
pub fn is_emitter(m: &Material) -> bool {
    !m.unlit && !m.emission.is_black() && m.emission.is_finite() && m.emission.max_component() > 0.0
}

/// True when a texture cuts out (MASK) or blends (BLEND) the material's surface texel by texel.
fn varies_coverage(m: &Material) -> bool {
    m.alpha_mode != AlphaMode::Opaque && (m.base_color_texture.is_some() || m.maps.alpha.is_some())
}

/// The radiance `m` emits at `p`: the emission factor × the emission texture, times the coverage
/// where the surface is cut out (MASK: 0 below the cutoff) or blended (BLEND: α), as the camera
/// sees it.
#[inline]
fn emitted(m: &Material, p: &SurfacePoint) -> Color {
    let mut le = m.emission;
    if let Some(t) = &m.maps.emission {
        let s = t.sample(p);
        le *= Color::new(s.x, s.y, s.z);
    }
    match m.alpha_mode {
        AlphaMode::Opaque => le,
        AlphaMode::Mask { cutoff } => {
            if m.alpha_at(p) < cutoff {
                Color::BLACK
            } else {
                le
            }
        }
        AlphaMode::Blend => le * m.alpha_at(p).clamp(0.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A unit square in the plane y = `h`, two triangles wound so that the normal is −Y (facing
    /// down) when `down`.
    fn quad(h: f32, half: f32, down: bool) -> Mesh {
        let mut m = Mesh::new("quad", 0);
        let [a, b, c, d] = [
            Vec3::new(-half, h, -half),
            Vec3::new(half, h, -half),
            Vec3::new(half, h, half),
            Vec3::new(-half, h, half),
        ];
        if down {
            // (b − a) × (c − a) = (2h,0,0) × (2h,0,2h) points to −Y.
            m.push_triangle(a, b, c);
            m.push_triangle(a, c, d);
        } else {
            m.push_triangle(a, c, b);
            m.push_triangle(a, d, c);
        }
        m
    }

    fn emissive(le: f32, double_sided: bool) -> Material {
        Material { emission: Color::splat(le), double_sided, ..Material::diffuse("e", Color::BLACK) }
    }

    #[test]
    fn only_emitting_lit_materials_are_lights() {
        let meshes = [quad(1.0, 0.5, true)];
        assert!(AreaLights::gather(&meshes, &[Material::default()]).is_none());
        let unlit = Material { unlit: true, ..emissive(2.0, true) };
        assert!(AreaLights::gather(&meshes, &[unlit]).is_none());
        let l = AreaLights::gather(&meshes, &[emissive(2.0, false)]).unwrap();
        assert_eq!(l.len(), 2);
        // Power π·A·L: A = 1, L = 2 (one-sided).
        assert!((l.power() - 2.0 * std::f32::consts::PI).abs() < 1e-5, "{}", l.power());
        let two = AreaLights::gather(&meshes, &[emissive(2.0, true)]).unwrap();
        assert!((two.power() - 4.0 * std::f32::consts::PI).abs() < 1e-5);
    }

    /// A one-sided unit square at height 1 facing down, L_e = 2, seen from the point below its
    /// centre: the mean of `L_e/pdf · cos θ` over a fine grid of samples is the irradiance
    /// E = π·L·F, with F the view factor of the square. Four 1/2 × 1/2 rectangles meet above the
    /// point, each seen from below its corner at distance c = 1 (Howell's catalogue of
    /// configuration factors, B-3): F = 1/(2π)·[A/√(1+A²)·atan(B/√(1+A²)) + B/√(1+B²)·atan(A/√(1+B²))]
    /// with A = B = 1/2: √1.25 = 1.1180340, A/√1.25 = 0.4472136, atan(0.4472136) = 0.4205343, so
    /// F = 2·0.4472136·0.4205343/(2π) = 0.0598641 per rectangle and E = π·2·4·0.0598641 = 1.504549.
    #[test]
    fn samples_estimate_the_irradiance_of_a_square_by_hand() {
        let meshes = [quad(1.0, 0.5, true)];
        let l = AreaLights::gather(&meshes, &[emissive(2.0, false)]).unwrap();
        let want = 1.504_549f32;
        let n = 200;
        let mut sum = 0f64;
        for j in 0..n {
            for i in 0..n {
                let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                if let AreaLightSample::Light(s) = l.sample(&[emissive(2.0, false)], Vec3A::ZERO, u) {
                    sum += (s.irradiance.r * s.wi.y) as f64;
                }
            }
        }
        let got = (sum / (n * n) as f64) as f32;
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
    }

    #[test]
    fn a_one_sided_light_seen_from_behind_gives_no_sample() {
        let meshes = [quad(1.0, 0.5, true)];
        let mats = [emissive(2.0, false)];
        let l = AreaLights::gather(&meshes, &mats).unwrap();
        let above = Vec3A::new(0.0, 2.0, 0.0);
        assert_eq!(l.sample(&mats, above, Vec2::new(0.3, 0.6)), AreaLightSample::Facing);
        assert!(matches!(l.sample(&mats, Vec3A::ZERO, Vec2::new(0.3, 0.6)), AreaLightSample::Light(_)));
        // Two-sided: lit from above too.
        let mats2 = [emissive(2.0, true)];
        let l2 = AreaLights::gather(&meshes, &mats2).unwrap();
        assert!(matches!(l2.sample(&mats2, above, Vec2::new(0.3, 0.6)), AreaLightSample::Light(_)));
        // The horizon test: a floor at y = 3 facing up sees nothing of a light at y = 1.
        assert!(l.below_horizon(Vec3A::new(0.0, 3.0, 0.0), Vec3A::Y));
        assert!(!l.below_horizon(Vec3A::ZERO, Vec3A::Y));
        // A wall at x = 0.6 facing +x: the light's bounds end at x = 0.5.
        assert!(l.below_horizon(Vec3A::new(0.6, 0.0, 0.0), Vec3A::X));
        assert!(!l.below_horizon(Vec3A::new(0.4, 0.0, 0.0), Vec3A::X));
    }

    /// Two lights, one three times as powerful: chosen 1/4 and 3/4 of the time, and the pdf is the
    /// choice times the area-to-solid-angle Jacobian r²/(A·cos θ_l).
    #[test]
    fn selection_follows_power() {
        let mut dim = quad(1.0, 0.5, true);
        dim.material = 0;
        let mut bright = quad(2.0, 0.5, true);
        bright.material = 1;
        let mats = [emissive(1.0, false), emissive(3.0, false)];
        let l = AreaLights::gather(&[dim, bright], &mats).unwrap();
        assert_eq!(l.len(), 4);
        let p: f32 = (0..4).map(|k| l.select.pmf(k)).sum();
        assert!((p - 1.0).abs() < 1e-6);
        assert!((l.select.pmf(0) - 0.125).abs() < 1e-6 && (l.select.pmf(2) - 0.375).abs() < 1e-6);
        // Straight up from the origin to the centre of the bright quad's first triangle's edge:
        // q = (0, 2, 0), r² = 4, cos θ_l = 1, A = 1/2: pdf = 0.375·4/0.5 = 3.
        assert!((l.pdf(2, Vec3A::ZERO, Vec3A::new(0.0, 2.0, 0.0)) - 3.0).abs() < 1e-5);
    }
}
