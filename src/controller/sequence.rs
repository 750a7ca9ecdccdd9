//! The startup sequencer (docs/design.md §4 steps 1–6, §4.4–§4.6): the mode transitions
//! `Align → If → Compensate → Terminal2 → Terminal3 → Sensorless` (or `If → Sensorless` with
//! `transition = Direct`) with their guards, the align vector's timeline, terminal 2's current,
//! closing the speed loop, the P&O cycle of terminal 3 and the loss-of-synchronism supervision.
//!
//! Owns: these `impl Controller` methods and the constants of the transitions. Must not
//! touch: the per-sample control law (`run` in `lib.rs`), the blocks' internals (it calls
//! their public methods), the mode bookkeeping and safe states (`stages.rs`), FMI.

use super::po::{PoConfig, PoPhase};
use super::transforms::Cplx;
use super::{Controller, ControllerEvent, FaultCode, Mode, Transition, math};
use std::f64::consts::PI;

/// How many times terminal 3 searches again when its search ended away from the optimum
/// (`po_accept`).
const PO_RETRIES_MAX: u32 = 2;

/// The first align step's park check uses this fraction of `align_park_emf` (docs/design.md §4.6):
/// far from the vector only part of the turning rotor's EMF lies across it.
const FIRST_PARK_FRACTION: f64 = 0.5;

impl Controller {
    /// Mode transitions of the startup sequence, with their guards.
    pub(super) fn sequence(&mut self, tk: f64, tau: f64, e_mag: f64, n_est: f64, ev: &mut Vec<ControllerEvent>) {
        let p = &self.params;
        let (t_align, t_compensate, t_terminal2, t_terminal3) =
            (p.t_align, p.t_compensate, p.t_terminal2, p.t_terminal3);
        let (transition, e_min, comp_tol, i_start, cos_min, po_timeout) =
            (p.transition, p.e_min_switch, p.comp_tol, p.i_start, p.cos_min, p.po_timeout);
        let emf_ok = e_mag >= e_min;
        let emf_msg = move || format!("estimated EMF {e_mag:.1} V below e_min_switch {e_min} V");
        let (t_first, ts) = (p.t_align_first, p.ts);
        match self.mode {
            Mode::Align if p.align_first_offset != 0.0 && tau >= t_first && tau < t_first + ts => {
                // Park check of the first step (docs/design.md §4.6): the vector turns onto
                // theta_align only once the rotor has come to rest at the first vector (a
                // heavy rotor with a large breakaway torque is still on its way); the
                // timeline waits with it, up to t_align_extend. Only the EMF across the
                // vector is seen (the running R̂ absorbs the part along the current), and
                // far from the vector that is a fraction of it: half the threshold.
                let (e_d, e_park, extend_max) =
                    (self.align_e_d.abs(), FIRST_PARK_FRACTION * p.align_park_emf, p.t_align_extend);
                if e_d >= e_park && self.align_held < extend_max {
                    self.t_start += ts;
                    self.align_held += ts;
                    let what = move || {
                        format!(
                            "rotor not parked at the first align vector: EMF {e_d:.2} V >= align_park_emf {e_park} V"
                        )
                    };
                    self.wait(tk, what, ev);
                } else if self.waiting {
                    self.waiting = false;
                    let (held, how) = (self.align_held, if e_d < e_park { "parked" } else { "still moving" });
                    let what = format!(
                        "rotor {how} at the first align vector after {held:.4} s: the vector turns onto theta_align, \
                         timeline moved by {held:.4} s"
                    );
                    ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what });
                }
            }
            Mode::Align if tau >= t_align => {
                // Park check (docs/design.md §4.6): the rotor is at rest when the EMF across the
                // align vector has died away; align is held up to t_align_extend for it.
                let (e_d, e_park, extend_max) = (self.align_e_d.abs(), p.align_park_emf, p.t_align_extend);
                let over = tau - t_align;
                let parked = e_d < e_park;
                if !parked && over < extend_max {
                    let what = move || {
                        format!("rotor not parked: EMF across the align vector {e_d:.2} V >= align_park_emf {e_park} V")
                    };
                    self.wait(tk, what, ev);
                } else {
                    let why = if !self.waiting {
                        "t_align elapsed: I-f ramp starts".to_string()
                    } else {
                        // the rest of the timeline moves with the extension
                        let shift = tk - self.t_start - t_align;
                        self.t_start += shift;
                        if parked {
                            format!("rotor parked {shift:.4} s after t_align: I-f ramp starts, timeline moved by it")
                        } else {
                            format!(
                                "rotor still moving after t_align_extend {extend_max} s (EMF {e_d:.2} V): I-f ramp \
                                 starts anyway, timeline moved by {shift:.4} s"
                            )
                        }
                    };
                    self.finish_identification(tk, ev);
                    self.change_mode(tk, Mode::If, why, ev);
                }
            }
            Mode::If => match transition {
                Transition::Smooth if tau >= t_compensate => {
                    self.theta_comp = 0.0;
                    self.change_mode(tk, Mode::Compensate, "t_compensate reached".into(), ev);
                }
                Transition::Direct if tau >= t_terminal2 => {
                    if emf_ok {
                        self.enter_closed_loop(n_est, i_start, Transition::Direct);
                        let why = "t_terminal2 reached: direct switch to sensorless (baseline)".into();
                        self.change_mode(tk, Mode::Sensorless, why, ev);
                    } else {
                        self.wait(tk, emf_msg, ev);
                    }
                }
                _ => {}
            },
            Mode::Compensate if tau >= t_terminal2 => {
                let converged = self.comp_err.abs() < comp_tol;
                if converged && emf_ok {
                    let why = format!(
                        "t_terminal2 reached, compensator converged (residual {:.3} deg, theta_comp {:.2} deg)",
                        self.comp_err.to_degrees(),
                        self.theta_comp.to_degrees()
                    );
                    self.change_mode(tk, Mode::Terminal2, why, ev);
                } else {
                    let residual = self.comp_err.abs().to_degrees();
                    let what = move || {
                        if converged {
                            emf_msg()
                        } else {
                            format!(
                                "compensator not converged (|residual| {residual:.3} deg >= comp_tol {:.3} deg)",
                                comp_tol.to_degrees()
                            )
                        }
                    };
                    self.wait(tk, what, ev);
                }
            }
            Mode::Terminal2 if tau >= t_terminal3 => {
                if emf_ok {
                    // bumpless: the speed PI's torque current is terminal 2's last iq*
                    let i_t = self.out.iq_ref * math::cos(self.theta_comp).max(cos_min);
                    self.enter_closed_loop(n_est, i_t, Transition::Smooth);
                    let why = "t_terminal3 reached: speed loop closed, P&O on theta_comp starts".into();
                    self.change_mode(tk, Mode::Terminal3, why, ev);
                } else {
                    self.wait(tk, emf_msg, ev);
                }
            }
            Mode::Terminal3 => {
                // Acceptance (docs/design.md §4.5): at the optimum u_d' ≈ ψ_f sin(θ_ctrl − θ_e)
                // vanishes; a search that ended where it does not (noise misled its climb)
                // starts again from there, in the direction u_d' gives.
                let g = self.po.slope_at_centre();
                let off = g.abs() > p.psi_f_est * math::sin(p.po_accept);
                let retry = off && self.po_retries < PO_RETRIES_MAX && !self.waiting;
                if self.po.phase() == PoPhase::Done && retry && tau < t_terminal3 + po_timeout {
                    let deg = (g / p.psi_f_est).clamp(-1.0, 1.0).asin().to_degrees();
                    let at = self.theta_comp;
                    let cfg = self.po_config();
                    self.po.start(at, -g, &cfg);
                    self.po_retries += 1;
                    let what = format!(
                        "P&O ended at theta_comp {:.2} deg where u_d' puts the angle {deg:.1} deg off (po_accept {:.1} \
                         deg): searching again from there",
                        at.to_degrees(),
                        self.params.po_accept.to_degrees()
                    );
                    ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what });
                } else if self.po.phase() == PoPhase::Done {
                    if self.theta_comp == self.po.target() {
                        // `waiting` is set here only by the timeout notice below.
                        let how = if self.waiting { "P&O stopped at po_timeout" } else { "P&O converged" };
                        let why = format!(
                            "{how} after {} observations, theta_comp {:.2} deg",
                            self.po.observations(),
                            self.theta_comp.to_degrees()
                        );
                        self.change_mode(tk, Mode::Sensorless, why, ev);
                    }
                } else if tau >= t_terminal3 + po_timeout {
                    self.po.finish_at_best();
                    let best = self.po.target().to_degrees();
                    let what = move || {
                        format!(
                            "P&O not converged within po_timeout {po_timeout} s; stopping at its best point {best:.2} deg"
                        )
                    };
                    self.wait(tk, what, ev);
                }
            }
            _ => {}
        }
    }

    /// Presets for closing the speed loop: the reference starts at the estimated speed
    /// and the integrator gives torque current `i_t` (bumpless).
    fn enter_closed_loop(&mut self, n_est: f64, i_t: f64, how: Transition) {
        let p = &self.params;
        self.n_ref = n_est;
        self.speed_pi.preset(i_t, 0.0, p.speed_kp, -p.iq_max, p.iq_max);
        match how {
            Transition::Direct => self.theta_comp = 0.0,
            Transition::Smooth => {
                let cfg = self.po_config();
                self.po.start(self.theta_comp, -self.theta_comp, &cfg);
                self.po_retries = 0;
            }
        }
    }

    /// Terminal 2's current (docs/design.md §4.4): `iq* = i_start + terminal2_speed_kp (n* − n̂)/cos θ_comp`,
    /// the fixed start current plus a proportional speed feedback toward the virtual speed,
    /// divided by `cos θ_comp` like the speed PI's torque current.
    pub(super) fn terminal2_iq(&self, omega_star: f64, n_est: f64) -> f64 {
        let p = &self.params;
        if p.terminal2_speed_kp == 0.0 {
            return p.i_start;
        }
        let n_star = omega_star * self.derived.rpm_per_rad;
        let cos_comp = math::cos(self.theta_comp).max(p.cos_min);
        (p.i_start + p.terminal2_speed_kp * (n_star - n_est) / cos_comp).clamp(-p.iq_max, p.iq_max)
    }

    /// Speed PI (docs/design.md §4, §7): torque current from the speed error, divided by
    /// `cos(theta_comp)` because the control frame leads the rotor by `theta_comp`.
    pub(super) fn speed_cycle(&mut self, speed_ref: f64, n_est: f64) -> f64 {
        let cos_comp = self.comp_rot().re;
        let p = &self.params;
        let target = speed_ref.clamp(p.speed_ref_min, p.speed_ref_max);
        let dn = p.speed_ref_rate * p.ts;
        self.n_ref += (target - self.n_ref).clamp(-dn, dn);
        let i_t = self.speed_pi.update(self.n_ref - n_est, p.speed_kp, p.speed_ki, p.ts, -p.iq_max, p.iq_max);
        (i_t / cos_comp.max(p.cos_min)).clamp(-p.iq_max, p.iq_max)
    }

    /// P&O cycle of terminal 3 (docs/design.md §4 step 5): observes
    /// `u_q' = (v_q − R_est i_q)/ω̂_e` in the control frame and slews `theta_comp` toward
    /// the search target. Returns the rate of `theta_comp` (rad/s).
    pub(super) fn po_cycle(&mut self, v_dq: Cplx, i_dq: Cplx) -> f64 {
        let p = &self.params;
        let cfg = self.po_config();
        let at_target = self.theta_comp == self.po.target();
        if self.omega_f.abs() > 0.0 {
            // docs/design.md §4 step 5: u_q' = (v_q − R_est i_q)/ω̂_e in the control frame, less
            // the cross-coupling drop L_est i_d (zero in steady state, as i_d* = 0; it
            // removes the current loop's transients from the objective). Its slope
            // −∂u_q'/∂theta_comp is u_d' = (v_d − R_est i_d)/ω̂_e + L_est i_q ≈ ψ_f sin Δ,
            // independent of R when i_d = 0 (docs/design.md §7), used by the final probe.
            let inv_w = 1.0 / self.omega_f;
            let r = self.r_used();
            let u_q = (v_dq.im - r * i_dq.im) * inv_w - p.l_est * i_dq.re;
            let u_d = (v_dq.re - r * i_dq.re) * inv_w + p.l_est * i_dq.im;
            self.po.sample(u_q, u_d, at_target, &cfg);
        }
        let max_move = p.po_slew * p.ts;
        let target = self.po.target();
        let old = self.theta_comp;
        if (target - old).abs() <= max_move {
            self.theta_comp = target;
        } else {
            self.theta_comp = old + (target - old).clamp(-max_move, max_move);
        }
        (self.theta_comp - old) / p.ts
    }

    /// P&O tuning from the parameters.
    fn po_config(&self) -> PoConfig {
        let p = &self.params;
        PoConfig {
            step: p.po_step,
            step_min: p.po_step_min,
            step_max: p.po_step_max,
            grow: p.po_grow,
            shrink: p.po_shrink,
            tol: p.po_tol,
            probe_rounds: p.po_probe_rounds,
            guide: p.po_guide,
            settle: p.po_settle_cycles,
            cycles: p.po_cycles,
            // the probe's observations span whole periods of the 2ω ripple that unequal
            // sensor gains leave in the control frame (negative sequence): at least one,
            // π/(|ω̂_e| Ts) samples
            probe_cycles: p.po_cycles.max(ripple_period_samples(self.omega_f, p.ts)),
            // Second difference of u_q' ≈ ψ_f cos(Δ) at the optimum for probes ±δ.
            curvature: 2.0 * p.psi_f_est * (1.0 - math::cos(p.po_step_min)),
            // Slope of u_d' ≈ ψ_f sin Δ over the probes ±δ.
            slope: p.psi_f_est * math::sin(p.po_step_min) / p.po_step_min,
        }
    }

    /// Loss-of-synchronism supervision: speed estimate against the command, EMF
    /// magnitude against `ψ_f_est·ω̂_e`, both only above `los_min_speed`.
    pub(super) fn check_sync(
        &mut self,
        tk: f64,
        e_mag: f64,
        n_est: f64,
        omega_star: f64,
        ev: &mut Vec<ControllerEvent>,
    ) {
        let p = &self.params;
        let n_cmd = match self.mode {
            Mode::If | Mode::Compensate | Mode::Terminal2 => omega_star * self.derived.rpm_per_rad,
            Mode::Terminal3 | Mode::Sensorless => self.n_ref,
            _ => 0.0,
        };
        if n_cmd < p.los_min_speed {
            self.los_timer = 0.0;
            return;
        }
        let speed_err = n_est - n_cmd;
        let e_expected = p.psi_f_est * self.omega_f.abs();
        let ratio = if e_expected > 0.0 { e_mag / e_expected } else { f64::INFINITY };
        let speed_bad = speed_err.abs() > p.los_speed_error;
        let emf_bad = ratio < p.los_emf_ratio_min || ratio > p.los_emf_ratio_max;
        if speed_bad || emf_bad {
            self.los_timer += p.ts;
        } else {
            self.los_timer = 0.0;
        }
        if self.los_timer >= p.los_time {
            let detail = format!(
                "for {:.3} s: speed_est {n_est:.1} rpm vs command {n_cmd:.1} rpm (limit ±{} rpm), \
                 EMF ratio {ratio:.2} (allowed [{}, {}])",
                self.los_timer, p.los_speed_error, p.los_emf_ratio_min, p.los_emf_ratio_max
            );
            self.enter_fault(tk, FaultCode::LossOfSync, detail, ev);
            self.safe_step_outputs_only();
        }
    }

    /// The align vector's angle at `tau` (docs/design.md §4.6): `theta_align + align_first_offset`
    /// until `t_align_first`, then turned onto `theta_align` over `t_align_slew`
    /// (`align_base` is `theta_align` turned on by the restarts).
    pub(super) fn align_angle(&self, tau: f64) -> f64 {
        let p = &self.params;
        let base = self.align_base;
        if p.align_first_offset == 0.0 || tau >= p.t_align_first + p.t_align_slew {
            base
        } else if tau < p.t_align_first {
            base + p.align_first_offset
        } else {
            base + p.align_first_offset * (1.0 - (tau - p.t_align_first) / p.t_align_slew)
        }
    }

    /// The align current at `tau` as a fraction of `i_start` (docs/design.md §4.6): it ramps at
    /// `i_start / t_align_ramp` after the calibration, in two steps to
    /// `align_first_current` until the vector has turned onto `theta_align` (a rotor far
    /// from the vector swings less), then on to 1.
    pub(super) fn align_level(&self, tau: f64) -> f64 {
        let p = &self.params;
        let rise = |from: f64| ((tau - from) / p.t_align_ramp).max(0.0);
        if p.align_first_offset == 0.0 {
            return rise(p.t_calibrate).min(1.0);
        }
        let turn_end = p.t_align_first + p.t_align_slew;
        let first = rise(p.t_calibrate).min(p.align_first_current);
        if tau < turn_end { first } else { (first + rise(turn_end)).min(1.0) }
    }
}

/// Samples in one period π/|ω_e| of the ripple at twice the electrical frequency, rounded
/// (0 at standstill or beyond `u32`).
fn ripple_period_samples(omega_e: f64, ts: f64) -> u32 {
    let n = (PI / (omega_e.abs() * ts)).round();
    if n.is_finite() && n < f64::from(u32::MAX) { n as u32 } else { 0 }
}
