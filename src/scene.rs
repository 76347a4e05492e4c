//! The scene description, and the prepared (world-space, accelerated) scene the tracer queries.

use crate::accel::{AccelConfig, Accelerator, RayAccelerator};
use crate::camera::Camera;
use crate::color::Color;
use crate::error::{Error, Result};
use crate::geometry::{
    condition_number, mesh_bytes, tangent_frame, AlphaSource, Bounds, Geometry, HitFilter, Instance, InstanceSet, Mesh,
    PlacedInstance, Prototype, Sphere,
};
use crate::intersection::Intersection;
use crate::light::{AreaLights, Environment, Light};
use crate::material::{AlphaMode, Material, ShadingFrame};
use crate::ray::{Hit, Ray};
use glam::{Vec2, Vec3, Vec3A, Vec4};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A scene as loaded or built: meshes (each with its object-to-world transform), spheres,
/// materials, lights and cameras. [`Scene::prepare`] turns it into a [`PreparedScene`].
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// Where the scene came from (file name or "built-in").
    pub name: String,
    /// Triangle meshes, each drawn once (through its own transform).
    pub meshes: Vec<Mesh>,
    /// Meshes stored once in object space and drawn by [`Self::instances`].
    pub prototypes: Vec<Prototype>,
    /// Placements of [`Self::prototypes`] (glTF: a mesh several nodes draw, or
    /// EXT_mesh_gpu_instancing). [`Scene::prepare`] builds a two-level accelerator over them.
    pub instances: Vec<Instance>,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Materials; meshes and spheres refer to them by index.
    pub materials: Vec<Material>,
    /// Lights.
    pub lights: Vec<Light>,
    /// Cameras (the first is the default).
    pub cameras: Vec<Camera>,
    /// Radiance of rays that leave the scene (when there is no [`Self::environment`]).
    pub background: Color,
    /// The environment (`--env`): seen by rays that leave the scene instead of the background,
    /// and a light.
    pub environment: Option<Arc<Environment>>,
    /// Emissive triangles are seen but light nothing (`--no-area-lights`): [`Scene::prepare`]
    /// builds no area lights.
    pub no_area_lights: bool,
    /// How [`Scene::framing_camera`] frames the scene when it has no camera.
    pub framing: Framing,
}

/// Where the camera of a scene without one looks from ([`Scene::framing_camera`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Framing {
    /// From above, right and in front (the Embree reference's `--auto-camera`): OBJ, PLY, the
    /// built-in scene.
    #[default]
    ThreeQuarter,
    /// From the front (+Z) along −Z, fitting the bounds tightly: glTF, whose assets face +Z.
    Front,
}

/// What a prepared scene needs of the tracer: work that no surface needs is skipped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SceneFeatures {
    /// Some material has a mirror part: reflection rays may be needed.
    pub reflection: bool,
    /// Some material has a dielectric part: refraction rays may be needed.
    pub refraction: bool,
    /// Some material has a texture (of any input).
    pub textures: bool,
    /// Some punctual light exists: shadow rays may be needed.
    pub lights: bool,
    /// Some triangle emits and area lights are on: area-light samples may be needed.
    pub area_lights: bool,
    /// An environment that is not black everywhere: environment samples may be needed.
    pub environment: bool,
    /// Some material is alpha-blended (glTF `BLEND`): camera and secondary rays continue through
    /// its surfaces, and shadow rays gather their transmittance.
    pub blend: bool,
    /// Some material is alpha-masked (glTF `MASK`): the accelerators filter its cut-out texels.
    pub masked: bool,
    /// Some material is single-sided: the accelerators cull its back faces for camera and
    /// mirror rays.
    pub single_sided: bool,
}

/// Counts for the one-line summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SceneCounts {
    /// Triangles drawn (each instance counts its mesh's), including those left out.
    pub triangles: usize,
    /// Triangles stored: the meshes' and each instanced mesh's once.
    pub unique_triangles: usize,
    /// Bytes of the stored vertex attributes and indices.
    pub unique_bytes: usize,
    /// Bytes the same would take with every instance copied (`--flatten-instances`).
    pub drawn_bytes: usize,
    /// Instances of meshes stored once.
    pub instances: usize,
    /// Meshes stored once and drawn by instances.
    pub prototypes: usize,
    /// Triangles with NaN/Inf vertices, left out of the accelerator.
    pub non_finite_triangles: usize,
    /// Zero-area triangles, left out of the accelerator.
    pub zero_area_triangles: usize,
    /// Spheres.
    pub spheres: usize,
    /// Meshes.
    pub meshes: usize,
    /// Materials.
    pub materials: usize,
    /// Distinct textures.
    pub textures: usize,
    /// Lights.
    pub lights: usize,
    /// Emissive triangles sampled as area lights (0 with `--no-area-lights`).
    pub emissive_triangles: usize,
    /// Cameras.
    pub cameras: usize,
}

impl Scene {
    /// An empty scene named `name`.
    pub fn new(name: impl Into<String>) -> Self {
        Scene { name: name.into(), ..Default::default() }
    }

    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        (self.materials.len() - 1) as u32
    }

    /// Every mesh: those drawn once, then the instanced meshes' parts (in object space).
    pub fn all_meshes(&self) -> impl Iterator<Item = &Mesh> + '_ {
        self.meshes.iter().chain(self.prototypes.iter().flat_map(|p| &p.meshes))
    }

    /// Copies every instance's meshes to world space into [`Self::meshes`] and drops the
    /// instances and their meshes (`--flatten-instances`, and instanced meshes that emit, whose
    /// triangles the area lights sample in world space).
    pub fn flatten_instances(&mut self) {
        self.flatten_instances_where(|_| true);
    }

    /// [`Self::flatten_instances`] for the instances of the meshes `which` picks (by index);
    /// meshes no instance draws any more are dropped.
    fn flatten_instances_where(&mut self, which: impl Fn(usize) -> bool) {
        let (flat, kept): (Vec<Instance>, Vec<Instance>) =
            std::mem::take(&mut self.instances).into_iter().partition(|i| which(i.prototype as usize));
        for i in &flat {
            self.meshes.extend(i.flattened(&self.prototypes[i.prototype as usize]));
        }
        let mut remap = vec![u32::MAX; self.prototypes.len()];
        let mut prototypes = Vec::new();
        for (k, p) in std::mem::take(&mut self.prototypes).into_iter().enumerate() {
            if kept.iter().any(|i| i.prototype as usize == k) {
                remap[k] = prototypes.len() as u32;
                prototypes.push(p);
            }
        }
        self.prototypes = prototypes;
        self.instances = kept.into_iter().map(|i| Instance { prototype: remap[i.prototype as usize], ..i }).collect();
    }

    /// World-space bounds of all geometry.
    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for m in &self.meshes {
            b = b.union(&m.world_bounds());
        }
        {
            use rayon::prelude::*;
            let placed = self
                .instances
                .par_iter()
                .filter_map(|i| Some(i.world_bounds(self.prototypes.get(i.prototype as usize)?)));
            b = b.union(&placed.reduce(|| Bounds::EMPTY, |x, y| x.union(&y)));
        }
        for s in &self.spheres {
            if s.is_valid() {
                b = b.union(&s.bounds());
            }
        }
        b
    }

    /// Counts of what the scene holds.
    pub fn counts(&self) -> SceneCounts {
        let mut c = SceneCounts {
            spheres: self.spheres.len(),
            meshes: self.meshes.len(),
            materials: self.materials.len(),
            lights: self.lights.len(),
            cameras: self.cameras.len(),
            ..Default::default()
        };
        for m in &self.meshes {
            c.triangles += m.triangle_count();
            c.unique_bytes += mesh_bytes(m);
            let s = m.defect_stats();
            c.non_finite_triangles += s.non_finite;
            c.zero_area_triangles += s.zero_area;
        }
        c.unique_triangles = c.triangles;
        c.drawn_bytes = c.unique_bytes;
        c.instances = self.instances.len();
        c.prototypes = self.prototypes.len();
        for p in &self.prototypes {
            c.unique_triangles += p.triangle_count();
            c.unique_bytes += p.bytes();
        }
        for i in &self.instances {
            let Some(p) = self.prototypes.get(i.prototype as usize) else { continue };
            c.triangles += p.triangle_count();
            c.drawn_bytes += p.bytes();
        }
        // Defects are counted in world space, as for a flattened copy.
        let (non_finite, zero_area) = {
            use rayon::prelude::*;
            self.instances
                .par_iter()
                .filter_map(|i| Some((i, self.prototypes.get(i.prototype as usize)?)))
                .map(|(i, p)| {
                    let mut n = (0, 0);
                    for m in &p.meshes {
                        for &[a, b, c] in &m.indices {
                            let w = |k: u32| Vec3A::from(i.transform.transform_point3(m.positions[k as usize]));
                            match crate::geometry::triangle_defect(&[w(a), w(b), w(c)]) {
                                Some(crate::geometry::TriangleDefect::NonFinite) => n.0 += 1,
                                Some(crate::geometry::TriangleDefect::ZeroArea) => n.1 += 1,
                                None => {}
                            }
                        }
                    }
                    n
                })
                .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1))
        };
        c.non_finite_triangles += non_finite;
        c.zero_area_triangles += zero_area;
        let mut seen: Vec<*const crate::material::Texture> = Vec::new();
        for m in &self.materials {
            for (_, slot, _) in m.texture_slots() {
                let p = std::sync::Arc::as_ptr(&slot.texture);
                if !seen.contains(&p) {
                    seen.push(p);
                }
            }
        }
        c.textures = seen.len();
        c
    }

    /// Checks references and values: mesh indices and attribute lengths, material indices,
    /// material parameters, sphere radii, light values.
    pub fn validate(&self) -> Result<()> {
        let nm = self.materials.len();
        for m in self.all_meshes() {
            m.validate().map_err(Error::Scene)?;
            if m.material as usize >= nm {
                return Err(Error::Scene(format!("mesh '{}' uses material {} of {nm}", m.name, m.material)));
            }
        }
        let np = self.prototypes.len();
        for (k, i) in self.instances.iter().enumerate() {
            if i.prototype as usize >= np {
                return Err(Error::Scene(format!("instance {k} draws mesh {} of {np}", i.prototype)));
            }
            let inverse_ok = i.transform.matrix3.determinant() != 0.0 && i.transform.inverse().is_finite();
            if !i.transform.is_finite() || !inverse_ok {
                return Err(Error::Scene(format!(
                    "instance {k} of mesh '{}': its transform is not finite and invertible",
                    self.prototypes[i.prototype as usize].name
                )));
            }
        }
        for (i, s) in self.spheres.iter().enumerate() {
            if !s.is_valid() {
                return Err(Error::Scene(format!("sphere {i}: centre {} radius {} is not valid", s.center, s.radius)));
            }
            if s.material as usize >= nm {
                return Err(Error::Scene(format!("sphere {i} uses material {} of {nm}", s.material)));
            }
        }
        for m in &self.materials {
            m.validate().map_err(Error::Scene)?;
        }
        for (i, l) in self.lights.iter().enumerate() {
            if !l.is_valid() {
                return Err(Error::Scene(format!("light {i} has non-finite values: {l}")));
            }
        }
        Ok(())
    }

    /// What the tracer will need for this scene.
    pub fn features(&self) -> SceneFeatures {
        let used = |i: usize| {
            self.all_meshes().any(|m| m.material as usize == i) || self.spheres.iter().any(|s| s.material as usize == i)
        };
        let mut f = SceneFeatures {
            lights: !self.lights.is_empty(),
            environment: self.environment.as_ref().is_some_and(|e| !e.is_black()),
            ..Default::default()
        };
        for (i, m) in self.materials.iter().enumerate().filter(|(i, _)| used(*i)) {
            f.reflection |= m.reflects();
            f.refraction |= m.transmits();
            f.textures |= m.lookups_per_hit() > 0;
            f.blend |= m.alpha_mode == AlphaMode::Blend;
            f.masked |= matches!(m.alpha_mode, AlphaMode::Mask { .. });
            // Spheres are always two-sided (the filter covers triangles only).
            f.single_sided |= !m.double_sided && self.all_meshes().any(|mesh| mesh.material as usize == i);
        }
        f
    }

    /// True when the scene is lit without punctual lights: some triangle of a mesh emits (and area
    /// lights are on), or the environment is not black. Such a scene gets no default light.
    pub fn lit_by_emitters_or_environment(&self) -> bool {
        let emitters = !self.no_area_lights
            && self.all_meshes().any(|m| {
                self.materials.get(m.material as usize).is_some_and(crate::light::area::is_emitter)
                    && m.triangle_count() > 0
            });
        emitters || self.environment.as_ref().is_some_and(|e| !e.is_black())
    }

    /// The camera used when the scene has none, for an image of `aspect` = width/height, vertical
    /// field of view 45°, up +Y (the scene's up), by [`Self::framing`]:
    /// - [`Framing::ThreeQuarter`]: it looks at the centre of the bounding box from
    ///   `centre + (0.6, 0.4, 1.0)·‖diagonal‖·1.2` (above, right and in front, +Z towards the
    ///   viewer) — the same rule as the Embree reference's `--auto-camera`, so both frame a model
    ///   identically;
    /// - [`Framing::Front`]: it looks along −Z at the centre (glTF's front view: a glTF asset
    ///   faces +Z), from the nearest distance at which all eight corners of the box are inside
    ///   the view, with a 5 % margin.
    ///
    /// `None` for an empty scene.
    pub fn framing_camera(&self, aspect: f32) -> Option<Camera> {
        let b = self.bounds();
        if b.is_empty() {
            return None;
        }
        let c = glam::Vec3::from(b.center());
        match self.framing {
            Framing::ThreeQuarter => {
                let d = b.diagonal().max(1e-6);
                Camera::look_at(c + glam::Vec3::new(0.6, 0.4, 1.0) * (d * 1.2), c, glam::Vec3::Y, 45.0)
            }
            Framing::Front => {
                let half = (glam::Vec3::from(b.max) - glam::Vec3::from(b.min)) * 0.5;
                let tan_y = (45.0f32.to_radians() * 0.5).tan();
                let tan_x = tan_y * if aspect.is_finite() && aspect > 0.0 { aspect } else { 1.0 };
                // A corner (±hx, ±hy, ±hz) seen from (0, 0, D) is inside the view when
                // hx ≤ (D − hz)·tan_x and hy ≤ (D − hz)·tan_y: the nearest corners decide.
                let distance = half.z + (half.x / tan_x).max(half.y / tan_y) * 1.05;
                let distance = distance.max(half.z + 1e-6 * half.length().max(1e-6));
                Camera::look_at(c + glam::Vec3::Z * distance, c, glam::Vec3::Y, 45.0)
            }
        }
    }

    /// The light added when the scene has none (and none is given on the command line): a white
    /// point light at `centre + (−0.5, 1.5, 0.5)·‖diagonal‖` (above and to the left of the
    /// framing camera), whose intensity gives an irradiance of 2.5 W/m² at the centre of the
    /// bounding box, so a white Lambertian surface facing it has radiance ≈ 0.64.
    pub fn default_light(&self) -> Option<Light> {
        let b = self.bounds();
        if b.is_empty() {
            return None;
        }
        let c = glam::Vec3::from(b.center());
        let offset = glam::Vec3::new(-0.5, 1.5, 0.5) * b.diagonal().max(1e-6);
        Some(Light::point(c + offset, Color::splat(2.5 * offset.length_squared())))
    }

    /// The light added when the scene has none and is seen through `camera` — one of the file's
    /// own cameras or a command-line one, which may look from any side (so the fixed offset of
    /// [`Scene::default_light`] could light the model from behind).
    ///
    /// From outside the scene's bounds: a white point light above and to the left of the eye, at
    /// `eye + (0.5·up − 0.5·right)·r` with `r` the eye's distance to the centre of the bounds (at
    /// least the diagonal), giving 2.5 W/m² at that centre like [`Scene::default_light`].
    ///
    /// From inside them (a camera in a room, such as Sponza's atrium): a headlight, the light
    /// `0.01·diagonal` above and to the left of the eye — a light pushed a diagonal away would
    /// sit outside the walls and leave every surface the camera sees in shadow; next to the eye it
    /// lights whatever the camera sees (up to the small offset's shadows). It gives 2.5 W/m² at the
    /// distance from the eye to the nearest face of the bounds.
    pub fn default_light_for(&self, camera: &Camera) -> Option<Light> {
        let b = self.bounds();
        if b.is_empty() {
            return None;
        }
        let up_left = camera.up * 0.5 - camera.right * 0.5;
        let diagonal = b.diagonal().max(1e-6);
        if b.contains(camera.eye) {
            let p = camera.eye + up_left * (0.01 * diagonal);
            // The distance to the nearest face of the bounds (a floor, a wall of the room), at
            // least 1 % of the diagonal: nearer surfaces are brighter, farther ones dimmer.
            let nearest_face = (camera.eye - b.min).min(b.max - camera.eye).min_element().max(0.01 * diagonal);
            return Some(Light::point(p.into(), Color::splat(2.5 * nearest_face * nearest_face)));
        }
        let c = b.center();
        let r = (c - camera.eye).length().max(diagonal);
        let p = camera.eye + up_left * r;
        let d2 = (p - c).length_squared();
        Some(Light::point(p.into(), Color::splat(2.5 * d2)))
    }

    /// Validates the scene, takes every mesh to world space, gathers its emissive triangles as
    /// area lights (when some triangle emits, unless [`Self::no_area_lights`]) and builds the
    /// accelerator.
    ///
    /// Instances of meshes stored once get the two-level accelerator ([`Accelerator::build_instanced`]);
    /// the instances of a mesh that emits are flattened first when area lights are on (the area
    /// lights sample world-space triangles).
    pub fn prepare(mut self, config: &AccelConfig) -> Result<PreparedScene> {
        self.validate()?;
        if !self.no_area_lights && !self.instances.is_empty() {
            let emits = |p: &Prototype| {
                p.meshes
                    .iter()
                    .any(|m| self.materials.get(m.material as usize).is_some_and(crate::light::area::is_emitter))
            };
            let emitting: Vec<bool> = self.prototypes.iter().map(emits).collect();
            if emitting.contains(&true) {
                self.flatten_instances_where(|k| emitting[k]);
            }
        }
        let mut features = self.features();
        let mut counts = self.counts();
        let mut geometry = Geometry::default();
        let mut mesh_first_triangle = Vec::with_capacity(self.meshes.len());
        let (vertices, triangles) =
            self.meshes.iter().fold((0, 0), |(v, t), m| (v + m.positions.len(), t + m.triangle_count()));
        geometry.triangles.reserve(vertices, triangles);
        for m in &mut self.meshes {
            m.bake_transform();
            mesh_first_triangle.push(geometry.triangles.len() as u32);
            geometry.triangles.extend_mesh(m);
        }
        geometry.spheres = self.spheres.clone();
        let area_lights = if self.no_area_lights { None } else { AreaLights::gather(&self.meshes, &self.materials) };
        features.area_lights = area_lights.is_some();
        counts.emissive_triangles = area_lights.as_ref().map_or(0, AreaLights::len);
        let emissive_spheres = self
            .spheres
            .iter()
            .filter(|s| self.materials.get(s.material as usize).is_some_and(crate::light::area::is_emitter))
            .count();
        if emissive_spheres > 0 && !self.no_area_lights {
            crate::diag!(
                "warning: {}: {emissive_spheres} emissive spheres are seen but not sampled as area lights \
                 (only emissive triangles are)",
                self.name
            );
        }
        if features.masked || features.single_sided {
            let n = geometry.triangles.len();
            geometry.filter = Some(Arc::new(hit_filter(&self.meshes, &self.materials, &mesh_first_triangle, n)));
        }
        let start = Instant::now();
        let instances =
            if self.instances.is_empty() { None } else { Some(self.instance_set(&features, geometry.len())?) };
        let accel = match &instances {
            None => Accelerator::build(&geometry, config),
            Some((set, _)) => Accelerator::build_instanced(&geometry, set, config),
        };
        let build_time = start.elapsed();
        let instance_base = instances.as_ref().map_or(u32::MAX, |_| geometry.len() as u32);
        Ok(PreparedScene {
            scene: self,
            geometry,
            mesh_first_triangle,
            instances,
            instance_base,
            accel,
            features,
            counts,
            build_time,
            area_lights,
        })
    }
}

impl Scene {
    /// The object-space primitives of every prototype (each with its hit filter) and the
    /// instances placing them, their triangles numbered from `first_prim` on, in instance order;
    /// with each prototype's [`PreparedScene::triangle_source`] table.
    fn instance_set(&self, features: &SceneFeatures, first_prim: usize) -> Result<(InstanceSet, Vec<Vec<u32>>)> {
        use rayon::prelude::*;
        let parts: Vec<(Geometry, Vec<u32>)> = self
            .prototypes
            .par_iter()
            .map(|p| {
                let mut g = Geometry::default();
                let mut first = Vec::with_capacity(p.meshes.len());
                for m in &p.meshes {
                    first.push(g.triangles.len() as u32);
                    g.triangles.extend_mesh(m);
                }
                if features.masked || features.single_sided {
                    let n = g.triangles.len();
                    g.filter = Some(Arc::new(hit_filter(&p.meshes, &self.materials, &first, n)));
                }
                (g, first)
            })
            .collect();
        let (prototypes, firsts): (Vec<Geometry>, Vec<Vec<u32>>) = parts.into_iter().unzip();
        let mut next = first_prim as u64;
        let mut instances = Vec::with_capacity(self.instances.len());
        for i in &self.instances {
            let n = prototypes[i.prototype as usize].triangles.len() as u64;
            instances.push((i, next));
            next += n;
        }
        if next > u32::MAX as u64 {
            return Err(Error::Scene(format!(
                "{}: {next} primitives drawn, more than the {} a primitive index holds",
                self.name,
                u32::MAX
            )));
        }
        let instances = instances
            .into_par_iter()
            .map(|(i, first)| PlacedInstance {
                prototype: i.prototype,
                world_to_object: i.transform.inverse(),
                object_to_world: i.transform,
                normal_matrix: i.transform.matrix3.inverse().transpose(),
                mirrors: i.transform.matrix3.determinant() < 0.0,
                bounds: i.world_bounds(&self.prototypes[i.prototype as usize]),
                first_prim: first as u32,
                condition: condition_number(&i.transform),
            })
            .collect();
        Ok((InstanceSet { prototypes, instances }, firsts))
    }
}

/// A scene in world space with its accelerator built: the two queries the tracer needs.
pub struct PreparedScene {
    /// The scene, with every mesh baked to world space.
    pub scene: Scene,
    /// The world-space primitives, in primitive order.
    pub geometry: Geometry,
    /// Primitive index of each mesh's first triangle.
    mesh_first_triangle: Vec<u32>,
    /// The prototypes' object-space primitives and the instances (scene-wide primitives from
    /// [`Self::instance_base`] on), with each prototype's first triangle per part; `None` without
    /// instances.
    pub instances: Option<(InstanceSet, Vec<Vec<u32>>)>,
    /// The first instanced primitive (`u32::MAX` without instances): world triangles and spheres
    /// come first.
    instance_base: u32,
    /// The accelerator.
    pub accel: Accelerator,
    /// What the tracer needs.
    pub features: SceneFeatures,
    /// What the scene holds.
    pub counts: SceneCounts,
    /// How long building the accelerator took.
    pub build_time: Duration,
    /// The emissive triangles as area lights (`None`: no triangle emits, or area lights are off).
    pub area_lights: Option<AreaLights>,
}

impl PreparedScene {
    /// Any-hit query (shadow rays): true when something lies within the ray's range.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }

    /// Any-hit queries of many rays at once (the shadow rays of one shading point; the wide BVH's
    /// packet path): `occluded[i]` = `occluded(&rays[i])`.
    #[inline]
    pub fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        self.accel.occluded_many(rays, occluded)
    }

    /// The radiance of a ray leaving the scene along `dir`: the environment's, else the
    /// background colour.
    #[inline]
    pub fn escaped(&self, dir: Vec3A) -> Color {
        match &self.scene.environment {
            Some(e) => e.eval(dir),
            None => self.scene.background,
        }
    }

    /// Closest-hit query without shading data.
    #[inline]
    pub fn closest_hit(&self, ray: &Ray) -> Option<Hit> {
        self.accel.closest_hit(ray)
    }

    /// Closest-hit queries of many rays at once (the accelerator's packet path, where it has one):
    /// `hits[i]` = `closest_hit(&rays[i])`.
    #[inline]
    pub fn closest_hits(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.accel.closest_hits(rays, hits)
    }

    /// Closest-hit query: the shading record of the nearest hit.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Intersection<'_>> {
        self.closest_hit(ray).map(|h| self.intersection(ray, &h))
    }

    /// World-space bounds of everything: the world primitives' and the instances'.
    pub fn bounds(&self) -> Bounds {
        let mut b = self.geometry.bounds();
        for i in self.instances.iter().flat_map(|(set, _)| &set.instances) {
            b = b.union(&i.bounds);
        }
        b
    }

    /// The world-space vertices of triangle primitive `prim` (a flat one, or an instance's taken
    /// through its transform); `None` for a sphere.
    pub fn triangle_vertices(&self, prim: u32) -> Option<[Vec3A; 3]> {
        if prim < self.geometry.triangles.len() as u32 {
            return Some(self.geometry.triangles.at(prim as usize));
        }
        let (set, _) = self.instances.as_ref().filter(|_| prim >= self.instance_base)?;
        let inst = &set.instances[set.instance_of(prim)];
        let [a, b, c] = set.prototypes[inst.prototype as usize].triangles.at((prim - inst.first_prim) as usize);
        let w = |p: Vec3A| inst.object_to_world.transform_point3a(p);
        Some([w(a), w(b), w(c)])
    }

    /// The sphere of primitive `prim`, if it is one.
    pub fn sphere(&self, prim: u32) -> Option<&Sphere> {
        let n = self.geometry.triangles.len() as u32;
        (prim >= n && prim < self.instance_base).then(|| self.geometry.spheres.get((prim - n) as usize)).flatten()
    }

    /// A fresh accelerator over the same primitives (the scene's own is [`Self::accel`]), for
    /// build timings.
    pub fn build_accelerator(&self, config: &AccelConfig) -> Accelerator {
        match &self.instances {
            None => Accelerator::build(&self.geometry, config),
            Some((set, _)) => Accelerator::build_instanced(&self.geometry, set, config),
        }
    }

    /// The mesh and local triangle index of triangle primitive `prim`.
    #[inline]
    pub fn triangle_source(&self, prim: u32) -> (usize, usize) {
        let m = self.mesh_first_triangle.partition_point(|&first| first <= prim) - 1;
        (m, (prim - self.mesh_first_triangle[m]) as usize)
    }

    /// Builds the shading record of `hit` on `ray`: position, normals, both uv sets, the vertex
    /// colour and, for a normal-mapped material, the normal map's frame. Attributes the mesh does
    /// not have are not interpolated, and the frame is only built where the material uses it.
    pub fn intersection(&self, ray: &Ray, hit: &Hit) -> Intersection<'_> {
        let n_tri = self.geometry.triangles.len() as u32;
        if hit.prim < n_tri {
            let (mi, ti) = self.triangle_source(hit.prim);
            let mesh = &self.scene.meshes[mi];
            let tri = self.geometry.triangles.at(hit.prim as usize);
            return self.triangle_intersection(ray, hit, mesh, ti, tri, Flat);
        }
        if hit.prim >= self.instance_base {
            return self.instance_intersection(ray, hit);
        }
        self.sphere_intersection(ray, hit, &self.geometry.spheres[(hit.prim - n_tri) as usize])
    }

    /// [`Self::intersection`] of a hit on sphere `s`.
    fn sphere_intersection(&self, ray: &Ray, hit: &Hit, s: &Sphere) -> Intersection<'_> {
        let view = -ray.dir;
        let p = ray.at(hit.t);
        // Re-project onto the surface (pbrt-v4 `Sphere::Intersect`): removes the error of o + t·d.
        let outward = (p - s.center).normalize();
        let position = s.center + outward * s.radius;
        let front_face = outward.dot(ray.dir) < 0.0;
        let n = if front_face { outward } else { -outward };
        let uv = Vec2::new(
            0.5 + outward.z.atan2(outward.x) * (0.5 * std::f32::consts::FRAC_1_PI),
            0.5 + outward.y.clamp(-1.0, 1.0).asin() * std::f32::consts::FRAC_1_PI,
        );
        let tangent = Some(Vec3A::new(-outward.z, 0.0, outward.x)).filter(|t| t.length_squared() > 1e-12);
        let material = &self.scene.materials[s.material as usize];
        // uv = (θ/2π, φ/π) + ½ over dA = r²·cos φ dθ dφ: du·dv/dA = 1 / (2π²·r²·cos φ).
        let mut uv_per_world_area = [0.0; 2];
        if self.features.textures {
            let cos_lat = (1.0 - outward.y * outward.y).max(0.0).sqrt();
            let r = 1.0 / (2.0 * std::f32::consts::PI * std::f32::consts::PI * s.radius * s.radius * cos_lat);
            uv_per_world_area = [r; 2];
        }
        // The longitude tangent with w = 1: the bitangent n × t points towards the north pole.
        let normal_frame = match (material.uses_normal_frame(), tangent) {
            (true, Some(t)) => frame(Vec3::from(outward), Vec4::from((Vec3::from(t), 1.0))),
            _ => None,
        };
        Intersection {
            position,
            geometric_normal: n,
            shading_normal: n,
            view,
            uv: [uv; 2],
            color: Vec4::ONE,
            normal_frame,
            tangent,
            t: hit.t,
            cone_width: 0.0,
            uv_per_world_area,
            prim: hit.prim,
            material,
            front_face,
            offset_widening: 1.0,
        }
    }

    /// [`Self::intersection`] of a hit on an instance: its mesh's triangle taken to world space
    /// through the instance's transform exactly as a flattened copy's vertices, normals
    /// (inverse transpose) and tangents are ([`Mesh::bake_transform`]), so the record equals the
    /// flattened hit's up to the rounding of `t`, `u`, `v`.
    #[cold]
    fn instance_intersection(&self, ray: &Ray, hit: &Hit) -> Intersection<'_> {
        let (set, firsts) = self.instances.as_ref().expect("instanced primitives exist only with instances");
        let inst = &set.instances[set.instance_of(hit.prim)];
        let local = hit.prim - inst.first_prim;
        let first = &firsts[inst.prototype as usize];
        let part = first.partition_point(|&f| f <= local) - 1;
        let mesh = &self.scene.prototypes[inst.prototype as usize].meshes[part];
        let ti = (local - first[part]) as usize;
        let p = |k: u32| Vec3A::from(inst.object_to_world.transform_point3(mesh.positions[k as usize]));
        let [a, b, c] = mesh.indices[ti];
        self.triangle_intersection(ray, hit, mesh, ti, [p(a), p(b), p(c)], inst)
    }

    /// The shading record of `hit` on triangle `ti` of `mesh`, whose world-space vertices are
    /// `[p0, p1, p2]`; `placement` takes the mesh's normals and tangents to world space. Generic
    /// so that the flat record ([`Flat`]) compiles without any of an instance's work.
    #[inline(always)]
    fn triangle_intersection<P: Placement>(
        &self,
        ray: &Ray,
        hit: &Hit,
        mesh: &Mesh,
        ti: usize,
        [p0, p1, p2]: [Vec3A; 3],
        placement: P,
    ) -> Intersection<'_> {
        let view = -ray.dir;
        let material = &self.scene.materials[mesh.material as usize];
        let idx = mesh.indices[ti];
        let normal = |k: u32| placement.normal(mesh.normals[k as usize]);
        let tangent4 = |k: u32| placement.tangent(mesh.tangents[k as usize]);
        let (u, v) = (hit.u, hit.v);
        let w = 1.0 - u - v;
        let position = p0 * w + p1 * u + p2 * v;
        let cross = (p1 - p0).cross(p2 - p0);
        // A mirroring instance reverses the winding of its transformed vertices; a flattened
        // copy swaps two vertices instead, so its winding normal is this one negated.
        let cross = if placement.mirrors() { -cross } else { cross };
        let ng_out = cross.normalize();
        let front_face = ng_out.dot(ray.dir) < 0.0;
        let ng = if front_face { ng_out } else { -ng_out };
        let mut ns = ng;
        // The interpolated normal as the mesh defines it (the geometric one without normals).
        let mut n_mesh = ng_out;
        if !mesh.normals.is_empty() {
            let [a, b, c] = idx.map(normal);
            let n = (a * w + b * u + c * v).normalize_or_zero();
            if n != Vec3A::ZERO && n.is_finite() {
                ns = if n.dot(ng) < 0.0 { -n } else { n };
                n_mesh = n;
            }
        }
        let mut uv = [Vec2::ZERO; 2];
        let mut tangent = None;
        // Twice the uv area over twice the world area, per set, for the texture footprint; the
        // world area only in scenes with textures.
        let mut uv_per_world_area = [0.0; 2];
        let inv_world_area = if self.features.textures { 1.0 / cross.length() } else { 0.0 };
        if !mesh.uvs.is_empty() {
            let [ta, tb, tc] = idx.map(|k| mesh.uvs[k as usize]);
            uv[0] = ta * w + tb * u + tc * v;
            // dp/du from the uv parametrisation (pbrt-v4 `Triangle::InteractionFromIntersection`).
            let (duv02, duv12) = (ta - tc, tb - tc);
            let det = duv02.x * duv12.y - duv02.y * duv12.x;
            uv_per_world_area[0] = det.abs() * inv_world_area;
            if det.abs() > 1e-12 {
                let (dp02, dp12) = (p0 - p2, p1 - p2);
                let dpdu = (dp02 * duv12.y - dp12 * duv02.y) / det;
                tangent = Some(dpdu).filter(|t| t.is_finite() && t.length_squared() > 0.0);
            }
        }
        if !mesh.uvs1.is_empty() {
            let [ta, tb, tc] = idx.map(|k| mesh.uvs1[k as usize]);
            uv[1] = ta * w + tb * u + tc * v;
            if self.features.textures {
                let (d0, d1) = (ta - tc, tb - tc);
                uv_per_world_area[1] = (d0.x * d1.y - d0.y * d1.x).abs() * inv_world_area;
            }
        }
        let mut color = Vec4::ONE;
        if !mesh.colors.is_empty() {
            let [a, b, c] = idx.map(|k| mesh.colors[k as usize]);
            color = a * w + b * u + c * v;
        }
        let mut normal_frame = None;
        if !mesh.tangents.is_empty() {
            let [a, b, c] = idx.map(tangent4);
            let t4 = a * w + b * u + c * v;
            let t = Vec3A::from(t4.truncate());
            tangent = Some(t).filter(|t| t.is_finite() && t.length_squared() > 0.0);
            if material.uses_normal_frame() {
                // The handedness of the triangle's first vertex (glTF requires one per triangle).
                normal_frame = frame(Vec3::from(n_mesh), t4.truncate().extend(a.w));
            }
        }
        Intersection {
            position,
            geometric_normal: ng,
            shading_normal: ns,
            view,
            uv,
            color,
            normal_frame,
            tangent,
            t: hit.t,
            cone_width: 0.0,
            uv_per_world_area,
            prim: hit.prim,
            material,
            front_face,
            offset_widening: placement.offset_widening(),
        }
    }
}

/// Where a triangle's mesh sits in the world, for its shading record: [`Flat`] for the world's
/// own meshes (the identity, at no cost), a [`PlacedInstance`] for an instance's.
trait Placement: Copy {
    /// A vertex normal in world space (as [`Mesh::bake_transform`] takes it: the inverse
    /// transpose, normalised).
    fn normal(self, n: Vec3) -> Vec3A;
    /// A vertex tangent with its handedness in world space (handedness flipped by a mirror).
    fn tangent(self, t: Vec4) -> Vec4;
    /// The transform reverses the winding.
    fn mirrors(self) -> bool;
    /// [`Intersection::offset_widening`] for surfaces placed so.
    fn offset_widening(self) -> f32;
}

/// The placement of the world's own meshes: already in world space.
#[derive(Clone, Copy)]
struct Flat;

impl Placement for Flat {
    #[inline(always)]
    fn normal(self, n: Vec3) -> Vec3A {
        Vec3A::from(n)
    }
    #[inline(always)]
    fn tangent(self, t: Vec4) -> Vec4 {
        t
    }
    #[inline(always)]
    fn mirrors(self) -> bool {
        false
    }
    #[inline(always)]
    fn offset_widening(self) -> f32 {
        1.0
    }
}

impl Placement for &PlacedInstance {
    #[inline]
    fn normal(self, n: Vec3) -> Vec3A {
        Vec3A::from(Vec3::from(self.normal_matrix * Vec3A::from(n)).normalize_or_zero())
    }
    #[inline]
    fn tangent(self, t: Vec4) -> Vec4 {
        let v = Vec3::from(self.object_to_world.matrix3 * Vec3A::from(t.truncate())).normalize_or_zero();
        v.extend(if self.mirrors { -t.w } else { t.w })
    }
    #[inline]
    fn mirrors(self) -> bool {
        self.mirrors
    }
    #[inline]
    fn offset_widening(self) -> f32 {
        self.condition.min(65536.0)
    }
}

/// The normal map's frame for the unit normal `n` and the tangent `t` with handedness `t.w`
/// ([`tangent_frame`]).
#[inline]
fn frame(n: Vec3, t: Vec4) -> Option<ShadingFrame> {
    tangent_frame(n, t).map(|(t, b)| ShadingFrame { t: t.into(), b: b.into(), n: n.into() })
}

/// The accelerators' hit filter for the world-space `meshes` (their triangles from
/// `first_triangle[i]` on, `triangles` in all): every triangle of a single-sided material is
/// flagged, and every triangle of an alpha-masked one gets its alpha test — the material's alpha
/// factor, the alpha texture (the alpha map's channel, else the base colour texture's A) read
/// through the slot's uv set and transform, and the vertex colours' alpha; the same inputs as
/// [`Material::alpha_at`]. The slot's affine transform is applied to the vertices' uvs, which
/// barycentric interpolation commutes with.
fn hit_filter(meshes: &[Mesh], materials: &[Material], first_triangle: &[u32], triangles: usize) -> HitFilter {
    let mut filter = HitFilter::new(triangles);
    let mut sources: Vec<Option<u32>> = vec![None; materials.len()];
    for (mesh, &first) in meshes.iter().zip(first_triangle) {
        let mi = mesh.material as usize;
        let m = &materials[mi];
        if !m.double_sided {
            (0..mesh.indices.len() as u32).for_each(|t| filter.single_sided(first + t));
        }
        let AlphaMode::Mask { cutoff } = m.alpha_mode else { continue };
        let (slot, channel) = match (&m.maps.alpha, &m.base_color_texture) {
            (Some(a), _) => (Some(&a.slot), a.channel as usize),
            (None, Some(t)) => (Some(t), 3),
            (None, None) => (None, 3),
        };
        let source = *sources[mi].get_or_insert_with(|| {
            let texture = slot.map(|s| s.texture.clone());
            filter.add_source(AlphaSource { factor: m.alpha, cutoff, texture, channel })
        });
        let uvs = if slot.is_some_and(|s| s.tex_coord == 1) { &mesh.uvs1 } else { &mesh.uvs };
        let transform = slot.and_then(|s| s.transform);
        for (t, idx) in mesh.indices.iter().enumerate() {
            let uv = idx.map(|k| {
                let uv = uvs.get(k as usize).copied().unwrap_or(Vec2::ZERO);
                transform.map_or(uv, |tr| tr.apply(uv))
            });
            let alpha = idx.map(|k| mesh.colors.get(k as usize).map_or(1.0, |c| c.w));
            filter.mask(first + t as u32, source, uv, alpha);
        }
    }
    filter
}

#[cfg(test)]
mod tests {
    use super::*;

    /// glTF's front framing: a box of half-size 1 centred at (1, 2, 3), aspect 4:3, fov 45°. The
    /// camera looks along −Z at the centre; the nearest face (z = 4) is at distance D − 1 and its
    /// corners (±1, ±1) must fit: D − 1 = 1.05·max(1/(t·4/3), 1/t) with t = tan 22.5°, so
    /// D = 1 + 1.05/0.41421356 = 3.5349. Every corner of the box projects inside the image.
    #[test]
    fn the_front_framing_fits_the_box_tightly() {
        let mut s = Scene::new("box");
        let mut m = Mesh::new("m", 0);
        m.push_triangle(glam::Vec3::new(0.0, 1.0, 2.0), glam::Vec3::new(2.0, 3.0, 2.0), glam::Vec3::new(0.0, 3.0, 4.0));
        s.meshes.push(m);
        s.add_material(Material::default());
        s.framing = Framing::Front;
        let cam = s.framing_camera(4.0 / 3.0).unwrap();
        let d = 1.0 + 1.05 / 0.414_213_56;
        assert!((glam::Vec3::from(cam.eye) - glam::Vec3::new(1.0, 2.0, 3.0 + d)).length() < 1e-4, "{}", cam.eye);
        assert!((cam.forward - Vec3A::NEG_Z).length() < 1e-6 && (cam.up - Vec3A::Y).length() < 1e-6);
        let t = 0.414_213_56f32;
        let mut widest = 0.0f32;
        for k in 0..8 {
            let c = Vec3A::new([0.0, 2.0][k & 1], [1.0, 3.0][(k >> 1) & 1], [2.0, 4.0][k >> 2]);
            let p = c - cam.eye;
            let z = p.dot(cam.forward);
            let (x, y) = (p.dot(cam.right) / (z * t * 4.0 / 3.0), p.dot(cam.up) / (z * t));
            assert!(x.abs() <= 1.0 && y.abs() <= 1.0, "corner {c} at ({x}, {y})");
            widest = widest.max(y.abs());
        }
        // Tight: the nearest corners fill 1/1.05 of the height.
        assert!((widest - 1.0 / 1.05).abs() < 1e-4, "{widest}");
        // OBJ-style scenes keep the Embree reference's three-quarter view.
        s.framing = Framing::ThreeQuarter;
        assert!(s.framing_camera(4.0 / 3.0).unwrap().forward.z < -0.5);
    }
}
