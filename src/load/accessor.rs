//! Reading glTF accessors with every bound checked first.
//!
//! The gltf crate's reader trusts the file: some inputs trip assertions in it (gltf-rs/gltf#400,
//! quantized attributes) and others would index past a buffer. Here each accessor is checked
//! before a byte is read — dimensions and component type against what the attribute allows,
//! `offset + stride·(count − 1) + element size` within its buffer view, the view within its
//! buffer, sparse indices within the accessor — and integer components are decoded per the spec
//! (glTF 2.0 §3.11: normalized `i8` is `max(c/127, −1)`, `u8` is `c/255`, and so on), which also
//! covers KHR_mesh_quantization.

use gltf::accessor::{sparse::IndexType, Accessor, DataType, Dimensions};
use rayon::prelude::*;

/// An accessor without a buffer view is all zeros (plus sparse values): refuse absurd counts
/// before allocating them.
const MAX_ZERO_FILLED: usize = 1 << 24;

/// Bytes of one component.
fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn type_name(t: DataType) -> &'static str {
    match t {
        DataType::I8 => "i8",
        DataType::U8 => "u8",
        DataType::I16 => "i16",
        DataType::U16 => "u16",
        DataType::U32 => "u32",
        DataType::F32 => "f32",
    }
}

/// The bytes of buffer view `view`, checked against its buffer.
pub(super) fn view_bytes<'b>(view: &gltf::buffer::View<'_>, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], String> {
    let b = view.buffer().index();
    let data =
        buffers.get(b).ok_or_else(|| format!("bufferView {} uses buffer {b}, which was not loaded", view.index()))?;
    let start = view.offset();
    match start.checked_add(view.length()) {
        Some(end) if end <= data.len() => Ok(&data[start..end]),
        _ => Err(format!(
            "bufferView {} (offset {start}, length {}) runs past the end of buffer {b} ({} bytes)",
            view.index(),
            view.length(),
            data.len()
        )),
    }
}

/// Checks that `count` elements of `elem` bytes at `offset` with `stride` fit in `len` bytes.
fn fits(count: usize, elem: usize, offset: usize, stride: usize, len: usize) -> bool {
    if count == 0 {
        return offset <= len;
    }
    (count - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(offset))
        .and_then(|x| x.checked_add(elem))
        .is_some_and(|end| end <= len)
}

/// Elements one parallel task decodes: smaller accessors are decoded on the calling thread.
const PAR_CHUNK: usize = 1 << 14;

/// Reads the accessor's `count` elements with `decode` (which receives one element's bytes:
/// its components, `n × component size`), applying sparse substitution (glTF 2.0 §3.6.2.3).
/// Elements without a bufferView are the decode of zero bytes. Large accessors are decoded in
/// parallel chunks; every element is decoded on its own, so the result does not depend on the
/// number of threads.
fn read_elements<U: Send>(
    acc: &Accessor<'_>,
    buffers: &[Vec<u8>],
    what: &str,
    decode: impl Fn(&[u8]) -> U + Sync,
) -> Result<Vec<U>, String> {
    let i = acc.index();
    let n = acc.dimensions().multiplicity();
    let elem = component_size(acc.data_type()) * n;
    let count = acc.count();
    let mut out: Vec<U> = match acc.view() {
        Some(view) => {
            let bytes = view_bytes(&view, buffers).map_err(|e| format!("accessor {i} ({what}): {e}"))?;
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(format!(
                    "accessor {i} ({what}): byteStride {stride} is smaller than an element ({elem} bytes)"
                ));
            }
            let offset = acc.offset();
            if !fits(count, elem, offset, stride, bytes.len()) {
                return Err(format!(
                    "accessor {i} ({what}): {count} elements of {elem} bytes (stride {stride}, offset {offset}) \
                     do not fit in bufferView {} ({} bytes)",
                    view.index(),
                    bytes.len()
                ));
            }
            let element = |k: usize| {
                let base = offset + k * stride;
                decode(&bytes[base..base + elem])
            };
            if count > PAR_CHUNK {
                (0..count).into_par_iter().with_min_len(PAR_CHUNK).map(element).collect()
            } else {
                (0..count).map(element).collect()
            }
        }
        None => {
            if count > MAX_ZERO_FILLED {
                return Err(format!("accessor {i} ({what}): {count} elements without a bufferView is too many"));
            }
            let zeros = vec![0u8; elem];
            (0..count).map(|_| decode(&zeros)).collect()
        }
    };
    if let Some(sparse) = acc.sparse() {
        let m = sparse.count();
        if m > count {
            return Err(format!("accessor {i} ({what}): {m} sparse values for {count} elements"));
        }
        let idx = sparse.indices();
        let isize_ = match idx.index_type() {
            IndexType::U8 => 1,
            IndexType::U16 => 2,
            IndexType::U32 => 4,
        };
        let ibytes =
            view_bytes(&idx.view(), buffers).map_err(|e| format!("accessor {i} ({what}) sparse indices: {e}"))?;
        let values = sparse.values();
        let vbytes =
            view_bytes(&values.view(), buffers).map_err(|e| format!("accessor {i} ({what}) sparse values: {e}"))?;
        if !fits(m, isize_, idx.offset(), isize_, ibytes.len()) || !fits(m, elem, values.offset(), elem, vbytes.len()) {
            return Err(format!("accessor {i} ({what}): {m} sparse entries do not fit in their bufferViews"));
        }
        for s in 0..m {
            let at = idx.offset() + s * isize_;
            let target = read_uint(&ibytes[at..at + isize_]) as usize;
            if target >= count {
                return Err(format!("accessor {i} ({what}): sparse index {target} out of range ({count} elements)"));
            }
            let base = values.offset() + s * elem;
            out[target] = decode(&vbytes[base..base + elem]);
        }
    }
    Ok(out)
}

/// Little-endian unsigned integer of 1, 2 or 4 bytes.
fn read_uint(b: &[u8]) -> u32 {
    match b.len() {
        1 => b[0] as u32,
        2 => u16::from_le_bytes([b[0], b[1]]) as u32,
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// One component as f32: floats as stored, integers normalized (glTF 2.0 §3.11) or converted.
fn decode_float(t: DataType, normalized: bool) -> impl Fn(&[u8]) -> f32 {
    move |b: &[u8]| match (t, normalized) {
        (DataType::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        (DataType::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
        (DataType::U8, true) => b[0] as f32 / 255.0,
        (DataType::I16, true) => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
        (DataType::U16, true) => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
        (DataType::U32, true) => read_uint(b) as f32 / u32::MAX as f32,
        (DataType::I8, false) => b[0] as i8 as f32,
        (DataType::I16, false) => i16::from_le_bytes([b[0], b[1]]) as f32,
        (DataType::U8 | DataType::U16 | DataType::U32, false) => read_uint(b) as f32,
    }
}

/// Checks that `acc` has dimensions `dims` and one of the component types `allowed`.
fn check_attribute(acc: &Accessor<'_>, what: &str, dims: Dimensions, allowed: &[DataType]) -> Result<(), String> {
    if acc.dimensions() != dims {
        return Err(format!("accessor {} ({what}) is {:?}, expected {dims:?}", acc.index(), acc.dimensions()));
    }
    let t = acc.data_type();
    if !allowed.contains(&t) {
        return Err(format!(
            "accessor {} ({what}) has component type {}, which {what} cannot have",
            acc.index(),
            type_name(t)
        ));
    }
    Ok(())
}

/// Reads a vertex attribute of `N` components per element (dimensions `dims`), each element's
/// floats (integers decoded per glTF 2.0 §3.11) passed through `map`. `allowed` lists the
/// component types the attribute may have (core glTF plus KHR_mesh_quantization).
pub(super) fn read_vectors<const N: usize, U: Send>(
    acc: &Accessor<'_>,
    buffers: &[Vec<u8>],
    what: &str,
    dims: Dimensions,
    allowed: &[DataType],
    map: impl Fn([f32; N]) -> U + Sync,
) -> Result<Vec<U>, String> {
    check_attribute(acc, what, dims, allowed)?;
    if dims.multiplicity() != N {
        return Err(format!("accessor {} ({what}): {dims:?} read as {N} components", acc.index()));
    }
    let t = acc.data_type();
    if t == DataType::F32 {
        // The common case, without the per-component dispatch of `decode_float`.
        let f = |b: &[u8], c: usize| f32::from_le_bytes([b[4 * c], b[4 * c + 1], b[4 * c + 2], b[4 * c + 3]]);
        return read_elements(acc, buffers, what, |b: &[u8]| map(std::array::from_fn(|c| f(b, c))));
    }
    let cs = component_size(t);
    let component = decode_float(t, acc.normalized());
    read_elements(acc, buffers, what, |b: &[u8]| map(std::array::from_fn(|c| component(&b[c * cs..(c + 1) * cs]))))
}

/// Reads a vertex attribute of dimensions `dims` as `count × dims` floats. `allowed` lists the
/// component types the attribute may have (core glTF plus KHR_mesh_quantization).
pub(super) fn read_floats(
    acc: &Accessor<'_>,
    buffers: &[Vec<u8>],
    what: &str,
    dims: Dimensions,
    allowed: &[DataType],
) -> Result<Vec<f32>, String> {
    fn flat<const N: usize>(v: Vec<[f32; N]>) -> Vec<f32> {
        v.into_iter().flatten().collect()
    }
    match dims.multiplicity() {
        1 => read_vectors(acc, buffers, what, dims, allowed, |a: [f32; 1]| a).map(flat),
        2 => read_vectors(acc, buffers, what, dims, allowed, |a: [f32; 2]| a).map(flat),
        3 => read_vectors(acc, buffers, what, dims, allowed, |a: [f32; 3]| a).map(flat),
        4 => read_vectors(acc, buffers, what, dims, allowed, |a: [f32; 4]| a).map(flat),
        _ => {
            check_attribute(acc, what, dims, allowed)?;
            Err(format!("accessor {} ({what}): {dims:?} is not a vertex attribute's type", acc.index()))
        }
    }
}

/// Reads an index accessor (scalar u8/u16/u32), checking every index against `vertex_count`.
pub(super) fn read_indices(acc: &Accessor<'_>, buffers: &[Vec<u8>], vertex_count: usize) -> Result<Vec<u32>, String> {
    check_index_accessor(acc)?;
    let indices = match acc.data_type() {
        DataType::U8 => read_elements(acc, buffers, "indices", |b: &[u8]| b[0] as u32)?,
        DataType::U16 => read_elements(acc, buffers, "indices", |b: &[u8]| u16::from_le_bytes([b[0], b[1]]) as u32)?,
        _ => read_elements(acc, buffers, "indices", |b: &[u8]| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))?,
    };
    check_index_range(acc, &indices, std::slice::from_ref, vertex_count)?;
    Ok(indices)
}

/// Reads the index accessor of a triangle list as triangles (a tail of 1 or 2 indices is not
/// read), checking every index against `vertex_count`: what [`read_indices`] and grouping by
/// three give, without the flat copy, when the indices are packed in a bufferView and not
/// sparse. `None` for other accessors (read them with [`read_indices`]).
pub(super) fn read_triangle_list(
    acc: &Accessor<'_>,
    buffers: &[Vec<u8>],
    vertex_count: usize,
) -> Option<Result<Vec<[u32; 3]>, String>> {
    let view = acc.view()?;
    let cs = component_size(acc.data_type());
    if acc.sparse().is_some() || view.stride().is_some_and(|s| s != cs) || check_index_accessor(acc).is_err() {
        return None;
    }
    let bytes = view_bytes(&view, buffers).ok()?;
    let (count, offset) = (acc.count(), acc.offset());
    if !fits(count, cs, offset, cs, bytes.len()) {
        return None;
    }
    let data = &bytes[offset..offset + count * cs];
    fn triangles<const S: usize>(data: &[u8], read: impl Fn(&[u8]) -> u32 + Sync) -> Vec<[u32; 3]> {
        let t = |b: &[u8]| [read(&b[..S]), read(&b[S..2 * S]), read(&b[2 * S..])];
        if data.len() / (3 * S) > PAR_CHUNK {
            data.par_chunks_exact(3 * S).with_min_len(PAR_CHUNK).map(t).collect()
        } else {
            data.chunks_exact(3 * S).map(t).collect()
        }
    }
    let tris = match cs {
        1 => triangles::<1>(data, |b| b[0] as u32),
        2 => triangles::<2>(data, |b| u16::from_le_bytes([b[0], b[1]]) as u32),
        _ => triangles::<4>(data, |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
    };
    // The tail (not read) is checked as `read_indices` checks it.
    let tail: Vec<u32> = data[tris.len() * 3 * cs..].chunks_exact(cs).map(read_uint).collect();
    let checked = check_index_range(acc, &tris, |t| t.as_slice(), vertex_count).and_then(|()| {
        check_index_range(acc, &tail, std::slice::from_ref, vertex_count)
            .map_err(|_| tail_error(acc, &tail, tris.len() * 3, vertex_count))
    });
    Some(checked.map(|()| tris))
}

/// The error for the first of `indices` that is not below `vertex_count`, if any (searched in
/// parallel, the first in order reported).
fn check_index_range<T: Sync>(
    acc: &Accessor<'_>,
    indices: &[T],
    flat: impl Fn(&T) -> &[u32] + Sync,
    vertex_count: usize,
) -> Result<(), String> {
    let bad = |t: &T| flat(t).iter().any(|&v| v as usize >= vertex_count);
    let first = if indices.len() > PAR_CHUNK {
        indices.par_iter().with_min_len(PAR_CHUNK).position_first(bad)
    } else {
        indices.iter().position(bad)
    };
    let Some(e) = first else { return Ok(()) };
    let per = flat(&indices[e]).len();
    let (j, v) = flat(&indices[e])
        .iter()
        .enumerate()
        .find(|(_, &v)| v as usize >= vertex_count)
        .map_or((0, 0), |(j, &v)| (j, v));
    Err(format!(
        "index accessor {}: index {} is {v}, but the primitive has {vertex_count} vertices",
        acc.index(),
        e * per + j
    ))
}

/// The error for an index of a triangle list's tail (which starts at index `first`).
fn tail_error(acc: &Accessor<'_>, tail: &[u32], first: usize, vertex_count: usize) -> String {
    let (j, v) = tail.iter().enumerate().find(|(_, &v)| v as usize >= vertex_count).map_or((0, 0), |(j, &v)| (j, v));
    format!("index accessor {}: index {} is {v}, but the primitive has {vertex_count} vertices", acc.index(), first + j)
}

/// Checks that `acc` is a scalar of u8, u16 or u32, not normalized (glTF 2.0 §3.7.2.1).
fn check_index_accessor(acc: &Accessor<'_>) -> Result<(), String> {
    let i = acc.index();
    if acc.dimensions() != Dimensions::Scalar {
        return Err(format!("index accessor {i} is {:?}, expected Scalar", acc.dimensions()));
    }
    if !matches!(acc.data_type(), DataType::U8 | DataType::U16 | DataType::U32) || acc.normalized() {
        return Err(format!(
            "index accessor {i} has component type {}, expected u8, u16 or u32",
            type_name(acc.data_type())
        ));
    }
    Ok(())
}

/// Reads a `COLOR_n` accessor as linear RGBA: VEC3 (alpha 1) or VEC4 of float or normalized
/// u8/u16 (glTF 2.0 §3.7.2.1). Non-finite components become 1.
pub(super) fn read_colors(acc: &Accessor<'_>, buffers: &[Vec<u8>]) -> Result<Vec<glam::Vec4>, String> {
    let what = "COLOR_0";
    let dims = acc.dimensions();
    if !matches!(dims, Dimensions::Vec3 | Dimensions::Vec4) {
        return Err(format!("accessor {} ({what}) is {dims:?}, expected Vec3 or Vec4", acc.index()));
    }
    if acc.data_type() != DataType::F32 && !acc.normalized() {
        return Err(format!(
            "accessor {} ({what}) has {} components that are not normalized (glTF requires normalized integer colours)",
            acc.index(),
            type_name(acc.data_type())
        ));
    }
    let allowed = &[DataType::F32, DataType::U8, DataType::U16];
    let fix = |c: f32| if c.is_finite() { c } else { 1.0 };
    match dims {
        Dimensions::Vec3 => read_vectors(acc, buffers, what, dims, allowed, |c: [f32; 3]| {
            glam::Vec4::new(fix(c[0]), fix(c[1]), fix(c[2]), 1.0)
        }),
        _ => read_vectors(acc, buffers, what, dims, allowed, |c: [f32; 4]| glam::Vec4::from_array(c.map(fix))),
    }
}
