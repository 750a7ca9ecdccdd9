//! Angle arithmetic and elementary functions shared by the plant, the controller and the
//! figures.
//!
//! Owns: the one wrap to [−π, π) of docs/design.md §2, and the transcendental functions the
//! models call (`sin`, `cos`, `sin_cos`, `atan2`, `exp`). Those come from `libm`, a pure-Rust
//! port of musl's, not from the platform's C library: glibc, the Windows CRT and glibc on
//! aarch64 (and glibc's FMA and non-FMA variants on different x86_64 processors) round
//! differently in the last bit, and the FMUs promise the same trajectory, bit for bit, on
//! every platform they ship for. `sqrt` and the arithmetic operators are IEEE-exact
//! everywhere and need no replacement. Also the one matrix exponential ([`expm`], of the
//! plant's network and the controller's estimator model; fixed-size arrays, no heap).
//! Must not depend on any other module.

#![forbid(unsafe_code)]

use std::f64::consts::{PI, TAU};

mod expm;
pub use expm::{ExpmRecipe, ScaleBy, TermStep, expm};

/// Wrap an angle to [−π, π): x − 2π·floor((x + π)/(2π)), with the interval ends guarded
/// against rounding. NaN stays NaN.
pub fn wrap(x: f64) -> f64 {
    if (-PI..PI).contains(&x) {
        return x;
    }
    let r = x - TAU * ((x + PI) / TAU).floor();
    if r >= PI {
        r - TAU
    } else if r < -PI {
        r + TAU
    } else {
        r
    }
}

/// sin x, the same bits on every platform.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// cos x, the same bits on every platform.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// (sin x, cos x), the same bits on every platform.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// The angle of (x, y) in (−π, π], the same bits on every platform.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

/// eˣ, the same bits on every platform.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}
