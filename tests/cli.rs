//! The command line as a user drives it: outputs, the stats file, AOVs and error handling.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn prtracer(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prtracer")).args(args).current_dir(dir).output().expect("run prtracer")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn renders_the_builtin_scene_with_stats() {
    let d = scratch("stats");
    let o = prtracer(&["render", "--size", "32x24", "--samples", "2", "-o", "img.png", "--stats", "s.json"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(d.join("img.png")).expect("a PNG was written");
    assert_eq!((img.width(), img.height()), (32, 24));
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).unwrap()).unwrap();
    assert_eq!(stats["width"], 32);
    assert_eq!(stats["height"], 24);
    assert_eq!(stats["samples"], 4);
    assert!(stats["seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(stats["rays"]["camera"], 32 * 24 * 4);
    for kind in ["shadow", "reflection", "refraction"] {
        assert!(stats["rays"][kind].as_u64().unwrap() > 0, "the built-in scene needs {kind} rays");
    }
}

#[test]
fn no_subcommand_renders_output_png() {
    let d = scratch("default");
    let o = prtracer(&[], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(d.join("output.png")).unwrap();
    assert_eq!((img.width(), img.height()), (512, 512));
}

#[test]
fn depth_aov_is_a_pfm_of_primary_distances() {
    let d = scratch("aov");
    let o = prtracer(&["render", "--aov", "depth", "--size", "16x12", "-o", "d.pfm", "--quiet"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(d.join("d.pfm")).unwrap();
    let header = b"Pf\n16 12\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    assert_eq!(bytes.len(), header.len() + 16 * 12 * 4);
    let (w, h, c, data) = prtracer::output::read_pfm(&d.join("d.pfm")).unwrap();
    assert_eq!((w, h, c), (16, 12, 1));
    // The top-left corner looks over the floor into the background: a miss (+inf). The bottom
    // row's centre sees the floor in front of the spheres: t = −eye.y / dir.y on the plane y = 0.
    assert_eq!(data[0], f32::INFINITY);
    let cam = prtracer::builtin_scene().cameras[0];
    let ray = cam.generate_ray(8, 11, 0.5, 0.5, 16, 12);
    let t_floor = -ray.origin.y / ray.dir.y;
    let got = data[11 * 16 + 8];
    assert!((got - t_floor).abs() < 1e-4 * t_floor, "{got} vs {t_floor}");
    // prim: −1 on a miss, a floor triangle index (< 512) at the bottom.
    let o = prtracer(&["render", "--aov", "prim", "--size", "16x12", "-o", "p.pfm", "--quiet"], &d);
    assert!(o.status.success());
    let (_, _, _, prim) = prtracer::output::read_pfm(&d.join("p.pfm")).unwrap();
    assert_eq!(prim[0], -1.0);
    assert!((0.0..512.0).contains(&prim[11 * 16 + 8]));
}

#[test]
fn bad_input_fails_with_a_clear_message() {
    let d = scratch("errors");
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--size", "0x5"], "out of range"),
        (&["render", "--size", "big"], "WIDTHxHEIGHT"),
        (&["render", "--samples", "0"], "samples"),
        (&["render", "--eye", "1,2"], "X,Y,Z"),
        (&["render", "--fov", "200"], "field of view"),
        (&["render", "--light", "0,1,0:1,1"], "R,G,B"),
        (&["render", "--accel", "octree"], "unknown accelerator"),
        (&["render", "--intersector", "fast"], "unknown intersector"),
        (&["render", "--aov", "roughness"], "unknown AOV"),
        (&["render", "-o", "image.bmp"], "unknown image format"),
        (&["render", "does-not-exist.obj"], "does-not-exist.obj"),
        (&["render", "scene.xyz"], "unsupported scene format"),
        (&["render", "--eye", "0,2,0", "--target", "0,2,0"], "degenerate camera"),
        (&["render", "--bogus"], "--bogus"),
        (&["render", "--bvh-leaf-cluster", "65"], "--bvh-leaf-cluster"),
        (&["render", "--accel", "bvh", "--bvh-leaf-cluster", "8"], "applies to --accel bvh-wide"),
    ];
    for (args, needle) in cases {
        let o = prtracer(args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: expected '{needle}' in: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!d.join("output.png").exists(), "nothing is written on error");
}

/// The radiance along `ray` of the built-in scene where the ray sees the floor directly or
/// nothing at all, computed here in f64 from the scene's description (none of it through the
/// renderer): ray–plane and ray–sphere intersection, the checkerboard's colour and each light's
/// `I/r² · albedo/π · cosθ`, with its shadow ray tested against the five spheres. `None` where
/// the ray sees a sphere first, or passes within 10⁻³ of a tile border, the floor's edge or a
/// sphere's outline (where f32 and f64 could decide differently).
fn builtin_floor_or_background(scene: &prtracer::Scene, ray: &prtracer::Ray) -> Option<[f64; 3]> {
    use glam::DVec3;
    let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
    // The nearest sphere crossing in (1e-9, t_max), or None; Err where the line grazes a sphere.
    let spheres = |o: DVec3, d: DVec3, t_max: f64| -> Result<Option<f64>, ()> {
        let mut best: Option<f64> = None;
        for s in &scene.spheres {
            let f = o - s.center.as_dvec3();
            let b = f.dot(d);
            let miss = (f - d * b).length() - s.radius as f64; // closest approach minus radius
            if miss.abs() < 1e-3 {
                return Err(());
            }
            if miss > 0.0 {
                continue;
            }
            let disc = (b * b - (f.dot(f) - (s.radius as f64).powi(2))).sqrt();
            for t in [-b - disc, -b + disc] {
                if t > 1e-9 && t < t_max && best.is_none_or(|x| t < x) {
                    best = Some(t);
                }
            }
        }
        Ok(best)
    };
    let background = scene.background;
    let t = -o.y / d.y;
    let p = o + d * t;
    let on_floor = t > 0.0 && p.x.abs() < 16.0 && p.z.abs() < 16.0;
    let first_sphere = spheres(o, d, if on_floor { t } else { f64::INFINITY }).ok()?;
    if first_sphere.is_some() {
        return None;
    }
    if !on_floor {
        let near_edge = t > 0.0 && (p.x.abs() - 16.0).abs().min((p.z.abs() - 16.0).abs()) < 1e-3;
        return (!near_edge).then_some([background.r as f64, background.g as f64, background.b as f64]);
    }
    // Tiles of side 2 from −16; tile (i, j) is light when i + j is even.
    let (u, v) = ((p.x + 16.0) / 2.0, (p.z + 16.0) / 2.0);
    if (u - u.round()).abs() < 5e-4 || (v - v.round()).abs() < 5e-4 {
        return None;
    }
    let albedo = if (u.floor() as i64 + v.floor() as i64) % 2 == 0 { [0.75, 0.75, 0.72] } else { [0.18, 0.18, 0.2] };
    let mut l = [0.0f64; 3];
    for light in &scene.lights {
        let prtracer::Light::Point(pl) = light else { unreachable!("the built-in scene has point lights") };
        let to = pl.position.as_dvec3() - p;
        let dist = to.length();
        let wi = to / dist;
        if spheres(p, wi, dist).ok()?.is_some() {
            continue;
        }
        let e = [pl.intensity.r as f64, pl.intensity.g as f64, pl.intensity.b as f64];
        for k in 0..3 {
            l[k] += e[k] / (dist * dist) * albedo[k] / std::f64::consts::PI * wi.y;
        }
    }
    Some(l)
}

#[test]
fn one_centred_sample_equals_the_pixel_centre_ray() {
    // --samples 1 --no-jitter: every pixel is traced once through its centre, so the seed of the
    // sample streams has nothing left to change ...
    let d = scratch("centre");
    let a = prtracer(&["render", "--samples", "1", "--no-jitter", "--size", "8x8", "-o", "a.pfm", "--quiet"], &d);
    let b = prtracer(
        &["render", "--samples", "1", "--no-jitter", "--size", "8x8", "-o", "b.pfm", "--quiet", "--seed", "9"],
        &d,
    );
    assert!(a.status.success() && b.status.success());
    assert_eq!(std::fs::read(d.join("a.pfm")).unwrap(), std::fs::read(d.join("b.pfm")).unwrap(), "no randomness left");
    // ... and that one sample is the centre ray, `generate_ray(x, y, 0.5, 0.5)`: every pixel whose
    // centre ray sees the floor or the background has the radiance computed independently
    // along that ray. 1e-5 relative: the renderer's f32 hit point is off by ~10⁻⁶ of the eye's
    // distance, which moves I/r²·cosθ by as little; half a pixel off (a sample at a corner)
    // moves the floor point by ~2 units, the radiance by percent.
    let (w, h, c, pixels) = prtracer::output::read_pfm(&d.join("a.pfm")).unwrap();
    assert_eq!((w, h, c), (8, 8, 3));
    let scene = prtracer::builtin_scene();
    let cam = scene.cameras[0];
    let background = [scene.background.r as f64, scene.background.g as f64, scene.background.b as f64];
    let (mut checked, mut floor) = (0, 0);
    for y in 0..h {
        for x in 0..w {
            let Some(want) = builtin_floor_or_background(&scene, &cam.generate_ray(x, y, 0.5, 0.5, w, h)) else {
                continue;
            };
            let got = &pixels[((y * w + x) * 3) as usize..][..3];
            for k in 0..3 {
                assert!(
                    (got[k] as f64 - want[k]).abs() <= 1e-5 * want[k],
                    "pixel ({x}, {y}) channel {k}: rendered {} vs the centre ray's {}",
                    got[k],
                    want[k]
                );
            }
            checked += 1;
            floor += (want != background) as u32;
        }
    }
    assert!(checked >= 32 && floor >= 16, "{checked} of 64 pixels checked, {floor} of them on the floor");
}

#[test]
fn normal_aov_holds_the_surfaces_normals() {
    // The built-in floor (y = 0, its triangles wound counter-clockwise from above) has the
    // normal (0, 1, 0) exactly: (p1 − p0) × (p2 − p0) of axis-aligned edges is exact. The top-left
    // pixel looks over the floor into the background: 0.
    let d = scratch("normal");
    let o = prtracer(&["render", "--aov", "normal", "--size", "16x12", "-o", "n.pfm", "--quiet"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, c, data) = prtracer::output::read_pfm(&d.join("n.pfm")).unwrap();
    assert_eq!((w, h, c), (16, 12, 3));
    assert_eq!(&data[..3], &[0.0, 0.0, 0.0], "a miss");
    let bottom_centre = ((11 * 16 + 8) * 3) as usize;
    assert_eq!(&data[bottom_centre..bottom_centre + 3], &[0.0, 1.0, 0.0], "the floor in front of the spheres");
}

#[test]
fn exr_and_pfm_hold_the_same_linear_values_and_threads_do_not_matter() {
    let d = scratch("formats");
    let base = ["render", "--size", "20x10", "--samples", "2", "--quiet"];
    let run = |extra: &[&str]| {
        let args: Vec<&str> = base.iter().chain(extra).copied().collect();
        let o = prtracer(&args, &d);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    };
    run(&["-o", "one.pfm", "--threads", "1"]);
    run(&["-o", "two.pfm", "--threads", "2"]);
    run(&["-o", "img.exr", "--threads", "2"]);
    let one = std::fs::read(d.join("one.pfm")).unwrap();
    assert_eq!(one, std::fs::read(d.join("two.pfm")).unwrap(), "1 and 2 threads give the same bytes");
    let (w, h, c, pfm) = prtracer::output::read_pfm(&d.join("one.pfm")).unwrap();
    assert_eq!((w, h, c), (20, 10, 3));
    let exr = image::open(d.join("img.exr")).expect("a readable EXR").into_rgb32f();
    assert_eq!(exr.dimensions(), (20, 10));
    assert_eq!(exr.into_raw(), pfm, "EXR and PFM store the same linear floats");
    assert!(pfm.iter().any(|&v| v > 0.0) && pfm.iter().all(|v| v.is_finite()));
}

#[test]
fn bench_reports_the_wide_tree_and_sweeps_every_preset() {
    let d = scratch("bench");
    let small = ["--size", "16x12", "--incoherent", "500", "--min-time", "0", "--build-repeats", "1"];
    let o = prtracer(&[&["bench", "--accel", "bvh-wide", "--json"][..], &small].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<serde_json::Value> =
        String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 3, "one line per ray set");
    for l in &lines {
        assert_eq!(l["accel"], "bvh-wide");
        assert_ne!(l["layout"], "-", "the wide tree's ISA is reported");
        assert_eq!(l["quality"], prtracer::accel::WIDE_DEFAULT_QUALITY.name(), "the wide BVH's own default preset");
        assert_eq!(l["build_repeats"], 1);
        // The stages of the (only) build: every one named, together no longer than the build.
        let stages = l["build_stages_ms"].as_object().expect("a BVH reports its build stages");
        let names: Vec<&str> = stages.keys().map(String::as_str).collect();
        assert_eq!(names, ["boxes", "clusters", "collapse", "expand", "layout", "ploc"]);
        let sum: f64 = stages.values().map(|v| v.as_f64().unwrap()).sum();
        assert!(stages["ploc"].as_f64().unwrap() > 0.0 && stages["collapse"].as_f64().unwrap() > 0.0);
        assert!(sum <= l["build_ms"].as_f64().unwrap() + 1e-3, "stages {sum} ms within the build's time");
        // The tree's memory: nodes and blocks of a small scene, too small for huge pages.
        let m = &l["tree_memory"];
        assert!(m["node_bytes"].as_u64().unwrap() > 0 && m["leaf_bytes"].as_u64().unwrap() > 0, "{m}");
        if cfg!(target_os = "linux") {
            assert_eq!(m["huge_page_bytes"], 0, "arrays under 2 MiB are ordinary allocations");
        }
    }
    // Without --build-repeats: embree_ref's rule, 3 to 10 builds (10 for a scene built in < 0.1 s).
    let o = prtracer(&["bench", "--json", "--size", "16x12", "--incoherent", "500", "--min-time", "0"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let first: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(first["build_repeats"], 10, "the built-in scene builds in well under 0.1 s");
    let args = [
        &["bench", "--accel", "bvh-wide", "--sweep-quality", "--rounds", "1", "--plot", "s.png", "--json"][..],
        &small,
    ]
    .concat();
    let o = prtracer(&args, &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let q: Vec<(String, u64)> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| {
            let v = serde_json::from_str::<serde_json::Value>(l).unwrap();
            (v["quality"].as_str().unwrap().to_string(), v["leaf_cluster"].as_u64().unwrap())
        })
        .collect();
    let fast = prtracer::accel::WIDE_DEFAULT_QUALITY.name();
    let expected: Vec<(String, u64)> =
        [("fastest", 1), ("fast", 1), ("medium", 1), ("slow", 1), ("sah", 1), ("sah-split", 1), (fast, 16)]
            .map(|(q, c)| (q.to_string(), c))
            .into();
    assert_eq!(q, expected, "every build (obvhs's presets, the binned SAH with and without pre-splits), then the default preset over leaf clusters of 16");
    let img = image::open(d.join("s.png")).expect("the plot was written");
    assert!(img.width() > 100 && img.height() > 100);
    // --rounds without --sweep-quality is refused.
    let o = prtracer(&["bench", "--rounds", "2"], &d);
    assert!(!o.status.success());
}

#[test]
fn a_closed_stdout_and_stderr_do_not_stop_a_render() {
    // `prtracer render … 2>&1 | head -1` closes the pipe after the first line: the notes and the
    // summary that follow must not abort the render (`eprintln!` panics on a broken pipe).
    let d = scratch("closed-pipes");
    let mut child = Command::new(env!("CARGO_BIN_EXE_prtracer"))
        .args(["render", "--size", "16x12", "-o", "img.png"])
        .current_dir(&d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run prtracer");
    // Close the read ends before the child writes its first line.
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().expect("wait for prtracer");
    assert!(status.success(), "{status}");
    let img = image::open(d.join("img.png")).expect("the PNG was still written");
    assert_eq!((img.width(), img.height()), (16, 12));
}

#[test]
fn a_missing_input_names_the_path_and_the_os_error_once() {
    let d = scratch("missing-input");
    let missing = d.join("no-such-folder").join("scene.obj");
    // The OS's own wording, as this process sees it for the same failure.
    let os = std::fs::read(&missing).unwrap_err().to_string();
    let cases: [Vec<&str>; 2] = [
        vec!["render", missing.to_str().unwrap(), "-o", "x.png"],
        vec!["converge", "--from-runs", missing.to_str().unwrap(), "--out-dir", "conv"],
    ];
    for args in &cases {
        let o = prtracer(args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        assert_eq!(err, format!("error: {}: {os}\n", missing.display()), "{args:?}");
        assert_eq!(err.matches(&os).count(), 1, "{args:?}: the OS error once: {err}");
    }
}

/// Runs `args` in `dir` and returns its stderr, asserting that it failed (without a panic),
/// named every one of `needles`, and did not get as far as the scene (`no-such-scene.obj`).
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let o = prtracer(args, dir);
    let err = stderr(&o);
    assert!(!o.status.success(), "{args:?} should fail: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for needle in needles {
        assert!(err.contains(needle), "{args:?}: expected '{needle}' in: {err}");
    }
    assert!(!err.contains("no-such-scene"), "{args:?}: the outputs are checked before the scene is loaded: {err}");
    err
}

#[test]
fn bad_outputs_are_refused_before_any_work() {
    let d = scratch("bad-outputs");
    std::fs::write(d.join("file"), b"not a folder").unwrap();
    std::fs::create_dir_all(d.join("folder.png")).unwrap();
    std::fs::create_dir_all(d.join("conv/converge.png")).unwrap();
    // The scene does not exist: had the outputs been checked only after loading it (or after the
    // render), the error would be about the scene.
    let scene = "no-such-scene.obj";
    let missing = &["missing/x", "the folder missing does not exist"][..];
    let cases: &[(&[&str], &[&str])] = &[
        (&["render", scene, "-o", "missing/x.png"], missing),
        (&["render", scene, "-o", "file/x.png"], &["file/x.png", "file is not a folder"]),
        (&["render", scene, "-o", "folder.png"], &["folder.png", "names a folder"]),
        (&["render", scene, "-o", "x.bmp"], &["x.bmp", "unknown image format"]),
        (&["render", scene, "--aov", "depth", "-o", "missing/x.pfm"], missing),
        (&["render", scene, "--adaptive", "--adaptive-map", "missing/x.png"], &["--adaptive-map", missing[1]]),
        (&["render", scene, "--adaptive", "--adaptive-map", "map.bmp"], &["map.bmp", "unknown image format"]),
        (&["render", scene, "--stats", "missing/x.json"], &["--stats", missing[1]]),
        (&["render", scene, "--stats", "stats.txt"], &["stats.txt", ".json"]),
        (&["gallery", "-o", "missing/x.png"], missing),
        (&["gallery", "-o", "gallery.jpg"], &["gallery.jpg", ".png"]),
        (&["bench", scene, "--sweep-quality", "--plot", "missing/x.png"], &["--plot", missing[1]]),
        (&["bench", scene, "--sweep-quality", "--plot", "plot.jpg"], &["plot.jpg", ".png"]),
        (&["converge", scene, "--out-dir", "conv"], &["conv/converge.png", "names a folder"]),
        (&["stress", "--quick", "--json", "missing/x.json"], &["--json", missing[1]]),
        (&["stress", "--quick", "--json", "rows.txt"], &["rows.txt", ".json"]),
    ];
    for (args, needles) in cases {
        refused(&d, args, needles);
    }
    let mut left: Vec<String> =
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["conv", "file", "folder.png"], "nothing is written, no temporary file is left");
}

#[test]
fn an_unwritable_output_folder_is_refused_before_any_work() {
    let d = scratch("unwritable");
    let locked = d.join("locked");
    std::fs::create_dir_all(&locked).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    }
    // A privileged user may write into a read-only folder; sysfs refuses new files even then.
    let can_create = |dir: &Path| {
        let probe = dir.join("probe");
        let ok = std::fs::File::create_new(&probe).is_ok();
        let _ = std::fs::remove_file(&probe);
        ok
    };
    let folder = [locked.clone(), PathBuf::from("/sys")].into_iter().find(|f| f.is_dir() && !can_create(f));
    let Some(folder) = folder else {
        eprintln!("note: no folder here refuses new files; the unwritable-folder test is left out");
        return;
    };
    let out = folder.join("x.png");
    let err = refused(&d, &["render", "no-such-scene.obj", "-o", out.to_str().unwrap()], &[out.to_str().unwrap()]);
    assert!(err.contains(&format!("cannot create files in the folder {}", folder.display())), "{err}");
    assert!(!out.exists());
}

#[test]
fn writing_leaves_only_the_outputs_behind() {
    let d = scratch("only-outputs");
    std::fs::write(d.join("img.png"), b"an older file").unwrap();
    let args = ["render", "--size", "16x12", "-q", "-o", "img.png", "--stats", "s.json"];
    let o = prtracer(&[&args[..], &["--adaptive", "--adaptive-map", "map.png"]].concat(), &d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(image::open(d.join("img.png")).expect("the old file was replaced").width(), 16);
    let mut left: Vec<String> =
        std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["img.png", "map.png", "s.json"], "no temporary or probe file is left");
}

/// `--eye/--target` without `--up` means the scene's up (+Y) for a scene without a camera — not
/// the framing camera's tilted image axis, which rolled the view: the image equals the one with
/// `--up 0,1,0` given. Looking straight down, where +Y cannot be the up, it still renders.
#[test]
fn a_missing_up_is_the_scenes_up() {
    let d = scratch("missing-up");
    let view = ["--eye", "3,2,4", "--target", "0,0.5,0", "--size", "32x24", "-q"];
    let with = |extra: &[&str], name: &str| {
        let out = d.join(name);
        let mut args: Vec<&str> = vec!["render"];
        args.extend(view);
        args.extend(extra);
        args.extend(["-o", out.to_str().unwrap()]);
        let o = prtracer(&args, &d);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        std::fs::read(&out).unwrap()
    };
    assert!(with(&[], "a.pfm") == with(&["--up", "0,1,0"], "b.pfm"), "a missing --up must mean +Y");
    assert!(with(&[], "a.pfm") != with(&["--up", "1,1,0"], "c.pfm"), "the check can see a roll");
    let o = prtracer(&["render", "--eye", "0,5,0", "--target", "0,0,0", "--size", "8x6", "-q", "-o", "t.pfm"], &d);
    assert!(o.status.success(), "looking straight down: {}", stderr(&o));
}
