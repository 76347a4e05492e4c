//! The built-in scene: an analogue of the course's `buildSpheres` — diffuse, mirror and glass
//! spheres on a triangulated checkerboard floor, two point lights and a look-at camera.

use crate::camera::Camera;
use crate::color::Color;
use crate::geometry::{Mesh, Sphere};
use crate::light::Light;
use crate::material::{BlinnPhong, Brdf, Material};
use crate::scene::Scene;
use glam::{Vec2, Vec3};

/// The eye of the built-in camera (the course's `buildSpheres` camera).
pub const BUILTIN_EYE: Vec3 = Vec3::new(22.0, 24.0, 26.0);
/// Where the built-in camera looks.
pub const BUILTIN_TARGET: Vec3 = Vec3::new(0.0, 2.0, 0.0);
/// The built-in camera's vertical field of view in degrees.
pub const BUILTIN_FOV: f32 = 52.0;

/// Builds the built-in scene: a 16×16-tile checkerboard floor (512 triangles) and five spheres —
/// red Lambertian, blue Blinn-Phong, a mirror, a glass ball (η = 1.5) and a small yellow one —
/// lit by a warm key light and a cooler fill light.
pub fn builtin_scene() -> Scene {
    let mut scene = Scene::new("built-in");
    let light_tile = scene.add_material(Material::diffuse("floor light", Color::new(0.75, 0.75, 0.72)));
    let dark_tile = scene.add_material(Material::diffuse("floor dark", Color::new(0.18, 0.18, 0.2)));
    let red = scene.add_material(Material::diffuse("red", Color::new(0.8, 0.12, 0.1)));
    let blue = scene.add_material(Material {
        brdf: Brdf::BlinnPhong(BlinnPhong { specular: Color::splat(0.3), shininess: 80.0, normalized: true }),
        ..Material::diffuse("blue glossy", Color::new(0.1, 0.2, 0.7))
    });
    let mirror = scene.add_material(Material::mirror("mirror", Color::splat(0.05), 0.9));
    let glass = scene.add_material(Material::glass("glass", 1.5));
    let yellow = scene.add_material(Material::diffuse("yellow", Color::new(0.85, 0.7, 0.1)));

    scene.meshes.extend(checkerboard(16, 2.0, light_tile, dark_tile));
    scene.spheres = vec![
        Sphere::new(Vec3::new(-5.0, 3.0, -4.0), 3.0, red),
        Sphere::new(Vec3::new(3.0, 4.0, -7.0), 4.0, mirror),
        Sphere::new(Vec3::new(5.0, 2.5, 4.0), 2.5, glass),
        Sphere::new(Vec3::new(-6.0, 2.0, 5.0), 2.0, blue),
        Sphere::new(Vec3::new(9.5, 1.0, -1.5), 1.0, yellow),
    ];
    scene.lights = vec![
        Light::point(Vec3::new(-10.0, 30.0, -4.0), Color::new(1000.0, 900.0, 800.0)),
        Light::point(Vec3::new(24.0, 18.0, 14.0), Color::new(300.0, 330.0, 420.0)),
    ];
    scene.cameras.push(Camera::look_at(BUILTIN_EYE, BUILTIN_TARGET, Vec3::Y, BUILTIN_FOV).expect("valid camera"));
    scene.background = Color::new(0.02, 0.025, 0.04);
    scene
}

/// An `n × n` checkerboard of square tiles of side `tile` centred on the origin in the y = 0
/// plane, as two meshes (one per colour), two triangles per tile, normals +Y.
fn checkerboard(n: u32, tile: f32, light: u32, dark: u32) -> [Mesh; 2] {
    let mut meshes = [Mesh::new("floor light", light), Mesh::new("floor dark", dark)];
    let half = n as f32 * tile * 0.5;
    for j in 0..n {
        for i in 0..n {
            let m = &mut meshes[((i + j) % 2) as usize];
            let (x0, z0) = (i as f32 * tile - half, j as f32 * tile - half);
            let (x1, z1) = (x0 + tile, z0 + tile);
            let base = m.positions.len() as u32;
            m.positions.extend([
                Vec3::new(x0, 0.0, z0),
                Vec3::new(x0, 0.0, z1),
                Vec3::new(x1, 0.0, z1),
                Vec3::new(x1, 0.0, z0),
            ]);
            m.uvs.extend([Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0)]);
            // Counter-clockwise seen from above: the geometric normal is +Y.
            m.indices.push([base, base + 1, base + 2]);
            m.indices.push([base, base + 2, base + 3]);
        }
    }
    meshes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_scene_is_valid_and_needs_everything() {
        let s = builtin_scene();
        s.validate().unwrap();
        let f = s.features();
        assert!(f.reflection && f.refraction && f.lights && !f.textures);
        assert_eq!(s.counts().triangles, 512);
        // Floor normals face up.
        let [a, b, c] = s.meshes[0].world_triangle(0);
        assert!((b - a).cross(c - a).y > 0.0);
    }
}
