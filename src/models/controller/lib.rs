//! The `CsiFocController` FMU: the variable table of docs/design.md §4 and its mapping onto
//! [`csifoc_controller::Controller`].
//!
//! Owns: names, units, defaults and bounds of the controller FMU's variables, and how
//! controller events reach the importer's log. Must not hold control equations (they live
//! in `csifoc_controller`).
//! This crate is what the `CsiFocController` FMU binary and the packager share; it knows nothing of
//! the plant and holds no C-ABI code (that is `csifoc_fmi2::abi`).

#![forbid(unsafe_code)]

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use csifoc_controller::{Controller, ControllerEvent, ControllerInputs, ControllerParams, FaultCode, Mode, Transition};
use csifoc_fmi2::{Model, ModelInfo, StepLog, Values, VarDecl};

mod decl;

pub use decl::ControllerVar;
use decl::INFO;

/// The GUID of the FMU, computed at build time from `decl.rs` (the build script).
pub const GUID: &str = include!(concat!(env!("OUT_DIR"), "/guid.rs"));

/// The FMI 3.0 instantiation token of the FMU, computed at build time from `decl.rs`.
pub const TOKEN: &str = include!(concat!(env!("OUT_DIR"), "/token.rs"));

/// The controller FMU's model.
///
/// Time: the controller runs on the time since the start time — the sum of the
/// communication steps, from 0 — so its sample instants are exact multiples of `Ts`
/// whatever `startTime` is (an absolute time of 1e12 s has a resolution of about 1e-4 s,
/// a whole sample). Results are therefore the same for every start time; log lines show
/// the absolute time.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ControllerModel {
    controller: Controller,
    /// An input the importer tried to set to a non-finite value: fed to the controller as
    /// NaN at its next sample, which latches fault InvalidInput.
    poisoned: Option<String>,
    /// `startTime` of fmi2SetupExperiment (s), for log lines only.
    start_time: f64,
    /// Time since the start (s): the sum of the communication steps taken.
    elapsed: f64,
}

/// Names of the inputs `on_invalid_input` may poison.
const POISONABLE: [&str; 8] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "speed_ref"];

fn params(v: &Values) -> Result<ControllerParams, String> {
    use ControllerVar::*;
    let t = v.integer(transition);
    let count = |var: ControllerVar| u32::try_from(v.integer(var)).map_err(|_| format!("{var:?} must be >= 0"));
    Ok(ControllerParams {
        ts: v.real(Ts),
        pole_pairs: count(pole_pairs)?,
        r_est: v.real(R_est),
        l_est: v.real(L_est),
        psi_f_est: v.real(psi_f_est),
        c_filter: v.real(C_filter),
        v_rect_est: v.real(v_rect_est),
        l_dc_est: v.real(L_dc_est),
        r_dc_est: v.real(R_dc_est),
        i_start: v.real(i_start),
        t_align: v.real(t_align),
        t_align_ramp: v.real(t_align_ramp),
        theta_align: v.real(theta_align),
        ramp_rate: v.real(ramp_rate),
        if_speed: v.real(if_speed),
        t_compensate: v.real(t_compensate),
        t_terminal2: v.real(t_terminal2),
        t_terminal3: v.real(t_terminal3),
        transition: Transition::from_i32(t)
            .ok_or_else(|| format!("transition = {t}: use 0 (smooth, the method) or 1 (direct, the baseline)"))?,
        computation_delay: v.boolean(computation_delay),
        observer_bandwidth: v.real(observer_bandwidth),
        pll_bandwidth: v.real(pll_bandwidth),
        pll_damping: v.real(pll_damping),
        pll_e_floor: v.real(pll_e_floor),
        speed_filter_bandwidth: v.real(speed_filter_bandwidth),
        current_kp: v.real(current_kp),
        current_ki: v.real(current_ki),
        dc_kp: v.real(dc_kp),
        dc_ki: v.real(dc_ki),
        m_target: v.real(m_target),
        i_dc_min: v.real(i_dc_min),
        i_dc_ramp_down: v.real(i_dc_ramp_down),
        i_dc_off: v.real(i_dc_off),
        speed_kp: v.real(speed_kp),
        speed_ki: v.real(speed_ki),
        iq_max: v.real(iq_max),
        cos_min: v.real(cos_min),
        speed_ref_min: v.real(speed_ref_min),
        speed_ref_max: v.real(speed_ref_max),
        speed_ref_rate: v.real(speed_ref_rate),
        comp_gain: v.real(comp_gain),
        comp_tol: v.real(comp_tol),
        e_min_switch: v.real(e_min_switch),
        po_step: v.real(po_step),
        po_step_min: v.real(po_step_min),
        po_step_max: v.real(po_step_max),
        po_grow: v.real(po_grow),
        po_shrink: v.real(po_shrink),
        po_cycles: count(po_cycles)?,
        po_settle_cycles: count(po_settle_cycles)?,
        po_slew: v.real(po_slew),
        po_tol: v.real(po_tol),
        po_probe_rounds: count(po_probe_rounds)?,
        po_timeout: v.real(po_timeout),
        i_max: v.real(i_max),
        los_speed_error: v.real(los_speed_error),
        los_emf_ratio_min: v.real(los_emf_ratio_min),
        los_emf_ratio_max: v.real(los_emf_ratio_max),
        los_time: v.real(los_time),
        los_min_speed: v.real(los_min_speed),
        identify_r: v.boolean(identify_r),
        r_ident_window: v.real(r_ident_window),
        r_ident_ratio_max: v.real(r_ident_ratio_max),
        estimator: v.boolean(estimator),
        est_sigma_i: v.real(est_sigma_i),
        est_sigma_v: v.real(est_sigma_v),
        est_q_iw: v.real(est_q_iw),
        est_q_e: v.real(est_q_e),
        est_q_dc: v.real(est_q_dc),
        f_grid_est: v.real(f_grid_est),
        pll_bandwidth_sensorless: v.real(pll_bandwidth_sensorless),
        speed_filter_bandwidth_sensorless: v.real(speed_filter_bandwidth_sensorless),
        align_first_offset: v.real(align_first_offset),
        t_align_first: v.real(t_align_first),
        t_align_slew: v.real(t_align_slew),
        align_first_current: v.real(align_first_current),
        align_damping: v.real(align_damping),
        align_damping_bandwidth: v.real(align_damping_bandwidth),
        align_park_emf: v.real(align_park_emf),
        t_align_extend: v.real(t_align_extend),
        if_damping: v.real(if_damping),
        if_damping_speed: v.real(if_damping_speed),
        if_damping_bandwidth: v.real(if_damping_bandwidth),
        terminal2_speed_kp: v.real(terminal2_speed_kp),
        po_accept: v.real(po_accept),
        po_guide: v.real(po_guide),
        restart_attempts: count(restart_attempts)?,
        restart_delay: v.real(restart_delay),
        t_calibrate: v.real(t_calibrate),
        noise_threshold_i: v.real(noise_threshold_i),
        noise_threshold_v: v.real(noise_threshold_v),
        pll_bandwidth_noisy: v.real(pll_bandwidth_noisy),
        speed_filter_bandwidth_noisy: v.real(speed_filter_bandwidth_noisy),
        noise_tuning: v.boolean(noise_tuning),
    })
}

/// Whether the parameter values in `v` make a valid controller (ranges and cross-checks,
/// [`ControllerParams::validate`]): what a retuning during the run must pass
/// ([`Model::retune`]); `Err` says what is wrong.
pub fn check_parameters(v: &Values) -> Result<(), String> {
    params(v)?.validate().map_err(|e| e.to_string())
}

fn inputs(v: &Values, poisoned: Option<&str>) -> ControllerInputs {
    use ControllerVar::*;
    let read = |var: ControllerVar, name: &str| if poisoned == Some(name) { f64::NAN } else { v.real(var) };
    ControllerInputs {
        i_a: read(i_a, "i_a"),
        i_b: read(i_b, "i_b"),
        i_c: read(i_c, "i_c"),
        v_a: read(v_a, "v_a"),
        v_b: read(v_b, "v_b"),
        v_c: read(v_c, "v_c"),
        i_dc: read(i_dc, "i_dc"),
        speed_ref: read(speed_ref, "speed_ref"),
        enable: v.boolean(enable),
    }
}

impl Model for ControllerModel {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDecl] {
        ControllerVar::TABLE
    }

    fn guid() -> Cow<'static, str> {
        Cow::Borrowed(GUID)
    }

    fn instantiation_token() -> Cow<'static, str> {
        Cow::Borrowed(TOKEN)
    }

    fn initialize(values: &Values, start_time: f64, _log: &mut StepLog) -> Result<Self, String> {
        let controller = Controller::new(params(values)?, 0.0).map_err(|e| e.to_string())?;
        Ok(ControllerModel { controller, poisoned: None, start_time, elapsed: 0.0 })
    }

    /// One control cycle per sample instant in the step, plus one.
    fn step_cost(&self, h: f64, _values: &Values) -> f64 {
        (h / self.controller.params().ts).ceil() + 1.0
    }

    fn validate(&self, values: &Values) -> Result<(), String> {
        self.controller.validate().map_err(|e| e.to_string())?;
        if params(values)? != *self.controller.params() {
            return Err("the controller's parameters differ from the parameter values stored with it".into());
        }
        if !(self.start_time.is_finite() && self.elapsed.is_finite() && self.elapsed >= 0.0) {
            return Err(format!("start time {} or elapsed time {} is not valid", self.start_time, self.elapsed));
        }
        if let Some(name) = &self.poisoned
            && !POISONABLE.contains(&name.as_str())
        {
            return Err(format!("`{name}` is not an input that can be poisoned"));
        }
        Ok(())
    }

    fn write_outputs(&self, v: &mut Values) {
        use ControllerVar::*;
        let o = self.controller.outputs();
        for (var, x) in [
            (m_a, o.m_a),
            (m_b, o.m_b),
            (m_c, o.m_c),
            (duty_dc, o.duty_dc),
            (theta_est, o.theta_est),
            (speed_est, o.speed_est),
            (theta_ctrl, o.theta_ctrl),
            (theta_virtual, o.theta_virtual),
            (theta_comp, o.theta_comp),
            (id_ctrl, o.id_ctrl),
            (iq_ctrl, o.iq_ctrl),
            (iq_ref, o.iq_ref),
            (i_dc_ref, o.i_dc_ref),
            (R_identified, o.r_identified),
            (noise_i_measured, o.noise_i_measured),
            (noise_v_measured, o.noise_v_measured),
        ] {
            v.set_real(var, x);
        }
        v.set_integer(mode, o.mode as i32);
        v.set_integer(fault, o.fault as i32);
        v.set_integer(restarts, o.restarts as i32);
    }

    fn do_step(&mut self, _t: f64, h: f64, values: &Values, log: &mut StepLog) -> Result<(), String> {
        let mut events = Vec::new();
        let inputs = inputs(values, self.poisoned.as_deref());
        // The layer has checked that the importer's t continues from the last step, so the
        // controller runs on the elapsed time (see the type's documentation).
        self.controller.do_step(self.elapsed, h, &inputs, &mut events);
        self.elapsed += h;
        if self.controller.mode() == Mode::Fault {
            self.poisoned = None;
        }
        for e in events {
            let e = e.shifted(self.start_time);
            match e {
                ControllerEvent::Fault { .. } => log.warning(e.to_string()),
                _ => log.event(e.to_string()),
            }
        }
        Ok(())
    }

    /// A gain or limit retuned during the run (the table's tunable parameters, the
    /// controller's `TUNABLE`): checked as a whole and taken from the next sample.
    fn retune(&mut self, values: &Values) -> Result<(), String> {
        let new = params(values)?;
        self.controller.retune(new).map_err(|e| e.to_string())
    }

    fn on_invalid_input(&mut self, name: &str, value: f64) -> Option<String> {
        if !POISONABLE.contains(&name) {
            return None;
        }
        self.poisoned = Some(name.to_string());
        Some(format!(
            "input {name} = {value} is not finite: the controller goes to fault {} (invalid input) at its next sample",
            FaultCode::InvalidInput as i32
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use csifoc_fmi2::description::validate_table;

    #[test]
    fn controller_table_is_legal_and_defaults_match_the_controller_defaults() {
        validate_table(ControllerVar::TABLE).unwrap();
        let p = params(&Values::from_table(ControllerVar::TABLE)).unwrap();
        assert_eq!(p, ControllerParams::default());
    }

    #[test]
    fn every_parameter_and_measurement_input_declares_a_range_the_controller_checks_alike() {
        use csifoc_fmi2::{Causality, VarType};
        for r in csifoc_controller::params::RANGES {
            let d = ControllerVar::TABLE.iter().find(|d| d.name == r.name).unwrap_or_else(|| panic!("{}", r.name));
            assert_eq!((d.min, d.max), (Some(r.min), Some(r.max)), "range of `{}`", r.name);
        }
        for d in ControllerVar::TABLE {
            let bounded = d.min.is_some() && d.max.is_some();
            if d.ty != VarType::Boolean && matches!(d.causality, Causality::Parameter | Causality::Input) {
                assert!(bounded, "`{}` has no declared range", d.name);
            }
        }
        // the bounds are exactly what the controller accepts: a value at a bound initializes
        for r in csifoc_controller::params::RANGES {
            let at = ControllerVar::TABLE.iter().position(|d| d.name == r.name).unwrap();
            for v in [r.min, r.max] {
                let mut values = Values::from_table(ControllerVar::TABLE);
                values.set(at, v);
                if let Err(e) = params(&values).and_then(|p| p.validate().map_err(|e| e.to_string())) {
                    // only a cross-check with another parameter may refuse a bound
                    assert!(!e.starts_with(&format!("parameter `{}`: must be in", r.name)), "{e}");
                }
            }
        }
    }

    #[test]
    fn step_cost_counts_control_cycles() {
        let values = Values::from_table(ControllerVar::TABLE);
        let m = ControllerModel::initialize(&values, 0.0, &mut StepLog::default()).unwrap();
        assert_eq!(m.step_cost(1e-4, &values), 2.0);
        assert_eq!(m.step_cost(1.0, &values), 10_001.0);
        assert!(m.step_cost(1e9, &values) > csifoc_fmi2::MAX_STEP_COST);
        assert!(m.step_cost(1e300, &values) > csifoc_fmi2::MAX_STEP_COST);
    }

    #[test]
    fn validate_refuses_a_model_whose_parameters_differ_from_the_values() {
        let values = Values::from_table(ControllerVar::TABLE);
        let m = ControllerModel::initialize(&values, 0.0, &mut StepLog::default()).unwrap();
        m.validate(&values).unwrap();
        let mut other = values.clone();
        other.set_real(ControllerVar::R_est, 10.0);
        assert!(m.validate(&other).unwrap_err().contains("differ"));
        let mut bad = m.clone();
        bad.poisoned = Some("enable".into());
        assert!(bad.validate(&values).is_err());
    }

    #[test]
    fn the_tunable_parameters_are_the_controllers_retunable_ones() {
        let table: Vec<&str> = ControllerVar::TABLE
            .iter()
            .filter(|d| d.variability == csifoc_fmi2::vars::Variability::Tunable)
            .map(|d| d.name)
            .collect();
        let mut expected = csifoc_controller::params::TUNABLE.to_vec();
        let mut got = table.clone();
        expected.sort_unstable();
        got.sort_unstable();
        assert_eq!(got, expected);
    }

    #[test]
    fn fault_codes_are_documented() {
        let n = (ControllerModel::info().notes_html)();
        for f in FaultCode::ALL {
            assert!(n.contains(f.describe()), "{f:?}");
        }
    }
}
