//! The generator's random values: valid and degenerate values of every type, step sizes,
//! the per-sequence seed, and the edits of serialized state bytes (resealing, the payload's
//! offset).
//!
//! Owns: how often a degenerate value is tried. Must not touch: the FMUs, instances or the
//! oracle (values only); it uses no other module.

use csifoc::fmi2::{VarDecl, VarType};
use rand::Rng;
use rand::rngs::StdRng;
use sha2::{Digest, Sha256};

pub(super) fn pick<T: Copy>(rng: &mut StdRng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

fn sign(rng: &mut StdRng) -> f64 {
    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
}

/// A valid value for a settable variable (finite, in range, of its type).
pub(super) fn valid_value(rng: &mut StdRng, d: &VarDecl) -> f64 {
    let start = d.start.unwrap_or(0.0);
    if rng.random_bool(0.4) {
        return start;
    }
    let s = 2.0 * start.abs() + 10.0;
    let lo = d.min.unwrap_or(f64::MIN).max(start - s);
    let hi = d.max.unwrap_or(f64::MAX).min(start + s);
    match d.ty {
        VarType::Real => lo + (hi - lo) * rng.random::<f64>(),
        VarType::Integer => (lo.ceil() + ((hi.floor() - lo.ceil()) * rng.random::<f64>()).round()).clamp(lo, hi),
        VarType::Boolean => f64::from(u8::from(rng.random_bool(0.5))),
    }
}

/// A Real value that is often degenerate: NaN, ±Inf, subnormal, ±MAX, just outside the range.
pub(super) fn wild_real(rng: &mut StdRng, d: Option<&VarDecl>) -> f64 {
    let min = d.and_then(|d| d.min).unwrap_or(-1.0);
    let max = d.and_then(|d| d.max).unwrap_or(1.0);
    match rng.random_range(0..20) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => sign(rng) * 5e-324,
        4 => sign(rng) * f64::MIN_POSITIVE,
        5 => sign(rng) * f64::MAX,
        6 => sign(rng) * 1e300,
        7 => sign(rng) * 1e-300,
        8 => -0.0,
        9 => 0.0,
        10 => min,
        11 => max,
        12 => min.next_down(),
        13 => max.next_up(),
        14 => sign(rng) * 10f64.powi(rng.random_range(-20..20)),
        15 => f64::from_bits(rng.random::<u64>()),
        _ => match d {
            Some(d) => valid_value(rng, d),
            None => rng.random::<f64>(),
        },
    }
}

pub(super) fn wild_int(rng: &mut StdRng, d: &VarDecl) -> i32 {
    let min = d.min.unwrap_or(0.0) as i32;
    let max = d.max.unwrap_or(1.0) as i32;
    match rng.random_range(0..12) {
        0 => i32::MIN,
        1 => i32::MAX,
        2 => 0,
        3 => -1,
        4 => 1,
        5 => min.saturating_sub(1),
        6 => max.saturating_add(1),
        7 => min,
        8 => max,
        9 => rng.random::<i32>(),
        10 => 2,
        _ => valid_value(rng, d) as i32,
    }
}

pub(super) fn wild_bool(rng: &mut StdRng) -> i32 {
    pick(rng, &[0, 1, 1, 0, 2, -1, i32::MIN, i32::MAX])
}

/// A communication step size: mostly sensible, often degenerate.
pub(super) fn wild_h(rng: &mut StdRng) -> f64 {
    match rng.random_range(0..100) {
        0..=44 => 1e-4,
        45..=59 => 10f64.powf(rng.random_range(-6.0..-3.0)),
        60..=66 => 10f64.powf(rng.random_range(-3.0..-1.5)),
        67..=71 => 10f64.powf(rng.random_range(-12.0..-7.0)),
        72 => 0.0,
        73 => -0.0,
        74 => -1e-4,
        75 => f64::NAN,
        76 => f64::INFINITY,
        77 => f64::NEG_INFINITY,
        78 => 5e-324,
        79 => f64::MIN_POSITIVE,
        80 => 1e-300,
        81 => f64::MAX,
        82 => 1e300,
        83 => 1e9,
        84..=86 => 10f64.powf(rng.random_range(3.0..300.0)),
        87 => -f64::MAX,
        88 => f64::from_bits(rng.random::<u64>()),
        89 | 90 => 10f64.powf(rng.random_range(0.0..3.0)), // near the FMUs' work bound
        _ => 1e-4 * f64::from(rng.random_range(1..20)),
    }
}

/// Per-sequence seed: any sequence can be replayed alone from (seed, index).
pub(super) fn sequence_seed(seed: u64, index: u64) -> u64 {
    let mut x = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Recompute the SHA-256 after editing serialized state bytes (layout of src/fmi2/state.rs).
pub(super) fn reseal(bytes: &mut Vec<u8>) {
    let body = bytes.len() - 32;
    let digest = Sha256::digest(&bytes[..body]);
    bytes.truncate(body);
    bytes.extend_from_slice(&digest);
}

/// Offset of the postcard payload in serialized state bytes: magic, version, GUID length,
/// GUID, payload length.
pub(super) fn payload_at(bytes: &[u8]) -> usize {
    let guid_len = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    8 + 4 + 2 + guid_len + 8
}

pub(super) type Observation = (Option<Vec<u64>>, Vec<u8>);
