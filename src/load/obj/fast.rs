//! A parallel front end for the common subset of OBJ: the same models tobj builds from the
//! sanitised text, at a fraction of the time on large files.
//!
//! The file is cut into chunks at line ends, the chunks are parsed in parallel into vertex arrays
//! and face corners (relative indices kept relative to the chunk's own counts), the counts are
//! summed up, the corners resolved and range-checked in parallel, and one serial pass groups the
//! faces into models exactly as tobj 4.0's `load_obj_buf` with `single_index` does: a new model
//! at `o`/`g` (when the current one has faces) and at a `usemtl` that changes the material, each
//! model's vertices the distinct (v, vt, vn) corners in order of first use.
//!
//! Anything outside the subset — a malformed statement, an index out of range, a warning the
//! serial path would give (`l`, `p`, free-form geometry, short faces, statements without a
//! name), `v x y z w`, vertex colours on only some vertices, backslash continuations, invalid
//! UTF-8 — makes [`parse`] return `None`, and the caller takes the serial path (the sanitiser and
//! tobj), which reports it with its line number. The two paths give the same meshes on every
//! input the fast one accepts (tested against tobj in `obj.rs`).

use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Files smaller than this take the serial path: below it, splitting costs more than it saves.
pub(super) const MIN_BYTES: usize = 1 << 20;
/// A missing corner index (tobj's `MISSING_INDEX`).
const MISSING: usize = usize::MAX;
/// Tag of a corner index that counts back from the chunk's own count at its line.
const RELATIVE: i64 = 1 << 60;

/// What the serial pass needs to know besides the models.
pub(super) struct Parsed {
    pub models: Vec<tobj::Model>,
    pub materials: Result<Vec<tobj::Material>, tobj::LoadError>,
    /// `usemtl` names in order of first use.
    pub usemtl_names: Vec<String>,
    /// Triangles the faces give (n − 2 per n-gon).
    pub triangles: u64,
}

/// A statement between faces, in file order.
enum Event {
    /// `o` / `g` with the name tobj takes (the arguments joined by single spaces).
    Name(String),
    MtlLib(String),
    UseMtl(String),
}

#[derive(Default)]
struct Chunk {
    positions: Vec<f32>,
    colors: Vec<f32>,
    /// `v` lines with colours and without.
    coloured: usize,
    plain: usize,
    texcoords: Vec<f32>,
    normals: Vec<f32>,
    /// Per corner (v, vt, vn): `i − 1` for a positive index `i`; `RELATIVE + count + i` for a
    /// negative one, `count` being the chunk's own count of that kind at the line; `i64::MIN`
    /// for none.
    corners: Vec<[i64; 3]>,
    /// Corners per face.
    arities: Vec<u32>,
    /// Events and the number of this chunk's faces before each.
    events: Vec<(usize, Event)>,
    /// Per kind, the largest `i − count` over positive corners and `|i| − count` over negative
    /// ones: the corners are in range iff this is at most the count of the earlier chunks.
    excess: [i64; 3],
}

/// Parses `bytes` into tobj's models when the whole file is in the fast subset, splitting it
/// into about `chunks` pieces; `load_mtl` reads a material library (called in file order, only
/// once the file is known to be in the subset, so a `None` has read none) and
/// `accept_triangles` checks the triangle count before the models are built. `None`: take the
/// serial path.
pub(super) fn parse(
    bytes: &[u8],
    chunks: usize,
    mut load_mtl: impl FnMut(&Path) -> tobj::MTLLoadResult,
    accept_triangles: impl FnOnce(u64) -> bool,
) -> Option<Parsed> {
    let pieces = split_at_lines(bytes, chunks.max(1));
    let mut parsed: Vec<Chunk> = pieces.par_iter().map(|p| parse_chunk(p)).collect::<Option<Vec<_>>>()?;

    // Vertex colours on every `v` or on none: tobj indexes them by vertex, so a mix misaligns.
    let coloured: usize = parsed.iter().map(|c| c.coloured).sum();
    let plain: usize = parsed.iter().map(|c| c.plain).sum();
    if coloured != 0 && plain != 0 {
        return None;
    }
    let triangles: u64 = parsed.iter().flat_map(|c| &c.arities).map(|&a| a as u64 - 2).sum();
    if !accept_triangles(triangles) {
        return None;
    }

    // Counts before each chunk; every corner in range of what is defined above its line.
    let mut before = Vec::with_capacity(parsed.len());
    let mut totals = [0usize; 3];
    for c in &parsed {
        if (0..3).any(|a| c.excess[a] > totals[a] as i64) {
            return None;
        }
        before.push(totals);
        totals[0] += c.positions.len() / 3;
        totals[1] += c.texcoords.len() / 2;
        totals[2] += c.normals.len() / 3;
    }
    // Resolved in place (a second array of corners would double the parse's largest one): each
    // corner becomes its absolute indices, `MISSING` stored as −1.
    parsed.par_iter_mut().zip(&before).for_each(|(c, base)| {
        for k in &mut c.corners {
            *k = std::array::from_fn(|a| match k[a] {
                i64::MIN => MISSING as i64,
                i if i >= RELATIVE / 2 => base[a] as i64 + (i - RELATIVE),
                i => i,
            });
        }
    });

    // Each chunk's vertices are freed once copied.
    let mut positions = Vec::with_capacity(totals[0] * 3);
    let mut colors = Vec::with_capacity(if coloured != 0 { totals[0] * 3 } else { 0 });
    let mut texcoords = Vec::with_capacity(totals[1] * 2);
    let mut normals = Vec::with_capacity(totals[2] * 3);
    for c in &mut parsed {
        positions.extend_from_slice(&std::mem::take(&mut c.positions));
        colors.extend_from_slice(&std::mem::take(&mut c.colors));
        texcoords.extend_from_slice(&std::mem::take(&mut c.texcoords));
        normals.extend_from_slice(&std::mem::take(&mut c.normals));
    }

    let arrays = Arrays { positions: &positions, colors: &colors, texcoords: &texcoords, normals: &normals };
    let mut builder = ModelBuilder::new(totals[0]);
    let mut materials = Materials::default();
    let mut usemtl_names: Vec<String> = Vec::new();
    // Chunks in file order, each freed once its faces are in the models.
    for c in parsed {
        let corners = &c.corners;
        let (mut face, mut corner) = (0usize, 0usize);
        let mut faces_until = |builder: &mut ModelBuilder, end: usize| {
            while face < end {
                let n = c.arities[face] as usize;
                builder.add_face(&corners[corner..corner + n], &arrays);
                corner += n;
                face += 1;
            }
        };
        for (at, event) in &c.events {
            faces_until(&mut builder, *at);
            match event {
                Event::Name(name) => {
                    if builder.has_faces() {
                        builder.pop();
                    }
                    builder.name = if name.is_empty() { "unnamed_object".to_owned() } else { name.clone() };
                }
                Event::MtlLib(lib) => materials.merge(load_mtl(Path::new(lib))),
                Event::UseMtl(name) => {
                    if !usemtl_names.contains(name) {
                        usemtl_names.push(name.clone());
                    }
                    let id = materials.map.get(name).copied();
                    if builder.material != id && builder.has_faces() {
                        builder.pop();
                    }
                    builder.material = id;
                }
            }
        }
        faces_until(&mut builder, c.arities.len());
    }
    builder.pop();
    Some(Parsed { models: builder.models, materials: materials.into_materials(), usemtl_names, triangles })
}

/// Splits `bytes` into about `n` pieces that end at line ends.
pub(super) fn split_at_lines(bytes: &[u8], n: usize) -> Vec<&[u8]> {
    let mut pieces = Vec::with_capacity(n);
    let mut start = 0;
    for k in 1..n {
        let target = (bytes.len() * k / n).max(start);
        let Some(nl) = bytes[target..].iter().position(|&b| b == b'\n') else { break };
        let end = target + nl + 1;
        pieces.push(&bytes[start..end]);
        start = end;
    }
    pieces.push(&bytes[start..]);
    pieces
}

/// Parses every number of `args` (all must be numbers, as the sanitiser requires) into `out`,
/// returning how many there were; `None` when one is not a number.
fn numbers<'a>(args: impl Iterator<Item = &'a str>, out: &mut [f32; 8]) -> Option<usize> {
    let mut n = 0;
    for a in args {
        let v = a.parse::<f32>().ok()?;
        if n < out.len() {
            out[n] = v;
        }
        n += 1;
    }
    Some(n)
}

/// One chunk of whole lines. `None` for anything outside the fast subset.
fn parse_chunk(bytes: &[u8]) -> Option<Chunk> {
    let text = std::str::from_utf8(bytes).ok()?;
    let mut c = Chunk { excess: [i64::MIN; 3], ..Default::default() };
    let mut num = [0f32; 8];
    for line in text.split('\n') {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.ends_with('\\') {
            return None;
        }
        let mut tokens = line.split_whitespace();
        let Some(keyword) = tokens.next() else { continue };
        match keyword {
            "v" => match numbers(tokens, &mut num)? {
                3 => {
                    c.positions.extend_from_slice(&num[..3]);
                    c.plain += 1;
                }
                6 => {
                    c.positions.extend_from_slice(&num[..3]);
                    c.colors.extend_from_slice(&num[3..6]);
                    c.coloured += 1;
                }
                _ => return None,
            },
            "vt" => match numbers(tokens, &mut num)? {
                0 => return None,
                1 => c.texcoords.extend_from_slice(&[num[0], 0.0]),
                _ => c.texcoords.extend_from_slice(&num[..2]),
            },
            "vn" => match numbers(tokens, &mut num)? {
                0..=2 => return None,
                _ => c.normals.extend_from_slice(&num[..3]),
            },
            "f" | "fo" => {
                let counts = [c.positions.len() / 3, c.texcoords.len() / 2, c.normals.len() / 3].map(|n| n as i64);
                let mut arity = 0u32;
                for corner in tokens {
                    let mut k = [i64::MIN; 3];
                    let mut parts = corner.split('/');
                    for (a, part) in parts.by_ref().take(3).enumerate() {
                        if part.is_empty() {
                            if a == 0 {
                                return None;
                            }
                            continue;
                        }
                        let i: i64 = part.parse().ok()?;
                        let (value, excess) = match i {
                            0 => return None,
                            i if i > 0 => (i - 1, i - counts[a]),
                            i => (RELATIVE + counts[a] + i, -i - counts[a]),
                        };
                        k[a] = value;
                        c.excess[a] = c.excess[a].max(excess);
                    }
                    if parts.next().is_some() {
                        return None;
                    }
                    c.corners.push(k);
                    arity += 1;
                }
                if arity < 3 {
                    return None;
                }
                c.arities.push(arity);
            }
            "l" | "p" | "curv" | "curv2" | "surf" | "cstype" => return None,
            "mtllib" | "usemtl" | "o" | "g" => {
                let name = tokens.collect::<Vec<_>>().join(" ");
                let event = match keyword {
                    "o" | "g" => Event::Name(name),
                    _ if name.is_empty() => return None,
                    "mtllib" => Event::MtlLib(name),
                    _ => Event::UseMtl(name),
                };
                c.events.push((c.arities.len(), event));
            }
            // Comments, smoothing groups and what the serial path ignores as well.
            _ => {}
        }
    }
    Some(c)
}

/// The file's vertex arrays, as tobj keeps them.
struct Arrays<'a> {
    positions: &'a [f32],
    colors: &'a [f32],
    texcoords: &'a [f32],
    normals: &'a [f32],
}

/// tobj's `TmpModels` with `single_index`: the current model's faces, its distinct corners.
struct ModelBuilder {
    models: Vec<tobj::Model>,
    name: String,
    material: Option<usize>,
    mesh: tobj::Mesh,
    faces: usize,
    all_triangles: bool,
    /// Per position index, the model vertex of the first corner using it with its (vt, vn):
    /// most corners of a position share them, so a dense table answers without hashing.
    first: Vec<u32>,
    first_key: Vec<[usize; 2]>,
    /// Corners whose position was first used with another (vt, vn).
    others: HashMap<[usize; 3], u32>,
    /// Position indices entered in `first`, to clear it per model.
    touched: Vec<u32>,
}

impl ModelBuilder {
    fn new(positions: usize) -> Self {
        ModelBuilder {
            models: Vec::new(),
            name: "unnamed_object".to_owned(),
            material: None,
            mesh: tobj::Mesh::default(),
            faces: 0,
            all_triangles: true,
            first: vec![u32::MAX; positions],
            first_key: vec![[0; 2]; positions],
            others: HashMap::new(),
            touched: Vec::new(),
        }
    }

    fn has_faces(&self) -> bool {
        self.faces != 0
    }

    /// Adds a face of resolved corners (`MISSING` as −1).
    fn add_face(&mut self, corners: &[[i64; 3]], a: &Arrays) {
        for &k in corners {
            let index = self.vertex(k.map(|i| i as usize), a);
            self.mesh.indices.push(index);
        }
        self.all_triangles &= corners.len() == 3;
        self.mesh.face_arities.push(corners.len() as u32);
        self.faces += 1;
    }

    /// The model vertex of corner `k`, appended on first use (tobj's `add_vertex`).
    fn vertex(&mut self, k: [usize; 3], a: &Arrays) -> u32 {
        let [v, vt, vn] = k;
        let slot = self.first[v];
        if slot != u32::MAX {
            if self.first_key[v] == [vt, vn] {
                return slot;
            }
            if let Some(&i) = self.others.get(&k) {
                return i;
            }
        }
        let next = (self.mesh.positions.len() / 3) as u32;
        let m = &mut self.mesh;
        m.positions.extend_from_slice(&a.positions[v * 3..v * 3 + 3]);
        if vt != MISSING {
            m.texcoords.extend_from_slice(&a.texcoords[vt * 2..vt * 2 + 2]);
        }
        if vn != MISSING {
            m.normals.extend_from_slice(&a.normals[vn * 3..vn * 3 + 3]);
        }
        if !a.colors.is_empty() {
            m.vertex_color.extend_from_slice(&a.colors[v * 3..v * 3 + 3]);
        }
        if slot == u32::MAX {
            self.first[v] = next;
            self.first_key[v] = [vt, vn];
            self.touched.push(v as u32);
        } else {
            self.others.insert(k, next);
        }
        next
    }

    /// Ends the current model (tobj's `pop_model`).
    fn pop(&mut self) {
        let mut mesh = std::mem::take(&mut self.mesh);
        mesh.material_id = self.material;
        if self.all_triangles {
            mesh.face_arities = Vec::new();
        }
        self.models.push(tobj::Model::new(mesh, self.name.clone()));
        for &v in &self.touched {
            self.first[v as usize] = u32::MAX;
        }
        self.touched.clear();
        self.others.clear();
        self.faces = 0;
        self.all_triangles = true;
    }
}

/// tobj's `TmpMaterials`: libraries merged in order, names mapped to the latest index.
#[derive(Default)]
struct Materials {
    list: Vec<tobj::Material>,
    map: HashMap<String, usize>,
    error: Option<tobj::LoadError>,
}

impl Materials {
    fn merge(&mut self, loaded: tobj::MTLLoadResult) {
        match loaded {
            Ok((mut mats, map)) => {
                let offset = self.list.len();
                self.list.append(&mut mats);
                for (name, i) in map {
                    self.map.insert(name, i + offset);
                }
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn into_materials(self) -> Result<Vec<tobj::Material>, tobj::LoadError> {
        match self.error {
            Some(e) if self.list.is_empty() => Err(e),
            _ => Ok(self.list),
        }
    }
}
