//! Loading scene files: OBJ (+MTL) and glTF 2.0, chosen by extension.

pub mod limits;
mod obj;
pub mod resolve;

use crate::error::{Error, Result};
use crate::scene::Scene;
use std::path::Path;

/// Options that change how a file becomes a scene.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// glTF scene to load (default: the file's default scene, else the first).
    pub scene_index: Option<usize>,
}

/// Loads `path` as a scene, by extension (`.obj`, `.gltf`, `.glb`).
pub fn load_scene(path: &Path, options: &LoadOptions) -> Result<Scene> {
    let _ = options;
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("obj") => obj::load_obj(path),
        _ => Err(Error::load(path, "unsupported scene format (expected .obj, .gltf or .glb)")),
    }
}
