//! Complex space vectors, the Clarke and Park transforms and angle wrapping (docs/design.md §2).
//!
//! Owns the coordinate conventions every other controller block uses; holds no state and
//! must not depend on any other controller block.

use serde::{Deserialize, Serialize};

use std::ops::{Add, AddAssign, Mul, Neg, Sub};

/// √3, used by the Clarke transform (docs/design.md §2).
const SQRT3: f64 = 1.732_050_807_568_877_2;

/// A space vector `re + j·im`: (α, β) in the stationary frame or (d, q) in a rotating one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cplx {
    /// Real part: α or d component.
    pub re: f64,
    /// Imaginary part: β or q component.
    pub im: f64,
}

impl Cplx {
    /// The zero vector.
    pub const ZERO: Cplx = Cplx { re: 0.0, im: 0.0 };

    /// Vector from its two components.
    pub const fn new(re: f64, im: f64) -> Cplx {
        Cplx { re, im }
    }

    /// Unit vector `e^{jθ}`.
    pub fn expj(theta: f64) -> Cplx {
        let (s, c) = csifoc_math::sin_cos(theta);
        Cplx { re: c, im: s }
    }

    /// Magnitude `|x|`, as `sqrt(re² + im²)`: the controller's vectors are bounded (its
    /// inputs are range-checked, |i| ≤ 1e4 A, |v| ≤ 1e5 V, and its gains and limits have
    /// declared ranges), far from where the squares could overflow or underflow, so it
    /// needs no `hypot` (several times slower). An overflow at the very edge of the
    /// ranges gives a non-finite output, which the controller turns into its
    /// `NonFinite` fault.
    #[inline]
    pub fn norm(self) -> f64 {
        (self.re * self.re + self.im * self.im).sqrt()
    }

    /// Squared magnitude `|x|²`.
    pub fn norm_sqr(self) -> f64 {
        self.re * self.re + self.im * self.im
    }

    /// Argument in (−π, π].
    pub fn arg(self) -> f64 {
        csifoc_math::atan2(self.im, self.re)
    }

    /// Complex conjugate.
    pub fn conj(self) -> Cplx {
        Cplx { re: self.re, im: -self.im }
    }

    /// Multiplication by `j` (rotation by +90°).
    pub fn mul_j(self) -> Cplx {
        Cplx { re: -self.im, im: self.re }
    }

    /// Scales the vector by a real factor.
    pub fn scale(self, k: f64) -> Cplx {
        Cplx { re: self.re * k, im: self.im * k }
    }

    /// Real part of `self · conj(other)`, i.e. the dot product of the two vectors.
    pub fn dot(self, other: Cplx) -> f64 {
        self.re * other.re + self.im * other.im
    }

    /// True when both components are finite.
    pub fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }

    /// Limits the magnitude to `max` keeping the direction; returns the vector and
    /// whether it had to be limited.
    pub fn limit(self, max: f64) -> (Cplx, bool) {
        let n = self.norm();
        if n > max { (self.scale(max / n), true) } else { (self, false) }
    }
}

impl Add for Cplx {
    type Output = Cplx;
    fn add(self, o: Cplx) -> Cplx {
        Cplx { re: self.re + o.re, im: self.im + o.im }
    }
}

impl AddAssign for Cplx {
    fn add_assign(&mut self, o: Cplx) {
        self.re += o.re;
        self.im += o.im;
    }
}

impl Sub for Cplx {
    type Output = Cplx;
    fn sub(self, o: Cplx) -> Cplx {
        Cplx { re: self.re - o.re, im: self.im - o.im }
    }
}

impl Neg for Cplx {
    type Output = Cplx;
    fn neg(self) -> Cplx {
        Cplx { re: -self.re, im: -self.im }
    }
}

impl Mul for Cplx {
    type Output = Cplx;
    fn mul(self, o: Cplx) -> Cplx {
        Cplx { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
}

impl Mul<f64> for Cplx {
    type Output = Cplx;
    fn mul(self, k: f64) -> Cplx {
        self.scale(k)
    }
}

/// Amplitude-invariant Clarke transform (docs/design.md §2):
/// `x_α = (2x_a − x_b − x_c)/3`, `x_β = (x_b − x_c)/√3`.
pub fn clarke(a: f64, b: f64, c: f64) -> Cplx {
    Cplx { re: (2.0 * a - b - c) / 3.0, im: (b - c) / SQRT3 }
}

/// Inverse Clarke transform without common mode: `x_a = x_α`,
/// `x_b = −x_α/2 + √3/2 x_β`, `x_c = −x_α/2 − √3/2 x_β`.
pub fn inv_clarke(x: Cplx) -> (f64, f64, f64) {
    let h = 0.5 * SQRT3 * x.im;
    (x.re, -0.5 * x.re + h, -0.5 * x.re - h)
}

/// Park transform with the rotation `rot = e^{jθ}` (docs/design.md §2):
/// `x_d = x_α cosθ + x_β sinθ`, `x_q = −x_α sinθ + x_β cosθ`, i.e. `x·e^{−jθ}`.
pub fn park(x: Cplx, rot: Cplx) -> Cplx {
    x * rot.conj()
}

/// Inverse Park transform with the rotation `rot = e^{jθ}`: `x_αβ = x_dq·e^{jθ}`.
pub fn inv_park(x: Cplx, rot: Cplx) -> Cplx {
    x * rot
}

/// Wraps an angle to [−π, π) (docs/design.md §2 output convention).
pub use csifoc_math::wrap;

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn clarke_matches_hand_values() {
        // a = 1, b = c = −1/2 is a unit vector on the α axis.
        let x = clarke(1.0, -0.5, -0.5);
        assert!(close(x.re, 1.0) && close(x.im, 0.0));
        // a = 0, b = √3/2, c = −√3/2 is a unit vector on the β axis.
        let x = clarke(0.0, 0.5 * SQRT3, -0.5 * SQRT3);
        assert!(close(x.re, 0.0) && close(x.im, 1.0));
        // A pure common mode vanishes.
        let x = clarke(3.0, 3.0, 3.0);
        assert!(close(x.re, 0.0) && close(x.im, 0.0));
    }

    #[test]
    fn inverse_clarke_round_trips_without_common_mode() {
        let (a, b, c) = inv_clarke(Cplx::new(0.3, -1.7));
        assert!(close(a + b + c, 0.0));
        let x = clarke(a, b, c);
        assert!(close(x.re, 0.3) && close(x.im, -1.7));
    }

    #[test]
    fn park_matches_hand_values() {
        // α = 1 seen from a frame at +90° lies on −q.
        let x = park(Cplx::new(1.0, 0.0), Cplx::expj(PI / 2.0));
        assert!(close(x.re, 0.0) && close(x.im, -1.0));
        // docs/design.md §2 formulas at θ = 30°.
        let th = PI / 6.0;
        let (s, c) = th.sin_cos();
        let x = park(Cplx::new(2.0, 5.0), Cplx::expj(th));
        assert!(close(x.re, 2.0 * c + 5.0 * s));
        assert!(close(x.im, -2.0 * s + 5.0 * c));
        let back = inv_park(x, Cplx::expj(th));
        assert!(close(back.re, 2.0) && close(back.im, 5.0));
    }

    #[test]
    fn back_emf_of_design_convention_lies_on_q_axis() {
        // e_αβ = ω ψ (−sin θ, cos θ) is +q in the rotor frame.
        let th: f64 = 1.234;
        let e = Cplx::new(-th.sin(), th.cos()).scale(100.0);
        let x = park(e, Cplx::expj(th));
        assert!(x.re.abs() < 1e-12 && close(x.im, 100.0));
    }

    #[test]
    fn wrap_maps_to_half_open_interval() {
        assert!(close(wrap(0.5), 0.5));
        assert_eq!(wrap(PI), -PI);
        assert_eq!(wrap(-PI), -PI);
        assert!(close(wrap(3.0 * PI + 0.1), -PI + 0.1));
        assert!(close(wrap(-7.0), -7.0 + TAU));
        for k in -50..50 {
            let w = wrap(k as f64 * 0.77);
            assert!((-PI..PI).contains(&w));
        }
        assert!(wrap(f64::NAN).is_nan());
    }
}
