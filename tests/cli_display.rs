//! The command line's exposure and tone mapping: `--exposure`, `--auto-exposure`, `--tonemap`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn prtracer(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prtracer")).args(args).current_dir(dir).output().expect("run prtracer")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-cli-display-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Renders the built-in scene small into `dir` with `extra` arguments; returns stderr.
fn render(dir: &Path, extra: &[&str]) -> String {
    let base = ["render", "--size", "40x30", "--samples", "2"];
    let args: Vec<&str> = base.iter().chain(extra).copied().collect();
    let o = prtracer(&args, dir);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stderr(&o)
}

fn pfm(dir: &Path, name: &str) -> Vec<f32> {
    prtracer::output::read_pfm(&dir.join(name)).unwrap().3
}

#[test]
fn the_defaults_write_the_same_bytes_as_no_flag() {
    let d = scratch("defaults");
    render(&d, &["-o", "plain.png", "--quiet"]);
    render(&d, &["-o", "clamp.png", "--quiet", "--tonemap", "clamp", "--exposure", "0"]);
    let read = |n: &str| std::fs::read(d.join(n)).unwrap();
    assert!(read("plain.png") == read("clamp.png"), "--tonemap clamp --exposure 0 changed the PNG");
    render(&d, &["-o", "plain.pfm", "--quiet"]);
    render(&d, &["-o", "zero.pfm", "--quiet", "--exposure", "-0"]);
    assert!(read("plain.pfm") == read("zero.pfm"), "--exposure -0 changed the PFM");
}

/// ×2 and ×1/4 are exact in binary floating point, so +1 EV doubles every stored value exactly
/// and −2 EV quarters it, in PFM and EXR alike; a tone curve leaves both linear (with a warning).
#[test]
fn exposure_scales_the_linear_formats_exactly_and_the_curve_leaves_them_alone() {
    let d = scratch("exposure");
    render(&d, &["-o", "plain.pfm", "--quiet"]);
    render(&d, &["-o", "up.pfm", "--quiet", "--exposure", "1"]);
    render(&d, &["-o", "down.exr", "--quiet", "--exposure=-2"]);
    let plain = pfm(&d, "plain.pfm");
    assert!(plain.iter().any(|&v| v > 0.0));
    assert!(pfm(&d, "up.pfm") == plain.iter().map(|v| v * 2.0).collect::<Vec<_>>(), "+1 EV is not ×2");
    let exr = image::open(d.join("down.exr")).unwrap().into_rgb32f().into_raw();
    assert!(exr == plain.iter().map(|v| v * 0.25).collect::<Vec<_>>(), "−2 EV is not ×1/4");
    let err = render(&d, &["-o", "aces.pfm", "--tonemap", "aces", "--stats", "aces.json"]);
    assert!(err.contains("--tonemap aces: ignored"), "{err}");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("aces.json")).unwrap()).unwrap();
    assert_eq!(stats["tonemap"], "none", "no curve was applied");
    assert!(pfm(&d, "aces.pfm") == plain, "the curve changed the PFM");
}

#[test]
fn a_curve_changes_the_png_and_aovs_are_left_alone() {
    let d = scratch("curves");
    render(&d, &["-o", "plain.png", "--quiet"]);
    let plain = image::open(d.join("plain.png")).unwrap().into_rgb8();
    for curve in ["khronos-neutral", "aces", "agx"] {
        let name = format!("{curve}.png");
        render(&d, &["-o", &name, "--quiet", "--tonemap", curve]);
        let img = image::open(d.join(&name)).unwrap().into_rgb8();
        assert_eq!(img.dimensions(), plain.dimensions());
        assert!(img.as_raw() != plain.as_raw(), "{curve} left the PNG as it was");
        if curve == "khronos-neutral" {
            // The top-left corner sees the background, radiance (0.02, 0.025, 0.04). By hand from
            // PBR Neutral's specification: min 0.02 < 0.08, so f = 0.02 − 0.02²/0.16 = 0.0175;
            // peak 0.0225 < 0.76: out = (0.0025, 0.0075, 0.0225); sRGB: 12.92·0.0025 = 0.0323
            // → 8; 1.055·0.0075^(1/2.4) − 0.055 = 0.0824 → 21; 0.0225 → 0.1621 → 41.
            assert_eq!(img.get_pixel(0, 0).0, [8, 21, 41]);
        }
    }
    render(&d, &["-o", "n.pfm", "--aov", "normal", "--quiet"]);
    let err = render(&d, &["-o", "n2.pfm", "--aov", "normal", "--exposure", "3", "--tonemap", "agx"]);
    assert!(err.contains("--exposure: ignored") && err.contains("--tonemap: ignored"), "{err}");
    assert!(pfm(&d, "n.pfm") == pfm(&d, "n2.pfm"), "normals are not radiance");
}

#[test]
fn bad_display_flags_name_the_flag_and_the_choices() {
    let d = scratch("errors");
    let cases: &[(&[&str], &[&str])] = &[
        (&["render", "--tonemap", "foo"], &["--tonemap", "'foo'", "clamp, khronos-neutral, aces or agx"]),
        (&["render", "--tonemap", "ACES"], &["--tonemap", "'ACES'"]),
        (&["render", "--exposure", "bright"], &["--exposure", "not a number"]),
        (&["render", "--exposure", "nan"], &["--exposure", "-64..=64"]),
        (&["render", "--exposure", "100"], &["--exposure", "-64..=64"]),
    ];
    for (args, needles) in cases {
        let o = prtracer(args, &d);
        assert!(!o.status.success(), "{args:?} should fail");
        let err = stderr(&o);
        for needle in *needles {
            assert!(err.contains(needle), "{args:?}: expected '{needle}' in: {err}");
        }
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!d.join("output.png").exists(), "nothing is written on error");
}

/// The log-average luminance (Reinhard et al. 2002, eq. 1) of an image, computed here from the
/// written file: Rec.709 weights, δ = 10⁻⁶, over pixels of finite luminance above 0.
fn log_average(rgb: &[f32]) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for p in rgb.chunks_exact(3) {
        let y = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
        if y.is_finite() && y > 0.0 {
            sum += (1e-6 + y).ln();
            n += 1;
        }
    }
    (sum / n as f64).exp()
}

#[test]
fn auto_exposure_maps_the_log_average_to_middle_grey_whatever_the_threads() {
    let d = scratch("auto");
    render(&d, &["-o", "plain.pfm", "--quiet"]);
    let ev = (0.18 / log_average(&pfm(&d, "plain.pfm"))).log2();
    let mut runs = Vec::new();
    for threads in ["1", "2"] {
        let (out, json) = (format!("auto{threads}.pfm"), format!("auto{threads}.json"));
        let o = prtracer(
            &["render", "--size", "40x30", "--samples", "2", "--auto-exposure", "--threads", threads, "-o", &out]
                .iter()
                .chain(&["--stats", &json])
                .copied()
                .collect::<Vec<_>>(),
            &d,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let summary = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(summary.contains("EV (auto ") && summary.contains("log-average luminance"), "{summary}");
        let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join(&json)).unwrap()).unwrap();
        runs.push((stats["exposure_ev"].as_f64().unwrap(), stats["auto_exposure"]["ev"].as_f64().unwrap()));
        // What was written has the log-average luminance of middle grey (δ shifts it by < 10⁻⁵).
        let written = log_average(&pfm(&d, &out));
        assert!((written - 0.18).abs() < 1e-4, "{written}");
    }
    assert_eq!(runs[0], runs[1], "1 and 2 threads pick the same exposure, to the bit");
    let (total, auto) = runs[0];
    assert_eq!(total, auto, "no --exposure: the total is the automatic one");
    assert!((auto - ev).abs() < 1e-9, "{auto} vs {ev} from the image");
    // --exposure is an offset on top of the automatic EV.
    let o = prtracer(
        &["render", "--size", "40x30", "--auto-exposure", "--exposure", "1.5", "-o", "o.png", "--stats", "o.json"],
        &d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("o.json")).unwrap()).unwrap();
    let (total, auto) = (stats["exposure_ev"].as_f64().unwrap(), stats["auto_exposure"]["ev"].as_f64().unwrap());
    assert!((total - (auto + 1.5)).abs() < 1e-12, "{total} vs {auto} + 1.5");
}
