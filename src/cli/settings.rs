//! What identifies one render across its tiles (README, "Crops and tiles"): a hash of the scene
//! and a canonical string of every render option that changes pixels.

use super::args::RenderArgs;
use prtracer::light::EnvSpec;
use prtracer::Scene;
use std::path::Path;

/// 64-bit FNV-1a over 8-byte words (Fowler–Noll–Vo, the FNV-1a step on words instead of bytes,
/// then a splitmix64 finaliser): stable across builds and platforms, unlike `std`'s hasher.
struct Hasher(u64);

impl Hasher {
    const PRIME: u64 = 0x0000_0100_0000_01B3;

    fn new() -> Self {
        Hasher(0xCBF2_9CE4_8422_2325)
    }

    fn bytes(&mut self, b: &[u8]) {
        self.word(b.len() as u64);
        let mut chunks = b.chunks_exact(8);
        for c in &mut chunks {
            self.word(u64::from_le_bytes(c.try_into().expect("8 bytes")));
        }
        let mut last = [0u8; 8];
        last[..chunks.remainder().len()].copy_from_slice(chunks.remainder());
        self.word(u64::from_le_bytes(last));
    }

    #[inline]
    fn word(&mut self, w: u64) {
        self.0 = (self.0 ^ w).wrapping_mul(Self::PRIME);
    }

    fn floats(&mut self, v: impl IntoIterator<Item = f32>) {
        for x in v {
            self.word(x.to_bits() as u64);
        }
    }

    fn finish(&self) -> String {
        let mut s = self.0;
        format!("{:016x}", prtracer::rng::splitmix64(&mut s))
    }
}

/// The scene's hash (`prtracer_scene`): the scene file's bytes (or the name of the built-in
/// scene), the `--env` image's bytes, and what was loaded — every mesh's positions, triangles and
/// transform, and the spheres, lights and cameras. Texture and material files other than the
/// geometry are covered only through the scene file that names them.
pub fn scene_hash(scene_file: Option<&Path>, env: Option<&EnvSpec>, scene: &Scene) -> std::io::Result<String> {
    let mut h = Hasher::new();
    match scene_file {
        Some(p) => h.bytes(&std::fs::read(p)?),
        None => h.bytes(b"built-in scene"),
    }
    if let Some(EnvSpec::File { path, .. }) = env {
        h.bytes(&std::fs::read(path)?);
    }
    let prototype_meshes = scene.prototypes.iter().flat_map(|p| &p.meshes);
    for m in scene.meshes.iter().chain(prototype_meshes) {
        h.floats(m.positions.iter().flat_map(|p| p.to_array()));
        for t in &m.indices {
            t.iter().for_each(|&i| h.word(i as u64));
        }
        h.floats(m.transform.to_cols_array());
        h.word(m.material as u64);
    }
    for i in &scene.instances {
        h.word(i.prototype as u64);
        h.floats(i.transform.to_cols_array());
    }
    h.bytes(format!("{:?}{:?}{:?}", scene.spheres, scene.lights, scene.cameras).as_bytes());
    Ok(h.finish())
}

/// The canonical settings string (`prtracer_settings`): `key=value` pairs joined by `;`, of every
/// option that changes pixels — all of `render`'s except `--crop`, `--tile`, `-o`, `--threads`,
/// `--stats`, `--quiet`, the load limits and `--allow-external-files`.
pub fn settings_string(a: &RenderArgs) -> String {
    let v = &a.view;
    let l = &a.lights;
    let adaptive = if a.adaptive {
        format!("on:max={},threshold={:?}", a.adaptive_max, a.adaptive_threshold)
    } else {
        "off".into()
    };
    [
        format!("size={}x{}", a.size.0, a.size.1),
        format!("aov={}", a.aov.name()),
        format!("samples={}", a.samples()),
        format!("adaptive={adaptive}"),
        format!("jitter={}", !a.no_jitter),
        format!("max-depth={}", a.max_depth),
        format!("seed={}", a.seed),
        format!("texture-filter={}", a.texture_filter.name()),
        format!("exposure={:?}", a.display.exposure),
        format!("tonemap={}", a.display.tonemap.name()),
        format!("light-samples={}", l.light_samples),
        format!("env-samples={}", l.env_samples),
        format!("no-area-lights={}", l.no_area_lights),
        format!("light-selection={:?}", l.light_selection),
        format!("flatten-instances={}", a.scene.flatten_instances),
        format!("env={:?}", l.env),
        format!("brdf={:?}", a.brdf),
        format!("scene-index={:?}", a.scene.scene_index),
        format!("camera-index={:?}", v.camera_index),
        format!("eye={:?}", v.eye.map(|e| e.to_array())),
        format!("target={:?}", v.target.map(|e| e.to_array())),
        format!("up={:?}", v.up.map(|e| e.to_array())),
        format!("fov={:?}", v.fov),
        format!("lights={:?}", v.lights.iter().map(|(p, c)| (p.to_array(), c.to_array())).collect::<Vec<_>>()),
        format!("accel={}", a.accel.name()),
        format!("intersector={}", a.intersector.name()),
        format!("bvh={:?}/{:?}/{:?}", a.bvh.layout, a.bvh.quality, a.bvh.leaf_cluster),
    ]
    .join(";")
}

/// The value of `key` in a settings string.
pub fn setting<'s>(settings: &'s str, key: &str) -> Option<&'s str> {
    settings.split(';').find_map(|kv| kv.split_once('=').filter(|(k, _)| *k == key).map(|(_, v)| v))
}
