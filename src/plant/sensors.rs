//! The measurement chain of the surface outputs (i_a, i_b, i_c, v_a, v_b, v_c, i_dc): per
//! channel y = ADC((1 + g)·x + o + σ·n) — the channel's gain error g and offset o, then
//! additive Gaussian noise, then a bipolar ADC. Never applied to the state or to the truth
//! outputs.
//!
//! The noise is counter based, so it is a pure function of (seed, sample, channel) and the
//! plant keeps only the sample counter: key = SplitMix64(SplitMix64(SplitMix64(seed) ⊕
//! sample) ⊕ channel), u₁ = (⌊key/2¹¹⌋ + 1)·2⁻⁵³ ∈ (0, 1], u₂ = ⌊SplitMix64(key)/2¹¹⌋·2⁻⁵³ ∈
//! [0, 1), and one standard normal sample √(−2 ln u₁)·cos(2π u₂) (Box–Muller, through the
//! pure-Rust libm so every platform computes the same bits).
//!
//! Owns: the generator, [`Channel`], [`Calibration`], [`quantize`], [`measure`]. Must not touch: the state equations,
//! FMI.

use std::f64::consts::TAU;

/// SplitMix64's increment (the golden ratio times 2⁶⁴).
const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
/// SplitMix64's two multipliers (Stafford's variant 13).
const MIX_1: u64 = 0xBF58_476D_1CE4_E5B9;
const MIX_2: u64 = 0x94D0_49BB_1331_11EB;
/// Bits dropped to keep a 53-bit mantissa, and 2⁻⁵³.
const MANTISSA_SHIFT: u32 = 11;
const TWO_POW_MINUS_53: f64 = 1.0 / 9_007_199_254_740_992.0;

/// The measured outputs, in channel order (the channel enters the noise key).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Channel {
    /// i_a, i_b, i_c (A).
    IA = 0,
    IB = 1,
    IC = 2,
    /// v_a, v_b, v_c (V).
    VA = 3,
    VB = 4,
    VC = 5,
    /// i_dc (A).
    IDc = 6,
}

/// SplitMix64's output function of `x` (one step of the generator from state x).
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(MIX_1);
    z = (z ^ (z >> 27)).wrapping_mul(MIX_2);
    z ^ (z >> 31)
}

/// One standard normal sample for (seed, sample, channel) (module doc).
pub(super) fn gaussian(seed: u32, sample: u64, channel: Channel) -> f64 {
    let key = splitmix64(splitmix64(splitmix64(u64::from(seed)) ^ sample) ^ channel as u64);
    // u₁ ∈ (0, 1] (ln u₁ finite), u₂ ∈ [0, 1)
    let u1 = ((key >> MANTISSA_SHIFT) + 1) as f64 * TWO_POW_MINUS_53;
    let u2 = (splitmix64(key) >> MANTISSA_SHIFT) as f64 * TWO_POW_MINUS_53;
    // Box–Muller: √(−2 ln u₁) cos(2π u₂)
    (-2.0 * libm::log(u1)).sqrt() * csifoc_math::cos(TAU * u2)
}

/// Bipolar mid-tread ADC of `bits` bits over [−fs, fs]: 2^bits codes
/// −2^(bits−1) … 2^(bits−1) − 1 of width q = fs/2^(bits−1), x ↦ q·clamp(round(x/q)) (round
/// half away from zero); `bits` = 0 is an ideal sensor (x unchanged).
pub(super) fn quantize(x: f64, fs: f64, bits: u32) -> f64 {
    if bits == 0 {
        return x;
    }
    let half_codes = f64::from(2u32.pow(bits - 1)); // 2^(bits−1) ≤ 2²³
    let q = fs / half_codes;
    (x / q).round().clamp(-half_codes, half_codes - 1.0) * q
}

/// The static error of one sensor channel: gain error g (0.02 = +2 %) and offset o, in the
/// channel's unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Calibration {
    /// g (–).
    pub gain_error: f64,
    /// o (A or V).
    pub offset: f64,
}

impl Calibration {
    /// (1 + g)·x + o, each term only where it is not zero, so g = o = 0 leaves x's bits alone
    /// (−0.0 + 0.0 would be +0.0).
    fn apply(self, x: f64) -> f64 {
        let scaled = if self.gain_error != 0.0 { (1.0 + self.gain_error) * x } else { x };
        if self.offset != 0.0 { scaled + self.offset } else { scaled }
    }
}

/// One measurement y = ADC((1 + g)·x + o + σ·n): gain error and offset first, then the noise
/// (σ > 0 only, so σ = 0 leaves the bits alone), then the ADC.
pub(super) fn measure(x: f64, cal: Calibration, sigma: f64, noise: impl FnOnce() -> f64, fs: f64, bits: u32) -> f64 {
    let calibrated = cal.apply(x);
    let noisy = if sigma > 0.0 { calibrated + sigma * noise() } else { calibrated };
    quantize(noisy, fs, bits)
}
