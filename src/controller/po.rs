//! Perturb-and-observe search of terminal 3 (docs/design.md §4 step 5, §7): moves a set point `x`
//! (the controller uses it for `theta_comp`) to maximize a measured objective `u` (the
//! controller feeds `u_q'`), with a second measurement `g` available for the final
//! probe (the controller feeds `u_d'`, which is `−∂u_q'/∂theta_comp`).
//!
//! Owns only the search state; the caller slews the real angle toward
//! [`PerturbObserve::target`], says when it got there, and feeds one pair of
//! measurements per sample.
//!
//! Design choices (docs/design.md §7 lists what worked on the prototype):
//! - **Settle, then average.** The angle moves to each new target at a limited slew rate
//!   (by the caller); once it is there the search waits `settle` samples (currents and
//!   speed loop settle; the torque command divided by `cos(theta_comp)` keeps the speed
//!   disturbance of a move small), then averages both measurements over `cycles`
//!   samples. One averaged pair is one observation; nothing is read while the angle is
//!   still moving.
//! - **Climb on `u`.** The first move goes in the direction given by the caller (toward
//!   `theta_comp = 0`, i.e. trusting the observer's angle). While observations improve
//!   the step grows by `grow` (up to `step_max`) — only until the first reversal; on a
//!   worse observation the direction flips and the step is multiplied by `shrink`
//!   (halved by default), never below `step_min`. Each observation is compared with the
//!   previous one (classic P&O).
//! - **Guided while far off.** Where the averaged slope `g ≈ ψ sin(x − x*)` says the
//!   point is more than `guide` from the optimum (`|g| > slope · sin(guide)`), the climb
//!   walks against the sign of `g` (growing steps, at most the offset `g` gives, no
//!   reversal on `u`): far from the optimum `g` is first order and its sign certain,
//!   while `u`'s differences are small against the noise. Where the walk brought it
//!   within `guide`, the symmetric probe starts there. `guide = 0` is the plain climb.
//! - **Symmetric probe.** A reversal at `step_min` ends the climb. The search then probes
//!   symmetrically around the better of the last two points `c`: observations at `c`,
//!   `c + δ`, `c − δ` (`δ = step_min`). Near the optimum `u ≈ ψ cos(x − x*)` is flat:
//!   its differences over ±δ are second order (≈ 1e-4 ψ for δ = 1°), below what 0.5 %
//!   measurement noise or the drift of `R·i_q` during speed-loop transients (when
//!   `R_est` is off) leave after averaging. The slope of the objective, however, is
//!   observed directly and to first order: `g = u_d' ≈ ψ sin(x − x*) = −∂u/∂x`. The
//!   probe therefore fits a line to the three `g` observations and takes its zero
//!   crossing as the maximum of `u` (the line's slope, `≈ ψ`, comes from the probes
//!   themselves, so neither `ψ_f` errors nor units matter). If the fitted slope is not
//!   within a factor 2 of the model slope `slope` (i.e. `g` does not behave like the
//!   derivative of `u`), the probe falls back to the vertex of the parabola through the
//!   three `u` observations, with the curvature clamped to a factor 2 of the model's.
//!   The move per round is limited to `step_max` for the slope fit (which measures how far
//!   off the centre is, so a climb that noise stopped early is corrected in one round)
//!   and to δ for the parabola; the limit is multiplied by `shrink` each time the move
//!   reverses direction (a bisection under noise, full-speed walk-back from a poor
//!   start). Done when the move is below `tol` or after `probe_rounds`
//!   rounds; the final target is the last centre.

use csifoc_math as math;
use serde::{Deserialize, Serialize};

/// Factor within which a fitted slope or curvature must agree with its model value to be
/// trusted (slope fit) or to be used unclamped (parabola fallback).
pub const MODEL_BAND: f64 = 2.0;

/// Tuning of the search (all angles in rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoConfig {
    /// First step (rad).
    pub step: f64,
    /// Smallest step and probe half-width δ (rad).
    pub step_min: f64,
    /// Largest step (rad).
    pub step_max: f64,
    /// Step growth factor while improving (> 1).
    pub grow: f64,
    /// Step factor on a reversal (in (0, 1)).
    pub shrink: f64,
    /// Vertex shift below which the probe phase is converged (rad).
    pub tol: f64,
    /// Largest number of probe rounds.
    pub probe_rounds: u32,
    /// Offset from the optimum beyond which the climb follows the slope `g` (rad);
    /// 0 disables it.
    pub guide: f64,
    /// Samples waited after the angle reached a new target.
    pub settle: u32,
    /// Samples averaged per observation of the climb.
    pub cycles: u32,
    /// Samples averaged per observation of the probe (its final accuracy).
    pub probe_cycles: u32,
    /// Expected second difference `2u(c) − u(c+δ) − u(c−δ)` at the optimum (model value,
    /// e.g. `2ψ(1 − cos δ)` for `u = ψ cos x`); the measured one is clamped to
    /// `[curvature/2, 2·curvature]` in the fallback parabola. 0 disables the clamp.
    pub curvature: f64,
    /// Expected slope `(g(c+δ) − g(c−δ))/(2δ)` near the optimum (`ψ sin δ/δ` for
    /// `g = ψ sin x`); the slope fit on `g` is used when the fitted slope lies in
    /// `[slope/2, 2·slope]`. 0 disables the `g` fit (parabola on `u` only).
    pub slope: f64,
}

/// Phase of the search.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PoPhase {
    /// Not started.
    #[default]
    Idle,
    /// Hill climb with growing/halving steps.
    Climb,
    /// Symmetric probing around the optimum.
    Probe,
    /// Converged; the target stays fixed.
    Done,
}

/// Where the probe is in its three observations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
enum ProbeStage {
    #[default]
    Centre,
    Plus,
    Minus,
}

/// Perturb-and-observe state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PerturbObserve {
    phase: PoPhase,
    target: f64,
    step: f64,
    dir: f64,
    reversed: bool,
    guided: bool,
    last: Option<f64>,
    last_x: f64,
    best_x: f64,
    best_u: Option<f64>,
    centre: f64,
    stage: ProbeStage,
    u_centre: f64,
    u_plus: f64,
    g_centre: f64,
    g_plus: f64,
    rounds: u32,
    probe_lim: f64,
    last_shift: f64,
    settle_left: u32,
    n: u32,
    acc: f64,
    acc_g: f64,
    observations: u32,
}

impl PerturbObserve {
    /// Whether every state value is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.target,
            self.step,
            self.dir,
            self.last.unwrap_or(0.0),
            self.last_x,
            self.best_x,
            self.best_u.unwrap_or(0.0),
            self.centre,
            self.u_centre,
            self.u_plus,
            self.g_centre,
            self.g_plus,
            self.probe_lim,
            self.last_shift,
            self.acc,
            self.acc_g,
        ]
        .iter()
        .all(|x| x.is_finite())
    }

    /// Starts a search at `x0`, first move in direction `dir` (sign only).
    pub fn start(&mut self, x0: f64, dir: f64, cfg: &PoConfig) {
        *self = PerturbObserve {
            phase: PoPhase::Climb,
            target: x0,
            step: cfg.step,
            dir: if dir < 0.0 { -1.0 } else { 1.0 },
            best_x: x0,
            centre: x0,
            settle_left: cfg.settle,
            ..PerturbObserve::default()
        };
    }

    /// Current phase.
    pub fn phase(&self) -> PoPhase {
        self.phase
    }

    /// Set point the caller should move the angle to (rad).
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Best point observed so far (rad).
    pub fn best(&self) -> f64 {
        self.best_x
    }

    /// The slope measurement `g` observed at the last probe centre (0 before the probe
    /// phase): `≈ ψ sin(x − x*)`, so it says how far the final point is from the optimum.
    pub fn slope_at_centre(&self) -> f64 {
        self.g_centre
    }

    /// Number of completed observations.
    pub fn observations(&self) -> u32 {
        self.observations
    }

    /// Ends the search at the best point observed (used on a timeout).
    pub fn finish_at_best(&mut self) {
        if self.best_u.is_some() {
            self.target = self.best_x;
        }
        self.phase = PoPhase::Done;
    }

    /// One sample: `u` is the objective, `g` the slope measurement (see the module doc),
    /// `at_target` whether the applied angle has reached [`PerturbObserve::target`].
    /// Returns true when the target changed.
    pub fn sample(&mut self, u: f64, g: f64, at_target: bool, cfg: &PoConfig) -> bool {
        if !matches!(self.phase, PoPhase::Climb | PoPhase::Probe) {
            return false;
        }
        if !at_target {
            self.settle_left = cfg.settle;
            self.n = 0;
            self.acc = 0.0;
            self.acc_g = 0.0;
            return false;
        }
        if self.settle_left > 0 {
            self.settle_left -= 1;
            return false;
        }
        self.acc += u;
        self.acc_g += g;
        self.n += 1;
        let window = if self.phase == PoPhase::Probe { cfg.probe_cycles } else { cfg.cycles };
        if self.n < window.max(1) {
            return false;
        }
        let obs = self.acc / self.n as f64;
        let obs_g = self.acc_g / self.n as f64;
        self.acc = 0.0;
        self.acc_g = 0.0;
        self.n = 0;
        self.settle_left = cfg.settle;
        self.observations += 1;
        let old = self.target;
        match self.phase {
            PoPhase::Climb => self.climb(obs, obs_g, cfg),
            PoPhase::Probe => self.probe(obs, obs_g, cfg),
            _ => {}
        }
        self.target != old
    }

    /// Hill-climb step on a new observation `(u, g)` at the current target.
    fn climb(&mut self, u: f64, g: f64, cfg: &PoConfig) {
        if self.best_u.is_none_or(|b| u > b) {
            self.best_u = Some(u);
            self.best_x = self.target;
        }
        // Guided walk (module doc): far off, the slope's sign says where the optimum is.
        if cfg.guide > 0.0 && cfg.slope > 0.0 && g.abs() > cfg.slope * math::sin(cfg.guide) {
            let dir = -g.signum();
            if self.last.is_some() && dir == self.dir {
                self.step = (self.step * cfg.grow).min(cfg.step_max);
            }
            self.dir = dir;
            // no further than the offset g gives, so the walk does not overshoot
            let s_off = (g.abs() / cfg.slope).min(1.0);
            let off = math::atan2(s_off, (1.0 - s_off * s_off).sqrt());
            self.last = Some(u);
            self.last_x = self.target;
            self.target += self.dir * self.step.min(off);
            self.guided = true;
            return;
        }
        if self.guided {
            // the walk ended within `guide` of the optimum: probe from here
            self.start_probe(self.target, cfg);
            return;
        }
        let Some(last) = self.last else {
            self.last = Some(u);
            self.last_x = self.target;
            self.target += self.dir * self.step;
            return;
        };
        let prev_x = self.last_x;
        self.last = Some(u);
        self.last_x = self.target;
        if u > last {
            if !self.reversed {
                self.step = (self.step * cfg.grow).min(cfg.step_max);
            }
            self.target += self.dir * self.step;
        } else if self.reversed && self.step <= cfg.step_min {
            // Reversal at the smallest step: the optimum is bracketed; probe around the
            // better of the last two points (fresher than the best seen during the walk).
            self.start_probe(prev_x, cfg);
        } else {
            self.dir = -self.dir;
            self.reversed = true;
            self.step = (self.step * cfg.shrink).max(cfg.step_min);
            self.target += self.dir * self.step;
        }
    }

    /// Enters the symmetric probe around `centre`.
    fn start_probe(&mut self, centre: f64, cfg: &PoConfig) {
        self.phase = PoPhase::Probe;
        self.centre = centre;
        self.stage = ProbeStage::Centre;
        self.rounds = 0;
        self.probe_lim = cfg.step_max;
        self.last_shift = 0.0;
        self.target = centre;
    }

    /// Probe step on a new observation `(u, g)` at the current target.
    fn probe(&mut self, u: f64, g: f64, cfg: &PoConfig) {
        let d = cfg.step_min;
        match self.stage {
            ProbeStage::Centre => {
                self.u_centre = u;
                self.g_centre = g;
                self.stage = ProbeStage::Plus;
                self.target = self.centre + d;
            }
            ProbeStage::Plus => {
                self.u_plus = u;
                self.g_plus = g;
                self.stage = ProbeStage::Minus;
                self.target = self.centre - d;
            }
            ProbeStage::Minus => {
                let (raw, trusted) = self.probe_shift(u, g, cfg);
                // a trusted slope fit may move up to the limit (from step_max, shrinking on
                // each reversal); the parabola fallback at most δ a round
                let lim = if trusted { self.probe_lim } else { self.probe_lim.min(d) };
                // NaN (not a panic) for a limit that is not a finite non-negative number.
                let shift = if lim >= 0.0 { raw.clamp(-lim, lim) } else { f64::NAN };
                self.rounds += 1;
                // The move limit shrinks only when the move reverses direction, so a
                // centre that started off can still walk back at full speed.
                if shift * self.last_shift < 0.0 {
                    self.probe_lim *= cfg.shrink;
                }
                self.last_shift = shift;
                self.centre += shift;
                self.best_x = self.centre;
                self.target = self.centre;
                self.stage = ProbeStage::Centre;
                if shift.abs() <= cfg.tol || self.rounds >= cfg.probe_rounds {
                    self.phase = PoPhase::Done;
                }
            }
        }
    }

    /// Estimated offset of the maximum from the probe centre, from the three probes
    /// (centre, +δ, and the `(u_minus, g_minus)` just observed at −δ).
    fn probe_shift(&self, u_minus: f64, g_minus: f64, cfg: &PoConfig) -> (f64, bool) {
        let d = cfg.step_min;
        // Zero crossing of the line fitted to g at (−δ, 0, +δ): slope from the ends,
        // intercept = mean (least squares for symmetric abscissae).
        let slope = (self.g_plus - g_minus) / (2.0 * d);
        if cfg.slope > 0.0 && slope >= cfg.slope / MODEL_BAND && slope <= MODEL_BAND * cfg.slope {
            let mean = (g_minus + self.g_centre + self.g_plus) / 3.0;
            return (-mean / slope, true);
        }
        // Fallback: vertex of the parabola through (−δ, u−), (0, u0), (δ, u+).
        let (u0, up, um) = (self.u_centre, self.u_plus, u_minus);
        let mut curv = 2.0 * u0 - up - um;
        if cfg.curvature > 0.0 {
            curv = curv.clamp(cfg.curvature / MODEL_BAND, MODEL_BAND * cfg.curvature);
        }
        let shift = if curv > 0.0 {
            d * (up - um) / (2.0 * curv)
        } else if up > um {
            d
        } else {
            -d
        };
        (shift, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::{Distribution, Normal};

    fn cfg() -> PoConfig {
        PoConfig {
            step: 4f64.to_radians(),
            step_min: 1f64.to_radians(),
            step_max: 16f64.to_radians(),
            grow: 2.0,
            shrink: 0.5,
            tol: 0.2f64.to_radians(),
            probe_rounds: 4,
            guide: 0.0,
            settle: 5,
            cycles: 50,
            probe_cycles: 50,
            curvature: 2.0 * 0.7 * (1.0 - 1f64.to_radians().cos()),
            slope: 0.7 * 1f64.to_radians().sin() / 1f64.to_radians(),
        }
    }

    /// Runs the search on `u = ψ cos(x − x_opt)`, `g = slope_gain·ψ sin(x − x_opt)`, both
    /// with Gaussian noise `sigma` per sample, the angle slewing 0.2° per sample.
    fn search(x0: f64, x_opt: f64, sigma: f64, slope_gain: f64, seed: u64) -> (f64, u32) {
        search_with(&cfg(), x0, x_opt, sigma, slope_gain, seed)
    }

    /// [`search`] with the configuration `c`.
    fn search_with(c: &PoConfig, x0: f64, x_opt: f64, sigma: f64, slope_gain: f64, seed: u64) -> (f64, u32) {
        let c = *c;
        let mut po = PerturbObserve::default();
        po.start(x0, -x0.signum(), &c);
        let (mut x, slew) = (x0, 0.2f64.to_radians());
        let mut rng = StdRng::seed_from_u64(seed);
        let noise = Normal::new(0.0, sigma).unwrap();
        for _ in 0..400_000 {
            if po.phase() == PoPhase::Done {
                break;
            }
            x += (po.target() - x).clamp(-slew, slew);
            let at = (po.target() - x).abs() < 1e-12;
            let u = 0.7 * (x - x_opt).cos() + noise.sample(&mut rng);
            let g = slope_gain * 0.7 * (x - x_opt).sin() + noise.sample(&mut rng);
            po.sample(u, g, at, &c);
        }
        assert_eq!(po.phase(), PoPhase::Done);
        (po.target(), po.observations())
    }

    #[test]
    fn po_finds_maximum_of_concave_function_without_noise() {
        let x_opt = 0.05;
        let (x, n) = search(74f64.to_radians(), x_opt, 0.0, 1.0, 1);
        assert!((x - x_opt).abs() < 0.05f64.to_radians(), "ended {x}, {n} observations");
        assert!(n < 40, "{n} observations");
    }

    #[test]
    fn po_finds_maximum_of_concave_function_under_noise() {
        // Per-sample noise 1.2 % of the peak (the 0.5 % measurement-noise case of the
        // drive); the probe's slope fit keeps the final error a fraction of a degree.
        for seed in 0..10 {
            let x_opt = -0.1;
            let (x, _) = search(1.2, x_opt, 0.0085, 1.0, seed);
            assert!((x - x_opt).abs() < 0.5f64.to_radians(), "seed {seed}: ended {} deg off", (x - x_opt).to_degrees());
        }
    }

    #[test]
    fn po_falls_back_to_parabola_when_slope_signal_is_inconsistent() {
        // g carries no information: the probe must use the parabola through u.
        let x_opt = 0.3;
        let (x, _) = search(1.0, x_opt, 0.0, 0.0, 2);
        assert!((x - x_opt).abs() < 0.2f64.to_radians(), "ended {} deg off", (x - x_opt).to_degrees());
    }

    #[test]
    fn po_reverses_when_first_direction_is_wrong() {
        let (x, _) = search(0.5, 0.8, 0.0, 1.0, 3);
        assert!((x - 0.8).abs() < 0.05f64.to_radians(), "ended {x}");
    }

    #[test]
    fn po_guided_walk_converges_from_far_off_in_fewer_observations_under_noise() {
        // 80° off (a light pump's load angle), per-sample noise 1.2 % of the peak: the walk
        // on the slope's sign reaches the optimum without the climb's noisy reversals.
        let guided = PoConfig { guide: 10f64.to_radians(), ..cfg() };
        let (mut n_plain, mut n_guided) = (0, 0);
        for seed in 0..10 {
            let x_opt = 0.02;
            let (x, n) = search_with(&guided, -80f64.to_radians(), x_opt, 0.0085, 1.0, seed);
            assert!((x - x_opt).abs() < 0.5f64.to_radians(), "seed {seed}: ended {} deg off", (x - x_opt).to_degrees());
            n_guided += n;
            n_plain += search(-80f64.to_radians(), x_opt, 0.0085, 1.0, seed).1;
        }
        // measured: 145 guided against 236 plain observations over the ten seeds (0.61)
        assert!(n_guided * 3 < n_plain * 2, "guided {n_guided} vs plain {n_plain} observations");
    }

    #[test]
    fn po_guided_walk_turns_when_first_direction_is_wrong() {
        let guided = PoConfig { guide: 10f64.to_radians(), ..cfg() };
        let (x, _) = search_with(&guided, 0.5, 1.4, 0.0, 1.0, 3);
        assert!((x - 1.4).abs() < 0.05f64.to_radians(), "ended {x}");
    }
}
