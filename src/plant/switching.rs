//! Space-vector modulation of the switched CSI: the active vectors, the sector and dwell
//! fractions of a reference m_αβ, the symmetric 7-segment sequence of a switching period and
//! the period latch kept in the plant state.
//!
//! Active vector I_k (k = 0..5): upper switch of leg x and lower switch of leg y conducting,
//! in amplitude-invariant αβ per unit i_dc of magnitude 2/√3 at k·60° − 30°: I_0 = (a+, b−),
//! I_1 = (a+, c−), I_2 = (b+, c−), I_3 = (b+, a−), I_4 = (c+, a−), I_5 = (c+, b−). The zero
//! (bypass) vector carries no inverter current. Sector k holds the angles φ ∈ [k·60° − 30°,
//! k·60° + 30°) (φ in [−30°, 330°)); with θ_s = φ − (k·60° − 30°): d1 = |m| sin(60° − θ_s) for
//! I_k, d2 = |m| sin θ_s for I_{k+1}, d0 = 1 − d1 − d2 for the zero vector, so that
//! d1 I_k + d2 I_{k+1} = m_αβ. A period is Z (d0/4) · I_k (d1/2) · I_{k+1} (d2/2) · Z (d0/2) ·
//! I_{k+1} (d2/2) · I_k (d1/2) · Z (d0/4), each times T_sw.
//!
//! Owns: [`Dwell`], [`Switching`], [`ACTIVE`], the sequence. Must not touch: the state
//! equations (`model.rs` integrates each segment), FMI.

use serde::{Deserialize, Serialize};

/// 1/√3 and 2/√3.
const INV_SQRT_3: f64 = 0.577_350_269_189_625_8;
const TWO_OVER_SQRT_3: f64 = 1.154_700_538_379_251_5;
/// √3/2 = cos 30°, and sin 30°.
const COS_30: f64 = 0.866_025_403_784_438_6;
const SIN_30: f64 = 0.5;

/// Number of active vectors (and sectors).
const SECTORS: usize = 6;

/// Segments of a switching period.
pub(super) const SEGMENTS: usize = 7;

/// The active vectors I_k (α, β) per unit i_dc: 2/√3 at k·60° − 30°.
pub(super) const ACTIVE: [(f64, f64); SECTORS] = [
    (1.0, -INV_SQRT_3),      // I_0 = (a+, b−) at −30°
    (1.0, INV_SQRT_3),       // I_1 = (a+, c−) at 30°
    (0.0, TWO_OVER_SQRT_3),  // I_2 = (b+, c−) at 90°
    (-1.0, INV_SQRT_3),      // I_3 = (b+, a−) at 150°
    (-1.0, -INV_SQRT_3),     // I_4 = (c+, a−) at 210°
    (0.0, -TWO_OVER_SQRT_3), // I_5 = (c+, b−) at 270°
];

/// The zero (bypass) vector.
const ZERO: (f64, f64) = (0.0, 0.0);

/// Number of switching vectors: the zero vector and the six active ones.
pub(super) const VECTORS: usize = SECTORS + 1;

/// The switching vectors by index ([`Dwell::vectors`]): the zero vector, then I_0 … I_5.
const BY_INDEX: [(f64, f64); VECTORS] = [ZERO, ACTIVE[0], ACTIVE[1], ACTIVE[2], ACTIVE[3], ACTIVE[4], ACTIVE[5]];

/// The switching vector of index `k` ([`Dwell::vectors`]): the zero vector for 0, I_{k−1} else.
#[inline(always)]
pub(super) fn switch_vector(k: usize) -> (f64, f64) {
    BY_INDEX[k]
}

/// Sector and dwell fractions of one switching period (latched at its start).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Dwell {
    /// Sector k (0..5): the period uses I_k and I_{k+1 mod 6}.
    pub(super) sector: u8,
    /// d0 (zero vector), d1 (I_k), d2 (I_{k+1}); d0 + d1 + d2 = 1.
    pub(super) d0: f64,
    pub(super) d1: f64,
    pub(super) d2: f64,
}

impl Dwell {
    /// The whole period on the zero vector (m = 0).
    pub(super) const IDLE: Dwell = Dwell { sector: 0, d0: 1.0, d1: 0.0, d2: 0.0 };

    /// Sector and dwell fractions of the reference m_αβ (|m| ≤ 1, as `modulation` limits it).
    pub(super) fn of(m_alpha: f64, m_beta: f64) -> Dwell {
        if m_alpha == 0.0 && m_beta == 0.0 {
            return Dwell::IDLE;
        }
        // Sector k holds φ in [k·60° − 30°, k·60° + 30°): which side of the lines at 30°/210°
        // (g30), 90°/270° (m_α) and 150°/330° (g150) m is on, no angle needed. (A reference
        // that rounding puts on the other side of a boundary gives the same sequence: there
        // the first or the second dwell fraction is 0.)
        let g30 = COS_30 * m_beta - SIN_30 * m_alpha; // > 0: φ in (30°, 210°)
        let g150 = COS_30 * m_beta + SIN_30 * m_alpha; // > 0: φ in (−30°, 150°)
        let k = if g30 >= 0.0 && m_alpha > 0.0 {
            1
        } else if m_alpha <= 0.0 && g150 > 0.0 {
            2
        } else if g150 <= 0.0 && g30 > 0.0 {
            3
        } else if g30 <= 0.0 && m_alpha < 0.0 {
            4
        } else if m_alpha >= 0.0 && g150 < 0.0 {
            5
        } else {
            0
        };
        // m rotated by −(k·60° − 30°) onto I_k's direction u: (|m| cos θ_s, |m| sin θ_s)
        let (u_alpha, u_beta) = (ACTIVE[k].0 * COS_30, ACTIVE[k].1 * COS_30);
        let along = m_alpha * u_alpha + m_beta * u_beta;
        let across = u_alpha * m_beta - u_beta * m_alpha;
        // d1 = |m| sin(60° − θ_s) = cos 30°·|m| cos θ_s − sin 30°·|m| sin θ_s, d2 = |m| sin θ_s
        let d1 = (COS_30 * along - SIN_30 * across).max(0.0);
        let d2 = across.max(0.0);
        let d0 = (1.0 - d1 - d2).max(0.0);
        Dwell { sector: k as u8, d0, d1, d2 }
    }

    /// The 7 segments of the period: (fraction of T_sw, switching vector per unit i_dc).
    pub(super) fn segments(&self) -> [(f64, (f64, f64)); SEGMENTS] {
        let k = usize::from(self.sector) % SECTORS;
        let (first, second) = (ACTIVE[k], ACTIVE[(k + 1) % SECTORS]);
        let (z_quarter, z_half) = (0.25 * self.d0, 0.5 * self.d0);
        let (a_half, b_half) = (0.5 * self.d1, 0.5 * self.d2);
        // Z (d0/4) · I_k (d1/2) · I_{k+1} (d2/2) · Z (d0/2) · I_{k+1} (d2/2) · I_k (d1/2) · Z (d0/4)
        [
            (z_quarter, ZERO),
            (a_half, first),
            (b_half, second),
            (z_half, ZERO),
            (b_half, second),
            (a_half, first),
            (z_quarter, ZERO),
        ]
    }

    /// The switching vector of each segment as an index: 0 for the zero vector, 1 + k for I_k
    /// ([`switch_vector`]).
    pub(super) fn vectors(&self) -> [usize; SEGMENTS] {
        let k = usize::from(self.sector) % SECTORS;
        let (first, second) = (1 + k, 1 + (k + 1) % SECTORS);
        [0, first, second, 0, second, first, 0]
    }

    /// End of each segment as a fraction of T_sw (the last is exactly 1).
    pub(super) fn boundaries(&self) -> [f64; SEGMENTS] {
        let mut ends = [0.0; SEGMENTS];
        let mut sum = 0.0;
        for (end, (fraction, _)) in ends.iter_mut().zip(self.segments()) {
            sum += fraction;
            *end = sum;
        }
        ends[SEGMENTS - 1] = 1.0;
        ends
    }
}

/// The switching period the plant is in, part of its state (so a saved state resumes the
/// period with the dwell times it latched).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Switching {
    /// Index n of the latched period [n T_sw, (n + 1) T_sw) of elapsed time.
    pub(super) period: u64,
    /// Whether a period has been latched (none before the first step).
    pub(super) latched: bool,
    /// Its sector and dwell fractions.
    pub(super) dwell: Dwell,
}

impl Switching {
    /// Before the first step: nothing latched.
    pub(super) const NONE: Switching = Switching { period: 0, latched: false, dwell: Dwell::IDLE };
}
