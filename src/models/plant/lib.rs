//! The `CsiPmsmPlant` FMU: the variable table of docs/design.md §3 and its mapping onto
//! [`csifoc_plant::Plant`].
//!
//! Owns: names, units, defaults and bounds of the plant FMU's variables. Must not hold
//! plant equations (they live in `csifoc_plant`).
//! This crate is what the `CsiPmsmPlant` FMU binary and the packager share; it knows nothing of
//! the controller and holds no C-ABI code (that is `csifoc_fmi2::abi`).

#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

use std::borrow::Cow;
use std::cell::Cell;

use csifoc_fmi2::{Model, ModelInfo, StepLog, Values, VarDecl};
use csifoc_plant::{CableModel, InverterModel, Plant, PlantError, PlantInputs, PlantParams, RectifierModel};

mod decl;

use decl::INFO;
pub use decl::PlantVar;

/// The GUID of the FMU, computed at build time from `decl.rs` (the build script).
pub const GUID: &str = include!(concat!(env!("OUT_DIR"), "/guid.rs"));

/// The FMI 3.0 instantiation token of the FMU, computed at build time from `decl.rs`.
pub const TOKEN: &str = include!(concat!(env!("OUT_DIR"), "/token.rs"));

/// The plant FMU's model: the plant plus what the binding remembers between steps.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlantModel {
    plant: Plant,
    /// The last [`Model::step_cost`] of the plant's own parameters, with the `h`, `R_c` and
    /// `T_break` it was counted for (the other parameters are fixed): the work bound is
    /// checked before every step, and a master steps with one h. Derived, not state.
    #[serde(skip)]
    cost: Cell<Option<StepCost>>,
}

/// A step cost and the bits of the `h`, `R_c` and `T_break` it was counted for.
#[derive(Clone, Copy, Debug)]
struct StepCost {
    key: [u64; 3],
    cost: f64,
}

/// Whether the parameter values in `v` make a valid plant (the checks of the plant's
/// construction, cross-checks included): what a retuning of `R_c` or `T_break` during the run
/// must pass ([`Model::retune`]); `Err` says what is wrong.
pub fn check_parameters(v: &Values) -> Result<(), String> {
    params(v)?.validate().map_err(|e| e.to_string())
}

/// The internal steps a communication step `h` takes with the parameters in `v`
/// ([`PlantParams::internal_steps`]; `None` when they are not a workable set): what
/// `fmi2DoStep` counts against its work bound.
pub fn internal_steps(v: &Values, h: f64) -> Option<u64> {
    params(v).ok().filter(|p| p.validate().is_ok()).map(|p| p.internal_steps(h))
}

fn params(v: &Values) -> Result<PlantParams, String> {
    use PlantVar::*;
    let code = v.integer(cable_model);
    let cable = CableModel::from_code(code)
        .ok_or_else(|| format!("cable_model = {code} is not a cable model; use 0 (series R-L) or 1 (pi section)"))?;
    let code = v.integer(inverter_model);
    let inverter =
        InverterModel::from_code(code).ok_or_else(|| PlantError::UnknownInverterModel { code }.to_string())?;
    let code = v.integer(rectifier_model);
    let rectifier =
        RectifierModel::from_code(code).ok_or_else(|| PlantError::UnknownRectifierModel { code }.to_string())?;
    let code = v.integer(adc_bits);
    let bits = u32::try_from(code).map_err(|_| format!("adc_bits = {code}: set adc_bits to 0 (ideal) or 1..24"))?;
    let code = v.integer(noise_seed);
    let seed = u32::try_from(code).map_err(|_| format!("noise_seed = {code}: set noise_seed to a value >= 0"))?;
    Ok(PlantParams {
        r_s: v.real(R_s),
        l_s: v.real(L_s),
        r_c: v.real(R_c),
        l_c: v.real(L_c),
        c_c: v.real(C_c),
        pole_pairs: u32::try_from(v.integer(pole_pairs)).map_err(|_| "pole_pairs must be >= 1".to_string())?,
        v_grid: v.real(V_grid),
        f_grid: v.real(f_grid),
        l_dc: v.real(L_dc),
        c_o: v.real(C_o),
        psi_f: v.real(psi_f),
        j: v.real(J),
        b: v.real(B),
        k_pump: v.real(k_pump),
        t_break: v.real(T_break),
        r_dc: v.real(R_dc),
        theta0: v.real(theta0),
        cable_model: cable,
        h_max: v.real(h_max),
        inverter_model: inverter,
        t_sw: v.real(T_sw),
        rectifier_model: rectifier,
        noise_i: v.real(noise_i),
        noise_v: v.real(noise_v),
        adc_bits: bits,
        i_fs: v.real(i_fs),
        v_fs: v.real(v_fs),
        noise_seed: seed,
        gain_error_i_a: v.real(gain_error_i_a),
        gain_error_i_b: v.real(gain_error_i_b),
        gain_error_i_c: v.real(gain_error_i_c),
        gain_error_v_a: v.real(gain_error_v_a),
        gain_error_v_b: v.real(gain_error_v_b),
        gain_error_v_c: v.real(gain_error_v_c),
        gain_error_i_dc: v.real(gain_error_i_dc),
        offset_i_a: v.real(offset_i_a),
        offset_i_b: v.real(offset_i_b),
        offset_i_c: v.real(offset_i_c),
        offset_v_a: v.real(offset_v_a),
        offset_v_b: v.real(offset_v_b),
        offset_v_c: v.real(offset_v_c),
        offset_i_dc: v.real(offset_i_dc),
    })
}

/// `params` with the tunable parameters `R_c` and `T_break` as set in `v`: what the next step
/// runs with.
fn tuned(params: &PlantParams, v: &Values) -> PlantParams {
    PlantParams { r_c: v.real(PlantVar::R_c), t_break: v.real(PlantVar::T_break), ..params.clone() }
}

/// Whether a tunable parameter in `v` differs from the one `params` holds (set since the last step).
fn retuned(params: &PlantParams, v: &Values) -> bool {
    v.real(PlantVar::R_c) != params.r_c || v.real(PlantVar::T_break) != params.t_break
}

fn inputs(v: &Values) -> PlantInputs {
    use PlantVar::*;
    PlantInputs {
        m_a: v.real(m_a),
        m_b: v.real(m_b),
        m_c: v.real(m_c),
        duty_dc: v.real(duty_dc),
        load_torque: v.real(load_torque),
    }
}

impl Model for PlantModel {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDecl] {
        PlantVar::TABLE
    }

    fn guid() -> Cow<'static, str> {
        Cow::Borrowed(GUID)
    }

    fn instantiation_token() -> Cow<'static, str> {
        Cow::Borrowed(TOKEN)
    }

    fn initialize(values: &Values, _start_time: f64, _log: &mut StepLog) -> Result<Self, String> {
        let plant = Plant::new(params(values)?).map_err(|e| e.to_string())?;
        Ok(PlantModel { plant, cost: Cell::new(None) })
    }

    /// Internal steps of a communication step ([`Plant::internal_steps`]; a step with a
    /// stick/slip or diode event adds a bounded number of short pieces), with the `R_c` and
    /// `T_break` the step will use.
    fn step_cost(&self, h: f64, values: &Values) -> f64 {
        let p = self.plant.params();
        if !retuned(p, values) {
            let key = [h.to_bits(), p.r_c.to_bits(), p.t_break.to_bits()];
            if let Some(c) = self.cost.get()
                && c.key == key
            {
                return c.cost;
            }
            let cost = self.plant.internal_steps(h) as f64;
            self.cost.set(Some(StepCost { key, cost }));
            return cost;
        }
        let next = tuned(self.plant.params(), values);
        match next.validate() {
            Ok(()) => next.internal_steps(h) as f64,
            Err(_) => self.plant.internal_steps(h) as f64, // the step will refuse it
        }
    }

    fn validate(&self, values: &Values) -> Result<(), String> {
        self.plant.params().validate().map_err(|e| e.to_string())?;
        // R_c and T_break are tunable: a value set since the last step is applied at the next one
        let (r_c, t_break) = (self.plant.params().r_c, self.plant.params().t_break);
        let stored = PlantParams { r_c, t_break, ..params(values)? };
        if stored != *self.plant.params() {
            return Err("the plant's parameters differ from the parameter values stored with it".into());
        }
        if !self.plant.state_is_finite() {
            return Err("the plant's state is not finite".into());
        }
        Ok(())
    }

    fn write_outputs(&self, v: &mut Values) {
        use PlantVar::*;
        let o = self.plant.outputs();
        for (var, x) in [
            (i_a, o.i_a),
            (i_b, o.i_b),
            (i_c, o.i_c),
            (v_a, o.v_a),
            (v_b, o.v_b),
            (v_c, o.v_c),
            (i_dc, o.i_dc),
            (theta_e, o.theta_e),
            (speed, o.speed),
            (torque, o.torque),
            (i_d, o.i_d),
            (i_q, o.i_q),
            (v_dc, o.v_dc),
        ] {
            v.set_real(var, x);
        }
        v.set_boolean(m_limited, o.m_limited);
    }

    /// A new `R_c` or `T_break` set during the run: refused at once when the parameter set with
    /// it would be invalid (it applies from the next step, below).
    fn retune(&mut self, values: &Values) -> Result<(), String> {
        tuned(self.plant.params(), values).validate().map_err(|e| e.to_string())
    }

    fn do_step(&mut self, t: f64, h: f64, values: &Values, log: &mut StepLog) -> Result<(), String> {
        // the tunable R_c and T_break, as last set
        let (r_c, t_break) = (self.plant.params().r_c, self.plant.params().t_break);
        self.plant
            .set_cable_resistance(values.real(PlantVar::R_c))
            .map_err(|e| format!("t = {t}: {e}; R_c stays {r_c} Ohm"))?;
        self.plant
            .set_breakaway_torque(values.real(PlantVar::T_break))
            .map_err(|e| format!("t = {t}: {e}; T_break stays {t_break} N.m"))?;
        let was_limited = self.plant.m_limited();
        self.plant.try_step(&inputs(values), h).map_err(|e| format!("t = {t}: {e}"))?;
        if self.plant.m_limited() && !was_limited {
            log.event(format!(
                "t = {t}: |m_alphabeta| > 1 after removing the common mode; the modulation was limited to 1"
            ));
        }
        if !self.plant.state_is_finite() {
            return Err(format!(
                "the plant state became non-finite during the step to {}; check the parameters (e.g. a very small \
                 L or C with a large h_max) and reduce h_max",
                t + h
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use csifoc_fmi2::description::validate_table;
    use csifoc_plant::ranges as R;

    #[test]
    fn plant_table_is_legal_and_defaults_match_the_plant_defaults() {
        validate_table(PlantVar::TABLE).unwrap();
        let p = params(&Values::from_table(PlantVar::TABLE)).unwrap();
        assert_eq!(p, PlantParams::default());
    }

    /// Every parameter declares min and max: the max is the plant's, the min too, or 0 for
    /// a strictly positive quantity (whose floor the plant checks); just beyond either of the
    /// plant's bounds the plant refuses the value, naming the parameter.
    #[test]
    fn step_cost_counts_internal_steps_and_validate_refuses_parameters_that_differ() {
        let values = Values::from_table(PlantVar::TABLE);
        let m = PlantModel::initialize(&values, 0.0, &mut StepLog::default()).unwrap();
        assert_eq!(m.step_cost(1e-4, &values), 1.0); // the default h_max = 1e-4 s, series cable
        assert_eq!(m.step_cost(1e-3, &values), 10.0);
        assert!(m.step_cost(1e9, &values) > csifoc_fmi2::MAX_STEP_COST);
        m.validate(&values).unwrap();
        let mut other = values.clone();
        other.set_real(PlantVar::h_max, 1e-6);
        assert!(m.validate(&other).unwrap_err().contains("differ"));
    }

    #[test]
    fn every_parameter_declares_the_range_the_plant_accepts() {
        use PlantVar::*;
        let declared = |v: PlantVar| {
            let d = PlantVar::TABLE[v as usize];
            (
                d.min.unwrap_or_else(|| panic!("{} has no min", d.name)),
                d.max.unwrap_or_else(|| panic!("{} has no max", d.name)),
            )
        };
        let cases = [
            (R_s, R::R_S),
            (L_s, R::L_S),
            (R_c, R::R_C),
            (L_c, R::L_C),
            (C_c, R::C_C),
            (pole_pairs, R::POLE_PAIRS),
            (V_grid, R::V_GRID),
            (f_grid, R::F_GRID),
            (L_dc, R::L_DC),
            (C_o, R::C_O),
            (psi_f, R::PSI_F),
            (J, R::J),
            (B, R::B),
            (k_pump, R::K_PUMP),
            (T_break, R::T_BREAK),
            (R_dc, R::R_DC),
            (theta0, R::THETA0),
            (cable_model, (0.0, 1.0)),
            (h_max, R::H_MAX),
            (gain_error_i_a, R::GAIN_ERROR),
            (gain_error_i_b, R::GAIN_ERROR),
            (gain_error_i_c, R::GAIN_ERROR),
            (gain_error_v_a, R::GAIN_ERROR),
            (gain_error_v_b, R::GAIN_ERROR),
            (gain_error_v_c, R::GAIN_ERROR),
            (gain_error_i_dc, R::GAIN_ERROR),
            (offset_i_a, R::OFFSET_I),
            (offset_i_b, R::OFFSET_I),
            (offset_i_c, R::OFFSET_I),
            (offset_v_a, R::OFFSET_V),
            (offset_v_b, R::OFFSET_V),
            (offset_v_c, R::OFFSET_V),
            (offset_i_dc, R::OFFSET_I),
        ];
        let strictly_positive = [L_s, L_c, V_grid, f_grid, L_dc, C_o, psi_f, J];
        for (var, (lo, hi)) in cases {
            let want = if strictly_positive.contains(&var) { (0.0, hi) } else { (lo, hi) };
            assert_eq!(declared(var), want, "{var:?}");
            if strictly_positive.contains(&var) {
                assert!(lo > 0.0, "{var:?}: the plant's floor must be positive");
            }
        }
        for d in PlantVar::TABLE.iter().filter(|d| d.causality == csifoc_fmi2::Causality::Parameter) {
            assert!(d.min.is_some() && d.max.is_some(), "{} has no declared range", d.name);
        }
        // Just outside a bound: the plant refuses it, naming the parameter.
        for (var, (lo, hi)) in cases {
            if var == cable_model {
                continue;
            }
            for bad in [lo - (lo.abs() * 1e-3).max(1e-12), hi * (1.0 + 1e-3)] {
                let mut v = Values::from_table(PlantVar::TABLE);
                if var == pole_pairs {
                    v.set_integer(var, bad.round() as i32 + if bad > hi { 1 } else { -1 });
                } else {
                    v.set_real(var, bad);
                }
                let name = PlantVar::TABLE[var as usize].name;
                let err = params(&v).and_then(|p| Plant::new(p).map_err(|e| e.to_string()));
                let msg = err.expect_err(&format!("{name} = {bad} accepted"));
                assert!(msg.contains(name), "{name} = {bad}: {msg}");
            }
        }
    }

    /// The table's tunable parameters are exactly those the model applies at the next step
    /// (`tuned`): R_c and T_break; a pending T_break is counted, checked and applied like R_c.
    #[test]
    fn the_tunable_parameters_are_r_c_and_t_break_and_apply_from_the_next_step() {
        let tunable: Vec<&str> = PlantVar::TABLE
            .iter()
            .filter(|d| d.variability == csifoc_fmi2::Variability::Tunable)
            .map(|d| d.name)
            .collect();
        assert_eq!(tunable, ["R_c", "T_break"]);
        let mut v = Values::from_table(PlantVar::TABLE);
        let mut log = StepLog::default();
        let mut m = PlantModel::initialize(&v, 0.0, &mut log).unwrap();
        v.set_real(PlantVar::T_break, 50.0);
        m.retune(&v).unwrap();
        assert_eq!(m.step_cost(1e-4, &v), 1.0);
        assert!(m.validate(&v).is_ok(), "a pending T_break is not a mismatch");
        m.do_step(0.0, 1e-4, &v, &mut log).unwrap();
        assert_eq!(m.plant.params().t_break, 50.0);
        m.validate(&v).unwrap();
        let mut bad = v.clone();
        bad.set_real(PlantVar::T_break, -1.0);
        assert!(m.retune(&bad).unwrap_err().contains("T_break"));
    }

    #[test]
    fn a_non_finite_input_fails_the_step_naming_it_and_leaves_the_plant_unchanged() {
        let mut v = Values::from_table(PlantVar::TABLE);
        let mut log = StepLog::default();
        let mut m = PlantModel::initialize(&v, 0.0, &mut log).unwrap();
        v.set_real(PlantVar::duty_dc, 0.2);
        v.set_real(PlantVar::m_a, 0.5);
        m.do_step(0.0, 1e-4, &v, &mut log).unwrap();
        let before = m.clone();
        v.set_real(PlantVar::load_torque, f64::NAN);
        let err = m.do_step(1e-4, 1e-4, &v, &mut log).unwrap_err();
        assert!(err.contains("load_torque = NaN"), "{err}");
        assert_eq!(m.plant, before.plant);
    }
}
