//! Wavefront OBJ loading with tobj.

use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::material::Material;
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use std::path::Path;

/// Loads an OBJ file: one mesh per object/group, positions, normals and uvs; faces are
/// fan-triangulated by tobj.
pub fn load_obj(path: &Path) -> Result<Scene> {
    if !path.is_file() {
        return Err(Error::load(path, "file not found"));
    }
    let opts = tobj::LoadOptions { single_index: true, triangulate: true, ignore_points: true, ignore_lines: true };
    let (models, _materials) =
        tobj::load_obj(path, &opts).map_err(|e| Error::load(path, format!("malformed OBJ: {e}")))?;
    let mut scene = Scene::new(path.display().to_string());
    let mat = scene.add_material(Material::default());
    for model in models {
        let m = &model.mesh;
        let mut mesh = Mesh::new(model.name.clone(), mat);
        mesh.positions = m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        if m.normals.len() == m.positions.len() {
            mesh.normals = m.normals.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        }
        if m.texcoords.len() / 2 == mesh.positions.len() {
            mesh.uvs = m.texcoords.chunks_exact(2).map(|p| Vec2::new(p[0], p[1])).collect();
        }
        mesh.indices = m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        mesh.validate().map_err(|e| Error::load(path, e))?;
        scene.meshes.push(mesh);
    }
    Ok(scene)
}
