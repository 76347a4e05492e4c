//! Arbitrary output variables: depth, primitive index and normal of the primary hit through each
//! pixel centre (one sample, no shading), for checking hits against other tracers.

use crate::camera::Camera;
use crate::scene::PreparedScene;
use rayon::prelude::*;

/// Which variable to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Shaded colour (the normal render; not handled by [`render_aov`]).
    Color,
    /// Distance `t` along the unit primary ray; +inf on a miss.
    Depth,
    /// Scene-wide primitive index; −1 on a miss.
    Prim,
    /// Unit geometric normal as the surface defines it (not flipped to the viewer); 0 on a miss.
    Normal,
}

impl std::str::FromStr for Aov {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "color" => Ok(Aov::Color),
            "depth" => Ok(Aov::Depth),
            "prim" => Ok(Aov::Prim),
            "normal" => Ok(Aov::Normal),
            _ => Err(format!("unknown AOV '{s}' (expected color, depth, prim or normal)")),
        }
    }
}

/// A float image of 1 (depth, prim) or 3 (normal) channels, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct AovImage {
    /// Which variable.
    pub aov: Aov,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// 1 or 3.
    pub channels: usize,
    /// Values, row-major from the top, `channels` per pixel.
    pub data: Vec<f32>,
}

/// Traces one ray through each pixel centre and records `aov` (not `Aov::Color`).
pub fn render_aov(scene: &PreparedScene, camera: &Camera, width: u32, height: u32, aov: Aov) -> AovImage {
    let channels = if aov == Aov::Normal { 3 } else { 1 };
    let rows: Vec<Vec<f32>> = (0..height)
        .into_par_iter()
        .map(|y| {
            let mut row = Vec::with_capacity(width as usize * channels);
            for x in 0..width {
                let ray = camera.generate_ray(x, y, 0.5, 0.5, width, height);
                match aov {
                    Aov::Depth | Aov::Color => {
                        row.push(scene.closest_hit(&ray).map_or(f32::INFINITY, |h| h.t));
                    }
                    Aov::Prim => row.push(scene.closest_hit(&ray).map_or(-1.0, |h| h.prim as f32)),
                    Aov::Normal => match scene.intersect(&ray) {
                        Some(is) => {
                            let n = if is.front_face { is.geometric_normal } else { -is.geometric_normal };
                            row.extend([n.x, n.y, n.z]);
                        }
                        None => row.extend([0.0; 3]),
                    },
                }
            }
            row
        })
        .collect();
    AovImage { aov, width, height, channels, data: rows.concat() }
}
