//! The constant linear part of the plant — the output filter and cable network of one αβ
//! axis (docs/design.md §3) — and the coefficients of the exponential integrator built on it.
//!
//! Per axis the network is `dz/dt = A z + forcing`, with
//! - series cable, z = (v, i_s): `C_o dv/dt = −i_s`, `(L_c + L_s) di_s/dt = v − (R_c + R_s) i_s`;
//! - π cable, z = (v, i_s, v_m, i_m): `(C_o + C_c/2) dv/dt = −i_s`,
//!   `L_c di_s/dt = v − R_c i_s − v_m`, `(C_c/2) dv_m/dt = i_s − i_m`,
//!   `L_s di_m/dt = v_m − R_s i_m`;
//!
//! and the forcing (inverter current `i_w` into the filter node, back-EMF `e` on the motor
//! branch) is handled explicitly by the integrator in `model/stepper.rs`. α and β share `A`.
//!
//! Owns: `NET` (the largest block size), [`network_matrix`], [`EtdCoeffs`] and the recipe
//! of the matrix exponential they are computed with (`csifoc_math::expm`: scaling and
//! squaring of a Taylor series, exact to rounding for these small, well-scaled matrices).
//! Must not touch: the nonlinear equations, the regimes, FMI.

use super::params::{CableModel, PlantParams};
use csifoc_math::{self as math, ExpmRecipe, ScaleBy, TermStep};

/// Largest network block (π cable: v, i_s, v_m, i_m); the series cable uses the top-left 2×2.
pub(super) const NET: usize = 4;

/// A network-sized square matrix, row-major.
pub(super) type Block = [[f64; NET]; NET];

/// Number of network states per axis of a cable model.
pub(super) fn network_size(model: CableModel) -> usize {
    match model {
        CableModel::Series => 2,
        CableModel::Pi => 4,
    }
}

/// The per-axis network matrix `A` (top-left `network_size` × `network_size` block used).
pub(super) fn network_matrix(p: &PlantParams) -> Block {
    let mut a = [[0.0; NET]; NET];
    match p.cable_model {
        CableModel::Series => {
            let l_loop = p.l_c + p.l_s;
            // C_o dv/dt = −i_s
            a[0][1] = -1.0 / p.c_o;
            // (L_c + L_s) di_s/dt = v − (R_c + R_s) i_s
            a[1][0] = 1.0 / l_loop;
            a[1][1] = -(p.r_c + p.r_s) / l_loop;
        }
        CableModel::Pi => {
            let half_c_c = 0.5 * p.c_c; // C_c/2 at each end
            // (C_o + C_c/2) dv/dt = −i_s
            a[0][1] = -1.0 / (p.c_o + half_c_c);
            // L_c di_s/dt = v − R_c i_s − v_m
            a[1][0] = 1.0 / p.l_c;
            a[1][1] = -p.r_c / p.l_c;
            a[1][2] = -1.0 / p.l_c;
            // (C_c/2) dv_m/dt = i_s − i_m
            a[2][1] = 1.0 / half_c_c;
            a[2][3] = -1.0 / half_c_c;
            // L_s di_m/dt = v_m − R_s i_m
            a[3][2] = 1.0 / p.l_s;
            a[3][3] = -p.r_s / p.l_s;
        }
    }
    a
}

/// Coefficients of one exponential Runge–Kutta step of length `h` (Krogstad's ETDRK4-B)
/// for `dz/dt = A z + n(t)`, with φ₁(x) = (eˣ − 1)/x, φ₂ = (eˣ − 1 − x)/x², φ₃ = (eˣ − 1 − x − x²/2)/x³:
/// - stages: `a = E½ z + Q n(z)`, `b = E½ z + Q n(a)`, `c = E½ a + Q (2 n(b) − n(z))`;
/// - step: `z⁺ = E z + F₁ n(z) + F₂ (n(a) + n(b)) + F₃ n(c)`;
///
/// with E = e^{hA}, E½ = e^{hA/2}, Q = (h/2) φ₁(hA/2), F₁ = h(φ₁ − 3φ₂ + 4φ₃)(hA),
/// F₂ = 2h(φ₂ − 2φ₃)(hA), F₃ = h(4φ₃ − φ₂)(hA). For A = 0 this is classic RK4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct EtdCoeffs {
    pub(super) e: Block,
    pub(super) e_half: Block,
    pub(super) q: Block,
    pub(super) f1: Block,
    pub(super) f2: Block,
    pub(super) f3: Block,
    /// Krogstad's stages: h φ₂(hA/2), h φ₁(hA), 2h φ₂(hA).
    pub(super) r2: Block,
    pub(super) p1: Block,
    pub(super) p2: Block,
}

impl EtdCoeffs {
    /// The coefficients for step length `h` of the `n`×`n` top-left block of `a`.
    pub(super) fn new(a: &Block, n: usize, h: f64) -> EtdCoeffs {
        let scaled = |s: f64| -> Block {
            let mut m = [[0.0; NET]; NET];
            for i in 0..n {
                for j in 0..n {
                    m[i][j] = s * a[i][j];
                }
            }
            m
        };
        let [e_half, phi1_half, phi2_half, _] = phi_functions(&scaled(0.5 * h), n);
        let [e, phi1, phi2, phi3] = phi_functions(&scaled(h), n);
        let mut c = EtdCoeffs {
            e: [[0.0; NET]; NET],
            e_half: [[0.0; NET]; NET],
            q: [[0.0; NET]; NET],
            f1: [[0.0; NET]; NET],
            f2: [[0.0; NET]; NET],
            f3: [[0.0; NET]; NET],
            r2: [[0.0; NET]; NET],
            p1: [[0.0; NET]; NET],
            p2: [[0.0; NET]; NET],
        };
        for i in 0..n {
            for j in 0..n {
                c.e[i][j] = e[i][j];
                c.e_half[i][j] = e_half[i][j];
                c.q[i][j] = 0.5 * h * phi1_half[i][j];
                c.f1[i][j] = h * (phi1[i][j] - 3.0 * phi2[i][j] + 4.0 * phi3[i][j]);
                c.f2[i][j] = 2.0 * h * (phi2[i][j] - 2.0 * phi3[i][j]);
                c.f3[i][j] = h * (4.0 * phi3[i][j] - phi2[i][j]);
                c.r2[i][j] = h * phi2_half[i][j];
                c.p1[i][j] = h * phi1[i][j];
                c.p2[i][j] = 2.0 * h * phi2[i][j];
            }
        }
        c
    }
}

/// e^X, φ₁(X), φ₂(X), φ₃(X) of a network block.
const BLOCKS: usize = 4;
/// The side of the block matrix [`phi_functions`] exponentiates.
const WIDE: usize = BLOCKS * NET;

/// The plant's recipe for [`math::expm`]: scale to ‖Y‖₁ ≤ 1/2, then 20 Taylor terms — the
/// remainder is below 0.5²¹/21! ≈ 1e-26, far under double rounding.
const EXPM: ExpmRecipe =
    ExpmRecipe { scale_by: ScaleBy::OneNorm, scaled_norm: 0.5, terms: 20, step: TermStep::TimesReciprocal };

/// e^X, φ₁(X), φ₂(X), φ₃(X) of the top-left n×n block of X, read off the exponential of
/// the block matrix [[X, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]], whose first
/// block row is [e^X, φ₁(X), φ₂(X), φ₃(X)].
fn phi_functions(x: &Block, n: usize) -> [Block; BLOCKS] {
    let size = BLOCKS * n;
    let mut w = [[0.0; WIDE]; WIDE];
    for i in 0..n {
        w[i][..n].copy_from_slice(&x[i][..n]);
        for b in 1..BLOCKS {
            // identity in block (b − 1, b)
            w[(b - 1) * n + i][b * n + i] = 1.0;
        }
    }
    let ew = math::expm(&w, size, EXPM);
    std::array::from_fn(|b| {
        let mut m = [[0.0; NET]; NET];
        for i in 0..n {
            m[i][..n].copy_from_slice(&ew[i][b * n..b * n + n]);
        }
        m
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_of_a_rotation_and_a_decay_is_exact() {
        // X = [[0, −w], [w, 0]] t: a rotation by w t.
        let w = 3.7;
        let e = math::expm(&[[0.0, -w], [w, 0.0]], 2, EXPM);
        let want = [w.cos(), -w.sin(), w.sin(), w.cos()];
        for (a, b) in e.iter().flatten().zip(want) {
            assert!((a - b).abs() < 1e-14, "{e:?}");
        }
        // scalar decay and its φ functions
        let x = -2.5f64;
        let mut xm = [[0.0; NET]; NET];
        xm[0][0] = x;
        let [e, p1, p2, p3] = phi_functions(&xm, 1);
        let ex = x.exp();
        assert!((e[0][0] - ex).abs() < 1e-15);
        assert!((p1[0][0] - (ex - 1.0) / x).abs() < 1e-15);
        assert!((p2[0][0] - (ex - 1.0 - x) / (x * x)).abs() < 1e-15);
        assert!((p3[0][0] - (ex - 1.0 - x - 0.5 * x * x) / (x * x * x)).abs() < 1e-15);
    }

    #[test]
    fn etd_coefficients_of_a_zero_matrix_are_classic_rk4() {
        let h = 1e-4;
        let c = EtdCoeffs::new(&[[0.0; NET]; NET], 2, h);
        for i in 0..2 {
            for j in 0..2 {
                let id = if i == j { 1.0 } else { 0.0 };
                assert_eq!(c.e[i][j], id);
                assert!((c.q[i][j] - 0.5 * h * id).abs() < 1e-20);
                assert!((c.f1[i][j] - h / 6.0 * id).abs() < 1e-20);
                assert!((c.f2[i][j] - h / 3.0 * id).abs() < 1e-20);
                assert!((c.f3[i][j] - h / 6.0 * id).abs() < 1e-20);
            }
        }
    }
}
