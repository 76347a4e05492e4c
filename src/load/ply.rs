//! Stanford PLY meshes (ASCII, binary little-endian and binary big-endian), read by a small
//! bounded parser of the loader's own.
//!
//! Why not a crate: `ply-rs` has had no release since 2020. Its maintained fork `ply-rs-bw` (4.0)
//! did not panic on 400 000 corrupted files and caps its pre-allocations, but it keys a header's
//! elements and an element's properties by name, so a header that repeats a name drops a property
//! and reads a binary body misaligned, without an error; its ASCII grammar refuses `nan`, `inf`
//! and `.5`, which C and Python writers produce; it collects every element into a value of its
//! own (a heap list per face) before a mesh can be built from them; and it needs Rust 1.87 (this
//! crate's floor is 1.85). PLY is small — a text header, then records in the order it declares —
//! so it is read here: every declared count is checked before anything is allocated, values go
//! straight into the mesh's arrays, and errors name the element, its number and the line or byte.
//!
//! What is read (README.md, "Loading models"): one mesh with the default material.
//! - `vertex`: `x y z` (required; any scalar type, doubles rounded to f32), normals `nx ny nz`,
//!   texture coordinates `u v`, `s t`, `texture_u texture_v` or `texture_s texture_t` (the first
//!   complete pair; as written, PLY has no uv convention and its writers use OBJ's), colours
//!   `red green blue [alpha]` (or `diffuse_red …`; integer types scaled by their maximum, so
//!   uchar / 255, floats as written). A group is read only whole.
//! - `face`: `vertex_indices` (or `vertex_index`), a list of any length: triangles as they are,
//!   polygons by [`triangulate_polygon`] as for OBJ.
//! - `tristrips`: `vertex_indices` lists of strips separated by −1; strip triangle j is
//!   (j, j+1, j+2) with every odd one's first two swapped, so all keep the first one's winding;
//!   triangles that repeat a vertex (the joins between strips) are dropped.
//!
//! Everything else is skipped with one warning naming it: other elements (`edge`, `material`,
//! …), other properties, incomplete groups (`nx ny` without `nz`). Colours become the mesh's
//! vertex colours (multiplying the base colour): integer ones are sRGB-decoded, as 8-bit colour
//! from scanners and tools is display-encoded; float ones are taken as linear.
//!
//! Bounds, before anything is allocated: each element's count times the fewest bytes one entry
//! can take (its fixed-size fields in binary; a token and a separator per property in ASCII)
//! must fit in the bytes after the header, and the face count — a face is at least one triangle
//! — must be within `--max-triangles`. The triangle count is checked again as faces are read,
//! and a list's length against the bytes left before its items are read. So memory stays within
//! a small multiple of the file's size, and a header declaring 10¹² vertices is refused at once.

use super::limits::LoadLimits;
use super::options::LoadOptions;
use super::report::{LoadReport, Loaded, WarningCounter};
use super::triangulate::{triangulate_polygon, PolygonKind};
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::material::{srgb_to_linear, Material};
use crate::scene::Scene;
use glam::{Vec2, Vec3, Vec4};
use std::fmt;
use std::path::Path;

/// Loads a PLY file whose bytes are `bytes` as one mesh with the default material.
pub(super) fn load_ply(path: &Path, bytes: &[u8], options: &LoadOptions) -> Result<Loaded> {
    let fail = |e: String| Error::load(path, e);
    let header = parse_header(bytes).map_err(fail)?;
    let mut report = LoadReport::default();
    if header.version != "1.0" {
        report.warnings.push(format!("format version {} read as 1.0, the only one there is", header.version));
    }
    let plan = Plan::new(&header, &mut report.warnings).map_err(fail)?;
    let body = bytes.get(header.body_start..).unwrap_or_default();
    check_declared_sizes(&header, body.len(), &options.limits).map_err(fail)?;

    let mut data = PlyData::new(&plan, options.limits);
    let trailing = match header.encoding {
        Encoding::Ascii => read_body(&mut Ascii::new(body, header.lines + 1), &header, &plan, &mut data),
        Encoding::BinaryLittleEndian => {
            read_body(&mut Binary::new(body, header.body_start, false), &header, &plan, &mut data)
        }
        Encoding::BinaryBigEndian => {
            read_body(&mut Binary::new(body, header.body_start, true), &header, &plan, &mut data)
        }
    }
    .map_err(fail)?;
    if let Some(t) = trailing {
        report.warnings.push(t);
    }
    data.triangulate_pending();

    let mut scene = Scene::new(path.display().to_string());
    let material = scene.add_material(Material::default());
    report.material_sources.push("default (a PLY file has no materials): Lambert 0.8 grey".into());
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "ply".into());
    let mut mesh = Mesh::new(name, material);
    mesh.positions = data.positions;
    mesh.normals = data.normals;
    mesh.uvs = data.uvs;
    mesh.indices = data.indices;
    // Integer colours are display values, as the images of the scanners and tools that write
    // them (8-bit sRGB): decoded to linear like an sRGB texture. Float colours are taken as linear.
    mesh.colors = data.vertex_colors;
    if plan.colours_srgb {
        for c in &mut mesh.colors {
            *c = Vec4::new(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z), c.w);
        }
    }
    data.counter.flush_into(&mut report.warnings);
    mesh.validate().map_err(fail)?;
    scene.meshes.push(mesh);
    Ok(Loaded { scene, report })
}

/// How the body is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLittleEndian,
    BinaryBigEndian,
}

/// A PLY scalar type (the names of the 1993 specification and the sized ones of later writers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// Bytes in a binary body.
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    /// The factor that maps a colour channel of this type to [0, 1]: integers are divided by
    /// their largest value (uchar by 255), floats are taken as written.
    fn colour_scale(self) -> f64 {
        match self {
            Scalar::I8 => 1.0 / i8::MAX as f64,
            Scalar::U8 => 1.0 / u8::MAX as f64,
            Scalar::I16 => 1.0 / i16::MAX as f64,
            Scalar::U16 => 1.0 / u16::MAX as f64,
            Scalar::I32 => 1.0 / i32::MAX as f64,
            Scalar::U32 => 1.0 / u32::MAX as f64,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        })
    }
}

/// A property's type: one value, or a list with its length first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Kind::Scalar(s) => write!(f, "{s}"),
            Kind::List { count, item } => write!(f, "list {count} {item}"),
        }
    }
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

impl Element {
    /// The fewest bytes one entry can take: its scalars and list lengths in binary; in ASCII a
    /// token and a separator per property (a list is at least its length).
    fn min_entry_bytes(&self, encoding: Encoding) -> u64 {
        match encoding {
            Encoding::Ascii => 2 * self.properties.len() as u64,
            _ => self
                .properties
                .iter()
                .map(|p| match p.kind {
                    Kind::Scalar(s) | Kind::List { count: s, .. } => s.size() as u64,
                })
                .sum(),
        }
    }
}

#[derive(Debug)]
struct Header {
    encoding: Encoding,
    version: String,
    elements: Vec<Element>,
    /// Offset of the first byte after the `end_header` line.
    body_start: usize,
    /// Lines in the header, so that ASCII body lines are numbered as in the file.
    lines: usize,
}

/// Parses the header: `ply`, `format`, `comment`/`obj_info`, `element` and `property` lines up to
/// `end_header`. Repeated element or property names are errors (they would make the records
/// ambiguous), as are unknown keywords and types; blank lines are allowed.
fn parse_header(bytes: &[u8]) -> Result<Header, String> {
    let mut pos = 0usize;
    let mut line_no = 0usize;
    let mut format: Option<(Encoding, String)> = None;
    let mut elements: Vec<Element> = Vec::new();
    while pos < bytes.len() {
        let rest = &bytes[pos..];
        let len = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let line = String::from_utf8_lossy(&rest[..len]);
        pos += (len + 1).min(rest.len());
        line_no += 1;
        let tokens: Vec<&str> = line.split_ascii_whitespace().collect();
        let at = |what: String| format!("header line {line_no}: {what}");
        if line_no == 1 {
            if tokens != ["ply"] {
                return Err(at("a PLY file starts with a line 'ply'".into()));
            }
            continue;
        }
        let Some((&keyword, args)) = tokens.split_first() else { continue };
        match keyword {
            "format" => {
                let [encoding, version] = args else {
                    return Err(at(format!("'format' needs an encoding and a version, got '{}'", args.join(" "))));
                };
                let encoding = match *encoding {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::BinaryLittleEndian,
                    "binary_big_endian" => Encoding::BinaryBigEndian,
                    other => {
                        return Err(at(format!(
                            "unknown format '{other}' (expected ascii, binary_little_endian or binary_big_endian)"
                        )))
                    }
                };
                if format.as_ref().is_some_and(|(e, v)| *e != encoding || v != version) {
                    return Err(at("a second, different 'format' line".into()));
                }
                format = Some((encoding, version.to_string()));
            }
            "comment" | "obj_info" => {}
            "element" => {
                let [name, count] = args else {
                    return Err(at(format!("'element' needs a name and a count, got '{}'", args.join(" "))));
                };
                let Ok(count) = count.parse::<u64>() else {
                    return Err(at(format!("element '{name}': count '{count}' is not a whole number")));
                };
                if elements.iter().any(|e| e.name == *name) {
                    return Err(at(format!("element '{name}' is declared twice")));
                }
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(at("a property before any element".into()));
                };
                let scalar = |t: &str| Scalar::parse(t).ok_or_else(|| at(format!("unknown property type '{t}'")));
                let (kind, name) = match args {
                    ["list", count, item, name] => {
                        let count = scalar(count)?;
                        if !count.is_integer() {
                            return Err(at(format!("list '{name}': its length type {count} is not an integer type")));
                        }
                        (Kind::List { count, item: scalar(item)? }, name)
                    }
                    [ty, name] if *ty != "list" => (Kind::Scalar(scalar(ty)?), name),
                    _ => {
                        return Err(at(format!(
                            "'property' needs a type and a name (or 'list', two types and a name), got '{}'",
                            args.join(" ")
                        )))
                    }
                };
                if element.properties.iter().any(|p| p.name == *name) {
                    return Err(at(format!("element '{}' declares property '{name}' twice", element.name)));
                }
                element.properties.push(Property { name: name.to_string(), kind });
            }
            "end_header" => {
                let Some((encoding, version)) = format else {
                    return Err(at("the header has no 'format' line".into()));
                };
                return Ok(Header { encoding, version, elements, body_start: pos, lines: line_no });
            }
            other => return Err(at(format!("unknown keyword '{other}'"))),
        }
    }
    Err(format!("the header ends without an 'end_header' line (after {line_no} lines): truncated, or not a PLY file"))
}

/// Slots of a vertex's values, in [`PlyData`]'s order.
const X: usize = 0;
const NX: usize = 3;
const U: usize = 6;
const RED: usize = 8;
const ALPHA: usize = 11;
const SLOTS: usize = 12;

/// Property name groups of a vertex; a group is read only when all its names are there.
const NORMAL_NAMES: [&str; 3] = ["nx", "ny", "nz"];
const UV_NAMES: [[&str; 2]; 4] = [["u", "v"], ["s", "t"], ["texture_u", "texture_v"], ["texture_s", "texture_t"]];
const COLOUR_NAMES: [[&str; 3]; 2] = [["red", "green", "blue"], ["diffuse_red", "diffuse_green", "diffuse_blue"]];

/// What a property of a read element feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Use {
    /// A vertex value slot.
    Slot(usize),
    /// The vertex index list of a face or strip.
    Indices,
    Skip,
}

/// What an element of the file becomes.
#[derive(Debug)]
enum ElementUse {
    Vertex(Vec<Use>),
    /// `face` (polygons) or `tristrips` (strips separated by −1).
    Faces {
        strips: bool,
        uses: Vec<Use>,
    },
    Skip,
}

/// What the header says to read, and how.
#[derive(Debug)]
struct Plan {
    elements: Vec<ElementUse>,
    vertex_count: u32,
    normals: bool,
    uvs: bool,
    colours: Option<[&'static str; 3]>,
    alpha: bool,
    /// The colours are of an integer type: sRGB-encoded.
    colours_srgb: bool,
    /// Per slot, the factor a value is multiplied by (colours of integer types to [0, 1]).
    scale: [f64; SLOTS],
}

impl Plan {
    /// Decides what each element and property feeds, with one warning per thing skipped.
    fn new(header: &Header, warnings: &mut Vec<String>) -> Result<Plan, String> {
        let mut plan = Plan {
            elements: Vec::new(),
            vertex_count: 0,
            normals: false,
            uvs: false,
            colours: None,
            alpha: false,
            colours_srgb: false,
            scale: [1.0; SLOTS],
        };
        let mut has_vertex = false;
        let mut faces = 0u64;
        for el in &header.elements {
            let what = match el.name.as_str() {
                "vertex" => {
                    has_vertex = true;
                    plan.vertex_count = u32::try_from(el.count)
                        .map_err(|_| format!("{} vertices, more than 32-bit indices can address", el.count))?;
                    ElementUse::Vertex(plan.vertex_uses(el, warnings)?)
                }
                "face" | "tristrips" => {
                    faces = faces.saturating_add(el.count);
                    ElementUse::Faces { strips: el.name == "tristrips", uses: face_uses(el, warnings)? }
                }
                _ => {
                    if el.count > 0 {
                        warnings.push(format!("element '{}' ({} entries) skipped", el.name, el.count));
                    }
                    ElementUse::Skip
                }
            };
            plan.elements.push(what);
        }
        if !has_vertex {
            return Err("the header declares no 'vertex' element".into());
        }
        if faces == 0 {
            return Err(
                "the file holds no faces (no 'face' or 'tristrips' entries: a point cloud?): nothing to render".into(),
            );
        }
        Ok(plan)
    }

    fn vertex_uses(&mut self, el: &Element, warnings: &mut Vec<String>) -> Result<Vec<Use>, String> {
        let mut uses = vec![Use::Skip; el.properties.len()];
        let scalar =
            |name: &str| el.properties.iter().position(|p| p.name == name && matches!(p.kind, Kind::Scalar(_)));
        // Assigns the slots from `first` on to `names` if every one of them is a scalar property.
        let group = |names: &[&str], first: usize, uses: &mut Vec<Use>| -> bool {
            let found: Option<Vec<usize>> = names.iter().map(|n| scalar(n)).collect();
            let Some(found) = found else { return false };
            for (k, i) in found.into_iter().enumerate() {
                uses[i] = Use::Slot(first + k);
            }
            true
        };
        if !group(&["x", "y", "z"], X, &mut uses) {
            let missing = ["x", "y", "z"].into_iter().find(|n| scalar(n).is_none()).unwrap_or("x");
            return Err(format!("element 'vertex' has no scalar property '{missing}' (positions need x, y and z)"));
        }
        self.normals = group(&NORMAL_NAMES, NX, &mut uses);
        self.uvs = UV_NAMES.iter().any(|pair| group(pair, U, &mut uses));
        self.colours = COLOUR_NAMES.into_iter().find(|names| group(names, RED, &mut uses));
        self.alpha = self.colours.is_some() && group(&["alpha"], ALPHA, &mut uses);
        for (p, u) in el.properties.iter().zip(&uses) {
            if let (Use::Slot(k), Kind::Scalar(s)) = (*u, p.kind) {
                if k >= RED {
                    self.scale[k] = s.colour_scale();
                }
                if k == RED {
                    self.colours_srgb = s.is_integer();
                }
                continue;
            }
            let name = p.name.as_str();
            let why = if NORMAL_NAMES.contains(&name) {
                ": normals need nx, ny and nz"
            } else if UV_NAMES.iter().flatten().any(|n| *n == name) {
                if self.uvs {
                    ": texture coordinates are read from another pair"
                } else {
                    ": texture coordinates need both of u v, s t, texture_u texture_v or texture_s texture_t"
                }
            } else if COLOUR_NAMES.iter().flatten().any(|n| *n == name) || name == "alpha" {
                if self.colours.is_some() {
                    ": colours are read from other properties"
                } else {
                    ": colours need red, green and blue"
                }
            } else {
                ""
            };
            warnings.push(format!("element 'vertex': property '{name}' ({}) skipped{why}", p.kind));
        }
        Ok(uses)
    }
}

/// The index list of a `face` or `tristrips` element; its other properties are skipped.
fn face_uses(el: &Element, warnings: &mut Vec<String>) -> Result<Vec<Use>, String> {
    let index = el
        .properties
        .iter()
        .position(|p| p.name == "vertex_indices" || p.name == "vertex_index")
        .ok_or_else(|| format!("element '{}' has no 'vertex_indices' list", el.name))?;
    let p = &el.properties[index];
    match p.kind {
        Kind::List { item, .. } if item.is_integer() => {}
        kind => {
            return Err(format!(
                "element '{}': property '{}' is {kind}, not a list of integer vertex indices",
                el.name, p.name
            ))
        }
    }
    let mut uses = vec![Use::Skip; el.properties.len()];
    uses[index] = Use::Indices;
    for (p, u) in el.properties.iter().zip(&uses) {
        if *u == Use::Skip {
            warnings.push(format!("element '{}': property '{}' ({}) skipped", el.name, p.name, p.kind));
        }
    }
    Ok(uses)
}

/// Refuses a header whose counts the body cannot hold, or whose faces exceed the triangle cap,
/// before anything is allocated for them.
fn check_declared_sizes(header: &Header, body_len: usize, limits: &LoadLimits) -> Result<(), String> {
    // In ASCII the last token may end the file without a separator.
    let slack = u128::from(header.encoding == Encoding::Ascii);
    let mut need = 0u128;
    for el in &header.elements {
        let per = el.min_entry_bytes(header.encoding);
        need = need.saturating_add(el.count as u128 * per as u128);
        if need > body_len as u128 + slack {
            return Err(format!(
                "element '{}' declares {} entries of at least {per} bytes each, more than the {body_len} bytes \
                 after the header can hold (a truncated file, or a count that is not true)",
                el.name, el.count
            ));
        }
    }
    let faces: u64 = header.elements.iter().filter(|e| e.name == "face").map(|e| e.count).sum();
    limits
        .check_triangles(faces)
        .map_err(|e| format!("the header declares {faces} faces, each at least one triangle: {e}"))
}

/// The values of a body, one at a time, in the header's order.
trait Source {
    /// The next value of type `ty`. Every PLY type's values are exact in f64.
    fn value(&mut self, ty: Scalar) -> Result<f64, String>;
    /// Skips `n` values of type `ty`.
    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), String>;
    /// Whether what is left could hold `n` more values of `ty`.
    fn can_hold(&self, ty: Scalar, n: u64) -> bool;
    /// Where the next value is: its line in ASCII, its byte offset in the file in binary.
    fn mark(&self) -> usize;
    /// A warning about data after the last element, if there is any.
    fn trailing(&mut self) -> Option<String>;

    /// A list length: a non-negative integer.
    fn length(&mut self, ty: Scalar) -> Result<u64, String> {
        let n = self.value(ty)?;
        if n < 0.0 {
            return Err(format!("a list length of {n}"));
        }
        Ok(n as u64)
    }
}

/// An ASCII body: whitespace-separated tokens (one entry per line by convention; any line breaks
/// are accepted).
struct Ascii<'a> {
    data: &'a [u8],
    pos: usize,
    /// Line of the byte at `pos` (kept at the next token's line).
    line: usize,
}

impl<'a> Ascii<'a> {
    fn new(data: &'a [u8], first_line: usize) -> Self {
        let mut a = Ascii { data, pos: 0, line: first_line };
        a.skip_space();
        a
    }

    fn skip_space(&mut self) {
        while let Some(&b) = self.data.get(self.pos) {
            if !b.is_ascii_whitespace() {
                break;
            }
            if b == b'\n' {
                self.line += 1;
            }
            self.pos += 1;
        }
    }

    fn token(&mut self) -> Result<&'a [u8], String> {
        let start = self.pos;
        while self.data.get(self.pos).is_some_and(|b| !b.is_ascii_whitespace()) {
            self.pos += 1;
        }
        if start == self.pos {
            return Err("the file ends in the middle of the data: truncated".into());
        }
        let t = &self.data[start..self.pos];
        self.skip_space();
        Ok(t)
    }
}

impl Source for Ascii<'_> {
    fn value(&mut self, ty: Scalar) -> Result<f64, String> {
        let line = self.line;
        let t = self.token()?;
        let text = std::str::from_utf8(t).unwrap_or("");
        let value = if ty.is_integer() { text.parse::<i64>().ok().map(|v| v as f64) } else { text.parse::<f64>().ok() };
        value.ok_or_else(|| {
            let kind = if ty.is_integer() { "an integer" } else { "a number" };
            format!("line {line}: '{}' is not {kind} ({ty})", String::from_utf8_lossy(t))
        })
    }

    fn skip(&mut self, _ty: Scalar, n: u64) -> Result<(), String> {
        for _ in 0..n {
            self.token()?;
        }
        Ok(())
    }

    fn can_hold(&self, _ty: Scalar, n: u64) -> bool {
        n <= (self.data.len() - self.pos) as u64
    }

    fn mark(&self) -> usize {
        self.line
    }

    fn trailing(&mut self) -> Option<String> {
        (self.pos < self.data.len()).then(|| format!("text after the last element ignored (from line {})", self.line))
    }
}

/// A binary body of either byte order.
struct Binary<'a> {
    data: &'a [u8],
    pos: usize,
    /// Where the body starts in the file, for byte offsets in messages.
    base: usize,
    big_endian: bool,
}

impl<'a> Binary<'a> {
    fn new(data: &'a [u8], base: usize, big_endian: bool) -> Self {
        Binary { data, pos: 0, base, big_endian }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let bytes = self.pos.checked_add(N).and_then(|end| self.data.get(self.pos..end));
        let Some(bytes) = bytes.and_then(|b| <[u8; N]>::try_from(b).ok()) else {
            return Err(self.truncated());
        };
        self.pos += N;
        Ok(bytes)
    }

    fn truncated(&self) -> String {
        format!(
            "the file ends at byte {} in the middle of the data: truncated binary body",
            self.base + self.data.len()
        )
    }
}

/// Decodes a binary value of `$t` in the body's byte order.
macro_rules! binary_value {
    ($self:ident, $t:ty) => {{
        let b = $self.take::<{ std::mem::size_of::<$t>() }>()?;
        (if $self.big_endian { <$t>::from_be_bytes(b) } else { <$t>::from_le_bytes(b) }) as f64
    }};
}

impl Source for Binary<'_> {
    fn value(&mut self, ty: Scalar) -> Result<f64, String> {
        Ok(match ty {
            Scalar::I8 => binary_value!(self, i8),
            Scalar::U8 => binary_value!(self, u8),
            Scalar::I16 => binary_value!(self, i16),
            Scalar::U16 => binary_value!(self, u16),
            Scalar::I32 => binary_value!(self, i32),
            Scalar::U32 => binary_value!(self, u32),
            Scalar::F32 => binary_value!(self, f32),
            Scalar::F64 => binary_value!(self, f64),
        })
    }

    fn skip(&mut self, ty: Scalar, n: u64) -> Result<(), String> {
        if !self.can_hold(ty, n) {
            return Err(self.truncated());
        }
        self.pos += n as usize * ty.size();
        Ok(())
    }

    fn can_hold(&self, ty: Scalar, n: u64) -> bool {
        n.checked_mul(ty.size() as u64).is_some_and(|b| b <= (self.data.len() - self.pos) as u64)
    }

    fn mark(&self) -> usize {
        self.base + self.pos
    }

    fn trailing(&mut self) -> Option<String> {
        let left = self.data.len() - self.pos;
        (left > 0).then(|| format!("{left} bytes after the last element ignored"))
    }
}

/// What the body gives, as it is read.
struct PlyData {
    limits: LoadLimits,
    vertex_count: u32,
    normals_on: bool,
    uvs_on: bool,
    colours_on: bool,
    alpha_on: bool,
    scale: [f64; SLOTS],
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    /// Colours in [0, 1] (see [`Scalar::colour_scale`]); alpha 1 when the file has none.
    vertex_colors: Vec<Vec4>,
    indices: Vec<[u32; 3]>,
    /// Whether the vertex element has been read (faces declared before it cannot be
    /// triangulated yet).
    vertices_read: bool,
    /// Polygons read before the vertices: each as its face number (saturated to 32 bits, for
    /// messages), its corner count and its corners, split once the positions are known.
    pending: Vec<u32>,
    triangles: u64,
    counter: WarningCounter,
    corners: Vec<u32>,
}

impl PlyData {
    fn new(plan: &Plan, limits: LoadLimits) -> Self {
        PlyData {
            limits,
            vertex_count: plan.vertex_count,
            normals_on: plan.normals,
            uvs_on: plan.uvs,
            colours_on: plan.colours.is_some(),
            alpha_on: plan.alpha,
            scale: plan.scale,
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            vertex_colors: Vec::new(),
            indices: Vec::new(),
            vertices_read: false,
            pending: Vec::new(),
            triangles: 0,
            counter: WarningCounter::default(),
            corners: Vec::new(),
        }
    }

    /// Reserves the vertex arrays (the count is within the file's size by now).
    fn reserve_vertices(&mut self) {
        let n = self.vertex_count as usize;
        self.positions.reserve_exact(n);
        if self.normals_on {
            self.normals.reserve_exact(n);
        }
        if self.uvs_on {
            self.uvs.reserve_exact(n);
        }
        if self.colours_on {
            self.vertex_colors.reserve_exact(n);
        }
    }

    fn push_vertex(&mut self, v: &[f64; SLOTS]) {
        let s = &self.scale;
        self.positions.push(Vec3::new(v[X] as f32, v[X + 1] as f32, v[X + 2] as f32));
        if self.normals_on {
            let n = Vec3::new(v[NX] as f32, v[NX + 1] as f32, v[NX + 2] as f32);
            self.normals.push(if n.is_finite() { n } else { Vec3::ZERO });
        }
        if self.uvs_on {
            let uv = Vec2::new(v[U] as f32, v[U + 1] as f32);
            self.uvs.push(if uv.is_finite() { uv } else { Vec2::ZERO });
        }
        if self.colours_on {
            let a = if self.alpha_on { v[ALPHA] * s[ALPHA] } else { 1.0 };
            let c = |k: usize| (v[k] * s[k]) as f32;
            self.vertex_colors.push(Vec4::new(c(RED), c(RED + 1), c(RED + 2), a as f32));
        }
    }

    /// Checks the vertex indices `raw` and stores them as the current corners.
    fn set_corners(&mut self, raw: &[f64]) -> Result<(), String> {
        self.corners.clear();
        for &i in raw {
            if !(0.0..self.vertex_count as f64).contains(&i) {
                return Err(format!("vertex index {i} out of range (the file has {} vertices)", self.vertex_count));
            }
            self.corners.push(i as u32);
        }
        Ok(())
    }

    /// Adds the polygon in `self.corners` (face `face`, 1-based, for messages).
    fn polygon(&mut self, face: u64) -> Result<(), String> {
        let n = self.corners.len();
        if n < 3 {
            self.counter.add("faces with fewer than 3 vertices skipped", || format!("face {face}"));
            return Ok(());
        }
        self.triangles += n as u64 - 2;
        self.limits.check_triangles(self.triangles).map_err(|e| format!("at least {e}"))?;
        if self.vertices_read {
            let corners = std::mem::take(&mut self.corners);
            self.split(&corners, face);
            self.corners = corners;
        } else {
            self.pending.extend([u32::try_from(face).unwrap_or(u32::MAX), n as u32]);
            self.pending.extend_from_slice(&self.corners);
        }
        Ok(())
    }

    /// Triangulates one polygon whose corners are in range and whose positions are read.
    fn split(&mut self, corners: &[u32], face: u64) {
        if let [a, b, c] = *corners {
            self.indices.push([a, b, c]);
            return;
        }
        let points: Vec<Vec3> =
            corners.iter().map(|&k| self.positions.get(k as usize).copied().unwrap_or(Vec3::NAN)).collect();
        let (tris, kind) = triangulate_polygon(&points);
        match kind {
            PolygonKind::Concave => {
                self.counter.add("concave polygons triangulated by ear clipping", || format!("face {face}"))
            }
            PolygonKind::Invalid => {
                self.counter.add("self-intersecting or huge concave polygons fan-triangulated", || {
                    format!("face {face}, {} vertices", corners.len())
                })
            }
            PolygonKind::Convex | PolygonKind::Degenerate => {}
        }
        self.indices.extend(tris.iter().map(|t| t.map(|i| corners[i])));
    }

    /// Splits the polygons read before the vertices, in file order.
    fn triangulate_pending(&mut self) {
        let pending = std::mem::take(&mut self.pending);
        let mut rest = pending.as_slice();
        while let [face, n, tail @ ..] = rest {
            let Some((corners, tail)) = tail.split_at_checked(*n as usize) else { break };
            self.split(corners, u64::from(*face));
            rest = tail;
        }
    }
}

/// Reads every element of the body in the header's order. Returns a warning about trailing data.
fn read_body<S: Source>(
    src: &mut S,
    header: &Header,
    plan: &Plan,
    data: &mut PlyData,
) -> Result<Option<String>, String> {
    let mut values = [0f64; SLOTS];
    let mut list: Vec<f64> = Vec::new();
    let unit = if header.encoding == Encoding::Ascii { "line" } else { "byte" };
    for (el, what) in header.elements.iter().zip(&plan.elements) {
        if el.properties.is_empty() {
            // Entries without properties take no bytes: nothing to read, however many.
            continue;
        }
        if matches!(what, ElementUse::Vertex(_)) {
            data.reserve_vertices();
        }
        let skip = vec![Use::Skip; el.properties.len()];
        let uses = match what {
            ElementUse::Vertex(u) | ElementUse::Faces { uses: u, .. } => u,
            ElementUse::Skip => &skip,
        };
        // The size check bounds every loop: each entry takes at least one byte.
        for i in 1..=el.count {
            let mark = src.mark();
            let at = |e: String| format!("{} {i} of {} ({unit} {mark}): {e}", el.name, el.count);
            read_entry(src, el, uses, &mut values, &mut list).map_err(at)?;
            let done = match what {
                ElementUse::Vertex(_) => {
                    data.push_vertex(&values);
                    Ok(())
                }
                ElementUse::Faces { strips: false, .. } => data.set_corners(&list).and_then(|()| data.polygon(i)),
                ElementUse::Faces { strips: true, .. } => strips(data, &list, i),
                ElementUse::Skip => Ok(()),
            };
            done.map_err(at)?;
        }
        if matches!(what, ElementUse::Vertex(_)) {
            data.vertices_read = true;
        }
    }
    Ok(src.trailing())
}

/// Reads one entry's properties: used scalars into `values`, the index list into `list`.
fn read_entry<S: Source>(
    src: &mut S,
    el: &Element,
    uses: &[Use],
    values: &mut [f64; SLOTS],
    list: &mut Vec<f64>,
) -> Result<(), String> {
    for (p, u) in el.properties.iter().zip(uses) {
        let named = |e: String| format!("property '{}': {e}", p.name);
        match (p.kind, *u) {
            (Kind::Scalar(ty), Use::Slot(k)) => values[k] = src.value(ty).map_err(named)?,
            (Kind::Scalar(ty), _) => src.skip(ty, 1).map_err(named)?,
            (Kind::List { count, item }, u) => {
                let n = src.length(count).map_err(named)?;
                if !src.can_hold(item, n) {
                    return Err(named(format!(
                        "a list of {n} values, more than the rest of the file holds: truncated"
                    )));
                }
                if u == Use::Indices {
                    list.clear();
                    for _ in 0..n {
                        list.push(src.value(item).map_err(named)?);
                    }
                } else {
                    src.skip(item, n).map_err(named)?;
                }
            }
        }
    }
    Ok(())
}

/// Adds the triangles of the strips in `list` (separated by −1) of tristrips entry `entry`.
fn strips(data: &mut PlyData, list: &[f64], entry: u64) -> Result<(), String> {
    for strip in list.split(|&i| i == -1.0) {
        data.set_corners(strip)?;
        let strip = std::mem::take(&mut data.corners);
        for j in 0..strip.len().saturating_sub(2) {
            let (a, b, c) = (strip[j], strip[j + 1], strip[j + 2]);
            if a == b || b == c || a == c {
                continue;
            }
            data.corners.clear();
            data.corners.extend(if j % 2 == 0 { [a, b, c] } else { [b, a, c] });
            data.polygon(entry)?;
        }
        data.corners = strip;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(text: &str) -> Result<Header, String> {
        parse_header(text.as_bytes())
    }

    #[test]
    fn header_lines_are_checked() {
        let h = header("ply\r\nformat binary_big_endian 1.0\r\ncomment x\r\n\r\nelement vertex 3\r\nproperty float32 x\r\nproperty list uint8 int32 vertex_indices\r\nend_header\r\nBODY").unwrap();
        assert_eq!(h.encoding, Encoding::BinaryBigEndian);
        assert_eq!(h.elements[0].properties[1].kind, Kind::List { count: Scalar::U8, item: Scalar::I32 });
        assert_eq!(&"ply\r\nformat binary_big_endian 1.0\r\ncomment x\r\n\r\nelement vertex 3\r\nproperty float32 x\r\nproperty list uint8 int32 vertex_indices\r\nend_header\r\nBODY"[h.body_start..], "BODY");
        let e = |t: &str| header(t).unwrap_err();
        assert!(e("ply\nformat ascii 1.0\nelement vertex 3\n").contains("without an 'end_header'"));
        assert!(e("ply\nformat ascii 1.0\nproperty float x\nend_header\n").contains("before any element"));
        assert!(e("ply\nformat ascii 1.0\nelement v 1\nproperty float x\nproperty float x\nend_header\n")
            .contains("header line 5: element 'v' declares property 'x' twice"));
        assert!(e("ply\nformat ascii 1.0\nelement v 1\nelement v 2\nend_header\n").contains("declared twice"));
        assert!(e("ply\nformat ascii 1.0\nelement v 1\nproperty list float int i\nend_header\n")
            .contains("not an integer type"));
        assert!(e("ply\nformat ascii 1.0\nelement v -1\nend_header\n").contains("not a whole number"));
        assert!(
            e("ply\nformat ascii 1.0\nelement v 1\nproperty half x\nend_header\n").contains("unknown property type")
        );
        assert!(e("ply\nformat xml 1.0\nend_header\n").contains("unknown format 'xml'"));
        assert!(e("ply\nelement v 1\nend_header\n").contains("no 'format' line"));
        assert!(e("ply\nformat ascii 1.0\nvertex 3\nend_header\n").contains("unknown keyword 'vertex'"));
        assert!(e("plyx\n").contains("header line 1"));
    }

    #[test]
    fn binary_values_follow_the_byte_order() {
        let mut le = Binary::new(&[1, 0, 0x80, 0xbf], 0, false);
        assert_eq!(le.value(Scalar::U16).unwrap(), 1.0);
        assert_eq!(le.value(Scalar::I16).unwrap(), -16512.0);
        assert!(le.value(Scalar::U8).unwrap_err().contains("truncated"));
        let mut be = Binary::new(&[0xbf, 0x80, 0, 0], 0, true);
        assert_eq!(be.value(Scalar::F32).unwrap(), -1.0);
        assert!(!be.can_hold(Scalar::F64, u64::MAX));
        assert!(be.skip(Scalar::F64, 1).is_err());
    }

    #[test]
    fn ascii_tokens_span_lines_and_accept_what_writers_write() {
        let mut a = Ascii::new(b"  nan -inf .5\n\n 1. 300 x", 10);
        for expected in [f64::NAN, f64::NEG_INFINITY, 0.5] {
            let v = a.value(Scalar::F32).unwrap();
            assert!(v == expected || (v.is_nan() && expected.is_nan()));
        }
        assert_eq!(a.mark(), 12);
        assert_eq!(a.value(Scalar::F64).unwrap(), 1.0);
        assert_eq!(a.value(Scalar::U8).unwrap(), 300.0);
        assert!(a.value(Scalar::I32).unwrap_err().contains("line 12: 'x' is not an integer"));
        assert!(a.value(Scalar::F32).unwrap_err().contains("truncated"));
    }
}
