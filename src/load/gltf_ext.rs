//! The glTF material extensions that layer on the metallic-roughness material
//! (`KHR_materials_specular`, `KHR_materials_clearcoat`, `KHR_materials_sheen`,
//! `KHR_materials_volume`), read into [`Extensions`]. The gltf crate types specular and volume;
//! clearcoat and sheen are read from the material's raw extension JSON. Textures are turned into
//! slots by the caller ([`TextureRef`] → [`TextureSlot`]), so that the core loader's texture cache
//! serves them too.

use super::texture::TexelSpace;
use crate::color::Color;
use crate::material::{
    Channel, Clearcoat, Extensions, NormalMap, ScalarMap, Sheen, Specular, TextureSlot, UvTransform, Volume,
};
use glam::Vec2;
use serde_json::{Map, Value};

/// The extension names read here.
pub const LAYER_EXTENSIONS: [&str; 4] =
    ["KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_specular", "KHR_materials_volume"];

/// A texture an extension refers to: the glTF texture index, the texture-coordinate set
/// (`texCoord`, or KHR_texture_transform's override), its transform and how its texels are read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TextureRef {
    /// Index into the document's `textures`.
    pub index: usize,
    /// TEXCOORD set.
    pub tex_coord: u32,
    /// KHR_texture_transform, when given.
    pub transform: Option<UvTransform>,
    /// sRGB colour or linear data.
    pub space: TexelSpace,
}

/// What [`read_extensions`] found.
#[derive(Debug, Default)]
pub(crate) struct ExtRead {
    /// The extensions' parameters; `None` when the material uses none of them.
    pub ext: Option<Extensions>,
    /// Values out of range (clamped) and inputs not used, for the load report.
    pub notes: Vec<String>,
}

/// Reads the material extensions of `m`. `slot` turns a texture reference into a slot (the
/// texture loaded and cached by the caller; `None`: a slot the caller drops, having warned).
/// Malformed extension JSON is an error naming the field; values out of their range are clamped
/// with a note.
pub(crate) fn read_extensions(
    m: &::gltf::Material,
    slot: &mut dyn FnMut(&TextureRef) -> Result<Option<TextureSlot>, String>,
) -> Result<ExtRead, String> {
    let mut out = ExtRead::default();
    let mut ext = Extensions::default();
    let notes = &mut out.notes;
    if let Some(s) = m.specular() {
        let mut sp = Specular {
            factor: non_negative(s.specular_factor(), "KHR_materials_specular.specularFactor", notes),
            color: Color::from(s.specular_color_factor()),
            ..Specular::default()
        };
        if !(sp.color.is_finite() && sp.color.r >= 0.0 && sp.color.g >= 0.0 && sp.color.b >= 0.0) {
            notes.push(format!("KHR_materials_specular.specularColorFactor {} is not ≥ 0; white used", sp.color));
            sp.color = Color::WHITE;
        }
        if let Some(info) = s.specular_texture() {
            let r = typed_ref(&info, TexelSpace::Data);
            sp.texture = slot(&r)?.map(|slot| ScalarMap { slot, channel: Channel::A });
        }
        if let Some(info) = s.specular_color_texture() {
            sp.color_texture = slot(&typed_ref(&info, TexelSpace::Color))?;
        }
        ext.specular = Some(sp);
    }
    if let Some(v) = m.volume() {
        let mut vol = Volume {
            thickness: non_negative(v.thickness_factor(), "KHR_materials_volume.thicknessFactor", notes),
            attenuation_distance: v.attenuation_distance(),
            attenuation_color: Color::from(v.attenuation_color()),
            ..Volume::default()
        };
        if !(vol.attenuation_distance > 0.0) {
            notes.push(format!(
                "KHR_materials_volume.attenuationDistance {} is not > 0; no attenuation",
                vol.attenuation_distance
            ));
            vol.attenuation_distance = f32::INFINITY;
        }
        let c = vol.attenuation_color;
        vol.attenuation_color = Color::new(
            unit(c.r, "KHR_materials_volume.attenuationColor", notes),
            unit(c.g, "KHR_materials_volume.attenuationColor", notes),
            unit(c.b, "KHR_materials_volume.attenuationColor", notes),
        );
        if let Some(info) = v.thickness_texture() {
            let r = typed_ref(&info, TexelSpace::Data);
            vol.thickness_texture = slot(&r)?.map(|slot| ScalarMap { slot, channel: Channel::G });
            notes.push(
                "KHR_materials_volume.thicknessTexture not used: the ray tracer measures path lengths".to_string(),
            );
        }
        ext.volume = Some(vol);
    }
    if let Some(raw) = m.extensions() {
        if let Some(v) = raw.get("KHR_materials_clearcoat") {
            ext.clearcoat = Some(clearcoat(object(v, "KHR_materials_clearcoat")?, slot, notes)?);
        }
        if let Some(v) = raw.get("KHR_materials_sheen") {
            ext.sheen = Some(sheen(object(v, "KHR_materials_sheen")?, slot, notes)?);
        }
    }
    let used = ext.specular.is_some() || ext.clearcoat.is_some() || ext.sheen.is_some() || ext.volume.is_some();
    out.ext = used.then_some(ext);
    Ok(out)
}

fn clearcoat(
    o: &Map<String, Value>,
    slot: &mut dyn FnMut(&TextureRef) -> Result<Option<TextureSlot>, String>,
    notes: &mut Vec<String>,
) -> Result<Clearcoat, String> {
    const E: &str = "KHR_materials_clearcoat";
    let mut c = Clearcoat {
        factor: unit(number(o, E, "clearcoatFactor", 0.0)?, "KHR_materials_clearcoat.clearcoatFactor", notes),
        roughness: unit(
            number(o, E, "clearcoatRoughnessFactor", 0.0)?,
            "KHR_materials_clearcoat.clearcoatRoughnessFactor",
            notes,
        ),
        ..Clearcoat::default()
    };
    if let Some(r) = json_ref(o, E, "clearcoatTexture", TexelSpace::Data)? {
        c.texture = slot(&r.0)?.map(|slot| ScalarMap { slot, channel: Channel::R });
    }
    if let Some(r) = json_ref(o, E, "clearcoatRoughnessTexture", TexelSpace::Data)? {
        c.roughness_texture = slot(&r.0)?.map(|slot| ScalarMap { slot, channel: Channel::G });
    }
    if let Some((r, info)) = json_ref(o, E, "clearcoatNormalTexture", TexelSpace::Data)? {
        let scale = number(info, E, "clearcoatNormalTexture.scale", 1.0)?;
        c.normal = slot(&r)?.map(|slot| NormalMap { slot, scale });
    }
    Ok(c)
}

fn sheen(
    o: &Map<String, Value>,
    slot: &mut dyn FnMut(&TextureRef) -> Result<Option<TextureSlot>, String>,
    notes: &mut Vec<String>,
) -> Result<Sheen, String> {
    const E: &str = "KHR_materials_sheen";
    let colour = match o.get("sheenColorFactor") {
        None => Color::BLACK,
        Some(v) => {
            let a = v.as_array().filter(|a| a.len() == 3).and_then(|a| {
                let c: Vec<f32> = a.iter().filter_map(Value::as_f64).map(|x| x as f32).collect();
                (c.len() == 3).then(|| Color::new(c[0], c[1], c[2]))
            });
            a.ok_or_else(|| format!("{E}.sheenColorFactor must be an array of 3 numbers"))?
        }
    };
    let mut s = Sheen {
        color: Color::new(
            unit(colour.r, "KHR_materials_sheen.sheenColorFactor", notes),
            unit(colour.g, "KHR_materials_sheen.sheenColorFactor", notes),
            unit(colour.b, "KHR_materials_sheen.sheenColorFactor", notes),
        ),
        roughness: unit(number(o, E, "sheenRoughnessFactor", 0.0)?, "KHR_materials_sheen.sheenRoughnessFactor", notes),
        ..Sheen::default()
    };
    if let Some(r) = json_ref(o, E, "sheenColorTexture", TexelSpace::Color)? {
        s.color_texture = slot(&r.0)?;
    }
    if let Some(r) = json_ref(o, E, "sheenRoughnessTexture", TexelSpace::Data)? {
        s.roughness_texture = slot(&r.0)?.map(|slot| ScalarMap { slot, channel: Channel::A });
    }
    Ok(s)
}

/// The reference of a typed texture info (the gltf crate has checked its index).
fn typed_ref(info: &::gltf::texture::Info, space: TexelSpace) -> TextureRef {
    let mut tex_coord = info.tex_coord();
    let transform = info.texture_transform().map(|t| {
        if let Some(set) = t.tex_coord() {
            tex_coord = set;
        }
        UvTransform::gltf(Vec2::from(t.offset()), t.rotation(), Vec2::from(t.scale()))
    });
    TextureRef { index: info.texture().index(), tex_coord, transform, space }
}

fn object<'v>(v: &'v Value, what: &str) -> Result<&'v Map<String, Value>, String> {
    v.as_object().ok_or_else(|| format!("{what} must be a JSON object"))
}

/// The number `key` of `o` (`default` when absent), finite.
fn number(o: &Map<String, Value>, ext: &str, key: &str, default: f32) -> Result<f32, String> {
    let field = key.rsplit('.').next().unwrap_or(key);
    match o.get(field) {
        None => Ok(default),
        Some(v) => v
            .as_f64()
            .map(|x| x as f32)
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{ext}.{key} must be a finite number, not {v}")),
    }
}

/// A texture reference with the JSON object it was read from.
type JsonRef<'o> = (TextureRef, &'o Map<String, Value>);

/// The texture info `key` of `o` as a reference, with the info object (for `scale`).
fn json_ref<'o>(
    o: &'o Map<String, Value>,
    ext: &str,
    key: &str,
    space: TexelSpace,
) -> Result<Option<JsonRef<'o>>, String> {
    let Some(v) = o.get(key) else { return Ok(None) };
    let what = format!("{ext}.{key}");
    let info = object(v, &what)?;
    let index = info
        .get("index")
        .and_then(Value::as_u64)
        .ok_or_else(|| format!("{what}.index must be a texture index (a non-negative integer)"))?;
    let mut tex_coord = match info.get("texCoord") {
        None => 0,
        Some(t) => t
            .as_u64()
            .filter(|&t| t <= u32::MAX as u64)
            .ok_or_else(|| format!("{what}.texCoord must be a non-negative integer"))? as u32,
    };
    let mut transform = None;
    if let Some(tt) = info.get("extensions").and_then(|e| e.get("KHR_texture_transform")) {
        let what = format!("{what}.extensions.KHR_texture_transform");
        let tt = object(tt, &what)?;
        let pair = |k: &str, d: Vec2| -> Result<Vec2, String> {
            match tt.get(k) {
                None => Ok(d),
                Some(v) => v
                    .as_array()
                    .filter(|a| a.len() == 2)
                    .and_then(|a| Some(Vec2::new(a[0].as_f64()? as f32, a[1].as_f64()? as f32)))
                    .filter(|p| p.is_finite())
                    .ok_or_else(|| format!("{what}.{k} must be an array of 2 numbers")),
            }
        };
        let rotation = number(tt, &what, "rotation", 0.0)?;
        transform = Some(UvTransform::gltf(pair("offset", Vec2::ZERO)?, rotation, pair("scale", Vec2::ONE)?));
        if let Some(t) = tt.get("texCoord") {
            tex_coord =
                t.as_u64()
                    .filter(|&t| t <= u32::MAX as u64)
                    .ok_or_else(|| format!("{what}.texCoord must be a non-negative integer"))? as u32;
        }
    }
    let index = usize::try_from(index).map_err(|_| format!("{what}.index {index} is out of range"))?;
    Ok(Some((TextureRef { index, tex_coord, transform, space }, info)))
}

/// `x` clamped to [0, 1], with a note when it was outside.
fn unit(x: f32, what: &str, notes: &mut Vec<String>) -> f32 {
    if (0.0..=1.0).contains(&x) {
        return x;
    }
    let c = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    notes.push(format!("{what} {x} is outside [0, 1]; {c} used"));
    c
}

/// `x` if finite and ≥ 0, else 0 with a note.
fn non_negative(x: f32, what: &str, notes: &mut Vec<String>) -> f32 {
    if x.is_finite() && x >= 0.0 {
        return x;
    }
    notes.push(format!("{what} {x} is not a finite number ≥ 0; 0 used"));
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::{Texels, Texture};
    use std::sync::Arc;

    /// The first material of a glTF document whose `materials[0]` is `material` (JSON), with
    /// `textures` texture entries.
    fn doc(material: &str, textures: usize) -> ::gltf::Document {
        let tex: Vec<String> = (0..textures).map(|_| r#"{"source":0}"#.to_string()).collect();
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"images":[{{"uri":"x.png"}}],"textures":[{}],"materials":[{material}]}}"#,
            tex.join(",")
        );
        ::gltf::Gltf::from_slice_without_validation(json.as_bytes()).unwrap().document
    }

    /// Slots whose texture is named after the reference: "t{index} set {texCoord} {space:?}".
    fn named(r: &TextureRef) -> Result<Option<TextureSlot>, String> {
        let name = format!("t{} {:?}", r.index, r.space);
        let t = Arc::new(Texture::from_texels(&name, 1, 1, Texels::Linear8(vec![[255; 4]])).unwrap());
        Ok(Some(TextureSlot { texture: t, tex_coord: r.tex_coord as u8, transform: r.transform }))
    }

    fn read(material: &str) -> Result<ExtRead, String> {
        let d = doc(material, 4);
        let m = d.materials().next().unwrap();
        read_extensions(&m, &mut named)
    }

    #[test]
    fn without_extensions_nothing() {
        let r = read(r#"{"pbrMetallicRoughness":{}}"#).unwrap();
        assert!(r.ext.is_none() && r.notes.is_empty());
    }

    #[test]
    fn clearcoat_and_sheen_from_the_raw_json() {
        let r = read(
            r#"{"extensions":{
                "KHR_materials_clearcoat":{"clearcoatFactor":0.75,"clearcoatRoughnessFactor":0.25,
                    "clearcoatTexture":{"index":1},"clearcoatRoughnessTexture":{"index":2,"texCoord":1},
                    "clearcoatNormalTexture":{"index":3,"scale":0.5,
                        "extensions":{"KHR_texture_transform":{"offset":[0.5,0],"texCoord":1}}}},
                "KHR_materials_sheen":{"sheenColorFactor":[0.5,0.25,1],"sheenRoughnessFactor":0.3,
                    "sheenColorTexture":{"index":0},"sheenRoughnessTexture":{"index":0}}}}"#,
        )
        .unwrap();
        let e = r.ext.unwrap();
        let c = e.clearcoat.unwrap();
        assert_eq!((c.factor, c.roughness), (0.75, 0.25));
        let t = c.texture.unwrap();
        assert_eq!((t.slot.texture.name.as_str(), t.channel), ("t1 Data", Channel::R));
        let rt = c.roughness_texture.unwrap();
        assert_eq!((rt.slot.texture.name.as_str(), rt.slot.tex_coord, rt.channel), ("t2 Data", 1, Channel::G));
        let n = c.normal.unwrap();
        assert_eq!((n.slot.texture.name.as_str(), n.scale, n.slot.tex_coord), ("t3 Data", 0.5, 1));
        assert_eq!(n.slot.transform, Some(UvTransform::gltf(Vec2::new(0.5, 0.0), 0.0, Vec2::ONE)));
        let s = e.sheen.unwrap();
        assert_eq!((s.color, s.roughness), (Color::new(0.5, 0.25, 1.0), 0.3));
        assert_eq!(s.color_texture.unwrap().texture.name, "t0 Color");
        let sr = s.roughness_texture.unwrap();
        assert_eq!((sr.slot.texture.name.as_str(), sr.channel), ("t0 Data", Channel::A));
        assert!(e.specular.is_none() && e.volume.is_none() && r.notes.is_empty());
    }

    #[test]
    fn specular_and_volume_through_the_crate() {
        let r = read(
            r#"{"extensions":{
                "KHR_materials_specular":{"specularFactor":0.5,"specularColorFactor":[2,1,0],
                    "specularTexture":{"index":1},"specularColorTexture":{"index":2}},
                "KHR_materials_volume":{"thicknessFactor":0.1,"attenuationDistance":2,
                    "attenuationColor":[0.5,0.25,1],"thicknessTexture":{"index":3}}}}"#,
        )
        .unwrap();
        let e = r.ext.unwrap();
        let s = e.specular.unwrap();
        assert_eq!((s.factor, s.color), (0.5, Color::new(2.0, 1.0, 0.0)));
        let t = s.texture.unwrap();
        assert_eq!((t.slot.texture.name.as_str(), t.channel), ("t1 Data", Channel::A));
        assert_eq!(s.color_texture.unwrap().texture.name, "t2 Color");
        let v = e.volume.unwrap();
        assert_eq!((v.thickness, v.attenuation_distance, v.attenuation_color), (0.1, 2.0, Color::new(0.5, 0.25, 1.0)));
        assert_eq!(v.thickness_texture.unwrap().channel, Channel::G);
        assert_eq!(r.notes.len(), 1, "{:?}", r.notes);
        assert!(r.notes[0].contains("thicknessTexture not used"));
        // Defaults of a bare volume: thin-walled, no attenuation.
        let v = read(r#"{"extensions":{"KHR_materials_volume":{}}}"#).unwrap().ext.unwrap().volume.unwrap();
        assert_eq!((v.thickness, v.attenuation_distance, v.attenuation_color), (0.0, f32::INFINITY, Color::WHITE));
        assert!(v.absorption().is_none());
    }

    #[test]
    fn bad_values_are_clamped_or_named() {
        let r = read(r#"{"extensions":{"KHR_materials_clearcoat":{"clearcoatFactor":1.5}}}"#).unwrap();
        assert_eq!(r.ext.unwrap().clearcoat.unwrap().factor, 1.0);
        assert!(r.notes[0].contains("clearcoatFactor 1.5 is outside [0, 1]"), "{:?}", r.notes);
        let e = read(r#"{"extensions":{"KHR_materials_clearcoat":{"clearcoatFactor":"high"}}}"#).unwrap_err();
        assert!(e.contains("KHR_materials_clearcoat.clearcoatFactor must be a finite number"), "{e}");
        let e = read(r#"{"extensions":{"KHR_materials_sheen":{"sheenColorTexture":{"index":-1}}}}"#).unwrap_err();
        assert!(e.contains("KHR_materials_sheen.sheenColorTexture.index must be a texture index"), "{e}");
        let e = read(r#"{"extensions":{"KHR_materials_sheen":{"sheenColorFactor":[1,2]}}}"#).unwrap_err();
        assert!(e.contains("sheenColorFactor must be an array of 3 numbers"), "{e}");
        let e = read(r#"{"extensions":{"KHR_materials_sheen":7}}"#).unwrap_err();
        assert!(e.contains("KHR_materials_sheen must be a JSON object"), "{e}");
    }
}
