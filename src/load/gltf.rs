//! glTF 2.0 loading: `.gltf` (external or data-URI buffers and images) and `.glb`.
//!
//! The gltf crate parses and validates the JSON; buffers, images and accessors are read here
//! (see `accessor.rs` for why). What is used: the default scene (or `--scene-index`), its node
//! hierarchy (TRS with normalized quaternions, or matrices), every triangle primitive (lists,
//! strips, fans; points and lines are skipped with a warning), positions, normals, `TEXCOORD_0`,
//! `TEXCOORD_1` (when a texture slot of the material reads it), `COLOR_0` and tangents (generated
//! with MikkTSpace when a normal map needs them); materials with every texture as a slot of its
//! own `texCoord` and KHR_texture_transform (see `material_map.rs`: made per primitive, so a
//! primitive without a uv set a slot reads gets a variant of the material without that slot);
//! perspective and orthographic cameras; KHR_lights_punctual lights.
//!
//! Units: KHR_lights_punctual gives point and spot intensities in candela (lm/sr) and
//! directional illuminance in lux (lm/m²). The renderer works in radiometric units, so they are
//! divided by 683 lm/W, the luminous efficacy that defines the candela (monochromatic light at
//! 540 THz, SI brochure 9th ed. §2.3.1): `W/sr = cd / 683`, `W/m² = lux / 683`, per RGB channel
//! after multiplying by the light's linear colour.
//!
//! UVs: glTF puts the texture origin at the top left, the renderer (like OBJ) at the bottom
//! left, so `v` is flipped on load (`v' = 1 − v`); each slot's KHR_texture_transform is applied
//! per hit in the flipped convention ([`UvTransform::gltf`]).

use super::accessor::{read_colors, read_floats, read_indices, read_triangle_list, read_vectors, view_bytes};
use super::gltf_ext::{read_extensions, TextureRef};
use super::limits::LoadLimits;
use super::material_map::{
    FileMaterial, GltfMaterial, MaterialParams, MaterialSource, SceneMaterials, SpecularGlossiness,
};
use super::options::LoadOptions;
use super::report::{LoadReport, Loaded, WarningCounter};
use super::resolve::{read_referenced_file, AssetResolver};
use super::texture::{to_texture, TexelSpace};
use crate::camera::{Camera, Projection};
use crate::color::Color;
use crate::error::{Error, Result};
use crate::geometry::{Instance, Mesh, Prototype};
use crate::light::{DirectionalLight, Light, SpotLight};
use crate::material::{
    AlphaMode, Extensions, Material, NormalMap, OcclusionMap, Texture, TextureSlot, UvTransform, WrapMode,
};
use crate::scene::Scene;
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::mesh::{Mode, Semantic};
use ::gltf::Gltf;
use glam::{Affine3A, Mat4, Quat, Vec2, Vec3, Vec3A, Vec4};
use image::DynamicImage;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// The extensions whose data is used (a file may require any of these).
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_clearcoat",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_pbrSpecularGlossiness",
    "KHR_materials_sheen",
    "KHR_materials_specular",
    "KHR_materials_transmission",
    "KHR_materials_unlit",
    "KHR_materials_volume",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
    "EXT_mesh_gpu_instancing",
];

/// The luminous efficacy that defines the candela, lm/W.
pub const LUMENS_PER_WATT: f32 = 683.0;

/// POSITION: float, or any 8/16-bit integer with KHR_mesh_quantization.
const POSITION_TYPES: &[DataType] = &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16];
/// NORMAL and TANGENT: float, or normalized i8/i16 with KHR_mesh_quantization.
const DIRECTION_TYPES: &[DataType] = &[DataType::F32, DataType::I8, DataType::I16];
/// TEXCOORD_n: float, normalized u8/u16 (core), i8/i16 and unnormalized (quantization).
const TEXCOORD_TYPES: &[DataType] = &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16];

/// Loads a glTF or GLB file whose bytes are `bytes`.
pub(super) fn load_gltf(path: &Path, bytes: &[u8], options: &LoadOptions) -> Result<Loaded> {
    let err = |m: String| Error::load(path, m);
    let mut gltf = parse(bytes).map_err(err)?;
    let resolver = AssetResolver::for_asset(path, options.allow_external_files);
    // The GLB binary chunk is moved into the buffers, not copied (a copy would double the load's
    // largest allocation).
    let blob = gltf.blob.take();
    let buffers = load_buffers(&gltf, blob, &resolver).map_err(err)?;
    check_declared_triangles(&gltf, &options.limits).map_err(err)?;
    let mut loader = Loader {
        doc: &gltf.document,
        resolver,
        limits: options.limits,
        buffers,
        images: HashMap::new(),
        textures: HashMap::new(),
        prefetched: HashMap::new(),
        collecting: None,
        materials: HashMap::new(),
        scene_materials: SceneMaterials::default(),
        default_material: None,
        scene: Scene::new(path.display().to_string()),
        report: LoadReport::default(),
        counter: WarningCounter::default(),
        cameras: Vec::new(),
        instanced_triangles: 0,
        declared_instances: 0,
    };
    for ext in gltf.extensions_used() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            loader.report.warnings.push(format!("extension {ext} is used by the file but not supported; ignored"));
        }
    }
    loader.load_scene(options).map_err(err)?;
    let Loader { mut scene, mut report, counter, mut cameras, .. } = loader;
    cameras.sort_by_key(|c| (c.0, c.1));
    for (_, _, cam, desc) in cameras {
        scene.cameras.push(cam);
        report.camera_sources.push(desc);
    }
    counter.flush_into(&mut report.warnings);
    Ok(Loaded { scene, report })
}

/// Parses and validates the document; a required extension that is not supported is named.
fn parse(bytes: &[u8]) -> Result<Gltf, String> {
    let gltf = Gltf::from_slice_without_validation(bytes).map_err(|e| match e {
        ::gltf::Error::Binary(e) => format!("malformed GLB container: {e}"),
        ::gltf::Error::Deserialize(e) => format!("malformed glTF JSON: {e}"),
        e => format!("cannot parse: {e}"),
    })?;
    let root = gltf.document.as_json();
    let version = root.asset.version.as_str();
    if !version.starts_with("2.") {
        return Err(format!("glTF version {version} is not supported (only 2.x)"));
    }
    let unsupported: Vec<&str> =
        root.extensions_required.iter().map(String::as_str).filter(|e| !SUPPORTED_EXTENSIONS.contains(e)).collect();
    if !unsupported.is_empty() {
        return Err(format!(
            "the file requires extension{} {}, which prtracer does not support (supported: {})",
            if unsupported.len() > 1 { "s" } else { "" },
            unsupported.join(", "),
            SUPPORTED_EXTENSIONS.join(", ")
        ));
    }
    // gltf-json's validation indexes `accessors` with the POSITION attribute's index before
    // checking it (gltf-json 1.4.1, mesh.rs `primitive_validate_hook`), so an out-of-range index
    // would panic there: check attribute indices first. (Found by tests/loader_fuzz.rs.)
    for (mi, mesh) in root.meshes.iter().enumerate() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= root.accessors.len() {
                    let name = match semantic {
                        ::gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        ::gltf::json::validation::Checked::Invalid => "an attribute".to_string(),
                    };
                    return Err(format!(
                        "meshes[{mi}].primitives[{pi}]: {name} refers to accessor {}, but the file has {}",
                        index.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    use ::gltf::json::validation::Validate;
    let mut errors = Vec::new();
    root.validate(root, ::gltf::json::Path::new, &mut |path, error| {
        let path = path().to_string();
        // Required extensions were checked above against our own list (which includes
        // KHR_mesh_quantization, handled here but unknown to the gltf crate). POSITION's
        // min/max are required by the spec but not needed (bounds are computed from the data),
        // and exporters omit them: not a reason to refuse a file.
        let position_bounds = path.contains("attributes[\"POSITION\"].m");
        if !path.starts_with("extensionsRequired") && !position_bounds {
            errors.push(format!("{path}: {error}"));
        }
    });
    if !errors.is_empty() {
        let n = errors.len();
        errors.truncate(5);
        return Err(format!(
            "invalid glTF: {}{}",
            errors.join("; "),
            if n > 5 { format!(" (and {} more)", n - 5) } else { String::new() }
        ));
    }
    Ok(gltf)
}

/// Refuses a file whose meshes declare more triangles than allowed, before reading them.
/// (Instancing — several nodes drawing one mesh — is counted as the meshes are instanced, in
/// [`Loader::add_mesh`].)
fn check_declared_triangles(gltf: &Gltf, limits: &LoadLimits) -> Result<(), String> {
    let total =
        gltf.meshes().flat_map(|m| m.primitives()).map(|p| declared_triangles(&p)).fold(0u64, u64::saturating_add);
    limits.check_triangles(total)
}

/// The triangles a primitive declares (from its accessor counts, before any data is read).
fn declared_triangles(prim: &::gltf::Primitive) -> u64 {
    let n = match prim.indices() {
        Some(a) => a.count(),
        None => prim.get(&Semantic::Positions).map_or(0, |a| a.count()),
    } as u64;
    match prim.mode() {
        Mode::Triangles => n / 3,
        Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
        _ => 0,
    }
}

/// Reads a URI: `data:` (base64 or percent-encoded) or a file reference that `resolver` allows,
/// of which at most `max_len` bytes are read (a buffer's byteLength: the rest is not part of it).
fn read_uri(resolver: &AssetResolver, uri: &str, max_len: Option<u64>) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (meta, payload) = rest.split_once(',').ok_or("data URI without ','")?;
        return if meta.ends_with(";base64") {
            base64::decode(payload.trim()).map_err(|e| format!("data URI is not valid base64: {e}"))
        } else {
            Ok(urlencoding::decode_binary(payload.as_bytes()).into_owned())
        };
    }
    let file = resolver.resolve_uri(uri)?;
    read_referenced_file(&file, max_len)
}

/// The data of every buffer, in order; `blob` is the GLB binary chunk, if any.
fn load_buffers(gltf: &Gltf, mut blob: Option<Vec<u8>>, resolver: &AssetResolver) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::new();
    for b in gltf.buffers() {
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                format!("buffer {} refers to the GLB binary chunk, which the file does not have", b.index())
            })?,
            ::gltf::buffer::Source::Uri(uri) => {
                read_uri(resolver, uri, Some(b.length() as u64)).map_err(|e| format!("buffer {}: {e}", b.index()))?
            }
        };
        if data.len() < b.length() {
            return Err(format!(
                "buffer {} has {} bytes, but the file declares byteLength {}",
                b.index(),
                data.len(),
                b.length()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// A camera found in the hierarchy: (glTF camera index, traversal order, camera, description).
type FoundCamera = (usize, usize, Camera, String);

struct Loader<'a> {
    doc: &'a ::gltf::Document,
    resolver: AssetResolver,
    limits: LoadLimits,
    buffers: Vec<Vec<u8>>,
    images: HashMap<usize, Arc<DynamicImage>>,
    textures: HashMap<TextureKey, Arc<Texture>>,
    /// The textures [`Loader::prefetch_textures`] made (or the error reading their image),
    /// taken by [`Loader::texture`] when a material asks for them.
    prefetched: HashMap<TextureKey, Result<Arc<Texture>, String>>,
    /// While [`Loader::prefetch_textures`] walks the materials: the textures and images they use.
    collecting: Option<TextureUse>,
    /// Each glTF material's data (textures loaded), made once whatever its primitives have.
    materials: HashMap<usize, (FileMaterial, GltfMaterialUse)>,
    /// Scene materials per (glTF material, what its primitive lacks of what it uses).
    scene_materials: SceneMaterials<usize>,
    /// The scene material of primitives without a material.
    default_material: Option<u32>,
    scene: Scene,
    report: LoadReport,
    counter: WarningCounter,
    cameras: Vec<FoundCamera>,
    /// Triangles declared by the mesh instances read so far: a small file can draw one large mesh
    /// from thousands of nodes, so the triangle cap is checked per instance, before reading it.
    instanced_triangles: u64,
    /// Mesh instances declared so far (nodes drawing a mesh, EXT_mesh_gpu_instancing entries),
    /// checked against the cap before their transforms are allocated.
    declared_instances: u64,
}

/// A texture as the scene uses it: the glTF image, its sampler's wrap modes (as `u8`) and how
/// its texels are read.
type TextureKey = (usize, u8, u8, TexelSpace);

/// The textures the scene's materials use, found before any image is read.
#[derive(Default)]
struct TextureUse {
    /// The textures the materials' slots make, in order of first use (repeats included).
    keys: Vec<TextureKey>,
    /// Every image a texture of the materials refers to, whether its slot is read or dropped.
    images: std::collections::HashSet<usize>,
}

/// What a primitive needs to know of its material before its attributes are read.
#[derive(Clone, Copy, Debug, Default)]
struct GltfMaterialUse {
    /// A texture slot reads `TEXCOORD_1` (which is read only then).
    reads_set1: bool,
}

/// A KHR_texture_transform as the file gives it: offset, rotation, scale, texCoord override.
type TransformSpec = (Vec2, f32, Vec2, Option<u32>);

/// KHR_texture_transform from its JSON (for normalTexture and occlusionTexture, whose
/// extension the gltf crate leaves unparsed), with the extension's defaults.
fn transform_from_json(v: &::gltf::json::Value) -> TransformSpec {
    let pair = |key: &str, default: Vec2| {
        let a = v.get(key).and_then(|a| a.as_array()).filter(|a| a.len() == 2);
        a.and_then(|a| Some(Vec2::new(a[0].as_f64()? as f32, a[1].as_f64()? as f32))).unwrap_or(default)
    };
    let rotation = v.get("rotation").and_then(|r| r.as_f64()).unwrap_or(0.0) as f32;
    let tex_coord = v.get("texCoord").and_then(|t| t.as_u64()).map(|t| t.min(u32::MAX as u64) as u32);
    (pair("offset", Vec2::ZERO), rotation, pair("scale", Vec2::ONE), tex_coord)
}

/// A textureInfo's transform.
fn info_transform(info: &::gltf::texture::Info) -> Option<TransformSpec> {
    info.texture_transform().map(|t| (Vec2::from(t.offset()), t.rotation(), Vec2::from(t.scale()), t.tex_coord()))
}

impl Loader<'_> {
    fn load_scene(&mut self, options: &LoadOptions) -> Result<(), String> {
        let n_scenes = self.doc.scenes().len();
        let roots: Vec<::gltf::Node> = match options.scene_index {
            Some(i) => self
                .doc
                .scenes()
                .nth(i)
                .ok_or_else(|| format!("--scene-index {i}: the file has {n_scenes} scene(s)"))?
                .nodes()
                .collect(),
            None => match self.doc.default_scene().or_else(|| self.doc.scenes().next()) {
                Some(s) => s.nodes().collect(),
                None => {
                    // No scene: render every node that is nobody's child.
                    let mut is_child = vec![false; self.doc.nodes().len()];
                    for n in self.doc.nodes() {
                        for c in n.children() {
                            is_child[c.index()] = true;
                        }
                    }
                    if self.doc.nodes().len() > 0 {
                        self.report.warnings.push("the file has no scenes; all root nodes are used".into());
                    }
                    self.doc.nodes().filter(|n| !is_child[n.index()]).collect()
                }
            },
        };
        let mut visited = vec![false; self.doc.nodes().len()];
        // Meshes are read after the walk, once it is known which are drawn more than once.
        let mut draws: Vec<(::gltf::Mesh, Mat4, String, Option<Vec<Mat4>>)> = Vec::new();
        let mut uses = vec![0u64; self.doc.meshes().len()];
        let mut stack: Vec<(::gltf::Node, Mat4)> = roots.into_iter().rev().map(|n| (n, Mat4::IDENTITY)).collect();
        let mut order = 0usize;
        while let Some((node, parent)) = stack.pop() {
            let i = node.index();
            if visited[i] {
                return Err(format!(
                    "node {i} appears twice in the scene's hierarchy (glTF requires a tree; a cycle?)"
                ));
            }
            visited[i] = true;
            let world = parent * self.local_matrix(&node)?;
            if !world.is_finite() {
                return Err(format!("node {i}: its world transform is not finite"));
            }
            let node_name = node.name().map_or_else(|| format!("node {i}"), |n| format!("node {i} '{n}'"));
            if let Some(mesh) = node.mesh() {
                let instances = self.instance_transforms(&node)?;
                if instances.is_none() {
                    self.declared_instances += 1;
                    self.limits.check_instances(self.declared_instances).map_err(|e| format!("{node_name}: {e}"))?;
                }
                uses[mesh.index()] += instances.as_ref().map_or(1, |v| v.len().max(1) as u64);
                draws.push((mesh, world, node_name.clone(), instances));
            }
            if let Some(cam) = node.camera() {
                self.add_camera(&cam, world, &node_name, order);
                order += 1;
            }
            if let Some(light) = node.light() {
                self.add_light(&light, world, &node_name);
            }
            if node.skin().is_some() {
                self.counter.add("skins ignored (meshes drawn in their bind pose)", || node_name.clone());
            }
            let children: Vec<_> = node.children().collect();
            for c in children.into_iter().rev() {
                stack.push((c, world));
            }
        }
        let mut used = std::collections::HashSet::new();
        let materials: Vec<::gltf::Material> = draws
            .iter()
            .flat_map(|d| d.0.primitives())
            .filter(|p| is_drawn(p))
            .map(|p| p.material())
            .filter(|m| m.index().is_some_and(|i| used.insert(i)))
            .collect();
        self.prefetch_textures(&materials);
        let mut prototypes: HashMap<usize, Option<u32>> = HashMap::new();
        for (mesh, world, node_name, instances) in draws {
            if options.flatten_instances || uses[mesh.index()] < 2 {
                self.add_flattened(&mesh, world, &node_name, instances)?;
                continue;
            }
            let prototype = match prototypes.get(&mesh.index()) {
                Some(p) => *p,
                None => {
                    let p = self.add_prototype(&mesh, &node_name)?;
                    prototypes.insert(mesh.index(), p);
                    p
                }
            };
            let Some(prototype) = prototype else { continue };
            let transforms = instances.unwrap_or_else(|| vec![Mat4::IDENTITY]);
            for (k, t) in transforms.iter().enumerate() {
                let m = world * *t;
                if !m.is_finite() {
                    return Err(format!("{node_name}: EXT_mesh_gpu_instancing instance {k} is not finite"));
                }
                let transform = Affine3A::from_mat4(m);
                if transform.matrix3.determinant() == 0.0 || !transform.inverse().is_finite() {
                    self.counter.add("mesh instances with a singular transform (nothing to draw) skipped", || {
                        format!("{node_name} instance {k}")
                    });
                    continue;
                }
                self.scene.instances.push(Instance { prototype, transform });
            }
        }
        if self.doc.animations().len() > 0 {
            self.report.warnings.push(format!("{} animation(s) ignored", self.doc.animations().len()));
        }
        Ok(())
    }

    /// Reads `mesh` once as a prototype for instances (object space); `None` when none of its
    /// primitives has triangles.
    fn add_prototype(&mut self, mesh: &::gltf::Mesh, node_name: &str) -> Result<Option<u32>, String> {
        let first = self.scene.meshes.len();
        self.add_mesh(mesh, Mat4::IDENTITY, node_name)?;
        let meshes = self.scene.meshes.split_off(first);
        if meshes.is_empty() {
            return Ok(None);
        }
        let name = mesh.name().map_or_else(|| format!("mesh {}", mesh.index()), str::to_string);
        self.scene.prototypes.push(Prototype { name, meshes });
        Ok(Some(self.scene.prototypes.len() as u32 - 1))
    }

    /// Draws `mesh` by copying it: once at `world`, or once per EXT_mesh_gpu_instancing instance
    /// (`world · instance`; the mesh is read for the first and its primitives are copied for the
    /// others).
    fn add_flattened(
        &mut self,
        mesh: &::gltf::Mesh,
        world: Mat4,
        node_name: &str,
        instances: Option<Vec<Mat4>>,
    ) -> Result<(), String> {
        let first = self.scene.meshes.len();
        let Some(instances) = instances else { return self.add_mesh(mesh, world, node_name) };
        let (head, rest) = instances.split_first().unwrap_or((&Mat4::IDENTITY, &[]));
        self.add_mesh(mesh, world * *head, &format!("{node_name} instance 0"))?;
        let added: Vec<Mesh> = self.scene.meshes[first..].to_vec();
        let triangles: u64 = added.iter().map(|m| m.indices.len() as u64).sum();
        for (k, t) in rest.iter().enumerate() {
            let m = world * *t;
            if !m.is_finite() {
                return Err(format!("{node_name}: EXT_mesh_gpu_instancing instance {} is not finite", k + 1));
            }
            self.instanced_triangles = self.instanced_triangles.saturating_add(triangles);
            self.limits
                .check_triangles(self.instanced_triangles)
                .map_err(|e| format!("{node_name}: {e} (counting every EXT_mesh_gpu_instancing instance)"))?;
            for mut copy in added.iter().cloned() {
                copy.transform = Affine3A::from_mat4(m);
                self.scene.meshes.push(copy);
            }
        }
        Ok(())
    }

    /// EXT_mesh_gpu_instancing: the node's instance transforms T·R·S (each attribute optional,
    /// all of one count; rotations are unit quaternions, float or normalized i8/i16), or `None`
    /// when the node does not use the extension.
    fn instance_transforms(&mut self, node: &::gltf::Node) -> Result<Option<Vec<Mat4>>, String> {
        let Some(ext) = node.extension_value("EXT_mesh_gpu_instancing") else { return Ok(None) };
        let what = format!("node {}: EXT_mesh_gpu_instancing", node.index());
        let attributes = ext
            .get("attributes")
            .and_then(|a| a.as_object())
            .ok_or_else(|| format!("{what} has no attributes object"))?;
        let read = |name: &str, dims: Dimensions, types: &[DataType]| -> Result<Option<Vec<f32>>, String> {
            let Some(v) = attributes.get(name) else { return Ok(None) };
            let index = v.as_u64().ok_or_else(|| format!("{what}.{name} must be an accessor index"))?;
            let acc = usize::try_from(index)
                .ok()
                .and_then(|i| self.doc.accessors().nth(i))
                .ok_or_else(|| format!("{what}.{name}: accessor {index} does not exist"))?;
            read_floats(&acc, &self.buffers, name, dims, types).map(Some).map_err(|e| format!("{what}: {e}"))
        };
        let t = read("TRANSLATION", Dimensions::Vec3, &[DataType::F32])?;
        let r = read("ROTATION", Dimensions::Vec4, &[DataType::F32, DataType::I8, DataType::I16])?;
        let s = read("SCALE", Dimensions::Vec3, &[DataType::F32])?;
        let counts =
            [t.as_ref().map(|v| v.len() / 3), r.as_ref().map(|v| v.len() / 4), s.as_ref().map(|v| v.len() / 3)];
        let Some(n) = counts.iter().flatten().copied().max() else {
            return Err(format!("{what} has none of TRANSLATION, ROTATION and SCALE"));
        };
        if counts.iter().flatten().any(|&c| c != n) {
            return Err(format!("{what}: TRANSLATION, ROTATION and SCALE have different counts {counts:?}"));
        }
        for other in attributes.keys().filter(|a| !["TRANSLATION", "ROTATION", "SCALE"].contains(&a.as_str())) {
            self.counter.add("EXT_mesh_gpu_instancing attributes other than TRS ignored", || format!("{what}.{other}"));
        }
        self.declared_instances += n as u64;
        self.limits.check_instances(self.declared_instances).map_err(|e| format!("{what}: {e}"))?;
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let tr = t.as_ref().map_or(Vec3::ZERO, |v| Vec3::from_slice(&v[3 * i..]));
            let sc = s.as_ref().map_or(Vec3::ONE, |v| Vec3::from_slice(&v[3 * i..]));
            let q = r.as_ref().map_or(Vec4::W, |v| Vec4::from_slice(&v[4 * i..]));
            let len = q.length();
            if !(tr.is_finite() && sc.is_finite() && len.is_finite() && len > 1e-12) {
                return Err(format!("{what}: instance {i} has a non-finite or zero transform"));
            }
            out.push(Mat4::from_scale_rotation_translation(sc, Quat::from_vec4(q / len), tr));
        }
        Ok(Some(out))
    }

    /// The node's local transform: its matrix, or T·R·S with the quaternion normalized.
    fn local_matrix(&mut self, node: &::gltf::Node) -> Result<Mat4, String> {
        let i = node.index();
        match node.transform() {
            ::gltf::scene::Transform::Matrix { matrix } => {
                let m = Mat4::from_cols_array_2d(&matrix);
                if !m.is_finite() {
                    return Err(format!("node {i}: matrix has non-finite entries"));
                }
                if m.row(3) != Vec4::new(0.0, 0.0, 0.0, 1.0) {
                    self.counter
                        .add("node matrices with a projective last row (used as affine)", || format!("node {i}"));
                }
                Ok(m)
            }
            ::gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                let (t, s) = (Vec3::from(translation), Vec3::from(scale));
                let q = Vec4::from(rotation);
                if !(t.is_finite() && s.is_finite() && q.is_finite()) {
                    return Err(format!("node {i}: translation, rotation or scale is not finite"));
                }
                let len = q.length();
                if len.is_nan() || len <= 1e-12 {
                    return Err(format!("node {i}: rotation quaternion {rotation:?} has zero length"));
                }
                if (len - 1.0).abs() > 1e-4 {
                    self.counter.add("non-unit rotation quaternions normalized", || format!("node {i}, length {len}"));
                }
                let q = Quat::from_vec4(q / len);
                Ok(Mat4::from_scale_rotation_translation(s, q, t))
            }
        }
    }

    /// Reads the triangle primitives of `mesh` drawn at `world` into scene meshes. What needs the
    /// loader (skips, the triangle cap, the material) is settled per primitive in file order, the
    /// attributes of all primitives are then decoded in parallel ([`decode_primitive`]), and the
    /// meshes are added in file order with their warnings in the order a serial read gives them.
    fn add_mesh(&mut self, mesh: &::gltf::Mesh, world: Mat4, node_name: &str) -> Result<(), String> {
        let transform = Affine3A::from_mat4(world);
        let n_prims = mesh.primitives().len();
        let mesh_name = mesh.name().map_or_else(|| format!("mesh {}", mesh.index()), str::to_string);
        let mut steps = Vec::with_capacity(n_prims);
        for prim in mesh.primitives() {
            let what = format!("{node_name}, mesh {} primitive {}", mesh.index(), prim.index());
            if !is_triangles(prim.mode()) {
                steps.push(Step::Skip("point and line primitives skipped", what));
                continue;
            }
            if prim.get(&Semantic::Positions).is_none() {
                steps.push(Step::Skip("primitives without POSITION skipped", what));
                continue;
            }
            self.instanced_triangles = self.instanced_triangles.saturating_add(declared_triangles(&prim));
            if let Err(e) = self.limits.check_triangles(self.instanced_triangles) {
                steps.push(Step::Fail(format!("{what}: {e} (counting every node that draws a mesh)")));
                break;
            }
            // The material's warnings are kept apart and replayed before the primitive's own.
            let outer = std::mem::take(&mut self.counter);
            let usage = self.material(&prim.material());
            let warnings = std::mem::replace(&mut self.counter, outer);
            match usage {
                Ok(usage) => {
                    let name = if n_prims > 1 { format!("{mesh_name}/{}", prim.index()) } else { mesh_name.clone() };
                    steps.push(Step::Draw(Box::new(PrimitiveJob { prim, name, what, usage, warnings })));
                }
                Err(e) => {
                    steps.push(Step::Fail(e));
                    break;
                }
            }
        }
        let (buffers, materials) = (&self.buffers, &self.materials);
        let decoded: Vec<Option<Result<Decoded, String>>> = steps
            .par_iter()
            .map(|s| match s {
                Step::Draw(job) => Some(decode_primitive(job, buffers, transform).map(|mut d| {
                    // MikkTSpace tangents, when the material's normal map needs them, here in
                    // parallel rather than when the scene material is made (where the mesh
                    // then has them): only for a mesh that is added.
                    let file = job.prim.material().index().and_then(|i| materials.get(&i)).map(|m| &m.0);
                    if let Some(file) = file.filter(|_| !d.mesh.indices.is_empty() && d.mesh.validate().is_ok()) {
                        d.tangent_note = d.mesh.prepare_for(&file.params).map(|note| format!("{}: {note}", file.what));
                    }
                    d
                })),
                _ => None,
            })
            .collect();
        for (step, decoded) in steps.into_iter().zip(decoded) {
            let job = match step {
                Step::Skip(kind, what) => {
                    self.counter.add(kind, || what);
                    continue;
                }
                Step::Fail(e) => return Err(e),
                Step::Draw(job) => job,
            };
            let PrimitiveJob { prim, what, warnings, .. } = *job;
            self.counter.absorb(warnings);
            let Some(decoded) = decoded else { continue };
            let Decoded { mut mesh, tangents_ignored, tail_ignored, tangent_note } = decoded?;
            if tangents_ignored {
                self.counter.add("TANGENT without NORMAL ignored (glTF 2.0 §3.7.2.1)", || what.clone());
            }
            if tail_ignored {
                self.counter.add("triangle lists whose length is not a multiple of 3 (tail ignored)", || what.clone());
            }
            if prim.morph_targets().len() > 0 {
                self.counter.add("morph targets ignored", || what.clone());
            }
            if mesh.indices.is_empty() {
                continue;
            }
            mesh.validate().map_err(|e| format!("{what}: {e}"))?;
            self.report.warnings.extend(tangent_note);
            mesh.material = self.scene_material(prim.material().index(), &mut mesh);
            self.scene.meshes.push(mesh);
        }
        Ok(())
    }

    /// Reads, in parallel, the images of the textures that `materials` (those of the drawn
    /// primitives) use and makes those textures, for [`Loader::texture`] to take. Which textures
    /// those are is found by reading the materials with [`Loader::texture`] only recording what
    /// is asked for (so a slot that is dropped, reading `TEXCOORD_2` say, reads no image). An
    /// image that no texture of these materials refers to is not read, and is warned about.
    fn prefetch_textures(&mut self, materials: &[::gltf::Material]) {
        let outer = std::mem::take(&mut self.counter);
        self.collecting = Some(TextureUse::default());
        for m in materials {
            // Errors are met again, in order, when the primitives are read.
            let _ = self.material(m);
        }
        let usage = self.collecting.take().unwrap_or_default();
        self.counter = outer;
        for image in self.doc.images().filter(|im| !usage.images.contains(&im.index())) {
            let json = &self.doc.as_json().images[image.index()];
            self.counter
                .add("images used by no material of the scene, not read", || image_description(&image, json, true));
        }
        let mut seen = std::collections::HashSet::new();
        let keys: Vec<TextureKey> = usage.keys.into_iter().filter(|k| seen.insert(*k)).collect();
        let mut seen = std::collections::HashSet::new();
        let images: Vec<::gltf::Image> =
            keys.iter().filter(|k| seen.insert(k.0)).filter_map(|k| self.doc.images().nth(k.0)).collect();
        let (doc, buffers, resolver, limits) = (self.doc, &self.buffers, &self.resolver, &self.limits);
        self.report.images_decoded += images.len();
        let decoded: HashMap<usize, Result<DynamicImage, String>> =
            images.par_iter().map(|im| (im.index(), read_image(doc, im, buffers, resolver, limits))).collect();
        let textures: Vec<(TextureKey, Result<Arc<Texture>, String>)> = keys
            .par_iter()
            .filter_map(|&key| {
                let (image, result) = (doc.images().nth(key.0)?, decoded.get(&key.0)?);
                let (wrap_u, wrap_v) = (wrap_from_u8(key.1), wrap_from_u8(key.2));
                let t = match result {
                    Ok(img) => Ok(Arc::new(make_texture(&image, img, wrap_u, wrap_v, key.3))),
                    Err(e) => Err(e.clone()),
                };
                Some((key, t))
            })
            .collect();
        self.prefetched.extend(textures);
    }

    fn image(&mut self, image: &::gltf::Image) -> Result<Arc<DynamicImage>, String> {
        let i = image.index();
        if let Some(img) = self.images.get(&i) {
            return Ok(img.clone());
        }
        self.report.images_decoded += 1;
        let img = Arc::new(read_image(self.doc, image, &self.buffers, &self.resolver, &self.limits)?);
        self.images.insert(i, img.clone());
        Ok(img)
    }

    /// A texture with the sampler's wrap modes, read as colour (sRGB → linear) or data.
    fn texture(&mut self, tex: &::gltf::Texture, space: TexelSpace) -> Result<Arc<Texture>, String> {
        let wrap = |m: ::gltf::texture::WrappingMode| match m {
            ::gltf::texture::WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
            ::gltf::texture::WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
            ::gltf::texture::WrappingMode::Repeat => WrapMode::Repeat,
        };
        let sampler = tex.sampler();
        let image = tex.source();
        let (wrap_u, wrap_v) = (wrap(sampler.wrap_s()), wrap(sampler.wrap_t()));
        let key = (image.index(), wrap_u as u8, wrap_v as u8, space);
        if let Some(c) = &mut self.collecting {
            c.keys.push(key);
            return Ok(Arc::new(Texture::new("(collecting)", 1, 1, vec![Color::BLACK]).expect("1x1 texture")));
        }
        if let Some(t) = self.textures.get(&key) {
            return Ok(t.clone());
        }
        let t = match self.prefetched.remove(&key) {
            Some(t) => t?,
            None => {
                let img = self.image(&image)?;
                Arc::new(make_texture(&image, &img, wrap_u, wrap_v, space))
            }
        };
        self.textures.insert(key, t.clone());
        Ok(t)
    }

    /// The slot of material property `property` of `what`: its texture, its `texCoord` (or its
    /// KHR_texture_transform's override) and its transform. None, with a warning naming both,
    /// when the set is above 1 (only `TEXCOORD_0` and `TEXCOORD_1` are read).
    fn slot(
        &mut self,
        what: &str,
        property: &str,
        tex: &::gltf::Texture,
        tex_coord: u32,
        transform: Option<TransformSpec>,
        space: TexelSpace,
    ) -> Result<Option<TextureSlot>, String> {
        let set = transform.and_then(|t| t.3).unwrap_or(tex_coord);
        if let Some(c) = &mut self.collecting {
            c.images.insert(tex.source().index());
        }
        if set > 1 {
            self.counter.add("texture slots reading TEXCOORD_2 or above ignored (only sets 0 and 1 are read)", || {
                format!("{what} {property} (texCoord {set})")
            });
            return Ok(None);
        }
        let texture = self.texture(tex, space).map_err(|e| format!("{what} {property}: {e}"))?;
        let transform = transform.map(|(offset, rotation, scale, _)| UvTransform::gltf(offset, rotation, scale));
        Ok(Some(TextureSlot { texture, tex_coord: set as u8, transform }))
    }

    /// [`Loader::slot`] of a textureInfo.
    fn info_slot(
        &mut self,
        what: &str,
        property: &str,
        info: Option<::gltf::texture::Info>,
        space: TexelSpace,
    ) -> Result<Option<TextureSlot>, String> {
        match info {
            Some(info) => self.slot(what, property, &info.texture(), info.tex_coord(), info_transform(&info), space),
            None => Ok(None),
        }
    }

    /// The scene material for `mesh`, drawn with glTF material `index` (None: no material),
    /// whose data [`Loader::material`] has prepared.
    fn scene_material(&mut self, index: Option<usize>, mesh: &mut Mesh) -> u32 {
        let prepared = index.and_then(|i| self.materials.get(&i).map(|(file, _)| (i, file)));
        if let Some((i, file)) = prepared {
            return self.scene_materials.get(i, file, mesh, &mut self.scene, &mut self.report);
        }
        if let Some(d) = self.default_material {
            return d;
        }
        let d = self.scene.add_material(Material::default());
        self.report.material_sources.push("default (primitives without a material): Lambert 0.8 grey".into());
        self.default_material = Some(d);
        d
    }

    /// Reads glTF material `m` (once per material): its data for the mapping, with every
    /// texture as a slot, and whether its primitives must provide `TEXCOORD_1`.
    fn material(&mut self, m: &::gltf::Material) -> Result<GltfMaterialUse, String> {
        let Some(index) = m.index() else {
            return Ok(GltfMaterialUse::default());
        };
        if let Some((_, usage)) = self.materials.get(&index) {
            return Ok(*usage);
        }
        let name = m.name().map_or_else(|| format!("material {index}"), str::to_string);
        let what = format!("material {index} '{name}'");
        let pbr = m.pbr_metallic_roughness();
        let factor = Vec4::from(pbr.base_color_factor());
        let w = what.as_str();
        let mut g = GltfMaterial {
            base_color: Color::from(factor.truncate().to_array()),
            alpha: factor.w,
            base_color_texture: self.info_slot(w, "baseColorTexture", pbr.base_color_texture(), TexelSpace::Color)?,
            metallic: pbr.metallic_factor(),
            roughness: pbr.roughness_factor(),
            metallic_roughness_texture: self.info_slot(
                w,
                "metallicRoughnessTexture",
                pbr.metallic_roughness_texture(),
                TexelSpace::Data,
            )?,
            emissive: Color::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0),
            emissive_texture: self.info_slot(w, "emissiveTexture", m.emissive_texture(), TexelSpace::Color)?,
            ior: m.ior().unwrap_or(1.5),
            unlit: m.unlit(),
            double_sided: m.double_sided(),
            alpha_mode: match m.alpha_mode() {
                ::gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                ::gltf::material::AlphaMode::Mask => AlphaMode::Mask { cutoff: m.alpha_cutoff().unwrap_or(0.5) },
                ::gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
            ..GltfMaterial::default()
        };
        if let AlphaMode::Mask { cutoff } = g.alpha_mode {
            if !cutoff.is_finite() || cutoff < 0.0 {
                return Err(format!("{what}: alphaCutoff {cutoff} must be a non-negative number"));
            }
        }
        if let Some(tr) = m.transmission() {
            g.transmission = tr.transmission_factor();
            g.transmission_texture =
                self.info_slot(w, "transmissionTexture", tr.transmission_texture(), TexelSpace::Data)?;
        }
        if let Some(n) = m.normal_texture() {
            let transform = n.extension_value("KHR_texture_transform").map(transform_from_json);
            let slot = self.slot(w, "normalTexture", &n.texture(), n.tex_coord(), transform, TexelSpace::Data)?;
            g.normal = slot.map(|slot| NormalMap { slot, scale: n.scale() });
        }
        if let Some(o) = m.occlusion_texture() {
            let transform = o.extension_value("KHR_texture_transform").map(transform_from_json);
            let slot = self.slot(w, "occlusionTexture", &o.texture(), o.tex_coord(), transform, TexelSpace::Data)?;
            if slot.is_some() && !g.unlit {
                self.counter
                    .add("occlusion maps scale only the environment's light: unused without --env", || what.clone());
            }
            g.occlusion = slot.map(|slot| OcclusionMap { slot, strength: o.strength() });
        }
        if let Some(sg) = m.pbr_specular_glossiness() {
            g.alpha = sg.diffuse_factor()[3];
            g.specular_glossiness = Some(SpecularGlossiness {
                diffuse: Color::from(Vec4::from(sg.diffuse_factor()).truncate().to_array()),
                specular: Color::from(sg.specular_factor()),
                glossiness: sg.glossiness_factor(),
                diffuse_texture: self.info_slot(w, "diffuseTexture", sg.diffuse_texture(), TexelSpace::Color)?,
                specular_glossiness_texture: self.info_slot(
                    w,
                    "specularGlossinessTexture",
                    sg.specular_glossiness_texture(),
                    TexelSpace::Color,
                )?,
            });
        }
        g.ext = self.material_extensions(m, &what)?.map(Box::new);
        let params = MaterialParams { name, source: MaterialSource::Gltf(g) };
        let mapped = params.mapped();
        let usage = GltfMaterialUse { reads_set1: mapped.texture_slots().iter().any(|(_, s, _)| s.tex_coord == 1) };
        let source = match &params.source {
            MaterialSource::Gltf(g) => describe(&what, g),
            MaterialSource::Mtl(_) => String::new(),
        };
        let file = FileMaterial { params, what, source };
        if self.collecting.is_none() {
            self.materials.insert(index, (file, usage));
        }
        Ok(usage)
    }

    /// KHR_materials_specular, clearcoat, sheen and volume of `m` ([`read_extensions`]), their
    /// textures loaded through the same cache as the core slots; notes on clamped or unused values
    /// are warned about.
    fn material_extensions(&mut self, m: &::gltf::Material, what: &str) -> Result<Option<Extensions>, String> {
        let doc = self.doc;
        let mut slot = |r: &TextureRef| -> Result<Option<TextureSlot>, String> {
            if let (Some(c), Some(tex)) = (&mut self.collecting, doc.textures().nth(r.index)) {
                c.images.insert(tex.source().index());
            }
            if r.tex_coord > 1 {
                self.counter
                    .add("texture slots reading TEXCOORD_2 or above ignored (only sets 0 and 1 are read)", || {
                        format!("{what} extension texture {} (texCoord {})", r.index, r.tex_coord)
                    });
                return Ok(None);
            }
            let tex = doc.textures().nth(r.index).ok_or_else(|| {
                format!("an extension's texture {} does not exist (the file has {})", r.index, doc.textures().len())
            })?;
            let texture = self.texture(&tex, r.space).map_err(|e| format!("extension texture {}: {e}", r.index))?;
            Ok(Some(TextureSlot { texture, tex_coord: r.tex_coord as u8, transform: r.transform }))
        };
        let read = read_extensions(m, &mut slot).map_err(|e| format!("{what}: {e}"))?;
        for note in read.notes {
            self.counter.add("material extension values clamped or not used", || format!("{what}: {note}"));
        }
        Ok(read.ext)
    }

    fn add_camera(&mut self, cam: &::gltf::Camera, world: Mat4, node_name: &str, order: usize) {
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z);
        let up = world.transform_vector3(Vec3::Y);
        let name =
            cam.name().map_or_else(|| format!("camera {}", cam.index()), |n| format!("camera {} '{n}'", cam.index()));
        let (projection, aspect) = match cam.projection() {
            ::gltf::camera::Projection::Perspective(p) => {
                (Projection::Perspective { vertical_fov_deg: p.yfov().to_degrees() }, p.aspect_ratio())
            }
            ::gltf::camera::Projection::Orthographic(o) => {
                (Projection::Orthographic { xmag: o.xmag().abs(), ymag: o.ymag().abs() }, None)
            }
        };
        match Camera::from_frame(eye, forward, up, projection) {
            Some(mut c) => {
                c.authored_aspect = aspect.filter(|a| a.is_finite() && *a > 0.0);
                let aspect = c.authored_aspect.map(|a| format!(", aspect ratio {a}")).unwrap_or_default();
                self.cameras.push((cam.index(), order, c, format!("glTF {name} on {node_name}{aspect}")));
            }
            None => self
                .report
                .warnings
                .push(format!("glTF {name} on {node_name} is degenerate (zero scale or field of view); skipped")),
        }
    }

    fn add_light(&mut self, light: &::gltf::khr_lights_punctual::Light, world: Mat4, node_name: &str) {
        use ::gltf::khr_lights_punctual::Kind;
        let colour = Color::from(light.color());
        let intensity = light.intensity();
        let radiometric = colour * (intensity / LUMENS_PER_WATT);
        let position = Vec3A::from(world.transform_point3(Vec3::ZERO));
        let direction = Vec3A::from(world.transform_vector3(-Vec3::Z)).normalize_or_zero();
        let name = light
            .name()
            .map_or_else(|| format!("light {}", light.index()), |n| format!("light {} '{n}'", light.index()));
        let (l, units) = match light.kind() {
            Kind::Point => (Light::Point(crate::light::PointLight { position, intensity: radiometric }), "cd"),
            Kind::Spot { inner_cone_angle, outer_cone_angle } => (
                Light::Spot(SpotLight {
                    position,
                    direction,
                    intensity: radiometric,
                    cos_inner: inner_cone_angle.cos(),
                    cos_outer: outer_cone_angle.cos(),
                }),
                "cd",
            ),
            Kind::Directional => (Light::Directional(DirectionalLight { direction, irradiance: radiometric }), "lux"),
        };
        if !l.is_valid()
            || (l.position().is_none() && direction == Vec3A::ZERO)
            || intensity.is_nan()
            || intensity < 0.0
        {
            self.report
                .warnings
                .push(format!("glTF {name} on {node_name} is not valid (intensity {intensity}); skipped"));
            return;
        }
        self.scene.lights.push(l);
        self.report.light_sources.push(format!(
            "glTF {name} on {node_name}: {intensity} {units} × colour {colour} → {radiometric} {}",
            if units == "cd" { "W/sr" } else { "W/m²" }
        ));
    }
}

/// Whether a primitive of mode `mode` has triangles (lists, strips, fans).
fn is_triangles(mode: Mode) -> bool {
    !matches!(mode, Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip)
}

/// Whether [`Loader::add_mesh`] reads `prim` (and so its material): triangles with POSITION.
fn is_drawn(prim: &::gltf::Primitive) -> bool {
    is_triangles(prim.mode()) && prim.get(&Semantic::Positions).is_some()
}

/// An image for messages: its index and name, and with `uri` its file's URI.
fn image_description(image: &::gltf::Image, json: &::gltf::json::Image, uri: bool) -> String {
    let i = image.index();
    let mut what = image.name().map_or_else(|| format!("image {i}"), |n| format!("image {i} '{n}'"));
    if let Some(uri) = json.uri.as_deref().filter(|u| uri && !u.starts_with("data:")) {
        what += &format!(" ({})", uri.chars().take(200).collect::<String>());
    }
    what
}

/// Reads and decodes `image` (from its bufferView or URI) under `limits`; errors name the image
/// and its file.
fn read_image(
    doc: &::gltf::Document,
    image: &::gltf::Image,
    buffers: &[Vec<u8>],
    resolver: &AssetResolver,
    limits: &LoadLimits,
) -> Result<DynamicImage, String> {
    // gltf 1.4.1's `Image::source` unwraps the mimeType of an image in a bufferView, which
    // glTF 2.0 (§5.16) requires but a damaged file may lack.
    let json = &doc.as_json().images[image.index()];
    let what = image_description(image, json, false);
    if json.buffer_view.is_some() && json.mime_type.is_none() {
        return Err(format!("{what}: it is stored in a bufferView but has no mimeType (glTF 2.0 §5.16 requires one)"));
    }
    if json.buffer_view.is_none() && json.uri.is_none() {
        return Err(format!("{what}: it has neither a uri nor a bufferView"));
    }
    let what = image_description(image, json, true);
    let bytes: Vec<u8> = match image.source() {
        ::gltf::image::Source::View { view, .. } => {
            view_bytes(&view, buffers).map_err(|e| format!("{what}: {e}"))?.to_vec()
        }
        ::gltf::image::Source::Uri { uri, .. } => read_uri(resolver, uri, None).map_err(|e| format!("{what}: {e}"))?,
    };
    limits.decode_image(&bytes).map_err(|e| format!("{what}: {e}"))
}

/// The texture of a decoded glTF image with its sampler's wrap modes, read as `space`.
fn make_texture(
    image: &::gltf::Image,
    img: &DynamicImage,
    wrap_u: WrapMode,
    wrap_v: WrapMode,
    space: TexelSpace,
) -> Texture {
    let name = image.name().map_or_else(|| format!("image {}", image.index()), str::to_string);
    let mut t = to_texture(&name, img, space);
    (t.wrap_u, t.wrap_v) = (wrap_u, wrap_v);
    t
}

/// The wrap mode stored as `WrapMode as u8` in a [`TextureKey`].
fn wrap_from_u8(m: u8) -> WrapMode {
    [WrapMode::ClampToEdge, WrapMode::MirroredRepeat, WrapMode::Repeat]
        .into_iter()
        .find(|w| *w as u8 == m)
        .unwrap_or(WrapMode::Repeat)
}

/// What [`Loader::add_mesh`] settles for a primitive before its attributes are read.
enum Step<'a> {
    /// Not drawn: the warning's kind and what it is about.
    Skip(&'static str, String),
    /// The load stops here with this error.
    Fail(String),
    /// Drawn: decoded by [`decode_primitive`].
    Draw(Box<PrimitiveJob<'a>>),
}

/// A triangle primitive to decode, with its material's needs and the warnings reading the
/// material gave.
struct PrimitiveJob<'a> {
    prim: ::gltf::Primitive<'a>,
    /// The scene mesh's name.
    name: String,
    /// The primitive, for messages.
    what: String,
    usage: GltfMaterialUse,
    warnings: WarningCounter,
}

/// A decoded primitive: the mesh (material not yet set) and what to warn about.
struct Decoded {
    mesh: Mesh,
    /// TANGENT given without NORMAL, and not read.
    tangents_ignored: bool,
    /// A triangle list whose index count is not a multiple of 3.
    tail_ignored: bool,
    /// The warning generating tangents gave (see `Mesh::prepare_for`).
    tangent_note: Option<String>,
}

/// Decodes the attributes and indices of a triangle primitive (which has POSITION) into a mesh
/// at `transform`: normals and tangents with non-finite values zeroed, uvs with `v` flipped,
/// `TEXCOORD_1` only when the material reads it, strips and fans turned into lists. Needs only
/// the buffers, so primitives are decoded in parallel; each accessor is too ([`read_vectors`]).
fn decode_primitive(job: &PrimitiveJob, buffers: &[Vec<u8>], transform: Affine3A) -> Result<Decoded, String> {
    let PrimitiveJob { prim, name, what, usage, .. } = job;
    let err = |e: String| format!("{what}: {e}");
    let pos_acc = prim.get(&Semantic::Positions).ok_or_else(|| format!("{what}: no POSITION"))?;
    let positions =
        read_vectors(&pos_acc, buffers, "POSITION", Dimensions::Vec3, POSITION_TYPES, Vec3::from_array).map_err(err)?;
    let n = positions.len();
    let same_count = |k: usize, attr: &str| -> Result<(), String> {
        if k != n {
            return Err(format!("{what}: {attr} has {k} elements but POSITION has {n}"));
        }
        Ok(())
    };
    let mut out = Mesh::new(name.clone(), 0);
    out.transform = transform;
    if let Some(acc) = prim.get(&Semantic::Normals) {
        let finite = |v: [f32; 3]| {
            let v = Vec3::from_array(v);
            if v.is_finite() {
                v
            } else {
                Vec3::ZERO
            }
        };
        out.normals = read_vectors(&acc, buffers, "NORMAL", Dimensions::Vec3, DIRECTION_TYPES, finite).map_err(err)?;
        same_count(out.normals.len(), "NORMAL")?;
    }
    let uvs = |set: u32| -> Result<Vec<Vec2>, String> {
        let Some(acc) = prim.get(&Semantic::TexCoords(set)) else { return Ok(Vec::new()) };
        let attr = format!("TEXCOORD_{set}");
        let flip = |uv: [f32; 2]| {
            let uv = Vec2::from_array(uv);
            if uv.is_finite() {
                Vec2::new(uv.x, 1.0 - uv.y)
            } else {
                Vec2::ZERO
            }
        };
        let v = read_vectors(&acc, buffers, &attr, Dimensions::Vec2, TEXCOORD_TYPES, flip).map_err(err)?;
        same_count(v.len(), &attr)?;
        Ok(v)
    };
    out.uvs = uvs(0)?;
    if usage.reads_set1 {
        out.uvs1 = uvs(1)?;
    }
    if let Some(acc) = prim.get(&Semantic::Colors(0)) {
        out.colors = read_colors(&acc, buffers).map_err(err)?;
        same_count(out.colors.len(), "COLOR_0")?;
    }
    let mut tangents_ignored = false;
    if let Some(acc) = prim.get(&Semantic::Tangents) {
        if out.normals.is_empty() {
            // glTF 2.0 §3.7.2.1: without normals, supplied tangents must be ignored.
            tangents_ignored = true;
        } else {
            let finite = |t: [f32; 4]| {
                let t = Vec4::from_array(t);
                if t.is_finite() {
                    t
                } else {
                    Vec4::ZERO
                }
            };
            out.tangents =
                read_vectors(&acc, buffers, "TANGENT", Dimensions::Vec4, DIRECTION_TYPES, finite).map_err(err)?;
            same_count(out.tangents.len(), "TANGENT")?;
        }
    }
    out.positions = positions;
    let mut tail_ignored = false;
    if let (Mode::Triangles, Some(acc)) = (prim.mode(), prim.indices()) {
        if let Some(triangles) = read_triangle_list(&acc, buffers, n) {
            out.indices = triangles.map_err(err)?;
            tail_ignored = acc.count() % 3 != 0;
            return Ok(Decoded { mesh: out, tangents_ignored, tail_ignored, tangent_note: None });
        }
    }
    let indices: Vec<u32> = match prim.indices() {
        Some(acc) => read_indices(&acc, buffers, n).map_err(err)?,
        None => (0..n as u32).collect(),
    };
    out.indices = match prim.mode() {
        Mode::Triangles => {
            tail_ignored = indices.len() % 3 != 0;
            indices.par_chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect()
        }
        // glTF 2.0 §3.7.2.1: strip triangle i is (i, i+1+i%2, i+2−i%2), keeping the winding.
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| [indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]])
            .collect(),
        // Fan triangle i is (i+1, i+2, 0).
        _ => (0..indices.len().saturating_sub(2)).map(|i| [indices[i + 1], indices[i + 2], indices[0]]).collect(),
    };
    Ok(Decoded { mesh: out, tangents_ignored, tail_ignored, tangent_note: None })
}

fn describe(what: &str, g: &GltfMaterial) -> String {
    let mut s = format!("glTF {what}: baseColor {}", g.base_color);
    if let Some(t) = &g.base_color_texture {
        s += &format!(" × texture {} ({}×{})", t.texture.name, t.texture.width, t.texture.height);
    }
    if g.alpha != 1.0 {
        s += &format!(", alpha {}", g.alpha);
    }
    s += &format!(", metallic {}, roughness {}", g.metallic, g.roughness);
    if !g.emissive.is_black() {
        s += &format!(", emissive {}", g.emissive);
    }
    if g.transmission > 0.0 {
        s += &format!(", transmission {}, ior {}", g.transmission, g.ior);
    }
    if g.unlit {
        s += ", unlit";
    }
    if g.specular_glossiness.is_some() {
        s += ", specular-glossiness";
    }
    if let Some(e) = &g.ext {
        s += &format!(", {}", e.names().join(", "));
    }
    s += match g.alpha_mode {
        AlphaMode::Opaque => ", OPAQUE".to_string(),
        AlphaMode::Mask { cutoff } => format!(", MASK (cutoff {cutoff})"),
        AlphaMode::Blend => ", BLEND".to_string(),
    }
    .as_str();
    s += if g.double_sided { ", double-sided" } else { ", single-sided" };
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn data_uris_and_bad_uris() {
        let r = AssetResolver::for_asset(Path::new("./x.gltf"), false);
        assert_eq!(read_uri(&r, "data:application/octet-stream;base64,AAEC", None).unwrap(), vec![0, 1, 2]);
        assert_eq!(read_uri(&r, "data:,a%20b", None).unwrap(), b"a b");
        assert!(read_uri(&r, "data:;base64,!!!", None).unwrap_err().contains("base64"));
        assert!(read_uri(&r, "%FF.bin", None).is_err());
        assert!(read_uri(&r, "http://example.com/a.bin", None).unwrap_err().contains("network"));
        assert!(read_uri(&r, "../outside.bin", None).unwrap_err().contains("outside the asset's folder"));
        assert!(read_uri(&r, "no-such-file.bin", None).unwrap_err().contains("no-such-file.bin"));
    }

    #[test]
    fn unsupported_required_extensions_are_named() {
        let json = br#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],"extensionsRequired":["KHR_draco_mesh_compression"]}"#;
        let e = parse(json).unwrap_err();
        assert!(e.contains("requires extension KHR_draco_mesh_compression"), "{e}");
        let q = br#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"]}"#;
        assert!(parse(q).is_ok());
        assert!(parse(br#"{"asset":{"version":"1.0"}}"#).unwrap_err().contains("version 1.0"));
        assert!(parse(br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":7}}]}]}"#)
            .unwrap_err()
            .contains("POSITION refers to accessor 7, but the file has 0"));
        assert!(parse(br#"{"asset":{"version":"2.0"},"nodes":[{"mesh":3}]}"#)
            .unwrap_err()
            .contains("invalid glTF: nodes[0].mesh"));
    }
}
