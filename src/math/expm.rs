//! The one matrix exponential of the workspace: scaling and squaring of a Taylor series,
//! only arithmetic (no libm, no heap), so the same bits on every platform.
//!
//! The plant (the filter/cable network's exponential integrator) and the controller (the
//! measurement estimator's zero-order-hold model) both call [`expm`]. They came from two
//! hand-written copies that differ in three choices, and each caller's trajectory is pinned
//! bit for bit, so the choices are the [`ExpmRecipe`] a caller passes rather than one
//! silently imposed on both: how the scaling is chosen ([`ScaleBy`]), how many Taylor
//! terms are summed, and whether the k-th term is divided by k or multiplied by 1/k
//! ([`TermStep`]). Everything else — the halving loop, the term recurrence `T ← T·Y`, the
//! summation order of every product, the squarings — is this one code.

/// How the scaling `X/2^s` of [`expm`] is chosen: halve until the bound is at most
/// [`ExpmRecipe::scaled_norm`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScaleBy {
    /// The 1-norm ‖X‖₁ (largest absolute column sum).
    OneNorm,
    /// n · max |x_ij|, an upper bound of ‖X‖₁ that needs no column sums.
    EntryBound,
}

/// How the k-th Taylor term is formed from the product `T·Y` of the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TermStep {
    /// `(T·Y) · (1/k)`.
    TimesReciprocal,
    /// `(T·Y) / k`.
    Divide,
}

/// The choices [`expm`] leaves to its caller (see the module documentation for why).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpmRecipe {
    /// The norm the scaling is chosen by.
    pub scale_by: ScaleBy,
    /// The norm `X/2^s` is halved down to (at most).
    pub scaled_norm: f64,
    /// Taylor terms summed after scaling (`Σ_{k=0}^{terms} Y^k/k!`).
    pub terms: usize,
    /// How each term is formed.
    pub step: TermStep,
}

/// e^X of the top-left `n`×`n` block of `x` (row major; entries outside it are ignored and
/// zero in the result) by scaling and squaring: e^X = (e^{X/2^s})^{2^s} with X/2^s within
/// `recipe.scaled_norm` and e^{X/2^s} from its Taylor series. Products accumulate in
/// ascending index order from +0, skipping zero left factors (identical to the full sum for
/// finite matrices). A non-finite `x` gives a non-finite result.
///
/// # Panics
/// If `n > N`.
pub fn expm<const N: usize>(x: &[[f64; N]; N], n: usize, recipe: ExpmRecipe) -> [[f64; N]; N] {
    assert!(n <= N, "expm: block {n} larger than the matrix {N}");
    let norm = match recipe.scale_by {
        ScaleBy::OneNorm => (0..n).map(|j| (0..n).map(|i| x[i][j].abs()).sum::<f64>()).fold(0.0, f64::max),
        ScaleBy::EntryBound => x[..n].iter().flat_map(|row| &row[..n]).fold(0.0f64, |a, v| a.max(v.abs())) * n as f64,
    };
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > recipe.scaled_norm {
        scale *= 0.5;
        squarings += 1;
    }
    let mut y = [[0.0; N]; N];
    for i in 0..n {
        for j in 0..n {
            y[i][j] = x[i][j] * scale;
        }
    }
    // e^Y = Σ Y^k / k!
    let mut sum = identity::<N>(n);
    let mut term = identity::<N>(n);
    for k in 1..=recipe.terms {
        term = matmul(&term, &y, n);
        let k = k as f64;
        match recipe.step {
            TermStep::TimesReciprocal => {
                let inv_k = 1.0 / k;
                for_each_in(&mut term, n, |t| *t *= inv_k);
            }
            TermStep::Divide => for_each_in(&mut term, n, |t| *t /= k),
        }
        for i in 0..n {
            for j in 0..n {
                sum[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..squarings {
        sum = matmul(&sum, &sum, n);
    }
    sum
}

fn for_each_in<const N: usize>(m: &mut [[f64; N]; N], n: usize, f: impl Fn(&mut f64)) {
    m[..n].iter_mut().flat_map(|row| &mut row[..n]).for_each(f);
}

fn identity<const N: usize>(n: usize) -> [[f64; N]; N] {
    let mut m = [[0.0; N]; N];
    for (i, row) in m.iter_mut().enumerate().take(n) {
        row[i] = 1.0;
    }
    m
}

/// A·B of the top-left `n`×`n` blocks: `c_ij = Σ_k a_ik b_kj`, k ascending, from +0.
fn matmul<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N], n: usize) -> [[f64; N]; N] {
    let mut c = [[0.0; N]; N];
    for i in 0..n {
        for k in 0..n {
            let aik = a[i][k];
            if aik != 0.0 {
                for j in 0..n {
                    c[i][j] += aik * b[k][j];
                }
            }
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    const RECIPES: [ExpmRecipe; 2] = [
        ExpmRecipe { scale_by: ScaleBy::OneNorm, scaled_norm: 0.5, terms: 20, step: TermStep::TimesReciprocal },
        ExpmRecipe { scale_by: ScaleBy::EntryBound, scaled_norm: 0.5, terms: 16, step: TermStep::Divide },
    ];

    #[test]
    fn exponential_of_a_rotation_is_exact() {
        let w = 3.7;
        for recipe in RECIPES {
            let e = expm(&[[0.0, -w], [w, 0.0]], 2, recipe);
            let want = [[w.cos(), -w.sin()], [w.sin(), w.cos()]];
            for (a, b) in e.iter().flatten().zip(want.iter().flatten()) {
                assert!((a - b).abs() < 1e-14, "{recipe:?}: {e:?}");
            }
        }
    }

    #[test]
    fn only_the_block_is_used_and_the_rest_is_zero() {
        let mut x = [[7.0; 3]; 3];
        x[0] = [-1.0, 0.0, 7.0];
        x[1] = [0.0, -2.0, 7.0];
        for recipe in RECIPES {
            let e = expm(&x, 2, recipe);
            assert!((e[0][0] - (-1.0f64).exp()).abs() < 1e-15);
            assert!((e[1][1] - (-2.0f64).exp()).abs() < 1e-15);
            assert_eq!([e[0][1], e[1][0], e[0][2], e[1][2]], [0.0; 4]);
            assert_eq!(e[2], [0.0; 3]);
        }
    }
}
