//! Value parsers for the command line (`--size WxH`, `--eye X,Y,Z`, `--light X,Y,Z[:R,G,B]`).

use glam::Vec3;
use prtracer::Color;

/// `WxH`, both at least 1 and at most 32768.
pub fn size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("'{s}' is not WIDTHxHEIGHT (e.g. 640x480)"))?;
    let parse = |v: &str| v.trim().parse::<u32>().map_err(|_| format!("'{s}' is not WIDTHxHEIGHT (e.g. 640x480)"));
    let (w, h) = (parse(w)?, parse(h)?);
    if !(1..=32768).contains(&w) || !(1..=32768).contains(&h) {
        return Err(format!("size {w}x{h} out of range (1..=32768 per side)"));
    }
    Ok((w, h))
}

/// `I/N`: tile I (from 0) of N.
pub fn tile(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("'{s}' is not I/N (tile I, from 0, of N tiles; e.g. 3/16)");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n) = (i.trim().parse::<u32>().map_err(|_| bad())?, n.trim().parse::<u32>().map_err(|_| bad())?);
    if n == 0 || i >= n {
        return Err(format!("--tile {s}: need 0 ≤ I < N (tiles are numbered from 0)"));
    }
    Ok((i, n))
}

/// `X,Y,Z` of finite numbers.
pub fn vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>().map_err(|_| format!("'{s}' is not X,Y,Z (three numbers)")))
        .collect::<Result<_, _>>()?;
    if v.len() != 3 {
        return Err(format!("'{s}' is not X,Y,Z (three numbers)"));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("'{s}' has a non-finite number"));
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

/// A point light: `X,Y,Z[:R,G,B]`, intensity in W/sr (default 100,100,100).
pub fn light(s: &str) -> Result<(Vec3, Color), String> {
    let (pos, rgb) = match s.split_once(':') {
        Some((p, c)) => (p, Some(c)),
        None => (s, None),
    };
    let p = vec3(pos)?;
    let c = match rgb {
        Some(c) => {
            let v = vec3(c).map_err(|_| format!("'{s}': the intensity after ':' must be R,G,B"))?;
            if v.min_element() < 0.0 {
                return Err(format!("'{s}': intensity must not be negative"));
            }
            Color::new(v.x, v.y, v.z)
        }
        None => Color::splat(100.0),
    };
    Ok((p, c))
}

/// A positive, finite field of view below 180 degrees.
pub fn fov(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if !(v > 0.0 && v < 180.0) {
        return Err(format!("field of view {v} must be in (0, 180) degrees"));
    }
    Ok(v)
}

/// A contrast threshold: a finite number ≥ 0.
pub fn threshold(s: &str) -> Result<f32, String> {
    let v: f32 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(format!("threshold {v} must be a finite number ≥ 0"));
    }
    Ok(v)
}

/// One adaptive setting `B-M:T` of `converge --adaptive-set`: base `B`, maximum `M` (counts in
/// 1..=64) and threshold `T` (as [`threshold`]); whether `M` suits `B` is checked by the caller.
pub fn adaptive_setting(s: &str) -> Result<(u32, u32, f32), String> {
    let bad = || format!("'{s}' is not B-M:T (e.g. 1-8:0.03)");
    let (grid, t) = s.split_once(':').ok_or_else(bad)?;
    let (b, m) = grid.split_once('-').ok_or_else(bad)?;
    let count = |v: &str| v.trim().parse::<u32>().ok().filter(|n| (1..=64).contains(n)).ok_or_else(bad);
    Ok((count(b)?, count(m)?, threshold(t.trim())?))
}

/// An exposure in EV: a finite number in [−64, 64] (2^±64 spans any radiance an f32 holds in
/// a sensible image).
pub fn exposure(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("'{s}' is not a number of EV"))?;
    if !(v.is_finite() && (-64.0..=64.0).contains(&v)) {
        return Err(format!("exposure {s} EV must be a finite number in -64..=64"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_refuses() {
        assert_eq!(size("640x480"), Ok((640, 480)));
        assert!(size("640").is_err() && size("0x5").is_err() && size("axb").is_err());
        assert_eq!(vec3("1,2.5,-3"), Ok(Vec3::new(1.0, 2.5, -3.0)));
        assert!(vec3("1,2").is_err() && vec3("1,2,nan").is_err());
        assert_eq!(light("0,1,0:5,6,7"), Ok((Vec3::Y, Color::new(5.0, 6.0, 7.0))));
        assert_eq!(light("0,1,0").unwrap().1, Color::splat(100.0));
        assert!(light("0,1,0:-1,0,0").is_err());
        assert!(fov("180").is_err() && fov("45").is_ok());
        assert!(threshold("-1").is_err() && threshold("inf").is_err() && threshold("0.05") == Ok(0.05));
    }
}
