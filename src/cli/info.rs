//! `prtracer info`.

use super::InfoArgs;
use anyhow::Result;

/// Prints the scene's contents.
pub fn run(args: &InfoArgs) -> Result<()> {
    let scene = super::render::load(&args.scene)?;
    let c = scene.counts();
    println!("scene: {}", scene.name);
    println!("bounds: {}", scene.bounds());
    println!(
        "triangles: {} ({} non-finite, {} zero-area, left out)",
        c.triangles, c.non_finite_triangles, c.zero_area_triangles
    );
    println!("spheres: {}", c.spheres);
    println!("meshes: {}", c.meshes);
    for m in &scene.meshes {
        let mat = scene.materials.get(m.material as usize).map_or("?", |m| m.name.as_str());
        println!(
            "  {:<24} {:>9} triangles, normals: {}, uvs: {}, material: {mat}",
            m.name,
            m.triangle_count(),
            if m.normals.is_empty() { "no" } else { "yes" },
            if m.uvs.is_empty() { "no" } else { "yes" }
        );
    }
    println!("materials: {}", c.materials);
    for m in &scene.materials {
        println!(
            "  {:<24} {} base {} reflect {} transmit {} ior {}{}",
            m.name,
            m.brdf.name(),
            m.base_color,
            m.reflectivity,
            m.transparency,
            m.ior,
            m.base_color_texture.as_ref().map(|t| format!(", texture {}", t.name)).unwrap_or_default()
        );
    }
    println!("textures: {}", c.textures);
    println!("lights: {}", c.lights);
    for l in &scene.lights {
        println!("  {l}");
    }
    println!("cameras: {}", c.cameras);
    for cam in &scene.cameras {
        println!("  {cam}");
    }
    Ok(())
}
