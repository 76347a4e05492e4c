//! Every command's arguments (clap derive), in one place: the subcommand files take them.

use clap::{Args, Parser, Subcommand};
use glam::Vec3;
use prtracer::accel::{BvhLayout, BvhOptions, BvhQuality, LeafCluster};
use prtracer::display::ToneMap;
use prtracer::{AccelKind, Aov, Brdf, Color, IntersectorKind, TextureFilter};

use super::parse;
use std::path::PathBuf;

/// A BVH-accelerated Whitted ray tracer for OBJ/MTL and glTF 2.0 models.
#[derive(Parser, Debug)]
#[command(name = "prtracer", version, about, long_about = None)]
pub struct Cli {
    /// What to do (default: render the built-in scene to output.png).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render a scene file (or the built-in scene) to PNG, EXR or PFM.
    Render(RenderArgs),
    /// Print what a scene file holds.
    Info(InfoArgs),
    /// Render the BRDF gallery: one row of spheres per model, a parameter swept along each row.
    Gallery(GalleryArgs),
    /// Render time against error: uniform N×N and adaptive sampling against a reference.
    Converge(ConvergeArgs),
    /// Numerical stability stress suite: leaks, false hits, self-intersection, acne, NaN.
    Stress(StressArgs),
    /// Time the accelerator build and primary, shadow and incoherent ray queries.
    Bench(BenchArgs),
    /// Join the tiles of one render (`render --tile` / `--crop`, .exr or .pfm) into the full image.
    Assemble(AssembleArgs),
    /// Print the tiling `render --tile I/N` uses: one line `I X0,Y0,X1,Y1` per tile.
    Tiles(TilesArgs),
}

/// `assemble` options.
#[derive(Args, Debug, Clone)]
pub struct AssembleArgs {
    /// The full image: .exr, .pfm (bytes as the single render's) or .png (through the render's
    /// --exposure and --tonemap, recorded in the tiles).
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// The tiles (.exr, or .pfm with their .pfm.json sidecars), in any order.
    #[arg(required = true, value_name = "TILE")]
    pub tiles: Vec<PathBuf>,
    /// Write the tiles' summed ray counts as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// No summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `tiles` options.
#[derive(Args, Debug, Clone)]
pub struct TilesArgs {
    /// Image size.
    #[arg(long, value_parser = parse::size, default_value = "512x512", value_name = "WxH")]
    pub size: (u32, u32),
    /// Number of tiles.
    #[arg(value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub n: u32,
}

/// Options shared by every command that loads a scene.
#[derive(Args, Debug, Clone, Default)]
pub struct SceneArgs {
    /// The scene file (.obj, .gltf, .glb); omitted: the built-in scene.
    pub scene: Option<PathBuf>,
    /// glTF: which scene of the file to load (default: its default scene).
    #[arg(long, value_name = "N")]
    pub scene_index: Option<usize>,
    /// Let the file reference files outside its own folder (absolute paths, `..`, symlinks).
    #[arg(long)]
    pub allow_external_files: bool,
    /// Refuse textures larger than this many pixels (default 67108864 = 8192²).
    #[arg(long, value_name = "N")]
    pub max_texture_pixels: Option<u64>,
    /// Refuse scenes that store more triangles than this (default 50000000; a mesh drawn by
    /// instances counts once).
    #[arg(long, value_name = "N")]
    pub max_triangles: Option<u64>,
    /// Refuse scenes with more mesh instances than this (default 16777216 = 2^24; glTF nodes
    /// drawing a mesh and EXT_mesh_gpu_instancing entries).
    #[arg(long, value_name = "N")]
    pub max_instances: Option<u64>,
    /// glTF: copy a mesh for every node (and EXT_mesh_gpu_instancing instance) that draws it,
    /// instead of storing it once and tracing it through a two-level BVH
    #[arg(long)]
    pub flatten_instances: bool,
}

/// Camera and light overrides.
#[derive(Args, Debug, Clone, Default)]
pub struct ViewArgs {
    /// Camera position (default: the scene's camera, else framed from the bounding box).
    #[arg(long, value_parser = parse::vec3, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// Point the camera looks at.
    #[arg(long, value_parser = parse::vec3, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// Camera up vector.
    #[arg(long, value_parser = parse::vec3, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long, value_parser = parse::fov, value_name = "DEG")]
    pub fov: Option<f32>,
    /// glTF: which of the file's cameras to use (default: the first).
    #[arg(long, value_name = "N")]
    pub camera_index: Option<usize>,
    /// Add a point light of intensity R,G,B in W/sr (default 100,100,100); repeatable.
    #[arg(long = "light", value_parser = parse::light, value_name = "X,Y,Z[:R,G,B]", allow_hyphen_values = true)]
    pub lights: Vec<(Vec3, Color)>,
}

/// Area lights and the environment (README, "Area lights and the environment").
#[derive(Args, Debug, Clone)]
pub struct LightArgs {
    /// N for N×N stratified samples per shading point over the emissive triangles (area lights).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16), value_name = "N")]
    pub light_samples: u32,
    /// Emissive triangles are seen but light nothing.
    #[arg(long)]
    pub no_area_lights: bool,
    /// How area-light samples choose among the emissive triangles: `auto` (by each one's
    /// importance at the point up to 64 triangles, through the light BVH beyond), `bvh` (the
    /// light BVH always) or `power` (by power alone).
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<prtracer::light::LightSelection>(), value_name = "MODE")]
    pub light_selection: prtracer::light::LightSelection,
    /// The environment: constant radiance R,G,B (W·m⁻²·sr⁻¹), or an equirectangular .hdr/.exr
    /// image (+Y up, Mitsuba 3's mapping) times SCALE; seen by rays that leave the scene, and a light.
    #[arg(long, value_parser = |s: &str| prtracer::light::EnvSpec::parse(s), value_name = "R,G,B|FILE[:SCALE]")]
    pub env: Option<prtracer::light::EnvSpec>,
    /// N for N×N stratified environment samples per shading point.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=16), value_name = "N")]
    pub env_samples: u32,
}

/// `render` options.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub lights: LightArgs,
    /// Output image: .png (sRGB), .exr or .pfm (linear).
    #[arg(short, long, default_value = "output.png", value_name = "FILE")]
    pub output: PathBuf,
    /// Image size.
    #[arg(long, value_parser = parse::size, default_value = "512x512", value_name = "WxH")]
    pub size: (u32, u32),
    /// N for N×N stratified samples per pixel (default 2; with `--adaptive`, the first pass, default 1).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64), value_name = "N")]
    pub samples: Option<u32>,
    /// Adaptive supersampling: N×N (`--samples`, default 1) everywhere; then every pixel whose
    /// sample differs from a neighbour's by more than `--adaptive-threshold` gets 2×2, and the
    /// strata of a pixel that differ from the strata (or the neighbouring pixels) next to them
    /// are split, level by level, up to `--adaptive-max`² (defaults: 1, 8, 0.03).
    #[arg(long)]
    pub adaptive: bool,
    /// Adaptive: display-space contrast (0..1, sRGB) above which a pixel is refined.
    #[arg(long, default_value_t = 0.03, value_parser = parse::threshold, value_name = "T")]
    pub adaptive_threshold: f32,
    /// Adaptive: M for at most M×M samples in refined pixels (a multiple of `--samples`).
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=64), value_name = "M")]
    pub adaptive_max: u32,
    /// Adaptive: also write where the samples went (grey level = the finest N×N grid a pixel reached / maximum; selectively refined pixels hold fewer than N² samples) as PNG.
    #[arg(long, value_name = "FILE.png", requires = "adaptive")]
    pub adaptive_map: Option<PathBuf>,
    /// Put each sample at its stratum's centre instead of jittering it.
    #[arg(long)]
    pub no_jitter: bool,
    /// Maximum recursion depth of reflection and refraction.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=64), value_name = "D")]
    pub max_depth: u32,
    /// Seed of the per-pixel sample streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Texture filtering: trilinear between mip levels at each ray's footprint (ray cones through
    /// the pixel, mirrors and refraction), or bilinear on the full-resolution level.
    #[arg(long, default_value = "trilinear", value_parser = |s: &str| s.parse::<TextureFilter>(), value_name = "FILTER")]
    pub texture_filter: TextureFilter,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024), value_name = "N")]
    pub threads: Option<u32>,
    /// What to write: the shaded colour, or the primary hit's depth, primitive index or normal.
    #[arg(long, default_value = "color", value_parser = |s: &str| s.parse::<Aov>())]
    pub aov: Aov,
    /// Accelerator.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<AccelKind>())]
    pub accel: AccelKind,
    /// Ray–triangle intersector.
    #[arg(long, default_value = "watertight", value_parser = |s: &str| s.parse::<IntersectorKind>())]
    pub intersector: IntersectorKind,
    /// Replace every material's BRDF, keeping its base colour and texture: NAME[:KEY=VALUE,...],
    /// NAME one of lambert, blinn-phong, schlick, oren-nayar, cook-torrance, ward,
    /// ashikhmin-shirley, lafortune (keys and defaults: README, "BRDFs").
    #[arg(long, value_parser = |s: &str| s.parse::<Brdf>().map(Box::new), value_name = "NAME[:KEY=VALUE,...]")]
    pub brdf: Option<Box<Brdf>>,
    #[command(flatten)]
    pub bvh: BvhArgs,
    #[command(flatten)]
    pub display: DisplayArgs,
    /// Write the render summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Render only the pixels [X0, X1) × [Y0, Y1) of the `--size` image, bitwise as the full
    /// render gives them, to .exr (data window) or .pfm (with a .pfm.json sidecar).
    #[arg(long, value_parser = |s: &str| s.parse::<prtracer::Rect>(), value_name = "X0,Y0,X1,Y1", conflicts_with = "tile")]
    pub crop: Option<prtracer::Rect>,
    /// Render tile I (from 0) of the image's fixed tiling into N tiles (README, "Crops and tiles").
    #[arg(long, value_parser = parse::tile, value_name = "I/N")]
    pub tile: Option<(u32, u32)>,
    /// Render the whole image in memory before writing it, instead of band by band.
    #[arg(long, hide = true)]
    pub whole_image: bool,
    /// Rows per band of the band-by-band render (default: about 4 M pixels' worth).
    #[arg(long, hide = true, value_parser = clap::value_parser!(u32).range(1..), value_name = "N")]
    pub band_rows: Option<u32>,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

impl RenderArgs {
    /// N of `--samples`: as given, else 1 for adaptive sampling's first pass and 2 otherwise.
    pub fn samples(&self) -> u32 {
        self.samples.unwrap_or(if self.adaptive { 1 } else { 2 })
    }
}

impl Default for RenderArgs {
    fn default() -> Self {
        let cli = Cli::parse_from(["prtracer", "render"]);
        match cli.command {
            Some(Command::Render(r)) => r,
            _ => unreachable!("'render' parses as the render command"),
        }
    }
}

/// How the rendered image is written (README, "Exposure and tone mapping"); the colour render
/// only, not the AOVs.
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct DisplayArgs {
    /// Scale the radiance by 2^EV before writing, in every format; with `--auto-exposure`, an
    /// offset added to the EV it picks.
    #[arg(long, default_value_t = 0.0, value_parser = parse::exposure, value_name = "EV", allow_hyphen_values = true)]
    pub exposure: f64,
    /// Pick the EV that maps the image's log-average luminance to middle grey 0.18 (Reinhard et
    /// al. 2002); printed in the summary.
    #[arg(long)]
    pub auto_exposure: bool,
    /// Tone curve of PNG output: clamp, khronos-neutral, aces or agx. EXR and PFM stay linear.
    #[arg(long, default_value = "clamp", value_parser = |s: &str| s.parse::<ToneMap>(), value_name = "CURVE")]
    pub tonemap: ToneMap,
}

/// BVH layout and build preset (used when the accelerator is, or `auto` picks, a BVH).
#[derive(Args, Debug, Clone, Copy, Default)]
pub struct BvhArgs {
    /// BVH node layout: bvh2 or cwbvh (default: bvh2, the faster on camera rays; see BENCHMARKS.md).
    #[arg(long = "bvh-layout", value_parser = |s: &str| s.parse::<BvhLayout>(), value_name = "LAYOUT")]
    pub layout: Option<BvhLayout>,
    /// BVH build: obvhs's PLOC presets fastest, fast, medium or slow; sah (top-down binned SAH)
    /// or sah-split (the same over spatially pre-split large triangles); or auto, chosen per
    /// scene (default: fast for bvh-wide and auto, medium for bvh and bvh-obvhs; BENCHMARKS.md).
    #[arg(long = "bvh-quality", value_parser = |s: &str| s.parse::<BvhQuality>(), value_name = "PRESET")]
    pub quality: Option<BvhQuality>,
    /// bvh-wide: build over Morton-order clusters of at most N primitives (2–64; 1 = none), each
    /// split by the SAH below — a faster build, a slower tree on small scenes (BENCHMARKS.md);
    /// default: 16 for scenes of at least 10⁶ primitives, else none.
    #[arg(long = "bvh-leaf-cluster", value_parser = clap::value_parser!(u32).range(1..=64), value_name = "N")]
    pub leaf_cluster: Option<u32>,
}

impl BvhArgs {
    /// The options for accelerator `kind`, defaults filled in: the preset defaults to
    /// [`AccelKind::default_quality`] (the wide BVH's own for `bvh-wide` and `auto`).
    /// `--bvh-leaf-cluster` is refused for the accelerators it does not apply to.
    pub fn options_for(&self, kind: AccelKind) -> anyhow::Result<BvhOptions> {
        let d = BvhOptions::default();
        if self.leaf_cluster.is_some() && !matches!(kind, AccelKind::BvhWide | AccelKind::Auto) {
            anyhow::bail!("--bvh-leaf-cluster applies to --accel bvh-wide (or auto) only, not {}", kind.name());
        }
        Ok(BvhOptions {
            layout: self.layout.unwrap_or(d.layout),
            quality: self.quality.unwrap_or(kind.default_quality()),
            leaf_cluster: match self.leaf_cluster {
                None => LeafCluster::Auto,
                Some(n) => LeafCluster::from_size(n).map_err(anyhow::Error::msg)?,
            },
        })
    }
}

/// `info` options.
#[derive(Args, Debug, Clone)]
pub struct InfoArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// `gallery` options.
#[derive(Args, Debug, Clone)]
pub struct GalleryArgs {
    /// Output image (.png).
    #[arg(short, long, default_value = "gallery.png", value_name = "FILE")]
    pub output: PathBuf,
    /// Width of one cell in pixels.
    #[arg(long, default_value_t = 112, value_parser = clap::value_parser!(u32).range(48..=1024), value_name = "PX")]
    pub cell: u32,
    /// N for N×N stratified samples per pixel.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=16), value_name = "N")]
    pub samples: u32,
    /// No summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `bench` options.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Camera overrides; the first `--light` is the shadow rays' point light (default: the
    /// scene's default light position).
    #[command(flatten)]
    pub view: ViewArgs,
    /// Primary-ray image size.
    #[arg(long, value_parser = parse::size, default_value = "1024x768", value_name = "WxH")]
    pub size: (u32, u32),
    /// Accelerator.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<AccelKind>())]
    pub accel: AccelKind,
    /// Ray–triangle intersector.
    #[arg(long, default_value = "watertight", value_parser = |s: &str| s.parse::<IntersectorKind>())]
    pub intersector: IntersectorKind,
    #[command(flatten)]
    pub bvh: BvhArgs,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024), value_name = "N")]
    pub threads: Option<u32>,
    /// Number of incoherent rays.
    #[arg(long, default_value_t = 1_000_000, value_name = "N")]
    pub incoherent: usize,
    /// Seed of the incoherent rays (splitmix64).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Each ray set repeats whole passes until at least this many seconds.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub min_time: f64,
    /// Builds to take the median build time of [default: Embree's embree_ref rule: at least 3,
    /// more until they total 1 s, at most 10].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000), value_name = "N")]
    pub build_repeats: Option<u32>,
    /// Use at most N rays of each set, evenly spread (for the O(n) list on large scenes).
    #[arg(long, value_name = "N")]
    pub ray_limit: Option<usize>,
    /// Ray sets to time: primary, shadow, incoherent, shadow-tiles (the shadow rays in tile order,
    /// 64 per `occluded_many` call).
    #[arg(long, value_delimiter = ',', default_value = "primary,shadow,incoherent", value_name = "LIST")]
    pub rays: Vec<String>,
    /// One JSON object per ray set and line instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Build and trace with every obvhs preset (fastest, fast, medium, slow) in turn, `--rounds`
    /// times, and report each preset's median build time and trace time per pass.
    #[arg(long)]
    pub sweep_quality: bool,
    /// Rounds of `--sweep-quality` (the presets alternate within a round, so machine noise
    /// spreads over all of them alike).
    #[arg(long, default_value_t = 3, value_name = "N", requires = "sweep_quality")]
    pub rounds: usize,
    /// With `--sweep-quality`: also draw build time against trace time per pass (log-log PNG).
    #[arg(long, value_name = "FILE.png", requires = "sweep_quality")]
    pub plot: Option<std::path::PathBuf>,
    /// A scene with instances is timed instanced and then flattened (`--flatten-instances`);
    /// this times it instanced only (for scenes whose flattened copy does not fit in memory).
    #[arg(long)]
    pub instanced_only: bool,
}

/// `converge` options.
#[derive(Args, Debug, Clone)]
pub struct ConvergeArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub lights: LightArgs,
    /// Image size (kept small: every setting is rendered `--repeats` times).
    #[arg(long, value_parser = parse::size, default_value = "128x96", value_name = "WxH")]
    pub size: (u32, u32),
    /// Read the reference image (linear .pfm or .exr of the same size) instead of rendering it.
    #[arg(long, value_name = "FILE")]
    pub reference: Option<PathBuf>,
    /// N for the N×N uniform reference render.
    #[arg(long, default_value_t = 32, value_parser = clap::value_parser!(u32).range(1..=256), value_name = "N")]
    pub reference_samples: u32,
    /// Uniform N×N settings to sweep.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,6,8,12", value_name = "N,..")]
    pub uniform: Vec<u32>,
    /// Adaptive contrast thresholds to sweep.
    #[arg(long, value_delimiter = ',', default_value = "0.1,0.03", value_parser = parse::threshold, value_name = "T,..")]
    pub thresholds: Vec<f32>,
    /// Adaptive: N for the N×N coarse pass.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64), value_name = "N")]
    pub adaptive_base: u32,
    /// Adaptive: M for at most M×M samples in refined pixels (multiples of the base); each M is
    /// swept with each threshold.
    #[arg(long, value_delimiter = ',', default_value = "4,8,12,16", value_name = "M,..")]
    pub adaptive_max: Vec<u32>,
    /// Adaptive settings to sweep, each `B-M:T` (base B×B, at most M×M, threshold T), e.g.
    /// `1-4:0.03,1-8:0.03`: instead of every `--adaptive-max` with every `--thresholds`.
    #[arg(long, value_delimiter = ',', value_parser = parse::adaptive_setting, value_name = "B-M:T,..", conflicts_with_all = ["adaptive_max", "thresholds", "adaptive_base"])]
    pub adaptive_set: Vec<(u32, u32, f32)>,
    /// Renders per setting (median and min..max are reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100), value_name = "K")]
    pub repeats: u32,
    /// Leave out the FLIP metric.
    #[arg(long)]
    pub no_flip: bool,
    /// Maximum recursion depth of reflection and refraction.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=64), value_name = "D")]
    pub max_depth: u32,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024), value_name = "N")]
    pub threads: Option<u32>,
    /// Accelerator.
    #[arg(long, default_value = "auto", value_parser = |s: &str| s.parse::<AccelKind>())]
    pub accel: AccelKind,
    /// Ray–triangle intersector.
    #[arg(long, default_value = "watertight", value_parser = |s: &str| s.parse::<IntersectorKind>())]
    pub intersector: IntersectorKind,
    /// Where converge.csv, converge_runs.csv, converge.png and reference.pfm go.
    #[arg(long, default_value = ".", value_name = "DIR")]
    pub out_dir: PathBuf,
    /// Plot title (default: the scene's name).
    #[arg(long)]
    pub title: Option<String>,
    /// Render nothing: redraw converge.csv and converge.png from a converge_runs.csv.
    #[arg(long, value_name = "FILE")]
    pub from_runs: Option<PathBuf>,
    /// Another renderer's timed images of the same view, put beside the sweep (plot, converge.csv,
    /// time to equal error): a CSV of `renderer,label,repeat,seed,samples_per_pixel,seconds,image`
    /// rows, images relative to it (`tools/mitsuba/render.py --curve` writes one), each compared
    /// with the same reference.
    #[arg(long, value_name = "FILE.csv")]
    pub compare: Option<PathBuf>,
    /// Sweep uniform N×N sampling only, no adaptive settings.
    #[arg(long)]
    pub no_adaptive: bool,
}

/// `stress` options.
#[derive(Args, Debug, Clone)]
pub struct StressArgs {
    /// Rays per watertightness cell (mesh × intersector × accelerator).
    #[arg(long, default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..), value_name = "N")]
    pub rays: u64,
    /// A real model (OBJ) for the watertightness test; skipped with a note when absent.
    #[arg(long, default_value = "../shared/models/stanford-bunny/stanford-bunny.obj", value_name = "FILE")]
    pub model: PathBuf,
    /// The small configuration the test suite uses.
    #[arg(long)]
    pub quick: bool,
    /// Intersectors to cover (default: all).
    #[arg(long, value_delimiter = ',', value_parser = |s: &str| s.parse::<prtracer::IntersectorKind>(), value_name = "NAME,..")]
    pub intersectors: Vec<prtracer::IntersectorKind>,
    /// Also write the rows as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
}
