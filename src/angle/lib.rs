//! Angle arithmetic shared by the plant, the controller and the figures.
//!
//! Owns: the one wrap to [−π, π) of DESIGN.md §2. Must not depend on any other module.

#![forbid(unsafe_code)]

use std::f64::consts::{PI, TAU};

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
