//! The measurement chain of the surface outputs (i_a, i_b, i_c, v_a, v_b, v_c, i_dc): per
//! channel y = ADC((1 + g)·x + o + σ·n) — the channel's gain error g and offset o, then
//! additive Gaussian noise, then a bipolar ADC. Never applied to the state or to the truth
//! outputs.
//!
//! The noise is counter based, so it is a pure function of (seed, sample, channel) and the
//! plant keeps only the sample counter: key = SplitMix64(SplitMix64(SplitMix64(seed) ⊕
//! sample) ⊕ channel), and one standard normal sample drawn by the ziggurat method
//! (Marsaglia and Tsang, 256 layers) from the SplitMix64 stream seeded with the key. Its
//! first word w picks the layer (w mod 256), the sign (bit 8) and u = ⌊w/2¹¹⌋·2⁻⁵³ ∈ [0, 1);
//! x = u·x_i is accepted when it lies inside the layer's rectangle (99 % of the draws);
//! otherwise the wedge or, in the base layer, the tail beyond R = 3.654… is sampled exactly
//! with further words. The layers' table is computed once through the pure-Rust libm, so
//! every platform computes the same bits.
//!
//! Owns: the generator, [`Channel`], [`Calibration`], [`quantize`], [`measure`]. Must not touch: the state equations,
//! FMI.

use std::sync::OnceLock;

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

/// The noise key of one sample, SplitMix64(SplitMix64(seed) ⊕ sample), shared by its channels.
#[derive(Clone, Copy, Debug)]
pub(super) struct SampleKey(u64);

impl SampleKey {
    pub(super) fn new(seed: u32, sample: u64) -> Self {
        SampleKey(splitmix64(splitmix64(u64::from(seed)) ^ sample))
    }

    /// One standard normal sample of `channel` (module doc).
    pub(super) fn gaussian(self, channel: Channel) -> f64 {
        ziggurat(Stream(splitmix64(self.0 ^ channel as u64)))
    }
}

/// One standard normal sample for (seed, sample, channel) (module doc).
#[cfg(test)]
pub(super) fn gaussian(seed: u32, sample: u64, channel: Channel) -> f64 {
    SampleKey::new(seed, sample).gaussian(channel)
}

/// The SplitMix64 generator: each word is SplitMix64 of the state, which then advances by
/// the golden gamma.
struct Stream(u64);

impl Stream {
    fn word(&mut self) -> u64 {
        let w = splitmix64(self.0);
        self.0 = self.0.wrapping_add(GOLDEN_GAMMA);
        w
    }

    /// ⌊w/2¹¹⌋·2⁻⁵³ ∈ [0, 1).
    fn unit(&mut self) -> f64 {
        (self.word() >> MANTISSA_SHIFT) as f64 * TWO_POW_MINUS_53
    }

    /// (⌊w/2¹¹⌋ + 1)·2⁻⁵³ ∈ (0, 1], whose logarithm is finite.
    fn unit_open_at_zero(&mut self) -> f64 {
        ((self.word() >> MANTISSA_SHIFT) + 1) as f64 * TWO_POW_MINUS_53
    }
}

/// Layers of the ziggurat.
const LAYERS: usize = 256;
/// Right edge R of the base layer, where the tail begins, and the area V of every layer
/// under f(x) = exp(−x²/2) (Marsaglia and Tsang's constants for 256 layers).
const ZIGGURAT_R: f64 = 3.654_152_885_361_009;
const ZIGGURAT_V: f64 = 4.928_673_233_99e-3;
/// The bits of a word below the uniform's 53: the layer (8 bits) and the sign.
const LAYER_MASK: u64 = (LAYERS as u64) - 1;
const SIGN_BIT: u64 = LAYERS as u64;

/// The layers' right edges x_0 = V/f(R) (the base layer's rectangle and tail as one
/// width), x_1 = R, f(x_{i+1}) = f(x_i) + V/x_i, x_256 = 0, and f_i = f(x_i).
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

/// f(x) = exp(−x²/2), the unnormalized density.
fn density(x: f64) -> f64 {
    libm::exp(-0.5 * x * x)
}

fn table() -> &'static Ziggurat {
    static TABLE: OnceLock<Ziggurat> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        x[0] = ZIGGURAT_V / density(ZIGGURAT_R);
        x[1] = ZIGGURAT_R;
        for i in 1..LAYERS - 1 {
            x[i + 1] = (-2.0 * libm::log(ZIGGURAT_V / x[i] + density(x[i]))).sqrt();
        }
        x[LAYERS] = 0.0;
        let f = x.map(density);
        Ziggurat { x, f }
    })
}

/// One standard normal sample from `s` by the ziggurat method (module doc).
fn ziggurat(mut s: Stream) -> f64 {
    let z = table();
    loop {
        let w = s.word();
        let i = (w & LAYER_MASK) as usize;
        let sign = if w & SIGN_BIT == 0 { 1.0 } else { -1.0 };
        let x = (w >> MANTISSA_SHIFT) as f64 * TWO_POW_MINUS_53 * z.x[i];
        if x < z.x[i + 1] {
            return sign * x; // inside the layer's rectangle
        }
        if i == 0 {
            // the tail beyond R (Marsaglia 1964): R + a with a ~ Exp(R), kept with
            // probability exp(−a²/2)
            loop {
                let a = -libm::log(s.unit_open_at_zero()) / ZIGGURAT_R;
                let b = -libm::log(s.unit_open_at_zero());
                if 2.0 * b > a * a {
                    return sign * (ZIGGURAT_R + a);
                }
            }
        }
        // the wedge between f(x_i) and f(x_{i+1}) (x_i < x_{i+1} in density)
        if z.f[i] + s.unit() * (z.f[i + 1] - z.f[i]) < density(x) {
            return sign * x;
        }
    }
}

/// Bipolar mid-tread ADC of `bits` bits over [−fs, fs]: 2^bits codes
/// −2^(bits−1) … 2^(bits−1) − 1 of width q = fs/2^(bits−1), x ↦ q·clamp(round(x/q)) (round
/// half away from zero); `bits` = 0 is an ideal sensor (x unchanged).
pub(super) fn quantize(x: f64, fs: f64, bits: u32) -> f64 {
    if bits == 0 {
        return x;
    }
    let half_codes = f64::from(1u32 << (bits - 1)); // 2^(bits−1) ≤ 2²³
    let q = fs / half_codes;
    // clamping before rounding gives the same code (every value beyond a clamped end rounds
    // to or past it) and keeps |y| small enough for the integer truncation
    let y = (x / q).clamp(-half_codes - 1.0, half_codes);
    round_half_away(y).clamp(-half_codes, half_codes - 1.0) * q
}

/// `y.round()` (half away from zero, the sign of zero kept) for |y| < 2⁶³ or NaN, without
/// a call to the library's `round`: the truncation t is exact, and so is y − t.
fn round_half_away(y: f64) -> f64 {
    if y.is_nan() {
        return y;
    }
    let t = ((y as i64) as f64).copysign(y);
    let d = y - t;
    if d >= 0.5 {
        t + 1.0
    } else if d <= -0.5 {
        t - 1.0
    } else {
        t
    }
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
