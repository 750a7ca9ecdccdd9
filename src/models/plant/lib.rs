//! The `CsiPmsmPlant` FMU: the variable table of DESIGN.md §3 and its mapping onto
//! [`csifoc_plant::Plant`].
//!
//! Owns: names, units, defaults and bounds of the plant FMU's variables. Must not hold
//! plant equations (they live in `csifoc_plant`).
//! This crate is what the `CsiPmsmPlant` FMU binary and the packager share; it knows nothing of
//! the controller and holds no C-ABI code (that is `csifoc_fmi2::abi`).

#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

use csifoc_fmi2::{DefaultExperiment, Model, ModelInfo, StepLog, Values, VarDecl, variables};
use csifoc_plant::{CableModel, Plant, PlantInputs, PlantParams};

variables! {
    /// Variables of `CsiPmsmPlant`; the discriminant is the value reference.
    pub enum PlantVar {
        R_s = real_parameter(2.16, "Ohm").min(0.0).describe("Stator resistance per phase"),
        L_s = real_parameter(4.56e-3, "H").min(0.0).display("mH").describe("Stator inductance per phase (> 0)"),
        R_c = real_parameter(11.76, "Ohm").min(0.0).describe("Cable series resistance per phase"),
        L_c = real_parameter(9.7e-3, "H").min(0.0).display("mH").describe("Cable series inductance per phase (> 0)"),
        C_c = real_parameter(111e-9, "F").min(0.0).display("uF").describe("Cable shunt capacitance per phase (pi section: half at each end)"),
        pole_pairs = integer_parameter(6).min(1.0).describe("Motor pole pairs P"),
        V_grid = real_parameter(480.0, "V").min(0.0).describe("Grid line-to-line rms voltage; v_rect = 1.35 V_grid (> 0)"),
        f_grid = real_parameter(60.0, "Hz").min(0.0).describe("Grid frequency (> 0)"),
        L_dc = real_parameter(10e-3, "H").min(0.0).display("mH").describe("DC-link inductance (> 0)"),
        C_o = real_parameter(50e-6, "F").min(0.0).display("uF").describe("CSI output filter capacitance per phase, Y-equivalent (> 0)"),
        psi_f = real_parameter(0.7, "Wb").min(0.0).describe("Permanent-magnet flux linkage (> 0)"),
        J = real_parameter(0.08, "kg.m2").min(0.0).describe("Rotor plus pump inertia (> 0)"),
        B = real_parameter(0.005, "N.m.s/rad").min(0.0).describe("Viscous friction"),
        k_pump = real_parameter(0.011, "N.m.s2/rad2").min(0.0).describe("Pump load coefficient: T = k_pump w|w|"),
        T_break = real_parameter(2.2, "N.m").min(0.0).describe("Breakaway (Coulomb) friction torque"),
        R_dc = real_parameter(0.1, "Ohm").min(0.0).describe("DC-link resistance"),
        theta0 = real_parameter(0.3, "rad").display("deg").describe("Initial electrical rotor angle"),
        cable_model = integer_parameter(0).min(0.0).max(1.0).describe("0: series R-L cable; 1: one pi section"),
        h_max = real_parameter(5e-6, "s").min(0.0).max(1e-3).describe("Largest internal integration step (> 0)"),
        m_a = real_input(0.0, "").describe("CSI modulation, phase a (common mode removed, |m_alphabeta| limited to 1)"),
        m_b = real_input(0.0, "").describe("CSI modulation, phase b"),
        m_c = real_input(0.0, "").describe("CSI modulation, phase c"),
        duty_dc = real_input(0.0, "").min(-1.0).max(1.0).describe("Duty of the asymmetric H-bridge on the DC link"),
        load_torque = real_input(0.0, "N.m").describe("Additional load torque on the shaft"),
        i_a = real_output("A").initially_depends_on(&[]).describe("Line current into the cable, phase a, after the filter capacitors"),
        i_b = real_output("A").initially_depends_on(&[]).describe("Line current into the cable, phase b"),
        i_c = real_output("A").initially_depends_on(&[]).describe("Line current into the cable, phase c"),
        v_a = real_output("V").initially_depends_on(&[]).describe("Filter capacitor phase voltage, phase a"),
        v_b = real_output("V").initially_depends_on(&[]).describe("Filter capacitor phase voltage, phase b"),
        v_c = real_output("V").initially_depends_on(&[]).describe("Filter capacitor phase voltage, phase c"),
        i_dc = real_output("A").initially_depends_on(&[]).describe("DC-link current"),
        theta_e = real_output("rad").display("deg").initially_depends_on(&["theta0"]).describe("True electrical rotor angle, wrapped to [-pi, pi) (verification only)"),
        speed = real_output("rpm").initially_depends_on(&[]).describe("True mechanical speed (verification only)"),
        torque = real_output("N.m").initially_depends_on(&[]).describe("Electromagnetic torque (verification only)"),
        i_d = real_output("A").initially_depends_on(&[]).describe("True motor current, rotor d axis (verification only)"),
        i_q = real_output("A").initially_depends_on(&[]).describe("True motor current, rotor q axis (verification only)"),
        v_dc = real_output("V").initially_depends_on(&[]).describe("CSI DC-side voltage v_inv = 1.5 (m_alpha v_alpha + m_beta v_beta)"),
        m_limited = boolean_output().initially_depends_on(&[]).describe("True when |m_alphabeta| exceeded 1 and was limited in the last step"),
    }
}

const INFO: ModelInfo = ModelInfo {
    model_identifier: "CsiPmsmPlant",
    description: "CSI-fed surface PMSM submersible-pump drive: diode front end with asymmetric H-bridge, DC-link \
                  inductor, averaged current-source inverter, output filter capacitors, long cable (series R-L or \
                  one pi section), SPMSM and pump load with breakaway friction.",
    version: env!("CARGO_PKG_VERSION"),
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 5.0, step_size: 1e-4 },
    notes_html: || PLANT_NOTES.to_string(),
};

const PLANT_NOTES: &str = r#"<h2>Conventions</h2>
<ul>
<li>Three-phase quantities are phase values (to the neutral). Amplitude-invariant Clarke:
x<sub>&alpha;</sub> = (2x<sub>a</sub> &minus; x<sub>b</sub> &minus; x<sub>c</sub>)/3, x<sub>&beta;</sub> = (x<sub>b</sub> &minus; x<sub>c</sub>)/&radic;3.</li>
<li>Electrical angle &theta;<sub>e</sub> of the rotor d axis (PM flux) from phase a, wrapped to [&minus;&pi;, &pi;);
speed is mechanical, in rpm; &omega;<sub>e</sub> = P&omega;<sub>m</sub>.</li>
<li>The averaged CSI removes the common mode of m<sub>abc</sub> and limits |m<sub>&alpha;&beta;</sub>| to 1
(output <code>m_limited</code>, and a <code>logEvents</code> line when it starts).</li>
<li>Inputs are held constant over each communication step. Outputs depend only on the state
(no direct feedthrough), so the plant can be stepped in any order.</li>
<li>Each <code>fmi2DoStep</code> of size h runs ceil(h/h_max) equal RK4 steps; any step size is accepted.</li>
<li>cable_model = 1 (one &pi; section): the sending-end half of C_c is lumped with C_o on the surface side of
the current sensor, so i_a, i_b, i_c are the currents in the cable's series branch; i_d, i_q and torque use the
motor current after the motor-end half of C_c.</li>
<li>Breakaway: at standstill the rotor stays put while |T_e &minus; load_torque| &le; T_break.</li>
</ul>"#;

/// The plant FMU's model: the plant plus what the binding remembers between steps.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlantModel {
    plant: Plant,
}

fn params(v: &Values) -> Result<PlantParams, String> {
    use PlantVar::*;
    let code = v.integer(cable_model);
    let cable = CableModel::from_code(code)
        .ok_or_else(|| format!("cable_model = {code} is not a cable model; use 0 (series R-L) or 1 (pi section)"))?;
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
    })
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

    fn initialize(values: &Values, _start_time: f64, _log: &mut StepLog) -> Result<Self, String> {
        let plant = Plant::new(params(values)?).map_err(|e| e.to_string())?;
        Ok(PlantModel { plant })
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

    fn do_step(&mut self, t: f64, h: f64, values: &Values, log: &mut StepLog) -> Result<(), String> {
        let was_limited = self.plant.outputs().m_limited;
        self.plant.step(&inputs(values), h);
        let o = self.plant.outputs();
        if o.m_limited && !was_limited {
            log.event(format!(
                "t = {t}: |m_alphabeta| > 1 after removing the common mode; the modulation was limited to 1"
            ));
        }
        let finite = [o.i_a, o.i_b, o.i_c, o.v_a, o.v_b, o.v_c, o.i_dc, o.theta_e, o.speed, o.torque, o.v_dc]
            .iter()
            .all(|x| x.is_finite());
        if !finite {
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

    #[test]
    fn plant_table_is_legal_and_defaults_match_the_plant_defaults() {
        validate_table(PlantVar::TABLE).unwrap();
        let p = params(&Values::from_table(PlantVar::TABLE)).unwrap();
        assert_eq!(p, PlantParams::default());
    }
}
