//! `render --brdf` and `gallery` as a user drives them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn prtracer(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prtracer")).args(args).current_dir(dir).output().expect("run prtracer")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("prtracer-brdf-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn render(d: &Path, brdf: Option<&str>, out: &str) -> Vec<f32> {
    let mut args = vec!["render", "--size", "48x48", "--samples", "1", "--no-jitter", "-q", "-o", out];
    if let Some(b) = brdf {
        args.extend(["--brdf", b]);
    }
    let o = prtracer(&args, d);
    assert!(o.status.success(), "{brdf:?}: {}", stderr(&o));
    let (_, _, _, px) = prtracer::output::read_pfm(&d.join(out)).unwrap();
    px
}

#[test]
fn brdf_override_applies_to_every_material() {
    let d = scratch("override");
    // Oren-Nayar at σ = 0 is exactly Lambert, so both overrides give the same image…
    let lambert = render(&d, Some("lambert"), "l.pfm");
    let on0 = render(&d, Some("oren-nayar:sigma=0"), "o.pfm");
    assert_eq!(lambert, on0);
    // …which differs from the scene's own materials (its blue sphere is Blinn-Phong)…
    let own = render(&d, None, "n.pfm");
    assert_ne!(own, lambert);
    // …and from every other model with its defaults.
    for name in ["blinn-phong", "schlick", "oren-nayar", "cook-torrance", "ward", "ashikhmin-shirley", "lafortune"] {
        let img = render(&d, Some(name), &format!("{name}.pfm"));
        assert_ne!(img, lambert, "{name}");
        assert!(img.iter().all(|v| v.is_finite() && *v >= 0.0), "{name}");
    }
    // Base colours are kept: the red sphere is still red under the override (and the blue one
    // still blue).
    let count = |img: &[f32], c: usize| {
        img.chunks(3).filter(|p| p[c] > 0.05 && (0..3).all(|k| k == c || p[c] > 2.0 * p[k])).count()
    };
    assert!(count(&lambert, 0) > 20 && count(&lambert, 0) * 2 > count(&own, 0), "red: {}", count(&lambert, 0));
    assert!(count(&lambert, 2) > 5, "blue: {}", count(&lambert, 2));
}

#[test]
fn bad_brdf_specifications_fail_with_a_clear_message() {
    let d = scratch("bad");
    for (spec, needle) in [
        ("phong", "unknown BRDF 'phong'"),
        ("cook-torrance:rough=1", "unknown key 'rough'"),
        ("ward:alpha=0", "alpha=0"),
        ("schlick:r", "not KEY=VALUE"),
    ] {
        let o = prtracer(&["render", "--size", "8x8", "-q", "-o", "x.png", "--brdf", spec], &d);
        assert!(!o.status.success(), "{spec} was accepted");
        let err = stderr(&o);
        assert!(err.contains(needle), "{spec}: {err}");
        assert!(!err.contains("panicked"), "{spec}: {err}");
    }
}

#[test]
fn gallery_writes_a_labelled_png() {
    let d = scratch("gallery");
    let o = prtracer(&["gallery", "-o", "g.png", "--cell", "48", "--samples", "1", "-q"], &d);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(d.join("g.png")).unwrap().to_rgb8();
    // 208 px of row labels + 7 cells; a 44 px title bar + 8 rows of round(48·1.18) = 57 px.
    assert_eq!((img.width(), img.height()), (208 + 7 * 48, 44 + 8 * 57));
    // The title is drawn in the label colour at the top left.
    let title =
        (0..30).flat_map(|y| (0..200).map(move |x| (x, y))).filter(|&(x, y)| img.get_pixel(x, y).0 == [235, 235, 235]);
    assert!(title.count() > 200);
    let o = prtracer(&["gallery", "-o", "g.jpg"], &d);
    assert!(!o.status.success() && stderr(&o).contains(".png"), "{}", stderr(&o));
}
