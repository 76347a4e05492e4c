//! Linear RGB radiance / reflectance values.

use std::fmt;
use std::ops::{Add, AddAssign, Div, DivAssign, Index, Mul, MulAssign, Sub};

/// A linear RGB triple (radiance, reflectance or intensity), `f32` per channel.
///
/// Arithmetic is component-wise, as in the course skeleton's `Color` class:
/// `a * b` multiplies channel by channel, `(a + b) / 2.0` averages two colours.
#[derive(Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Color {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
}

impl Color {
    /// Black (0, 0, 0).
    pub const BLACK: Color = Color::new(0.0, 0.0, 0.0);
    /// White (1, 1, 1).
    pub const WHITE: Color = Color::new(1.0, 1.0, 1.0);

    /// A colour from its three channels.
    pub const fn new(r: f32, g: f32, b: f32) -> Self {
        Color { r, g, b }
    }

    /// The same value in all three channels.
    pub const fn splat(v: f32) -> Self {
        Color { r: v, g: v, b: v }
    }

    /// The largest channel.
    pub fn max_component(self) -> f32 {
        self.r.max(self.g).max(self.b)
    }

    /// Rec. 709 luminance (Y of linear sRGB).
    pub fn luminance(self) -> f32 {
        0.2126 * self.r + 0.7152 * self.g + 0.0722 * self.b
    }

    /// True when every channel is exactly zero.
    pub fn is_black(self) -> bool {
        self.r == 0.0 && self.g == 0.0 && self.b == 0.0
    }

    /// True when every channel is finite (no NaN or infinity).
    pub fn is_finite(self) -> bool {
        self.r.is_finite() && self.g.is_finite() && self.b.is_finite()
    }

    /// Channel-wise linear interpolation `self·(1−t) + other·t`.
    pub fn lerp(self, other: Color, t: f32) -> Color {
        self * (1.0 - t) + other * t
    }

    /// Applies `f` to each channel.
    pub fn map(self, f: impl Fn(f32) -> f32) -> Color {
        Color::new(f(self.r), f(self.g), f(self.b))
    }

    /// The channels as an array `[r, g, b]`.
    pub fn to_array(self) -> [f32; 3] {
        [self.r, self.g, self.b]
    }
}

impl From<[f32; 3]> for Color {
    fn from(a: [f32; 3]) -> Self {
        Color::new(a[0], a[1], a[2])
    }
}

impl Add for Color {
    type Output = Color;
    fn add(self, o: Color) -> Color {
        Color::new(self.r + o.r, self.g + o.g, self.b + o.b)
    }
}
impl AddAssign for Color {
    fn add_assign(&mut self, o: Color) {
        *self = *self + o;
    }
}
impl Sub for Color {
    type Output = Color;
    fn sub(self, o: Color) -> Color {
        Color::new(self.r - o.r, self.g - o.g, self.b - o.b)
    }
}
impl Mul for Color {
    type Output = Color;
    fn mul(self, o: Color) -> Color {
        Color::new(self.r * o.r, self.g * o.g, self.b * o.b)
    }
}
impl MulAssign for Color {
    fn mul_assign(&mut self, o: Color) {
        *self = *self * o;
    }
}
impl Mul<f32> for Color {
    type Output = Color;
    fn mul(self, s: f32) -> Color {
        Color::new(self.r * s, self.g * s, self.b * s)
    }
}
impl Mul<Color> for f32 {
    type Output = Color;
    fn mul(self, c: Color) -> Color {
        c * self
    }
}
impl MulAssign<f32> for Color {
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl Div<f32> for Color {
    type Output = Color;
    fn div(self, s: f32) -> Color {
        Color::new(self.r / s, self.g / s, self.b / s)
    }
}
impl DivAssign<f32> for Color {
    fn div_assign(&mut self, s: f32) {
        *self = *self / s;
    }
}
impl Index<usize> for Color {
    type Output = f32;
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.r,
            1 => &self.g,
            2 => &self.b,
            _ => panic!("Color index {i} out of range 0..3"),
        }
    }
}

impl fmt::Display for Color {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "({}, {}, {})", self.r, self.g, self.b)
    }
}
impl fmt::Debug for Color {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Color({}, {}, {})", self.r, self.g, self.b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_component_wise() {
        let a = Color::new(1.0, 0.0, 0.0);
        let b = Color::new(0.3, 0.9, 0.4);
        assert_eq!(a * b, Color::new(0.3, 0.0, 0.0));
        assert_eq!((a + b) / 2.0, Color::new(0.65, 0.45, 0.2));
        assert_eq!(b - b, Color::BLACK);
        assert_eq!(2.0 * Color::splat(0.5), Color::WHITE);
    }

    #[test]
    fn prints_readably() {
        assert_eq!(format!("{}", Color::new(1.0, 0.5, 0.25)), "(1, 0.5, 0.25)");
        assert_eq!(format!("{:?}", Color::splat(0.0)), "Color(0, 0, 0)");
    }
}
