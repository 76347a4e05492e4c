//! From linear radiance to what is written: exposure, automatic exposure and the tone curves of
//! 8-bit output.
//!
//! Exposure scales the beauty image's radiance by 2^EV before it is written, in every format.
//! A [`ToneMap`] then maps the exposed radiance to display-referred linear values in [0, 1] for
//! PNG only, before the sRGB OETF (IEC 61966-2-1); EXR and PFM keep the exposed linear values.
//! AOVs (depth, normals, albedo, ...) are not radiance and are written untouched.
//!
//! The curves work in f64 on a sanitised input (NaN and negative channels are 0, +∞ is
//! `f32::MAX`), so every finite or infinite input gives a value in [0, 1].

use crate::color::Color;
use glam::{DMat3, DVec3};

/// The tone curve of 8-bit output (`--tonemap`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneMap {
    /// No curve: the sRGB encoding clamps each channel to [0, 1].
    #[default]
    Clamp,
    /// Khronos PBR Neutral (the `khronos_neutral` curve below).
    KhronosNeutral,
    /// Stephen Hill's fit of the ACES RRT + sRGB ODT as three.js uses it (`aces` below).
    Aces,
    /// AgX (Troy Sobotka) as three.js implements it (`agx` below).
    Agx,
}

impl ToneMap {
    /// Every curve, in the order the command line lists them.
    pub const ALL: [ToneMap; 4] = [ToneMap::Clamp, ToneMap::KhronosNeutral, ToneMap::Aces, ToneMap::Agx];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            ToneMap::Clamp => "clamp",
            ToneMap::KhronosNeutral => "khronos-neutral",
            ToneMap::Aces => "aces",
            ToneMap::Agx => "agx",
        }
    }

    /// Maps exposed linear Rec.709 radiance to linear display values, each channel in [0, 1] for
    /// every curve but [`ToneMap::Clamp`], which returns `c` unchanged (the sRGB encoding clamps).
    pub fn apply(self, c: Color) -> Color {
        let curve = match self {
            ToneMap::Clamp => return c,
            ToneMap::KhronosNeutral => khronos_neutral,
            ToneMap::Aces => aces,
            ToneMap::Agx => agx,
        };
        let v = curve(DVec3::new(sanitise(c.r), sanitise(c.g), sanitise(c.b)));
        Color::new(v.x as f32, v.y as f32, v.z as f32)
    }
}

impl std::str::FromStr for ToneMap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ToneMap::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| format!("unknown tone map '{s}' (expected clamp, khronos-neutral, aces or agx)"))
    }
}

impl std::fmt::Display for ToneMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A channel as the curves take it: radiance is never negative (a negative or NaN channel is a
/// numerical accident, taken as 0) and +∞ is the largest finite radiance.
fn sanitise(v: f32) -> f64 {
    if v >= 0.0 {
        v.min(f32::MAX) as f64
    } else {
        0.0
    }
}

/// Khronos PBR Neutral, transcribed from the reference GLSL (KhronosGroup/ToneMapping,
/// PBR_Neutral/pbrNeutral.glsl, and its specification in PBR_Neutral/README.md): F90 = 0.04,
/// compression starts at K_s = 0.8 − F90, desaturation K_d = 0.15. Its input and output are
/// linear Rec.709; the output is sRGB-encoded afterwards (the README: "the linear output color").
/// Below the compression start (and min channel ≥ 0.08) it only subtracts F90.
fn khronos_neutral(c: DVec3) -> DVec3 {
    const START_COMPRESSION: f64 = 0.8 - 0.04;
    const DESATURATION: f64 = 0.15;
    let x = c.min_element();
    let offset = if x < 0.08 { x - 6.25 * x * x } else { 0.04 };
    let c = c - offset;
    let peak = c.max_element();
    if peak < START_COMPRESSION {
        return c;
    }
    let d = 1.0 - START_COMPRESSION;
    let new_peak = 1.0 - d * d / (peak + d - START_COMPRESSION);
    let c = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (DESATURATION * (peak - new_peak) + 1.0);
    c.lerp(DVec3::splat(new_peak), g)
}

/// ACES filmic: Stephen Hill's fit of the ACES RRT and sRGB ODT (ltc_code
/// webgl/shaders/ltc/ltc_blit.fs; BakingLab ACES.hlsl), as three.js's `ACESFilmicToneMapping`
/// (src/renderers/shaders/ShaderChunk/tonemapping_pars_fragment.glsl.js) applies it, with
/// three.js's 1/0.6 pre-scale (its "brighter viewing environment", three.js #19621). Not
/// Narkowicz's 2015 single-curve fit. Input: linear sRGB; the input matrix takes it to ACES AP1
/// with the RRT's saturation, the output matrix back to linear sRGB, clamped to [0, 1] and
/// sRGB-encoded afterwards (three.js's output encoding; BakingLab's `LinearTosRGB`).
fn aces(c: DVec3) -> DVec3 {
    // sRGB → XYZ → D65→D60 → AP1 → RRT_SAT; columns as in three.js (the source's rows).
    const INPUT: DMat3 = DMat3::from_cols(
        DVec3::new(0.59719, 0.07600, 0.02840),
        DVec3::new(0.35458, 0.90834, 0.13383),
        DVec3::new(0.04823, 0.01566, 0.83777),
    );
    // ODT_SAT → XYZ → D60→D65 → sRGB.
    const OUTPUT: DMat3 = DMat3::from_cols(
        DVec3::new(1.60475, -0.10208, -0.00327),
        DVec3::new(-0.53108, 1.10813, -0.07276),
        DVec3::new(-0.07367, -0.00605, 1.07602),
    );
    let v = INPUT * (c / 0.6);
    // RRTAndODTFit.
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.4329510) + 0.238081;
    (OUTPUT * (a / b)).clamp(DVec3::ZERO, DVec3::ONE)
}

/// AgX (Troy Sobotka, github.com/sobotka/AgX), as three.js's `AgXToneMapping` implements it
/// (tonemapping_pars_fragment.glsl.js, after Filament's port of Blender's AgX, google/filament
/// #7236): linear sRGB → linear Rec.2020 (ITU-R BT.2407, 4-digit matrices), the AgX inset
/// matrix, log2 encoding over [−12.47393, 4.026069] EV (= log2(0.18·2^−10), log2(0.18·2^6.5)),
/// the 6th-order polynomial fit of the default AgX sigmoid (Benjamin Wrensch, iolite "minimal
/// AgX implementation"), the outset matrix, then the sigmoid's display encoding undone with
/// x^2.2 back to linear, Rec.2020 → linear sRGB, clamped to [0, 1]. The output is linear
/// and sRGB-encoded afterwards, as in three.js (where the sigmoid's own 2.2 encoding and the
/// sRGB OETF differ slightly, by design of that implementation).
fn agx(c: DVec3) -> DVec3 {
    const REC2020_TO_SRGB: DMat3 = DMat3::from_cols(
        DVec3::new(1.6605, -0.1246, -0.0182),
        DVec3::new(-0.5876, 1.1329, -0.1006),
        DVec3::new(-0.0728, -0.0083, 1.1187),
    );
    const SRGB_TO_REC2020: DMat3 = DMat3::from_cols(
        DVec3::new(0.6274, 0.0691, 0.0164),
        DVec3::new(0.3293, 0.9195, 0.0880),
        DVec3::new(0.0433, 0.0113, 0.8956),
    );
    const INSET: DMat3 = DMat3::from_cols(
        DVec3::new(0.856627153315983, 0.137318972929847, 0.11189821299995),
        DVec3::new(0.0951212405381588, 0.761241990602591, 0.0767994186031903),
        DVec3::new(0.0482516061458583, 0.101439036467562, 0.811302368396859),
    );
    // three.js: "explicit AgXOutsetMatrix generated from Filaments AgXOutsetMatrixInv".
    const OUTSET: DMat3 = DMat3::from_cols(
        DVec3::new(1.1271005818144368, -0.1413297634984383, -0.14132976349843826),
        DVec3::new(-0.11060664309660323, 1.157823702216272, -0.11060664309660294),
        DVec3::new(-0.016493938717834573, -0.016493938717834257, 1.2519364065950405),
    );
    const MIN_EV: f64 = -12.47393;
    const MAX_EV: f64 = 4.026069;
    let v = INSET * (SRGB_TO_REC2020 * c);
    let log = |x: f64| ((x.max(1e-10).log2() - MIN_EV) / (MAX_EV - MIN_EV)).clamp(0.0, 1.0);
    let x = DVec3::new(log(v.x), log(v.y), log(v.z));
    // agxDefaultContrastApprox.
    let x2 = x * x;
    let x4 = x2 * x2;
    let s = 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232;
    let v = OUTSET * s;
    let lin = |x: f64| x.max(0.0).powf(2.2);
    (REC2020_TO_SRGB * DVec3::new(lin(v.x), lin(v.y), lin(v.z))).clamp(DVec3::ZERO, DVec3::ONE)
}

/// 2^`ev`: the factor exposure `ev` applies to radiance.
pub fn exposure_scale(ev: f64) -> f32 {
    ev.exp2() as f32
}

/// Rec.709 luminance of linear sRGB, in f64 (ITU-R BT.709-6, item 3.2: Y = 0.2126 R + 0.7152 G
/// + 0.0722 B).
pub fn luminance(c: Color) -> f64 {
    0.2126 * c.r as f64 + 0.7152 * c.g as f64 + 0.0722 * c.b as f64
}

/// The grey that the log-average luminance is mapped to: Reinhard et al. 2002's "key" for a
/// normal-key scene.
pub const MIDDLE_GREY: f64 = 0.18;

/// δ of Reinhard et al. 2002, eq. 1, in W·m⁻²·sr⁻¹: keeps the logarithm of near-black pixels
/// finite.
pub const LOG_AVERAGE_DELTA: f64 = 1e-6;

/// The exposure `--auto-exposure` picks for an image.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AutoExposure {
    /// The log-average luminance L̄ (Reinhard et al. 2002, eq. 1).
    pub log_average_luminance: f64,
    /// log2(0.18 / L̄): the EV that maps L̄ to middle grey.
    pub ev: f64,
    /// The pixels averaged (finite, luminance > 0).
    pub pixels: usize,
}

/// The exposure that maps the image's log-average luminance to middle grey (Reinhard, Stark,
/// Shirley, Ferwerda 2002, "Photographic tone reproduction for digital images", eq. 1:
/// L̄ = exp(1/N Σ log(δ + L(x, y)))), EV = log2(0.18 / L̄). L is Rec.709 luminance.
///
/// The average runs over the pixels whose luminance is finite and above zero: pixels that see
/// nothing (camera rays that miss a black background, light-less shadows) are left out, where
/// eq. 1 would count them at log δ and the exposure would then depend on how much of the frame
/// is background. `None` when no pixel qualifies. The sum is in f64, in pixel order, so the
/// result does not depend on how the image was rendered.
pub fn auto_exposure(pixels: &[Color]) -> Option<AutoExposure> {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for &c in pixels {
        let y = luminance(c);
        if y.is_finite() && y > 0.0 {
            sum += (LOG_AVERAGE_DELTA + y).ln();
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    let log_average_luminance = (sum / n as f64).exp();
    Some(AutoExposure { log_average_luminance, ev: (MIDDLE_GREY / log_average_luminance).log2(), pixels: n })
}

/// How the beauty image is written: the exposure applied to every format and the tone curve of
/// 8-bit output. The default writes the radiance as it is, clamped in PNG.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Display {
    /// Exposure in EV: radiance is scaled by 2^EV.
    pub exposure_ev: f64,
    /// The curve of PNG output.
    pub tonemap: ToneMap,
}

impl Display {
    /// The factor radiance is scaled by.
    pub fn scale(&self) -> f32 {
        exposure_scale(self.exposure_ev)
    }

    /// True when writing changes nothing: no exposure, no curve.
    pub fn is_identity(&self) -> bool {
        self.exposure_ev == 0.0 && self.tonemap == ToneMap::Clamp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(got: Color, want: [f64; 3], tol: f64) -> bool {
        got.to_array().iter().zip(want).all(|(&g, w)| (g as f64 - w).abs() <= tol)
    }

    #[test]
    fn names_round_trip_and_a_bad_name_lists_the_choices() {
        for t in ToneMap::ALL {
            assert_eq!(t.name().parse::<ToneMap>(), Ok(t));
        }
        let e = "foo".parse::<ToneMap>().unwrap_err();
        assert!(e.contains("'foo'") && e.contains("clamp, khronos-neutral, aces or agx"), "{e}");
        assert_eq!(ToneMap::default(), ToneMap::Clamp);
    }

    #[test]
    fn clamp_is_the_identity() {
        for c in [Color::new(0.25, 3.0, -1.0), Color::splat(f32::INFINITY)] {
            assert_eq!(ToneMap::Clamp.apply(c).to_array(), c.to_array());
        }
        assert!(ToneMap::Clamp.apply(Color::splat(f32::NAN)).r.is_nan());
    }

    /// By hand from the specification (PBR_Neutral/README.md): below K_s = 0.76 the output is
    /// c − f, f = 0.04 when min(c) ≥ 0.08 (the README's first note), f = x − x²/(4·0.04) below.
    #[test]
    fn khronos_neutral_below_the_compression_start_subtracts_the_offset_only() {
        let t = ToneMap::KhronosNeutral;
        // min 0.2 ≥ 0.08: f = 0.04; peak 0.46 < 0.76.
        assert!(close(t.apply(Color::new(0.5, 0.3, 0.2)), [0.46, 0.26, 0.16], 1e-7));
        // 0.08 ≤ all ≤ 0.8: c − 0.04 (the README's first note).
        assert!(close(t.apply(Color::new(0.1, 0.75, 0.4)), [0.06, 0.71, 0.36], 1e-7));
        // min 0.04 < 0.08: f = 0.04 − 6.25·0.04² = 0.03.
        assert!(close(t.apply(Color::new(0.04, 0.5, 0.6)), [0.01, 0.47, 0.57], 1e-7));
        // Middle grey 0.18 → 0.14.
        assert!(close(t.apply(Color::splat(0.18)), [0.14; 3], 1e-7));
    }

    /// By hand: grey 1.0 → c − 0.04 = 0.96 ≥ 0.76, d = 0.24, p_n = 1 − 0.0576/(0.96 + 0.24 − 0.76)
    /// = 1 − 0.0576/0.44 = 239/275, and a grey stays grey (mix of p_n with p_n). A colour above
    /// the start: from tests/tonemap/reference.py (the GLSL transcribed into numpy).
    #[test]
    fn khronos_neutral_compresses_highlights() {
        let t = ToneMap::KhronosNeutral;
        assert!(close(t.apply(Color::WHITE), [239.0 / 275.0; 3], 1e-7));
        assert!(close(t.apply(Color::new(4.0, 2.0, 0.5)), [0.9832558, 0.6399514, 0.3824731], 2e-7));
        assert!(close(t.apply(Color::new(100.0, 10.0, 1.0)), [0.9994208, 0.9426274, 0.9369481], 2e-7));
    }

    /// tests/tonemap/reference.py: three.js ACESFilmicToneMapping transcribed into numpy (f64).
    #[test]
    fn aces_matches_the_reference_shader() {
        let t = ToneMap::Aces;
        assert!(close(t.apply(Color::splat(0.18)), [0.2131054, 0.2131054, 0.2131033], 2e-7));
        assert!(close(t.apply(Color::WHITE), [0.7633974, 0.7633974, 0.7633898], 2e-7));
        assert!(close(t.apply(Color::new(4.0, 2.0, 0.5)), [0.9713344, 0.8924811, 0.6915848], 2e-7));
        assert!(close(t.apply(Color::new(0.05, 0.3, 0.9)), [0.09650616, 0.3761548, 0.7309647], 2e-7));
        assert!(close(t.apply(Color::new(100.0, 10.0, 1.0)), [1.0, 1.0, 0.9625858], 2e-7));
    }

    /// tests/tonemap/reference.py: three.js AgXToneMapping transcribed into numpy (f64).
    #[test]
    fn agx_matches_the_reference_shader() {
        let t = ToneMap::Agx;
        assert!(close(t.apply(Color::splat(0.18)), [0.2145486, 0.2145024, 0.2144992], 2e-7));
        assert!(close(t.apply(Color::WHITE), [0.5902294, 0.5901361, 0.5901023], 2e-7));
        assert!(close(t.apply(Color::new(4.0, 2.0, 0.5)), [0.8903364, 0.7411849, 0.5434206], 2e-7));
        assert!(close(t.apply(Color::new(0.05, 0.3, 0.9)), [0.1422833, 0.3529633, 0.6111848], 2e-7));
        assert!(close(t.apply(Color::new(100.0, 10.0, 1.0)), [1.0, 0.9977229, 0.9532559], 2e-7));
    }

    #[test]
    fn every_curve_keeps_black_black_rises_and_stays_in_the_unit_range() {
        for t in [ToneMap::KhronosNeutral, ToneMap::Aces, ToneMap::Agx] {
            assert_eq!(t.apply(Color::BLACK).to_array(), [0.0; 3], "{t}");
            assert_eq!(t.apply(Color::splat(f32::NAN)).to_array(), [0.0; 3], "{t}: NaN is black");
            assert_eq!(t.apply(Color::splat(-1.0)).to_array(), [0.0; 3], "{t}: negative is black");
            // Ramps over 2^-20 .. 2^40 in quarter stops: each channel of a grey never falls, nor
            // the luminance of a colour, and everything stays in [0, 1]. Per channel, a colour
            // never falls under Neutral and ACES; under AgX its weakest channel dips where the
            // others rise (the reference does the same: tests/tonemap/reference.py), so only
            // its luminance is checked.
            for tint in [Color::WHITE, Color::new(1.0, 0.3, 0.05), Color::new(0.02, 0.2, 1.0)] {
                let per_channel = tint == Color::WHITE || t != ToneMap::Agx;
                let mut last = Color::BLACK;
                for k in -80..=160 {
                    let ev = k as f32 / 4.0;
                    let v = t.apply(tint * ev.exp2());
                    for ch in 0..3 {
                        assert!((0.0..=1.0).contains(&v[ch]), "{t} {tint} 2^{ev}: {v}");
                        assert!(!per_channel || v[ch] >= last[ch], "{t} {tint} 2^{ev}: {v} after {last}");
                    }
                    assert!(luminance(v) >= luminance(last), "{t} {tint} 2^{ev}: {v} after {last}");
                    last = v;
                }
            }
            for huge in [f32::MAX, f32::INFINITY] {
                let v = t.apply(Color::new(huge, huge, 0.0)).to_array();
                assert!(v.iter().all(|x| (0.0..=1.0).contains(x)), "{t} at {huge}: {v:?}");
            }
            // Highlights roll off towards white instead of clipping at 1.0 radiance.
            assert!(t.apply(Color::splat(1.0)).r < t.apply(Color::splat(2.0)).r, "{t}");
        }
    }

    /// On paper: a constant image of luminance L has L̄ = exp(log(δ + L)) = δ + L, so
    /// EV = log2(0.18/(L + δ)); Rec.709 weights sum to 1, so grey L has luminance L and pure red
    /// 1.0 has 0.2126.
    #[test]
    fn auto_exposure_of_a_constant_image_maps_it_to_middle_grey() {
        let a = auto_exposure(&vec![Color::splat(0.5); 64]).unwrap();
        assert!((a.log_average_luminance - 0.500001).abs() < 1e-12, "{a:?}");
        assert!((a.ev - (0.18f64 / 0.500001).log2()).abs() < 1e-12, "{a:?}");
        assert_eq!(a.pixels, 64);
        let red = auto_exposure(&[Color::new(1.0, 0.0, 0.0); 3]).unwrap();
        assert!((red.ev - (0.18f64 / (0.2126 + 1e-6)).log2()).abs() < 1e-9, "{red:?}");
    }

    /// On paper: two values a and b in equal numbers average to √((a + δ)(b + δ)); black,
    /// NaN and infinite pixels are left out.
    #[test]
    fn auto_exposure_is_the_geometric_mean_over_the_pixels_that_see_something() {
        let (a, b) = (0.02f64, 8.0f64);
        let mut px = vec![Color::splat(a as f32), Color::splat(b as f32), Color::BLACK, Color::BLACK];
        px.push(Color::new(f32::NAN, 1.0, 1.0));
        px.push(Color::splat(f32::INFINITY));
        let got = auto_exposure(&px).unwrap();
        let want = ((a as f32 as f64 + 1e-6) * (b + 1e-6)).sqrt();
        assert!((got.log_average_luminance - want).abs() < 1e-12 * want, "{got:?} vs {want}");
        assert_eq!(got.pixels, 2);
        assert_eq!(auto_exposure(&[Color::BLACK; 4]), None, "nothing to expose for");
        assert_eq!(auto_exposure(&[]), None);
    }

    #[test]
    fn exposure_is_a_power_of_two() {
        assert_eq!(exposure_scale(0.0), 1.0);
        assert_eq!(exposure_scale(1.0), 2.0);
        assert_eq!(exposure_scale(-3.0), 0.125);
        assert!((exposure_scale(0.5) - std::f32::consts::SQRT_2).abs() < 1e-7);
        assert!(Display::default().is_identity());
        assert_eq!(Display { exposure_ev: 2.0, ..Default::default() }.scale(), 4.0);
    }
}
