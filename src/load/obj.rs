//! Wavefront OBJ (+MTL) loading with tobj.
//!
//! tobj parses; this module makes that safe and complete:
//! - A first pass over the text checks every statement tobj would trust (face indices in range,
//!   numbers where numbers belong) and reports the first problem with its line number — tobj's
//!   own errors carry neither, and some inputs would make it panic (an MTL colour with fewer than
//!   three numbers, or index arithmetic that overflows). It also rewrites what the OBJ/MTL
//!   specifications allow but tobj does not accept (`vt u` without `v`, `Kd r` meaning grey,
//!   tabs after `mtllib`/`usemtl`, backslash line continuations) and drops `l` (line) elements,
//!   which tobj would otherwise turn into triangles.
//! - Faces are loaded untriangulated and split by [`triangulate_polygon`] (fan for convex, ear
//!   clipping for concave), one mesh per object/group and material.
//! - A missing `.mtl` or texture file is a warning: the affected meshes get the default material
//!   or lose the texture. A texture that exists but does not decode is an error.
//! - Materials are made per mesh (`Mesh::create_material`) with every texture map as a slot
//!   (`map_Kd`, `map_Ks`, `map_Ns`, `map_d`, `map_Ke`, `map_Pr`, `map_Pm`, `bump`/`map_Bump`/`norm`
//!   as a tangent-space normal map) and its `-o`/`-s`/`-clamp`/`-imfchan`/`-bm` options: meshes
//!   without `vt` get a variant without the maps, with a warning; normal-mapped meshes get
//!   MikkTSpace tangents, and those without `vn` lose the normal map, with a warning.
//! - `v x y z r g b` vertex colours multiply the base colour.

use super::limits::LoadLimits;
use super::material_map::{FileMaterial, MaterialParams, MaterialSource, MtlMaterial, SceneMaterials};
use super::options::LoadOptions;
use super::report::{LoadReport, Loaded, WarningCounter};
use super::resolve::{read_referenced_file, AssetResolver};
use super::texture::{to_texture, TexelSpace};
use super::triangulate::{triangulate_polygon_into, PolygonKind};
use crate::color::Color;
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::material::{Channel, Material, NormalMap, ScalarMap, Texture, TextureSlot, UvTransform, WrapMode};
use crate::scene::Scene;
use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod fast;

/// Loads an OBJ file whose bytes are `bytes`.
pub(super) fn load_obj(path: &Path, bytes: &[u8], options: &LoadOptions) -> Result<Loaded> {
    let resolver = AssetResolver::for_asset(path, options.allow_external_files);
    let libs = MaterialLibraries {
        resolver: resolver.clone(),
        loaded: RefCell::new(Vec::new()),
        warnings: RefCell::new(Vec::new()),
        refused: RefCell::new(None),
    };
    // Large files in the common subset go through the parallel front end; everything else (and
    // anything it declines) through the sanitiser and tobj, which report problems by line.
    // PRT_OBJ_SERIAL=1 forces the serial path (benches/load.rs compares the two).
    let fast = (bytes.len() >= fast::MIN_BYTES && std::env::var_os("PRT_OBJ_SERIAL").is_none())
        .then(|| {
            fast::parse(
                bytes,
                2 * rayon::current_num_threads(),
                |p| libs.load(p),
                |t| options.limits.check_triangles(t).is_ok(),
            )
        })
        .flatten();
    let (models, materials, notes) = match fast {
        Some(p) => {
            let notes = ObjNotes { usemtl_names: p.usemtl_names, triangles: p.triangles, ..Default::default() };
            (p.models, p.materials, notes)
        }
        None => {
            let text = String::from_utf8_lossy(bytes);
            let mut notes = ObjNotes::default();
            let clean = sanitize_obj(&text, &mut notes).map_err(|e| Error::load(path, e))?;
            // Refuse absurd triangle counts before tobj allocates them.
            options.limits.check_triangles(notes.triangles).map_err(|e| Error::load(path, e))?;
            let opts =
                tobj::LoadOptions { single_index: true, triangulate: false, ignore_points: true, ignore_lines: true };
            let (models, materials) = tobj::load_obj_buf(&mut Cursor::new(clean.as_bytes()), &opts, |p| libs.load(p))
                .map_err(|e| Error::load(path, format!("malformed OBJ: {e}")))?;
            (models, materials, notes)
        }
    };
    if let Some(e) = libs.refused.take() {
        return Err(Error::load(path, format!("mtllib {e}")));
    }
    let mut report = LoadReport::default();
    report.warnings.extend(libs.warnings.take());
    let materials = materials.unwrap_or_else(|e| {
        report.warnings.push(format!("material libraries could not be read ({e}); default material used"));
        Vec::new()
    });
    let material_dirs: Vec<PathBuf> = libs.loaded.take();

    let mut scene = Scene::new(path.display().to_string());
    let mut builder = MaterialBuilder {
        materials: &materials,
        dirs: &material_dirs,
        allow_external: options.allow_external_files,
        limits: options.limits,
        prepared: vec![None; materials.len()],
        variants: SceneMaterials::default(),
        default: None,
        textures: HashMap::new(),
    };
    let known: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    for name in &notes.usemtl_names {
        if !known.contains(&name.as_str()) {
            report
                .warnings
                .push(format!("usemtl '{name}': no such material in the material libraries; default material used"));
        }
    }
    let mut counter = notes.counter;
    for model in models {
        let Some(mesh) = build_mesh(&model, &mut counter).map_err(|e| Error::load(path, e.to_string()))? else {
            continue;
        };
        let mut mesh = mesh;
        mesh.material =
            builder.material(model.mesh.material_id, &mut mesh, &mut scene, &mut report, &mut counter, path)?;
        scene.meshes.push(mesh);
    }
    counter.flush_into(&mut report.warnings);
    Ok(Loaded { scene, report })
}

/// Faces one parallel task triangulates in [`build_mesh`].
const FACES_PER_TASK: usize = 1 << 13;

/// Converts one tobj model to a mesh (None when it has no faces). Large arrays are converted and
/// polygons triangulated in parallel, in chunks whose results are joined in file order.
fn build_mesh(model: &tobj::Model, w: &mut WarningCounter) -> Result<Option<Mesh>, Error> {
    let m = &model.mesh;
    let n = m.positions.len() / 3;
    if m.indices.is_empty() || n == 0 {
        return Ok(None);
    }
    let mut mesh = Mesh::new(model.name.clone(), 0);
    mesh.positions = m.positions.par_chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
    if m.normals.len() == 3 * n {
        mesh.normals = m
            .normals
            .par_chunks_exact(3)
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .map(|v| if v.is_finite() { v } else { Vec3::ZERO })
            .collect();
    } else if !m.normals.is_empty() {
        w.add("normals on only some vertices (mesh shaded flat)", || format!("object '{}'", model.name));
    }
    if m.texcoords.len() == 2 * n {
        mesh.uvs = m
            .texcoords
            .par_chunks_exact(2)
            .map(|p| Vec2::new(p[0], p[1]))
            .map(|v| if v.is_finite() { v } else { Vec2::ZERO })
            .collect();
    } else if !m.texcoords.is_empty() {
        w.add("texture coordinates on only some vertices (dropped)", || format!("object '{}'", model.name));
    }
    if m.vertex_color.len() == 3 * n {
        mesh.colors = m
            .vertex_color
            .par_chunks_exact(3)
            .map(|c| Vec4::new(c[0], c[1], c[2], 1.0))
            .map(|c| if c.is_finite() { c } else { Vec4::ONE })
            .collect();
    } else if !m.vertex_color.is_empty() {
        w.add("vertex colours on only some vertices (dropped)", || format!("object '{}'", model.name));
    }
    if m.face_arities.is_empty() {
        mesh.indices = m.indices.par_chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    } else {
        // Where each face's corners start; a face list shorter than its arities is refused
        // before any face is triangulated.
        let mut starts = Vec::with_capacity(m.face_arities.len());
        let mut end = 0usize;
        for &arity in &m.face_arities {
            starts.push(end);
            end += arity as usize;
        }
        if end > m.indices.len() {
            return Err(Error::Scene(format!("object '{}': face list shorter than its arities", model.name)));
        }
        let positions = &mesh.positions;
        let chunks: Vec<Triangulated> = starts
            .par_chunks(FACES_PER_TASK)
            .zip(m.face_arities.par_chunks(FACES_PER_TASK))
            .map(|(starts, arities)| triangulate_faces(&m.indices, starts, arities, positions))
            .collect();
        mesh.indices = Vec::with_capacity(chunks.iter().map(|c| c.triangles.len()).sum());
        // Over the whole model: the first concave face and their count; the first invalid face,
        // their count and the first one's vertex count.
        let mut concave: Option<(usize, usize)> = None;
        let mut invalid: Option<(usize, usize, usize)> = None;
        for (k, c) in chunks.iter().enumerate() {
            mesh.indices.extend_from_slice(&c.triangles);
            let base = k * FACES_PER_TASK;
            if let Some((first, n)) = c.concave {
                concave = Some(concave.map_or((base + first, n), |(at, total)| (at, total + n)));
            }
            if let Some((first, n, v)) = c.invalid {
                invalid = Some(invalid.map_or((base + first, n, v), |(at, total, v0)| (at, total + n, v0)));
            }
        }
        // The warnings in the order of their first face, as one face after another gives them.
        let concave_warning = concave.map(|(at, count)| (at, count, None));
        let invalid_warning = invalid.map(|(at, count, v)| (at, count, Some(v)));
        let mut warnings: Vec<_> = [concave_warning, invalid_warning].into_iter().flatten().collect();
        warnings.sort_by_key(|w| w.0);
        for (_, count, vertices) in warnings {
            match vertices {
                None => w.add_n("concave polygons triangulated by ear clipping", count, || {
                    format!("object '{}'", model.name)
                }),
                Some(v) => w.add_n("self-intersecting or huge concave polygons fan-triangulated", count, || {
                    format!("object '{}', {v} vertices", model.name)
                }),
            }
        }
    }
    if mesh.indices.is_empty() {
        return Ok(None);
    }
    mesh.validate().map_err(Error::Scene)?;
    Ok(Some(mesh))
}

/// The triangles of a run of faces, with the concave and invalid polygons among them.
struct Triangulated {
    triangles: Vec<[u32; 3]>,
    /// The first concave face (index in the run) and how many there are.
    concave: Option<(usize, usize)>,
    /// The first invalid face, how many there are, and the first one's vertex count.
    invalid: Option<(usize, usize, usize)>,
}

/// Triangulates the faces whose corners start at `starts` with `arities` corners
/// ([`triangulate_polygon`]: triangles as they are, fans of convex polygons, ear clipping).
fn triangulate_faces(indices: &[u32], starts: &[usize], arities: &[u32], positions: &[Vec3]) -> Triangulated {
    let mut out = Triangulated { triangles: Vec::with_capacity(starts.len() * 2), concave: None, invalid: None };
    let (mut corners, mut local) = (Vec::new(), Vec::new());
    for (f, (&start, &arity)) in starts.iter().zip(arities).enumerate() {
        let face = &indices[start..start + arity as usize];
        if face.len() == 3 {
            out.triangles.push([face[0], face[1], face[2]]);
            continue;
        }
        corners.clear();
        corners.extend(face.iter().map(|&k| positions.get(k as usize).copied().unwrap_or(Vec3::NAN)));
        let first = local.len();
        let kind = triangulate_polygon_into(&corners, &mut local);
        match kind {
            PolygonKind::Concave => {
                let (first, n) = out.concave.unwrap_or((f, 0));
                out.concave = Some((first, n + 1));
            }
            PolygonKind::Invalid => {
                let (first, n, v) = out.invalid.unwrap_or((f, 0, face.len()));
                out.invalid = Some((first, n + 1, v));
            }
            PolygonKind::Convex | PolygonKind::Degenerate => {}
        }
        out.triangles.extend(local.drain(first..).map(|t| t.map(|i| face[i])));
    }
    out
}

/// Builds scene materials from MTL materials on first use, one per MTL material and what its
/// meshes lack of what it uses ([`SceneMaterials`]).
struct MaterialBuilder<'a> {
    materials: &'a [tobj::Material],
    /// The `.mtl` file each material came from (its textures are relative to it).
    dirs: &'a [PathBuf],
    allow_external: bool,
    limits: LoadLimits,
    /// Each MTL material's data with its textures loaded, made once whatever its meshes have.
    prepared: Vec<Option<FileMaterial>>,
    variants: SceneMaterials<usize>,
    default: Option<u32>,
    textures: HashMap<(PathBuf, TexelSpace, bool), LoadedMap>,
}

/// A texture map statement's texture as loaded, with what its checks need.
#[derive(Clone)]
struct LoadedMap {
    texture: Arc<Texture>,
    /// The image has an alpha channel.
    has_alpha: bool,
    /// The image has one channel (or two: grey and alpha).
    grey: bool,
}

impl MaterialBuilder<'_> {
    /// The scene material for `mesh`, drawn with MTL material `id`.
    fn material(
        &mut self,
        id: Option<usize>,
        mesh: &mut Mesh,
        scene: &mut Scene,
        report: &mut LoadReport,
        counter: &mut WarningCounter,
        obj: &Path,
    ) -> Result<u32> {
        let Some(id) = id.filter(|&i| i < self.materials.len()) else {
            if let Some(d) = self.default {
                return Ok(d);
            }
            let d = scene.add_material(Material::default());
            report.material_sources.push("default (no usemtl or no material library): Lambert 0.8 grey".into());
            self.default = Some(d);
            return Ok(d);
        };
        let file = match self.prepared[id].take() {
            Some(f) => f,
            None => {
                let t = &self.materials[id];
                let dir = self.dirs.get(id).cloned().unwrap_or_default();
                let params = self.mtl_params(t, &dir, obj, report, counter)?;
                FileMaterial {
                    what: format!("material '{}'", t.name),
                    source: describe_mtl(&t.name, &params),
                    params: MaterialParams { name: t.name.clone(), source: MaterialSource::Mtl(params) },
                }
            }
        };
        let i = self.variants.get(id, &file, mesh, scene, report);
        self.prepared[id] = Some(file);
        Ok(i)
    }

    /// The fields of an MTL material for the mapping, with its texture maps loaded.
    fn mtl_params(
        &mut self,
        t: &tobj::Material,
        dir: &Path,
        obj: &Path,
        report: &mut LoadReport,
        counter: &mut WarningCounter,
    ) -> Result<MtlMaterial> {
        let mut params = mtl_scalars(t);
        let what = format!("material '{}'", t.name);
        let unknown = |key: &str| t.unknown_param.get(key).map(String::as_str);
        if let Some(spec) = &t.ambient_texture {
            counter.add("map_Ka ignored (no ambient light)", || format!("{what}: map_Ka {spec}"));
        }
        for key in ["disp", "decal", "refl", "map_aat"] {
            if let Some(spec) = unknown(key) {
                counter.add("MTL maps disp, decal, refl, map_aat ignored", || format!("{what}: {key} {spec}"));
            }
        }
        let (colour, data) = (TexelSpace::Color, TexelSpace::Data);
        let mut ctx = MapContext { dir, obj, report, counter };
        params.map_kd = self.map("map_Kd", t.diffuse_texture.as_deref(), colour, &mut ctx)?.map(|m| m.1);
        params.map_ks = self.map("map_Ks", t.specular_texture.as_deref(), colour, &mut ctx)?.map(|m| m.1);
        params.map_ke = self.map("map_Ke", unknown("map_Ke"), colour, &mut ctx)?.map(|m| m.1);
        params.map_ns = self.scalar_map("map_Ns", t.shininess_texture.as_deref(), false, &what, &mut ctx)?;
        params.map_pr = self.scalar_map("map_Pr", unknown("map_Pr"), false, &what, &mut ctx)?;
        params.map_pm = self.scalar_map("map_Pm", unknown("map_Pm"), false, &what, &mut ctx)?;
        // map_d: the matte channel, i.e. alpha where the image has one, else its grey value.
        if let Some(map) = self.scalar_map("map_d", t.dissolve_texture.as_deref(), true, &what, &mut ctx)? {
            params.map_d_binary = is_binary(&map);
            params.map_d = Some(map);
        }
        // tobj reads `bump` and `map_Bump` as the normal texture and leaves `norm` unknown.
        let normal_spec = t.normal_texture.as_deref().or(unknown("norm"));
        if let Some((m, slot)) = self.map("bump map", normal_spec, data, &mut ctx)? {
            let scale = parse_map_statement(normal_spec.unwrap_or_default()).bm.unwrap_or(1.0);
            if m.grey || is_grey(&m.texture) {
                // A height map (one channel) is not a tangent-space normal map: its texels would
                // read as one tilt along (1, 1, 1).
                ctx.report.warnings.push(format!(
                    "{what}: bump map '{}' is greyscale — a height map, which is not rendered (bump, map_Bump \
                     and norm are read as tangent-space normal maps); ignored",
                    m.texture.name
                ));
            } else if !scale.is_finite() {
                ctx.report.warnings.push(format!("{what}: bump map -bm {scale} is not a number; 1 used"));
                params.normal_map = Some(NormalMap { slot, scale: 1.0 });
            } else {
                params.normal_map = Some(NormalMap { slot, scale });
            }
        }
        Ok(params)
    }

    /// A scalar map: [`MaterialBuilder::map`] read from the channel `-imfchan` names (r, g, b;
    /// m, the matte, is alpha; l of a grey image is its R), by default R, or A when `alpha_first`
    /// and the image has alpha.
    fn scalar_map(
        &mut self,
        statement: &str,
        spec: Option<&str>,
        alpha_first: bool,
        what: &str,
        ctx: &mut MapContext,
    ) -> Result<Option<ScalarMap>> {
        let Some((m, slot)) = self.map(statement, spec, TexelSpace::Data, ctx)? else { return Ok(None) };
        let channel = match parse_map_statement(spec.unwrap_or_default()).imfchan.as_deref() {
            None if alpha_first && m.has_alpha => Channel::A,
            None => Channel::R,
            Some("r") => Channel::R,
            Some("g") => Channel::G,
            Some("b") => Channel::B,
            Some("m") => Channel::A,
            Some("l") if m.grey => Channel::R,
            Some(other) => {
                ctx.counter.add("-imfchan l (of a colour image) and z read as r", || {
                    format!("{what}: {statement} -imfchan {other} on {}", m.texture.name)
                });
                Channel::R
            }
        };
        Ok(Some(ScalarMap { slot, channel }))
    }

    /// Loads the texture of map statement `statement` (`spec`: its options and file name) as
    /// `space`, with its slot (`-o`/`-s` as the transform, `-clamp on` as clamp-to-edge). None,
    /// with a warning, when the statement names no file or the file is not found.
    fn map(
        &mut self,
        statement: &str,
        spec: Option<&str>,
        space: TexelSpace,
        ctx: &mut MapContext,
    ) -> Result<Option<(LoadedMap, TextureSlot)>> {
        let Some(spec) = spec else { return Ok(None) };
        let map = parse_map_statement(spec);
        for option in &map.ignored {
            ctx.counter.add("MTL texture options ignored (only -o, -s, -clamp, -imfchan and -bm are used)", || {
                format!("{statement} {option}")
            });
        }
        let Some(loaded) = self.texture(statement, &map, space, ctx)? else { return Ok(None) };
        let transform = (map.offset.is_some() || map.scale.is_some())
            .then(|| UvTransform::mtl(map.offset.unwrap_or(Vec2::ZERO), map.scale.unwrap_or(Vec2::ONE)));
        let slot = TextureSlot { texture: loaded.texture.clone(), tex_coord: 0, transform };
        Ok(Some((loaded, slot)))
    }

    fn texture(
        &mut self,
        statement: &str,
        map: &MapStatement,
        space: TexelSpace,
        ctx: &mut MapContext,
    ) -> Result<Option<LoadedMap>> {
        let (dir, obj) = (ctx.dir, ctx.obj);
        if map.file.is_empty() {
            ctx.report.warnings.push(format!("{statement} '{}' names no file; texture ignored", map.spec));
            return Ok(None);
        }
        let resolver = AssetResolver::for_asset(&dir.join("x.mtl"), self.allow_external);
        let file = match find_texture(&resolver, &map.file) {
            Ok(Some(f)) => f,
            Ok(None) => {
                ctx.report.warnings.push(format!(
                    "texture '{}' ({statement}) not found (looked in {}); the material keeps its factor",
                    map.file,
                    resolver.root().display()
                ));
                return Ok(None);
            }
            // A reference the confinement rules refuse is an error, not a missing file: the
            // user must see that the asset reaches outside its folder (README, "Untrusted assets").
            Err(e) => return Err(Error::load(obj, format!("{statement} {e} (in {})", dir.display()))),
        };
        let key = (file.clone(), space, map.clamp);
        if let Some(t) = self.textures.get(&key) {
            return Ok(Some(t.clone()));
        }
        ctx.report.images_decoded += 1;
        let bytes = read_referenced_file(&file, None).map_err(|e| Error::load(obj, format!("{statement}: {e}")))?;
        let img = self
            .limits
            .decode_image(&bytes)
            .map_err(|e| Error::load(&file, format!("{e} (texture of {})", obj.display())))?;
        let name = file.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
        let mut tex = to_texture(&name, &img, space);
        if map.clamp {
            tex.wrap_u = WrapMode::ClampToEdge;
            tex.wrap_v = WrapMode::ClampToEdge;
        }
        let loaded = LoadedMap {
            texture: Arc::new(tex),
            has_alpha: img.color().has_alpha(),
            grey: img.color().channel_count() <= 2,
        };
        self.textures.insert(key, loaded.clone());
        Ok(Some(loaded))
    }
}

/// Where a material's maps are loaded from and reported to.
struct MapContext<'a> {
    /// The `.mtl` file's folder.
    dir: &'a Path,
    obj: &'a Path,
    report: &'a mut LoadReport,
    counter: &'a mut WarningCounter,
}

/// True when every texel of `map`'s channel is 0 or 1: a cut-out, not a partial coverage.
fn is_binary(map: &ScalarMap) -> bool {
    let t = &map.slot.texture;
    (0..t.height).all(|y| (0..t.width).all(|x| matches!(map.channel.of(t.texel(x, y)), 0.0 | 1.0)))
}

/// True when every texel has R = G = B (a height map saved as RGB).
fn is_grey(t: &Texture) -> bool {
    (0..t.height).all(|y| {
        (0..t.width).all(|x| {
            let c = t.texel(x, y);
            c.x == c.y && c.y == c.z
        })
    })
}

/// The scalar and colour statements of a tobj material, including the PBR extension's that tobj
/// leaves in `unknown_param`; the maps are loaded by [`MaterialBuilder::mtl_params`].
fn mtl_scalars(t: &tobj::Material) -> MtlMaterial {
    let c = |v: Option<[f32; 3]>| v.map(Color::from);
    let f = |key: &str| -> Option<f32> {
        t.unknown_param.get(key).and_then(|v| v.split_whitespace().next()).and_then(|v| v.parse().ok())
    };
    let tf = t.unknown_param.get("Tf").and_then(|v| {
        let n: Vec<f32> = v.split_whitespace().filter_map(|x| x.parse().ok()).collect();
        (n.len() == 3).then(|| Color::new(n[0], n[1], n[2]))
    });
    MtlMaterial {
        kd: c(t.diffuse),
        ks: c(t.specular),
        ka: c(t.ambient),
        ke: c(t.emissive),
        tf,
        ns: t.shininess,
        ni: t.optical_density,
        d: t.dissolve,
        tr: f("Tr"),
        illum: t.illumination_model,
        pr: f("Pr"),
        pm: f("Pm"),
        ps: f("Ps"),
        pc: f("Pc"),
        pcr: f("Pcr"),
        aniso: f("aniso"),
        anisor: f("anisor"),
        ..MtlMaterial::default()
    }
}

fn describe_mtl(name: &str, m: &MtlMaterial) -> String {
    let mut s = format!("MTL '{name}':");
    let mut field = |k: &str, v: Option<String>| {
        if let Some(v) = v {
            let _ = write!(s, " {k} {v}");
        }
    };
    field("illum", m.illum.map(|v| v.to_string()));
    field("Kd", m.kd.map(|v| v.to_string()));
    field("Ks", m.ks.map(|v| v.to_string()));
    field("Ns", m.ns.map(|v| v.to_string()));
    field("Ke", m.ke.map(|v| v.to_string()));
    field("Ni", m.ni.map(|v| v.to_string()));
    field("d", m.d.map(|v| v.to_string()));
    field("Tr", m.tr.map(|v| v.to_string()));
    field("Tf", m.tf.map(|v| v.to_string()));
    field("Pr", m.pr.map(|v| v.to_string()));
    field("Pm", m.pm.map(|v| v.to_string()));
    field("Ps", m.ps.map(|v| v.to_string()));
    field("Pc", m.pc.map(|v| v.to_string()));
    field("aniso", m.aniso.map(|v| v.to_string()));
    let slot = |t: &TextureSlot| format!("{} ({}×{})", t.texture.name, t.texture.width, t.texture.height);
    let scalar = |m: &ScalarMap| format!("{} {}", slot(&m.slot), m.channel);
    field("map_Kd", m.map_kd.as_ref().map(slot));
    field("map_Ks", m.map_ks.as_ref().map(slot));
    field("map_Ke", m.map_ke.as_ref().map(slot));
    field("map_Ns", m.map_ns.as_ref().map(scalar));
    field("map_d", m.map_d.as_ref().map(scalar));
    field("map_Pr", m.map_pr.as_ref().map(scalar));
    field("map_Pm", m.map_pm.as_ref().map(scalar));
    field("bump", m.normal_map.as_ref().map(|n| format!("{} -bm {}", slot(&n.slot), n.scale)));
    s
}

/// A parsed texture map statement: the options the renderer uses and the file name.
#[derive(Debug, PartialEq, Default)]
struct MapStatement {
    /// The statement's text after the keyword.
    spec: String,
    file: String,
    /// `-clamp on`.
    clamp: bool,
    /// `-o u [v [w]]` (u, v; v defaults to 0, w is ignored).
    offset: Option<Vec2>,
    /// `-s u [v [w]]` (u, v; v defaults to 1, w is ignored).
    scale: Option<Vec2>,
    /// `-bm mult`.
    bm: Option<f32>,
    /// `-imfchan r|g|b|m|l|z`.
    imfchan: Option<String>,
    /// Options given but not used (`-blendu on`, `-mm 0 1`, …), as written.
    ignored: Vec<String>,
}

/// Splits a texture statement into options and file name (MTL spec, "Texture map statements").
/// Options take a fixed number of arguments, except `-o`, `-s` and `-t`, which take one to
/// three numbers. The rest is the file name, which may contain spaces.
fn parse_map_statement(spec: &str) -> MapStatement {
    let tokens: Vec<&str> = spec.split_whitespace().collect();
    let mut i = 0;
    let mut m = MapStatement { spec: spec.to_string(), ..Default::default() };
    while i < tokens.len() {
        let args = match tokens[i] {
            "-blendu" | "-blendv" | "-cc" | "-clamp" | "-imfchan" | "-type" | "-bm" | "-boost" | "-texres" => 1,
            "-mm" => 2,
            "-o" | "-s" | "-t" => {
                let numbers = tokens[i + 1..].iter().take(3).take_while(|t| t.parse::<f32>().is_ok()).count();
                numbers.max(1)
            }
            _ => break,
        };
        let values = tokens.get(i + 1..(i + 1 + args).min(tokens.len())).unwrap_or_default();
        let number = |k: usize| values.get(k).and_then(|v| v.parse::<f32>().ok());
        match tokens[i] {
            "-clamp" => m.clamp = values.first().is_some_and(|v| v.eq_ignore_ascii_case("on")),
            "-o" => m.offset = number(0).map(|u| Vec2::new(u, number(1).unwrap_or(0.0))),
            "-s" => m.scale = number(0).map(|u| Vec2::new(u, number(1).unwrap_or(1.0))),
            "-bm" => m.bm = number(0),
            "-imfchan" => m.imfchan = values.first().map(|v| v.to_ascii_lowercase()),
            option => m.ignored.push(format!("{option} {}", values.join(" "))),
        }
        i += 1 + args;
    }
    m.file = tokens.get(i..).map(|t| t.join(" ")).unwrap_or_default();
    m
}

/// Finds a texture file named in an MTL file, within what `resolver` allows: as written
/// (Windows separators work, see [`AssetResolver::resolve_path`]), then by its bare name next to
/// the MTL file (exporters often write the path on the artist's machine). `Err` when the
/// reference is refused.
fn find_texture(resolver: &AssetResolver, name: &str) -> Result<Option<PathBuf>, String> {
    let as_written = resolver.resolve_path(name);
    if let Ok(p) = &as_written {
        if p.is_file() {
            return Ok(Some(p.clone()));
        }
    }
    let forward = name.replace('\\', "/");
    if let Some(base) = Path::new(&forward).file_name().and_then(|b| b.to_str()) {
        if let Ok(p) = resolver.resolve_path(base) {
            if p.is_file() {
                return Ok(Some(p));
            }
        }
    }
    as_written.map(|_| None)
}

/// tobj's material-library callback: reads and sanitizes each `.mtl`, records which directory
/// each material came from (textures are relative to it), and turns a missing file into a
/// warning.
struct MaterialLibraries {
    resolver: AssetResolver,
    loaded: RefCell<Vec<PathBuf>>,
    warnings: RefCell<Vec<String>>,
    /// The first library reference the confinement rules refused (the load then fails).
    refused: RefCell<Option<String>>,
}

impl MaterialLibraries {
    fn load(&self, name: &Path) -> tobj::MTLLoadResult {
        let name = name.to_string_lossy();
        let whole = self.resolver.resolve_path(&name);
        let references: Vec<&str> = match &whole {
            Ok(p) if p.is_file() => vec![&name],
            // `mtllib a.mtl b.mtl` names several libraries.
            _ if name.split_whitespace().count() > 1 => name.split_whitespace().collect(),
            _ => vec![&name],
        };
        let mut files = Vec::new();
        for r in references {
            match self.resolver.resolve_path(r) {
                Ok(f) => files.push(f),
                Err(e) => {
                    self.refused.borrow_mut().get_or_insert(e);
                }
            }
        }
        // An empty library gives the (material list, name → index map) pair in tobj's own types.
        let mut result = tobj::load_mtl_buf(&mut Cursor::new(b""))?;
        let (materials, map) = (&mut result.0, &mut result.1);
        for file in files {
            let text = match read_referenced_file(&file, None) {
                Ok(b) => String::from_utf8_lossy(&b).into_owned(),
                Err(e) => {
                    self.warnings
                        .borrow_mut()
                        .push(format!("material library: {e}; its materials are replaced by the default"));
                    continue;
                }
            };
            let mut notes = Vec::new();
            let clean = sanitize_mtl(&text, &mut notes);
            for n in notes {
                self.warnings.borrow_mut().push(format!("{}: {n}", file.display()));
            }
            match tobj::load_mtl_buf(&mut Cursor::new(clean.as_bytes())) {
                Ok((mats, _)) => {
                    let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
                    for m in mats {
                        map.insert(m.name.clone(), materials.len());
                        materials.push(m);
                        self.loaded.borrow_mut().push(dir.clone());
                    }
                }
                Err(e) => self.warnings.borrow_mut().push(format!(
                    "material library {}: malformed ({e}); its materials are replaced by the default",
                    file.display()
                )),
            }
        }
        Ok(result)
    }
}

/// What the OBJ pre-pass collects besides the cleaned text.
#[derive(Default)]
struct ObjNotes {
    counter: WarningCounter,
    usemtl_names: Vec<String>,
    /// Triangles the faces will give (n − 2 per n-gon).
    triangles: u64,
}

/// Joins backslash-continued lines, yielding (first line number, logical line).
fn logical_lines(text: &str) -> impl Iterator<Item = (usize, String)> + '_ {
    let mut lines = text.lines().enumerate();
    std::iter::from_fn(move || {
        let (i, first) = lines.next()?;
        let mut line = first.trim_end_matches('\r').to_string();
        while line.ends_with('\\') {
            line.pop();
            match lines.next() {
                Some((_, next)) => {
                    line.push(' ');
                    line.push_str(next.trim_end_matches('\r'));
                }
                None => break,
            }
        }
        Some((i + 1, line))
    })
}

fn parse_numbers(tokens: &[&str]) -> Option<Vec<f32>> {
    tokens.iter().map(|t| t.parse::<f32>().ok()).collect()
}

/// Checks an OBJ file statement by statement and returns the text tobj should parse.
fn sanitize_obj(text: &str, notes: &mut ObjNotes) -> Result<String, String> {
    let mut out = String::with_capacity(text.len() + 64);
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    for (line_no, line) in logical_lines(text) {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        let Some(&keyword) = tokens.first() else { continue };
        let args = &tokens[1..];
        let err = |what: String| Err(format!("line {line_no}: {what}"));
        match keyword {
            "v" => {
                let Some(n) = parse_numbers(args) else {
                    return err(format!("'v' needs numbers, got '{}'", args.join(" ")));
                };
                match n.len() {
                    3 | 6 => {}
                    4 if n[3] == 0.0 => return err("vertex weight w = 0".into()),
                    4 => {}
                    k => return err(format!("'v' has {k} numbers (expected x y z, x y z w or x y z r g b)")),
                }
                nv += 1;
                out.push_str(&line);
            }
            "vt" => {
                let Some(n) = parse_numbers(args) else {
                    return err(format!("'vt' needs numbers, got '{}'", args.join(" ")));
                };
                match n.len() {
                    0 => return err("'vt' has no coordinates".into()),
                    // `vt u` means v = 0 (OBJ spec); tobj wants two numbers.
                    1 => {
                        let _ = write!(out, "vt {} 0", args[0]);
                    }
                    _ => {
                        let _ = write!(out, "vt {} {}", args[0], args[1]);
                    }
                }
                nvt += 1;
            }
            "vn" => {
                match parse_numbers(args) {
                    Some(n) if n.len() >= 3 => {
                        let _ = write!(out, "vn {} {} {}", args[0], args[1], args[2]);
                    }
                    _ => return err(format!("'vn' needs three numbers, got '{}'", args.join(" "))),
                }
                nvn += 1;
            }
            "f" | "fo" => {
                if args.len() < 3 {
                    notes.counter.add("faces with fewer than 3 vertices skipped", || format!("line {line_no}"));
                    continue;
                }
                for corner in args {
                    check_corner(corner, nv, nvt, nvn).map_err(|e| format!("line {line_no}: {e}"))?;
                }
                notes.triangles += args.len() as u64 - 2;
                out.push_str("f ");
                out.push_str(&args.join(" "));
            }
            "l" => {
                notes.counter.add("line elements (l) skipped", || format!("line {line_no}"));
                continue;
            }
            "p" => {
                notes.counter.add("point elements (p) skipped", || format!("line {line_no}"));
                continue;
            }
            "curv" | "curv2" | "surf" | "cstype" => {
                notes.counter.add("free-form curves and surfaces ignored", || format!("line {line_no}"));
                continue;
            }
            "mtllib" | "usemtl" => {
                if args.is_empty() {
                    notes.counter.add("mtllib/usemtl without a name ignored", || format!("line {line_no}"));
                    continue;
                }
                let name = args.join(" ");
                if keyword == "usemtl" && !notes.usemtl_names.contains(&name) {
                    notes.usemtl_names.push(name.clone());
                }
                let _ = write!(out, "{keyword} {name}");
            }
            "o" | "g" => {
                let _ = write!(out, "{keyword} {}", args.join(" "));
            }
            // Comments, smoothing groups and anything tobj ignores.
            _ => continue,
        }
        out.push('\n');
    }
    Ok(out)
}

/// Checks one face corner `v`, `v/vt`, `v//vn` or `v/vt/vn` against the counts so far (negative
/// indices are relative to the end, as in tobj and the OBJ spec).
fn check_corner(corner: &str, nv: usize, nvt: usize, nvn: usize) -> Result<(), String> {
    let parts: Vec<&str> = corner.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        return Err(format!("face corner '{corner}' is not v, v/vt, v//vn or v/vt/vn"));
    }
    for (k, part) in parts.iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        let (what, count) = [("vertex", nv), ("texture coordinate", nvt), ("normal", nvn)][k];
        let i: i64 = part.parse().map_err(|_| format!("face corner '{corner}': '{part}' is not an index"))?;
        let ok = match i {
            0 => return Err(format!("face corner '{corner}': index 0 (OBJ indices start at 1)")),
            i if i > 0 => (i as u64) <= count as u64,
            i => i.unsigned_abs() <= count as u64,
        };
        if !ok {
            return Err(format!("face corner '{corner}': {what} index {i} out of range ({count} defined so far)"));
        }
    }
    Ok(())
}

/// Checks an MTL file statement by statement; malformed statements are dropped with a note.
/// Returns the text tobj should parse.
fn sanitize_mtl(text: &str, notes: &mut Vec<String>) -> String {
    let mut out = String::with_capacity(text.len() + 64);
    for (line_no, line) in logical_lines(text) {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        let Some(&keyword) = tokens.first() else { continue };
        let args = &tokens[1..];
        let mut drop = |why: &str| notes.push(format!("line {line_no}: '{}' ignored ({why})", line.trim()));
        match keyword {
            "Ka" | "Kd" | "Ks" | "Ke" | "Tf" => {
                if matches!(args.first(), Some(&"spectral") | Some(&"xyz")) {
                    drop("spectral and CIE XYZ colours are not supported");
                    continue;
                }
                match parse_numbers(args).as_deref() {
                    // `Kd r` means r = g = b (MTL spec).
                    Some([r]) => {
                        let _ = write!(out, "{keyword} {r} {r} {r}");
                    }
                    Some([r, g, b, ..]) => {
                        let _ = write!(out, "{keyword} {r} {g} {b}");
                    }
                    _ => {
                        drop("expected r g b");
                        continue;
                    }
                }
            }
            "Ns" | "Ni" | "d" | "Tr" | "Pr" | "Pm" | "Ps" | "Pc" | "Pcr" | "aniso" | "anisor" | "sharpness" => {
                // `d -halo f` is a dissolve that depends on the view; its factor is used as is.
                let value = if keyword == "d" && args.first() == Some(&"-halo") { args.get(1) } else { args.first() };
                match value.and_then(|v| v.parse::<f32>().ok()) {
                    Some(v) => {
                        let _ = write!(out, "{keyword} {v}");
                    }
                    None => {
                        drop("expected a number");
                        continue;
                    }
                }
            }
            "illum" => match args.first().and_then(|v| v.parse::<f32>().ok()) {
                Some(v) if v.fract() == 0.0 && (0.0..=255.0).contains(&v) => {
                    let _ = write!(out, "illum {}", v as u8);
                }
                _ => {
                    drop("expected an illumination model 0–10");
                    continue;
                }
            },
            "newmtl" => {
                if args.is_empty() {
                    drop("no material name");
                    continue;
                }
                let _ = write!(out, "newmtl {}", args.join(" "));
            }
            k if k.starts_with("map_") || k == "bump" || k == "disp" || k == "decal" || k == "refl" || k == "norm" => {
                if args.is_empty() {
                    drop("no file name");
                    continue;
                }
                let _ = write!(out, "{k} {}", args.join(" "));
            }
            _ if keyword.starts_with('#') => continue,
            _ => {
                out.push_str(line.trim());
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_corners_are_checked_with_tobjs_rules() {
        assert!(check_corner("3", 3, 0, 0).is_ok());
        assert!(check_corner("-3", 3, 0, 0).is_ok());
        assert!(check_corner("4", 3, 0, 0).unwrap_err().contains("vertex index 4 out of range"));
        assert!(check_corner("-4", 3, 0, 0).is_err());
        assert!(check_corner("0", 3, 0, 0).unwrap_err().contains("start at 1"));
        assert!(check_corner("1/2", 3, 1, 0).unwrap_err().contains("texture coordinate"));
        assert!(check_corner("1//1", 3, 0, 1).is_ok());
        assert!(check_corner("1/1/1/1", 3, 1, 1).is_err());
        assert!(check_corner("x", 3, 0, 0).is_err());
        assert!(check_corner("99999999999999999999", 3, 0, 0).is_err());
        assert!(check_corner("-9223372036854775808", 3, 0, 0).is_err());
    }

    #[test]
    fn obj_sanitizer_reports_line_numbers_and_rewrites() {
        let mut n = ObjNotes::default();
        let e = sanitize_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\n", &mut n).unwrap_err();
        assert!(e.starts_with("line 3:") && e.contains("vertex index 3"), "{e}");
        let mut n = ObjNotes::default();
        let s = sanitize_obj("v 0 0 0\nvt 0.5\nl 1 1\nmtllib\ta b.mtl\nf 1 1 1\n", &mut n).unwrap();
        assert_eq!(s, "v 0 0 0\nvt 0.5 0\nmtllib a b.mtl\nf 1 1 1\n");
        assert!(sanitize_obj("v 1 2\n", &mut ObjNotes::default()).unwrap_err().contains("line 1"));
        assert!(sanitize_obj("v 1 2 3 0\n", &mut ObjNotes::default()).unwrap_err().contains("w = 0"));
        assert!(sanitize_obj("v 0 0 0 \\\n 1\n", &mut ObjNotes::default()).is_ok(), "continuation gives a w");
    }

    #[test]
    fn mtl_sanitizer_completes_grey_colours_and_drops_junk() {
        let mut notes = Vec::new();
        let s = sanitize_mtl("newmtl a\nKd 0.5\nKs 1 x 2\nKa spectral f.rfl\nillum 2.0\nNs\nPr 0.3\n", &mut notes);
        assert_eq!(s, "newmtl a\nKd 0.5 0.5 0.5\nillum 2\nPr 0.3\n");
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(notes[0].starts_with("line 3:"));
        // tobj must accept what the sanitizer lets through.
        let (mats, _) = tobj::load_mtl_buf(&mut Cursor::new(s.as_bytes())).unwrap();
        assert_eq!(mats[0].diffuse, Some([0.5; 3]));
        assert_eq!(mats[0].unknown_param.get("Pr").map(String::as_str), Some("0.3"));
    }

    #[test]
    fn map_statement_options_are_skipped() {
        let spec = "-o 0.5 0.25 -s 2 3 1 -clamp on -bm 0.3 -imfchan M -mm 0 1 my texture.png";
        let m = parse_map_statement(spec);
        let want = MapStatement {
            spec: spec.into(),
            file: "my texture.png".into(),
            clamp: true,
            offset: Some(Vec2::new(0.5, 0.25)),
            scale: Some(Vec2::new(2.0, 3.0)),
            bm: Some(0.3),
            imfchan: Some("m".into()),
            ignored: vec!["-mm 0 1".into()],
        };
        assert_eq!(m, want);
        // One number: -o u means v = 0, -s u means v = 1.
        let m = parse_map_statement("-o 0.5 -s 2 t.png");
        assert_eq!(
            (m.offset, m.scale, m.file.as_str()),
            (Some(Vec2::new(0.5, 0.0)), Some(Vec2::new(2.0, 1.0)), "t.png")
        );
        assert_eq!(parse_map_statement("tex.png").file, "tex.png");
        assert_eq!(parse_map_statement("-s 2 tex.png").file, "tex.png");
        assert_eq!(parse_map_statement("-clamp").file, "");
    }
}

/// The parallel front end ([`fast`]) against the serial path it must equal.
#[cfg(test)]
mod fast_path_tests {
    use crate::load::obj::fast::{parse, split_at_lines};
    use crate::load::obj::{sanitize_obj, ObjNotes};
    use crate::rng::Rng;
    use std::fmt::Write as _;
    use std::io::Cursor;
    use std::path::Path;

    const MTL: &str = "newmtl red\nKd 1 0 0\nnewmtl green\nKd 0 1 0\nnewmtl blue\nKd 0 0 1\n";

    fn load_mtl(_: &Path) -> tobj::MTLLoadResult {
        tobj::load_mtl_buf(&mut Cursor::new(MTL.as_bytes()))
    }

    /// The serial path's models (sanitiser, then tobj), with the sanitiser's warnings.
    fn serial(text: &str) -> Result<(String, Vec<String>, Vec<String>, u64), String> {
        let mut notes = ObjNotes::default();
        let clean = sanitize_obj(text, &mut notes)?;
        let opts =
            tobj::LoadOptions { single_index: true, triangulate: false, ignore_points: true, ignore_lines: true };
        let (models, mats) =
            tobj::load_obj_buf(&mut Cursor::new(clean.as_bytes()), &opts, load_mtl).map_err(|e| e.to_string())?;
        let mut warnings = Vec::new();
        notes.counter.flush_into(&mut warnings);
        if !warnings.is_empty() {
            return Err(format!("warnings: {warnings:?}"));
        }
        let names = mats.map_err(|e| e.to_string())?.into_iter().map(|m| m.name).collect();
        Ok((format!("{models:?}"), names, notes.usemtl_names, notes.triangles))
    }

    fn fast(text: &str, chunks: usize) -> Option<(String, Vec<String>, Vec<String>, u64)> {
        let p = parse(text.as_bytes(), chunks, load_mtl, |_| true)?;
        let names = p.materials.ok()?.into_iter().map(|m| m.name).collect();
        Some((format!("{:?}", p.models), names, p.usemtl_names, p.triangles))
    }

    /// A random OBJ in the fast subset (or, with `hostile`, sometimes just outside it): vertices
    /// with or without colours, `vt` of 1–3 numbers, faces of 3–6 corners in every corner form with
    /// positive and negative indices, objects, groups, materials switching, comments, smoothing
    /// groups, blank lines and CRLF line ends.
    fn random_obj(rng: &mut Rng, hostile: bool) -> String {
        let mut s = String::new();
        let coloured = rng.coin();
        let eol = if rng.below(4) == 0 { "\r\n" } else { "\n" };
        let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
        if rng.coin() {
            let _ = write!(s, "mtllib scene.mtl{eol}");
        }
        let num = |rng: &mut Rng| format!("{}", (rng.range(-2.0, 2.0) * 1000.0).round() / 1000.0);
        for _ in 0..rng.below(120) + 10 {
            match rng.below(14) {
                0..=3 => {
                    let _ = write!(s, "v {} {} {}", num(rng), num(rng), num(rng));
                    if coloured != (hostile && rng.below(30) == 0) {
                        let _ = write!(s, " {} {} {}", num(rng), num(rng), num(rng));
                    }
                    nv += 1;
                }
                4 => {
                    let k = rng.below(3) + 1;
                    let _ = write!(s, "vt{}", (0..k).map(|_| format!(" {}", num(rng))).collect::<String>());
                    nt += 1;
                }
                5 => {
                    let _ = write!(s, "vn {} {} {}", num(rng), num(rng), num(rng));
                    nn += 1;
                }
                6..=9 if nv > 0 => {
                    let form = rng.below(4);
                    let corners = rng.below(4) + 3 - usize::from(hostile && rng.below(20) == 0);
                    s.push('f');
                    for _ in 0..corners {
                        let index = |rng: &mut Rng, n: i64| {
                            let n = n.max(1);
                            let i = rng.below(n as usize) as i64 + 1 + i64::from(hostile && rng.below(40) == 0);
                            if rng.coin() {
                                i
                            } else {
                                i - n - 1
                            }
                        };
                        let v = index(rng, nv);
                        let _ = match form {
                            1 if nt > 0 => write!(s, " {v}/{}", index(rng, nt)),
                            2 if nn > 0 => write!(s, " {v}//{}", index(rng, nn)),
                            3 if nt > 0 && nn > 0 => write!(s, " {v}/{}/{}", index(rng, nt), index(rng, nn)),
                            _ => write!(s, " {v}"),
                        };
                    }
                }
                10 => {
                    let names = ["red", "green", "blue", "missing"];
                    let _ = write!(s, "usemtl {}", names[rng.below(4)]);
                }
                11 => {
                    let _ = write!(s, "{} part {}", ["o", "g"][rng.below(2)], rng.below(3));
                }
                12 => s.push_str(["# a comment", "s 1", "", "s off", "g"][rng.below(5)]),
                _ if hostile => s.push_str(["l 1 2", "v 1 2 3 0.5", "f 1 2 3 \\", "p 1", "usemtl"][rng.below(5)]),
                _ => {}
            }
            s.push_str(eol);
        }
        s
    }

    /// Every clean file: the fast path accepts it and builds exactly tobj's models, whatever the
    /// chunking; every file it accepts is one the serial path reads without a warning.
    #[test]
    fn the_fast_path_builds_tobjs_models() {
        let mut rng = Rng::new(7);
        let (mut accepted, mut declined) = (0, 0);
        for case in 0..600 {
            let hostile = case % 3 == 2;
            let text = random_obj(&mut rng, hostile);
            let want = serial(&text);
            for chunks in [1, 2, 3, 7, 16] {
                match (fast(&text, chunks), &want) {
                    (Some(got), Ok(want)) => assert_eq!(&got, want, "case {case}, {chunks} chunks:\n{text}"),
                    (Some(_), Err(e)) => panic!("case {case}: accepted, but the serial path says {e}\n{text}"),
                    (None, Ok(_)) if !hostile => panic!("case {case}: a clean file declined\n{text}"),
                    (None, _) => {}
                }
            }
            match fast(&text, 3) {
                Some(_) => accepted += 1,
                None => declined += 1,
            }
        }
        // The generator reaches both sides of the subset's edge.
        assert!(accepted > 300 && declined > 50, "{accepted} accepted, {declined} declined");
    }

    #[test]
    fn outside_the_subset_it_declines() {
        let head = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        for tail in [
            "l 1 2\n",
            "p 1\n",
            "f 1 2\n",
            "f 1 2 4\n",
            "f 1 2 -4\n",
            "f 1 2 0\n",
            "f 1/1 2 3\n",
            "f 1 2 3/1/1/1\n",
            "v 1 2 3 0.5\n",
            "v 1 2 3 1 1 1\n",
            "f 1 2 \\\n 3\n",
            "usemtl\n",
            "vn 1 2\n",
            "v 1 2 x\n",
            "curv 0 1 1 2\n",
        ] {
            let text = format!("{head}{tail}");
            assert!(fast(&text, 1).is_none(), "accepted {tail:?}");
        }
        assert!(fast(head, 1).is_some());
        assert!(parse(&[0xff, b'\n'], 1, load_mtl, |_| true).is_none(), "invalid UTF-8");
        // Too many triangles: declined, for the serial path's error.
        assert!(parse(format!("{head}f 1 2 3\n").as_bytes(), 1, load_mtl, |t| t < 1).is_none());
    }

    #[test]
    fn chunks_end_at_line_ends() {
        let text = b"v 1 2 3\nv 4 5 6\nf 1 2 3\n";
        for n in 1..10 {
            let pieces = split_at_lines(text, n);
            assert_eq!(pieces.concat(), text.to_vec());
            assert!(pieces.iter().rev().skip(1).all(|p| p.ends_with(b"\n")), "{n}: {pieces:?}");
        }
    }
}
