//! The sensorless field-oriented controller of docs/design.md §4: I-f startup from standstill,
//! then the paper's three-terminal transition to back-EMF observer + PLL control.
//!
//! This module owns the control law and its sample clock. It knows nothing of FMI (the
//! FMU binding is built on the public API below) nor of the plant's internals: it sees
//! only the surface measurements of [`ControllerInputs`] and produces the CSI modulation
//! and DC-link duty of [`ControllerOutputs`].
//!
//! Blocks (one submodule each): [`transforms`] (Clarke/Park, docs/design.md §2), [`observer`]
//! (back-EMF on surface quantities with `R_est = R_s + R_c`, `L_est = L_s + L_c`),
//! [`pll`] (`theta_est`, speed), [`current`] (control-frame current loop with
//! filter-capacitor compensation `i_w* = i_s* + jω C_filter v_c`), [`dclink`] (PI on
//! `duty_dc` with CSI DC-side voltage feed-forward and one-cycle-delay compensation,
//! docs/design.md §7), [`pi`] (speed PI with anti-windup), [`po`] (perturb and observe on
//! `theta_comp`, design choices in its module doc), [`rident`] (the lumped resistance
//! identified at standstill over the end of align, which replaces `R_est` in the observer
//! and in `u_q'` from then on), [`estimator`] (with `estimator = true`: a steady-state
//! Kalman filter of the measurements, whose estimates the current loop, the modulation,
//! the DC-link regulator and the P&O's current use), [`clock`] (sample instants), and
//! [`params`] (every gain and limit). Once sensorless the PLL and the speed filter use
//! `pll_bandwidth_sensorless` and `speed_filter_bandwidth_sensorless`.
//!
//! The controller itself is split by responsibility into private submodules: `interface`
//! ([`Mode`], [`FaultCode`], [`ControllerInputs`], [`ControllerOutputs`], [`ControllerEvent`],
//! re-exported here), `derived` (the constants derived from the parameters and from the
//! calibration's measured noise), and, as `impl Controller` blocks, `sequence` (the startup
//! sequencer's transitions and guards, the P&O cycle, the loss-of-synchronism supervision) and
//! `stages` (mode changes, faults and fresh starts, the end of calibration and identification,
//! the safe outputs). The controller's state and the per-sample control law are here.
//!
//! Sequencer (docs/design.md §4; times from the rising edge of `enable`):
//! `Stopped → Align → If → Compensate → Terminal2 → Terminal3 → Sensorless`, or with
//! `transition = Direct`: `… → If → Sensorless` at `t_terminal2`. A terminal switch whose
//! precondition fails (compensator not converged, EMF below `e_min_switch`) waits and
//! emits [`ControllerEvent::GuardWaiting`] once. In terminal 3 the speed PI is closed
//! bumplessly (integrator preset to `i_start·cos(theta_comp)`, reference preset to the
//! estimated speed) with the torque command divided by `cos(theta_comp)` (docs/design.md §7),
//! and the P&O maximizes `u_q' = (v_q − R_est i_q)/ω̂_e − L_est i_d` in the control frame
//! (the `L_est i_d` cross-coupling term is zero in steady state since `i_d* = 0`; it
//! keeps the current loop's transients after each move out of the objective). Its final
//! symmetric probe locates the maximum through the objective's slope
//! `u_d' = (v_d − R_est i_d)/ω̂_e + L_est i_q ≈ ψ_f sin(theta_ctrl − theta_e)
//! = −∂u_q'/∂theta_comp`, which does not depend on `R` while `i_d = 0` (docs/design.md §7) and
//! is first order in the angle error (details in [`po`]). When the search has converged
//! the mode becomes `Sensorless` and `theta_comp` stays where it ended (the observer's
//! `R`-induced bias vanishes with `i_d = 0`, so it needs no further tracking).
//!
//! Safe states: `enable = false` gives a controlled stop (zero modulation, DC-link
//! current ramped down at `i_dc_ramp_down`, mode `Stopped`); `enable = true` again is a
//! fresh start with all estimator and regulator states reset. A fault (loss of
//! synchronism, over-current, non-finite input) gives the same safe outputs with mode
//! `Fault`; it stays latched (mode 7, `fault` code kept) until `enable` goes false and
//! then true again, which is a fresh start.
//!
//! Timing (docs/design.md §4): [`Controller::do_step`] runs every sample instant `t0 + k·Ts` in
//! `[t, t+h)`. The command computed from the measurements of sample k is always computed
//! for the interval in which the plant applies it, [t_{k+1}, t_{k+2}) (one cycle of
//! computation delay, as on the DSP): the modulation angle is advanced by 1.5 samples of
//! the control-frame rotation and the DC-link current is predicted one sample ahead.
//! `computation_delay` only decides when that command becomes an output: at sample k+1
//! (`true`, for Gauss–Seidel masters, where the plant steps right after the controller)
//! or at sample k (`false`, for Jacobi masters, which hand it to the plant one step later
//! themselves). Both arrangements therefore give the same trajectory, bit for bit.
//! Angle outputs are those used for the measurements of the last sample instant.

#![forbid(unsafe_code)]

pub mod calibrate;
pub mod clock;
pub mod current;
pub mod dclink;
pub mod estimator;
pub mod observer;
pub mod params;
pub mod pi;
pub mod pll;
pub mod po;
pub mod rident;
pub mod transforms;

mod derived;
mod interface;

pub use interface::{ControllerEvent, ControllerInputs, ControllerOutputs, FaultCode, Mode};
pub use params::{ControllerError, ControllerParams, Transition};

use calibrate::Calibration;
use clock::SampleClock;
use csifoc_math as math;
use current::{CurrentControl, CurrentGains};
use dclink::{DcLink, DcLinkModel};
use derived::{Derived, Tuning, estimator_gains};
use estimator::{Applied, MeasurementEstimator};
use observer::{EmfObserver, ObserverModel};
use pi::Pi;
use pll::Pll;
use po::PerturbObserve;
use rident::ResistanceFit;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;
use transforms::{Cplx, clarke, inv_clarke, inv_park, park, wrap};

/// Smallest DC-link current used as divisor in `m = i_w*/i_dc` (A) (numerical guard only:
/// below it the modulation saturates at |m| = 1 anyway).
const I_DC_DIVISOR_MIN: f64 = 1e-9;

/// Largest angle the I-f stabilizer moves the control angle by (rad).
const IF_DAMPING_MAX_ANGLE: f64 = 0.5;

/// Largest magnitude of a measured current (`i_a`, `i_b`, `i_c`, `i_dc`) the controller
/// accepts (A); beyond it (or not finite) the input is invalid (fault 3). The FMU declares
/// it as the inputs' min/max.
pub const MAX_CURRENT: f64 = 1e4;
/// Largest magnitude of a measured voltage (`v_a`, `v_b`, `v_c`) accepted (V).
pub const MAX_VOLTAGE: f64 = 1e5;
/// Largest magnitude of the speed reference accepted (rpm) (it is then clamped to
/// [`ControllerParams::speed_ref_min`], `speed_ref_max`).
pub const MAX_SPEED_REF: f64 = 1e5;

/// `e^{j·theta_comp}` for the last `theta_comp` it was asked for: a cache, not state —
/// not serialized, and equal to any other (so two controllers in the same state compare
/// equal whatever they computed before).
#[derive(Clone, Copy, Debug, Default)]
struct RotCache {
    valid: bool,
    angle: f64,
    rot: Cplx,
}

impl PartialEq for RotCache {
    fn eq(&self, _: &RotCache) -> bool {
        true
    }
}

/// The controller: all state is serializable and cloneable (FMU get/set/serialize state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    params: ControllerParams,
    derived: Derived,
    clock: SampleClock,
    mode: Mode,
    fault: FaultCode,
    enable_prev: bool,
    /// Sample instant of the last rising edge of `enable` (s).
    t_start: f64,
    /// The Kalman filter of the measurements (used when `estimator` is on).
    est: MeasurementEstimator,
    obs: EmfObserver,
    pll: Pll,
    /// Filtered electrical speed estimate (rad/s).
    omega_f: f64,
    /// The PLL speed low-passed for the I-f stabilizer (rad/s).
    omega_stab: f64,
    /// Virtual frame angle θ* for the next sample (rad).
    theta_v: f64,
    /// Virtual frame speed ω* [rad/s electrical].
    omega_v: f64,
    /// Compensation angle (unwrapped, small) (rad).
    theta_comp: f64,
    /// Compensator residual `wrap(θ* − θ_est − θ_comp)` (rad).
    comp_err: f64,
    speed_pi: Pi,
    /// Rate-limited speed reference (rpm).
    n_ref: f64,
    cur: CurrentControl,
    dc: DcLink,
    po: PerturbObserve,
    /// How long a loss-of-sync condition has lasted (s).
    los_timer: f64,
    /// A guard-waiting event was emitted for the present mode.
    waiting: bool,
    i_dc_ref: f64,
    /// Modulation and duty computed at the last sample, output at the next (delay).
    pending_m: Cplx,
    pending_duty: f64,
    /// The standstill fit of `R` over the end of align.
    r_fit: ResistanceFit,
    /// `R` identified in this start (Ω), used instead of `R_est` once set.
    r_identified: Option<f64>,
    /// Align angle `theta_align` of this start (turned on by each automatic restart) (rad).
    align_base: f64,
    /// Low-passed EMF across the align vector: the d-axis voltage less `R i_d` (V).
    align_e_d: f64,
    /// Time the first align step has been held for a rotor still moving (s).
    align_held: f64,
    /// The same low-pass of `v·i` (W) and `|i|²` (A²) in align: the running fit of R.
    align_vi: f64,
    align_ii: f64,
    /// The zero-current calibration's sums, and what it set.
    calibration: Calibration,
    tuning: Tuning,
    /// Automatic restarts since `enable` went true.
    restarts: u32,
    /// Sample instant from which the pending automatic restart is due (s).
    restart_at: Option<f64>,
    /// The zero-current calibration of this start is under way.
    calibrating: bool,
    /// Searches started again in this terminal 3 (`po_accept`).
    po_retries: u32,
    out: ControllerOutputs,
    #[serde(skip)]
    comp_rot: RotCache,
}

/// The gains of the measurement estimator in use: chosen by the calibration
/// (`noise_tuning`), else those of the parameters (`estimator`), else none.
macro_rules! est_gains {
    ($self:ident) => {
        $self.tuning.est.as_deref().or($self.derived.est.as_deref())
    };
}

// The sequencer and the mode bookkeeping (`impl Controller` in child modules), declared after
// `est_gains!` so that they can use it.
mod sequence;
mod stages;

impl Controller {
    /// A stopped controller whose sample clock starts at `start_time` (s); the first
    /// sample with `enable = true` starts the drive.
    pub fn new(params: ControllerParams, start_time: f64) -> Result<Controller, ControllerError> {
        params.validate()?;
        if !start_time.is_finite() {
            return Err(ControllerError {
                parameter: "startTime",
                message: format!("the start time must be finite; got {start_time}"),
            });
        }
        Ok(Controller {
            derived: Derived::new(&params)?,
            clock: SampleClock::new(start_time, params.ts),
            mode: Mode::Stopped,
            fault: FaultCode::None,
            enable_prev: false,
            t_start: start_time,
            est: MeasurementEstimator::default(),
            obs: EmfObserver::default(),
            pll: Pll::default(),
            omega_f: 0.0,
            omega_stab: 0.0,
            theta_v: 0.0,
            omega_v: 0.0,
            theta_comp: 0.0,
            comp_err: 0.0,
            speed_pi: Pi::default(),
            n_ref: 0.0,
            cur: CurrentControl::default(),
            dc: DcLink::default(),
            po: PerturbObserve::default(),
            los_timer: 0.0,
            waiting: false,
            i_dc_ref: 0.0,
            pending_m: Cplx::ZERO,
            pending_duty: 0.0,
            r_fit: ResistanceFit::default(),
            r_identified: None,
            align_base: params.theta_align,
            align_e_d: 0.0,
            align_held: 0.0,
            align_vi: 0.0,
            align_ii: 0.0,
            calibration: Calibration::default(),
            tuning: Tuning::default(),
            restarts: 0,
            restart_at: None,
            calibrating: false,
            po_retries: 0,
            out: ControllerOutputs::default(),
            comp_rot: RotCache::default(),
            params,
        })
    }

    /// Checks a controller that did not come from [`Controller::new`] and stepping (one
    /// restored from serialized bytes) as strictly as `new` checks its parameters: the
    /// parameters themselves, the constants derived from them, the sample clock, and that
    /// every state and output is finite.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.params.validate()?;
        let state = |message: String| Err(ControllerError { parameter: "state", message });
        if self.derived != Derived::new(&self.params)? {
            return state("the constants derived from the parameters do not match the parameters".into());
        }
        if !self.clock.is_consistent(self.params.ts) {
            return state(format!("the sample clock does not run with Ts = {} s", self.params.ts));
        }
        let scalars = [
            ("t_start", self.t_start),
            ("omega_f", self.omega_f),
            ("omega_stab", self.omega_stab),
            ("theta_v", self.theta_v),
            ("omega_v", self.omega_v),
            ("theta_comp", self.theta_comp),
            ("comp_err", self.comp_err),
            ("n_ref", self.n_ref),
            ("los_timer", self.los_timer),
            ("i_dc_ref", self.i_dc_ref),
            ("pending_duty", self.pending_duty),
            ("pending_m", self.pending_m.re),
            ("pending_m", self.pending_m.im),
            ("align_base", self.align_base),
            ("align_e_d", self.align_e_d),
            ("align_held", self.align_held),
            ("align_vi", self.align_vi),
            ("align_ii", self.align_ii),
            ("restart_at", self.restart_at.unwrap_or(0.0)),
        ];
        if let Some((name, v)) = scalars.into_iter().find(|(_, v)| !v.is_finite()) {
            return state(format!("`{name}` = {v} is not finite"));
        }
        if let Some((name, v)) = self.out.first_non_finite() {
            return state(format!("output `{name}` = {v} is not finite"));
        }
        for (block, finite) in [
            ("measurement estimator", self.est.is_finite()),
            ("observer", self.obs.is_finite()),
            ("PLL", self.pll.is_finite()),
            ("speed PI", self.speed_pi.is_finite()),
            ("current loop", self.cur.is_finite()),
            ("DC-link loop", self.dc.is_finite()),
            ("perturb and observe", self.po.is_finite()),
            ("calibration", self.calibration.is_finite()),
        ] {
            if !finite {
                return state(format!("the {block} state is not finite"));
            }
        }
        if let Some(g) = &self.tuning.est {
            let p = &self.params;
            let (si, sv) = self.tuning.cal.estimator_sigmas(p.noise_threshold_i, p.noise_threshold_v);
            match estimator_gains(p, si, sv) {
                Ok(want) if want == **g => {}
                _ => return state("the estimator's gains do not match the measured noise".into()),
            }
        }
        Ok(())
    }

    /// `e^{j·theta_comp}`, computed again only when `theta_comp` changed (it is constant
    /// in most modes); bit for bit `Cplx::expj(theta_comp)`.
    fn comp_rot(&mut self) -> Cplx {
        let a = self.theta_comp;
        if !(self.comp_rot.valid && self.comp_rot.angle.to_bits() == a.to_bits()) {
            self.comp_rot = RotCache { valid: true, angle: a, rot: Cplx::expj(a) };
        }
        self.comp_rot.rot
    }

    /// The parameters in use.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Retunes the controller during a run: `new` differs from the parameters in use only
    /// in [`params::TUNABLE`] ones ([`ControllerParams::check_retune`]) and applies from the
    /// next sample. The states carry on: the integrators keep their values, so a new
    /// proportional gain moves the output by its change times the present error. A refused
    /// retuning changes nothing.
    pub fn retune(&mut self, new: ControllerParams) -> Result<(), ControllerError> {
        if new == self.params {
            return Ok(());
        }
        self.params.check_retune(&new)?;
        self.derived = Derived::new(&new)?;
        self.params = new;
        Ok(())
    }

    /// Present mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Present fault code.
    pub fn fault(&self) -> FaultCode {
        self.fault
    }

    /// Instant of the next sample that has not run yet (s).
    pub fn next_sample_time(&self) -> f64 {
        self.clock.instant(self.clock.next_index())
    }

    /// Runs every control cycle whose sample instant `t0 + k·Ts` falls in `[t, t+h)`
    /// (integer counter, tolerance 1e-6·Ts), with `inputs` as the measurements; appends
    /// what happened to `events`.
    pub fn do_step(&mut self, t: f64, h: f64, inputs: &ControllerInputs, events: &mut Vec<ControllerEvent>) {
        if !(t.is_finite() && h.is_finite() && h >= 0.0) {
            return;
        }
        while let Some(tk) = self.clock.next_in(t, h) {
            self.sample(tk, inputs, events);
        }
    }

    /// Outputs of the last sample instant.
    pub fn outputs(&self) -> ControllerOutputs {
        self.out
    }

    // ---------------------------------------------------------------------------------
    // One control cycle
    // ---------------------------------------------------------------------------------

    /// One control cycle at sample instant `tk`, then the check of its own outputs: a
    /// non-finite output is a fault ([`FaultCode::NonFinite`]) with the safe outputs,
    /// never a result.
    fn sample(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        if est_gains!(self).is_some() {
            self.est.next_sample();
        }
        self.cycle(tk, inp, ev);
        if let Some((name, value)) = self.out.first_non_finite() {
            if self.mode != Mode::Fault {
                let detail = format!("output `{name}` = {value} is not finite; the safe state replaces this sample");
                self.enter_fault(tk, FaultCode::NonFinite, detail, ev);
            }
            self.dc.rest();
            if !self.i_dc_ref.is_finite() {
                self.i_dc_ref = 0.0;
            }
            self.safe_step(inp.i_dc);
            self.out.zero_non_finite();
        }
    }

    /// The control cycle proper.
    fn cycle(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        // Invalid input (docs/design.md §4 step 7): latch the fault, safe outputs.
        if let Some((name, value)) = first_invalid(inp) {
            if self.mode != Mode::Fault {
                let detail = format!("input `{name}` = {value} is not finite or outside its range");
                self.enter_fault(tk, FaultCode::InvalidInput, detail, ev);
            }
            self.enable_prev = inp.enable;
            self.safe_step(inp.i_dc);
            return;
        }
        // Enable handling: rising edge = fresh start, false = controlled stop.
        let rising = inp.enable && !self.enable_prev;
        self.enable_prev = inp.enable;
        match self.mode {
            Mode::Fault => {
                if rising {
                    self.restarts = 0;
                    self.fresh_start(tk, "enable false then true: fault cleared, fresh start".into(), ev);
                } else if !inp.enable {
                    self.restart_at = None;
                } else if self.restart_at.is_some_and(|t| tk + clock::CLOCK_TOLERANCE * self.params.ts >= t) {
                    // automatic restart (docs/design.md §4.7), aligning 120° further on
                    let after = self.fault;
                    self.restarts += 1;
                    let (attempt, of) = (self.restarts, self.params.restart_attempts);
                    ev.push(ControllerEvent::Restart { time: tk, attempt, of, after });
                    self.fresh_start(tk, format!("automatic restart {attempt} of {of}"), ev);
                }
            }
            Mode::Stopped => {
                if inp.enable {
                    self.restarts = 0;
                    self.fresh_start(tk, "enable true: fresh start".into(), ev);
                }
            }
            _ => {
                if !inp.enable {
                    self.change_mode(tk, Mode::Stopped, "enable went false: controlled stop".into(), ev);
                }
            }
        }
        // Over-current (docs/design.md §4 step 7): any phase current or i_dc above i_max.
        if self.mode != Mode::Fault {
            let peak = [inp.i_a, inp.i_b, inp.i_c, inp.i_dc].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if peak > self.params.i_max {
                let detail = format!(
                    "measured |i| = {peak:.3} A > i_max = {} A (i_a {:.3}, i_b {:.3}, i_c {:.3}, i_dc {:.3})",
                    self.params.i_max, inp.i_a, inp.i_b, inp.i_c, inp.i_dc
                );
                self.enter_fault(tk, FaultCode::OverCurrent, detail, ev);
            }
        }
        if matches!(self.mode, Mode::Stopped | Mode::Fault) {
            self.safe_step(inp.i_dc);
            return;
        }
        self.run(tk, inp, ev);
    }

    /// Control cycle of the running modes (Align … Sensorless).
    fn run(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        let ts = self.params.ts;
        // Time since the start, nudged by the clock tolerance so an instant k·Ts that is
        // meant to equal a switch time (e.g. 3.0 s) is not lost to rounding.
        let tau = tk - self.t_start + clock::CLOCK_TOLERANCE * ts;
        // Zero-current calibration at the start of align (calibrate): the samples read
        // only the sensors' offsets and noise; from its end on the offsets are removed.
        let raw = [inp.i_a, inp.i_b, inp.i_c, inp.v_a, inp.v_b, inp.v_c, inp.i_dc];
        if self.mode == Mode::Align && self.calibrating {
            if tau < self.params.t_calibrate {
                // no current at all meanwhile, DC link included: the safe outputs
                self.calibration.add(&raw);
                self.safe_step(inp.i_dc);
                return;
            }
            self.finish_calibration(tk, ev);
        }
        let o = &self.tuning.cal.offsets;
        let y: [f64; calibrate::CHANNELS] = std::array::from_fn(|k| raw[k] - o[k]);
        // Clarke of the surface measurements (docs/design.md §2).
        let i_raw = clarke(y[0], y[1], y[2]);
        let v_raw = clarke(y[3], y[4], y[5]);
        let i_dc_raw = y[6];

        // Standstill resistance fit over the end of align (rident: v_c = R i_s), on the
        // samples themselves (it averages them).
        let p = &self.params;
        if self.mode == Mode::Align && p.identify_r && tau >= p.t_align - p.r_ident_window {
            self.r_fit.add(i_raw, v_raw);
        }

        // Half a sample along the PLL's speed, e^{jω̂ T_s/2}: the estimator's and the
        // observer's rotation (one sine and cosine for both).
        let half_e = Cplx::expj(0.5 * self.pll.omega() * ts);
        // Measurement estimator (estimator): the control law sees its estimates.
        let (i, v, i_dc) = match est_gains!(self) {
            Some(g) => {
                let x = self.est.update(i_raw, v_raw, i_dc_raw, half_e, p.v_rect_est, g);
                (x.i, x.v, x.i_dc)
            }
            None => (i_raw, v_raw, i_dc_raw),
        };

        // Back-EMF observer (docs/design.md §4: e = v_c − R i_s − L_est di_s/dt, R identified or
        // R_est) and PLL, on the samples themselves: the observer filters in its own
        // synchronous frame, and the estimator's EMF turns with the PLL's own speed, a
        // loop its gains were not computed for (module doc of `estimator`).
        let obs_model = ObserverModel { r: self.r_used(), l: p.l_est, ts, a: self.derived.obs_a };
        let e_hat = self.obs.update_turned(i_raw, v_raw, half_e, &obs_model);
        let e_mag = e_hat.norm();
        // Tracking gains once sensorless: the narrower PLL and speed filter
        // (`pll_bandwidth_sensorless`, `speed_filter_bandwidth_sensorless`).
        let d = &self.derived;
        let (pll_kp, pll_ki, speed_a) = if self.mode == Mode::Sensorless {
            if self.tuning.noisy {
                (d.pll_kp_noisy, d.pll_ki_noisy, d.speed_a_noisy)
            } else {
                (d.pll_kp_run, d.pll_ki_run, d.speed_a_run)
            }
        } else {
            (d.pll_kp, d.pll_ki, d.speed_a)
        };
        let (theta_est, est_rot) = self.pll.update_with(e_hat, e_mag, pll_kp, pll_ki, ts, p.pll_e_floor);
        if self.mode == Mode::Align {
            // The align current holds the rotor: no speed to estimate (keeps the PLL from
            // drifting on the vanishing EMF at standstill).
            self.pll.hold_speed();
        }
        self.omega_f += speed_a * (self.pll.omega() - self.omega_f);
        let n_est = self.omega_f * self.derived.rpm_per_rad;

        // Sequencer (docs/design.md §4 steps 1–6).
        self.sequence(tk, tau, e_mag, n_est, ev);

        // Align vector (docs/design.md §4.6): two steps, first theta_align + align_first_offset,
        // then turned onto theta_align; the virtual frame's d axis 90° behind it.
        if self.mode == Mode::Align {
            self.theta_v = wrap(self.align_angle(tau) - FRAC_PI_2);
        }
        // Virtual frame (docs/design.md §4 step 2): θ* = ∫ω*, ω* ramped at ramp_rate to if_speed.
        let theta_star = self.theta_v;
        let omega_star = self.omega_v;
        if self.mode != Mode::Align {
            self.omega_v = (self.omega_v + self.derived.accel_if * ts).min(self.derived.omega_if);
        }
        self.theta_v = wrap(self.theta_v + omega_star * ts);

        // I-f stabilizer (docs/design.md §4.5): θ_if = θ* − if_damping·(ω̂_e − ω*), with the PLL's
        // own speed (the least lag), faded in from half of `if_damping_speed` to all of it
        // (the PLL locks on the EMF first); it damps the rotor's hunting about θ*.
        let p = &self.params;
        self.omega_stab += self.derived.stab_a * (self.pll.omega() - self.omega_stab);
        let theta_if = if matches!(self.mode, Mode::If | Mode::Compensate) && p.if_damping > 0.0 {
            let n_star = omega_star * self.derived.rpm_per_rad;
            let gate = (2.0 * n_star / p.if_damping_speed - 1.0).clamp(0.0, 1.0);
            let shift = -p.if_damping * (self.omega_stab - omega_star) * gate;
            theta_star + shift.clamp(-IF_DAMPING_MAX_ANGLE, IF_DAMPING_MAX_ANGLE)
        } else {
            theta_star
        };

        // Compensator (docs/design.md §4 step 3): dθ_comp/dt = k·wrap(θ* − θ_est − θ_comp), on the
        // virtual angle itself: the stabilizer's shift averages to zero, and its noise
        // stays out of θ_comp.
        if self.mode == Mode::Compensate {
            let err = wrap(theta_star - theta_est - self.theta_comp);
            self.theta_comp = wrap(self.theta_comp + self.params.comp_gain * ts * err);
            self.comp_err = wrap(theta_star - theta_est - self.theta_comp);
        }

        // Control angle and current reference per mode (docs/design.md §4 steps 1–6).
        let p = &self.params;
        let (theta_ctrl, omega_base, iq_fixed) = match self.mode {
            Mode::Align => (theta_star, 0.0, Some(p.i_start * self.align_level(tau))),
            Mode::If | Mode::Compensate => (theta_if, omega_star, Some(p.i_start)),
            Mode::Terminal2 => (theta_est + self.theta_comp, self.omega_f, Some(self.terminal2_iq(omega_star, n_est))),
            _ => (theta_est + self.theta_comp, self.omega_f, None),
        };
        // e^{j·theta_ctrl}: from the PLL's e^{j·theta_est} rotated by theta_comp where the
        // control frame is theta_est + theta_comp (no sine or cosine of its own)
        let rot = match self.mode {
            Mode::Align | Mode::If | Mode::Compensate => Cplx::expj(theta_ctrl),
            _ => est_rot * self.comp_rot(),
        };
        let i_dq = park(i, rot);
        let v_dq = park(v, rot);

        // Align damping (docs/design.md §4.6): the EMF across the align vector, e_d = v_d − R i_d
        // (low-passed), is the turning rotor's; a d current −align_damping·e_d brakes it.
        // R is the standstill fit R̂ = ⟨v·i⟩/⟨|i|²⟩ running over the same low-pass (the
        // swing's EMF lies across the current and averages out), so that an error of R_est
        // does not feed the damping current back on itself; damping acts from half of
        // the first step's current to the resistance fit's window.
        let mut id_ref = 0.0;
        if self.mode == Mode::Align {
            let (a, p) = (self.derived.align_a, &self.params);
            let (i_s, v_s) = (park(i_raw, rot), park(v_raw, rot));
            self.align_vi += a * (v_s.re * i_s.re + v_s.im * i_s.im - self.align_vi);
            self.align_ii += a * (i_s.norm_sqr() - self.align_ii);
            // the damping acts from half of the first step's current, with at most that
            let i_half = 0.5 * p.align_first_current.min(1.0) * p.i_start;
            let r_hat = if self.align_ii >= i_half * i_half {
                (self.align_vi / self.align_ii).clamp(p.r_est / p.r_ident_ratio_max, p.r_est * p.r_ident_ratio_max)
            } else {
                p.r_est
            };
            let e_d = v_s.re - r_hat * i_s.re;
            self.align_e_d += a * (e_d - self.align_e_d);
            // (not over the resistance fit's window, whose samples must be v_c = R i_s)
            let fitting = p.identify_r && tau >= p.t_align - p.r_ident_window;
            if p.align_damping > 0.0 && self.align_ii >= i_half * i_half && !fitting {
                id_ref = (-p.align_damping * self.align_e_d).clamp(-i_half, i_half);
            }
        }

        let mut theta_comp_rate = 0.0;
        let iq_ref = match iq_fixed {
            Some(iq) => iq,
            None => {
                if self.mode == Mode::Terminal3 {
                    // the sampled voltage and current, averaged by the search's own windows
                    // (the estimator's carry its averaged model's offset from the switched
                    // inverter, about 0.4° in the angle found, and sensor gain errors bias
                    // its blend of model and samples)
                    let (v_po, i_po) =
                        if est_gains!(self).is_some() { (park(v_raw, rot), park(i_raw, rot)) } else { (v_dq, i_dq) };
                    theta_comp_rate = self.po_cycle(v_po, i_po);
                }
                self.speed_cycle(inp.speed_ref, n_est)
            }
        };
        let omega_ctrl = omega_base + theta_comp_rate;

        // Current loop in the control frame (docs/design.md §4): i_w* = i_s* + jω C_filter v_c.
        let p = &self.params;
        let gains = CurrentGains { kp: p.current_kp, ki: p.current_ki, integ_max: p.i_max, c_filter: p.c_filter, ts };
        let i_ref = Cplx::new(id_ref, iq_ref);
        let i_w = self.cur.update(i_ref, i_dq, v_dq, omega_ctrl, &gains);

        // DC-link reference (docs/design.md §4): i_dc_ref = |i_w*|/m_target, floor i_dc_min.
        self.i_dc_ref = (i_w.norm() / p.m_target).max(p.i_dc_min);
        // Computed for application one cycle later in either arrangement (module doc);
        // `computation_delay` only shifts the output below.
        let model = self.dc_model(true);

        // Modulation (docs/design.md §4): m = i_w*/i_dc with i_dc predicted at application, |m| ≤ 1,
        // rotated to the middle of the interval in which it is applied.
        // One sine and cosine for the three rotations along omega_ctrl: half a sample (the
        // prediction of i_dc) and the lead of `model.lead()` samples (1.5 = three halves with
        // the delay, else 0.5) of the modulation and the feed-forward.
        let half = Cplx::expj(0.5 * omega_ctrl * ts);
        let lead = if model.delay { half * half * half } else { half };
        let (i_hat, d_ff) = match est_gains!(self) {
            // the estimator's own prediction, and its DC-link disturbance as feed-forward
            Some(g) => (self.est.predict_i_dc(v * half, g, p.v_rect_est), self.est.disturbance_ahead(g)),
            None => (self.dc.predict_rot(i_dc, v, half, &model), 0.0),
        };
        let (m_dq, limited) = i_w.scale(1.0 / i_hat.max(I_DC_DIVISOR_MIN)).limit(1.0);
        self.cur.set_limited(limited);
        let m_ab = inv_park(m_dq, rot * lead);

        // DC-link PI with v_inv feed-forward and delay compensation (docs/design.md §7).
        let duty = self.dc.duty_rot(self.i_dc_ref, i_hat, m_ab, v, lead, d_ff, &model);
        if est_gains!(self).is_some() {
            self.est.set_command(Applied { m: m_ab, duty });
        }

        let (m_out, duty_out) = if p.computation_delay {
            let prev = (self.pending_m, self.pending_duty);
            self.pending_m = m_ab;
            self.pending_duty = duty;
            prev
        } else {
            (m_ab, duty)
        };
        let (m_a, m_b, m_c) = inv_clarke(m_out);
        self.out = ControllerOutputs {
            m_a,
            m_b,
            m_c,
            duty_dc: duty_out,
            theta_est: wrap(theta_est),
            speed_est: n_est,
            theta_ctrl: wrap(theta_ctrl),
            theta_virtual: wrap(theta_star),
            theta_comp: wrap(self.theta_comp),
            id_ctrl: i_dq.re,
            iq_ctrl: i_dq.im,
            iq_ref,
            i_dc_ref: self.i_dc_ref,
            r_identified: self.r_identified.unwrap_or(0.0),
            noise_i_measured: self.tuning.cal.sigma_i,
            noise_v_measured: self.tuning.cal.sigma_v,
            restarts: self.restarts,
            mode: self.mode,
            fault: self.fault,
        };

        // Loss of synchronism (docs/design.md §4 step 7).
        self.check_sync(tk, e_mag, n_est, omega_star, ev);
    }

    /// DC-link model and gains from the parameters.
    fn dc_model(&self, delay: bool) -> DcLinkModel {
        let p = &self.params;
        DcLinkModel {
            v_rect: p.v_rect_est,
            l_dc: p.l_dc_est,
            r_dc: p.r_dc_est,
            kp: p.dc_kp,
            ki: p.dc_ki,
            ts: p.ts,
            delay,
        }
    }
}

/// The first input that is not finite or outside its range, with its value.
fn first_invalid(inp: &ControllerInputs) -> Option<(&'static str, f64)> {
    [
        ("i_a", inp.i_a, MAX_CURRENT),
        ("i_b", inp.i_b, MAX_CURRENT),
        ("i_c", inp.i_c, MAX_CURRENT),
        ("v_a", inp.v_a, MAX_VOLTAGE),
        ("v_b", inp.v_b, MAX_VOLTAGE),
        ("v_c", inp.v_c, MAX_VOLTAGE),
        ("i_dc", inp.i_dc, MAX_CURRENT),
        ("speed_ref", inp.speed_ref, MAX_SPEED_REF),
    ]
    .into_iter()
    .find(|(_, v, limit)| !v.is_finite() || v.abs() > *limit)
    .map(|(n, v, _)| (n, v))
}

#[cfg(test)]
mod tests;
