//! The declarations of the `CsiFocController` FMU's interface: the variable table and the
//! model info. They are all the GUID depends on, so this file is included twice: by the
//! crate (`lib.rs`) and by its build script, which computes the GUID from it at build time
//! ([`csifoc_fmi2::description::guid_of`]).
//!
//! Owns: names, units, defaults and bounds of the variables, the model info and its notes.
//! Must not use anything but `csifoc_fmi2` and `csifoc_controller` (the build script's
//! dependencies).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use csifoc_controller::{FaultCode, MAX_CURRENT, MAX_SPEED_REF, MAX_VOLTAGE};
use csifoc_fmi2::{DefaultExperiment, ModelInfo, variables};

variables! {
    /// Variables of `CsiFocController`; the discriminant is the value reference.
    pub enum ControllerVar {
        Ts = real_parameter(1e-4, "s").min(1e-6).max(1e-2).display("ms").describe("Control period; one control cycle per sample instant k*Ts"),
        pole_pairs = integer_parameter(6).min(1.0).max(100.0).describe("Motor pole pairs P"),
        R_est = real_parameter(13.92, "Ohm").min(0.0).max(1e4).describe("Lumped resistance R_s + R_c of motor and cable (observer, u_q')"),
        L_est = real_parameter(14.26e-3, "H").min(1e-6).max(10.0).display("mH").describe("Lumped inductance L_s + L_c of motor and cable (> 0)"),
        psi_f_est = real_parameter(0.7, "Wb").min(1e-3).max(100.0).describe("PM flux linkage estimate (> 0)"),
        C_filter = real_parameter(50e-6, "F").min(0.0).max(0.1).display("uF").describe("Output filter capacitance per phase (compensation i_w* = i_s* + j w C v)"),
        v_rect_est = real_parameter(648.0, "V").min(1.0).max(1e5).describe("Rectifier voltage estimate 1.35 V_grid (DC-link feed-forward, > 0)"),
        L_dc_est = real_parameter(10e-3, "H").min(1e-6).max(10.0).display("mH").describe("DC-link inductance estimate (delay compensation, > 0)"),
        R_dc_est = real_parameter(0.1, "Ohm").min(0.0).max(1e3).describe("DC-link resistance estimate (feed-forward)"),
        i_start = real_parameter(7.0, "A").min(1e-3).max(1e4).describe("Align current and I-f q-axis current (> 0)"),
        t_align = real_parameter(0.5, "s").min(1e-6).max(1e4).describe("End of the align stage, from enable"),
        t_align_ramp = real_parameter(0.2, "s").min(1e-6).max(1e4).describe("Duration of the align current ramp after the calibration (t_calibrate + t_align_ramp <= t_align)"),
        theta_align = real_parameter(0.0, "rad").min(-TAU).max(TAU).display("deg").describe("Electrical angle of the align current; the virtual frame starts 90 deg behind it"),
        ramp_rate = real_parameter(200.0, "rpm/s").min(1e-3).max(1e6).describe("I-f speed ramp rate (> 0)"),
        if_speed = real_parameter(300.0, "rpm").min(1.0).max(1e5).describe("I-f final speed (> 0)"),
        t_compensate = real_parameter(2.5, "s").min(0.0).max(1e6).describe("Start of the compensator (terminal 1), from enable"),
        t_terminal2 = real_parameter(3.0, "s").min(0.0).max(1e6).describe("Switch to terminal 2 (baseline: to closed-loop sensorless), from enable"),
        t_terminal3 = real_parameter(3.5, "s").min(0.0).max(1e6).describe("Switch to terminal 3, from enable"),
        transition = integer_parameter(0).min(0.0).max(1.0).describe("0: the three-terminal smooth transition; 1: baseline, direct switch at t_terminal2"),
        computation_delay = boolean_parameter(true).describe("When the command computed at sample k becomes an output: true at k+1 (Gauss-Seidel masters), false already at k (Jacobi masters, which pass it on one step later themselves)"),
        observer_bandwidth = real_parameter(1000.0, "rad/s").min(1e-3).max(1e6).tunable().describe("Back-EMF observer low-pass corner (> 0)"),
        pll_bandwidth = real_parameter(100.0, "rad/s").min(1e-3).max(1e6).tunable().describe("PLL natural frequency (> 0)"),
        pll_damping = real_parameter(1.0, "").min(0.01).max(100.0).tunable().describe("PLL damping ratio (> 0)"),
        pll_e_floor = real_parameter(5.0, "V").min(1e-6).max(1e5).describe("EMF below which the PLL phase-detector gain is reduced in proportion"),
        speed_filter_bandwidth = real_parameter(100.0, "rad/s").min(1e-3).max(1e6).tunable().describe("Low-pass corner of speed_est (> 0)"),
        current_kp = real_parameter(0.0, "").min(0.0).max(100.0).tunable().describe("Current-loop proportional gain, control frame [A/A]"),
        current_ki = real_parameter(100.0, "1/s").min(0.0).max(1e6).tunable().describe("Current-loop integral gain, control frame"),
        dc_kp = real_parameter(20.0, "V/A").min(0.0).max(1e4).tunable().describe("DC-link current PI proportional gain"),
        dc_ki = real_parameter(2000.0, "V/(A.s)").min(0.0).max(1e8).tunable().describe("DC-link current PI integral gain"),
        m_target = real_parameter(0.85, "").min(0.01).max(1.0).describe("Target modulation depth: i_dc_ref = |i_w*|/m_target, in (0, 1]"),
        i_dc_min = real_parameter(1.0, "A").min(1e-3).max(1e4).describe("Floor of the DC-link current reference"),
        i_dc_ramp_down = real_parameter(100.0, "A/s").min(1e-3).max(1e7).describe("Ramp-down rate of the DC-link current on stop and fault (> 0)"),
        i_dc_off = real_parameter(0.05, "A").min(0.0).max(1e4).describe("DC-link current below which a stopped drive sets duty_dc = 0"),
        speed_kp = real_parameter(0.08, "A/rpm").min(0.0).max(1e3).tunable().describe("Speed PI proportional gain"),
        speed_ki = real_parameter(1.0, "A/(rpm.s)").min(0.0).max(1e5).tunable().describe("Speed PI integral gain"),
        iq_max = real_parameter(10.0, "A").min(1e-3).max(1e4).tunable().describe("Limit of the torque current and of iq_ref (> 0)"),
        cos_min = real_parameter(0.05, "").min(0.01).max(1.0).describe("Floor of cos(theta_comp) in iq* = i_T*/cos(theta_comp)"),
        speed_ref_min = real_parameter(100.0, "rpm").min(1e-3).max(1e5).tunable().describe("Lowest accepted speed reference (sensorless needs EMF; stop with enable)"),
        speed_ref_max = real_parameter(900.0, "rpm").min(1e-3).max(1e5).tunable().describe("Highest accepted speed reference"),
        speed_ref_rate = real_parameter(200.0, "rpm/s").min(1e-3).max(1e7).tunable().describe("Rate limit of the speed reference in closed loop (> 0)"),
        comp_gain = real_parameter(20.0, "1/s").min(1e-3).max(1e6).describe("Compensator gain: d(theta_comp)/dt = k wrap(theta* - theta_est - theta_comp)"),
        comp_tol = real_parameter(1f64.to_radians(), "rad").min(1e-12).max(PI).display("deg").describe("Terminal-2 guard: compensator error below this"),
        e_min_switch = real_parameter(20.0, "V").min(0.0).max(1e5).describe("Terminal-switch guard: least estimated EMF magnitude"),
        po_step = real_parameter(4f64.to_radians(), "rad").min(1e-6).max(PI).display("deg").tunable().describe("First perturb-and-observe step on theta_comp (> 0)"),
        po_step_min = real_parameter(1f64.to_radians(), "rad").min(1e-6).max(PI).display("deg").tunable().describe("Smallest P&O step and probe half-width (> 0)"),
        po_step_max = real_parameter(24f64.to_radians(), "rad").min(1e-6).max(PI).display("deg").tunable().describe("Largest P&O step"),
        po_grow = real_parameter(2.0, "").min(1.0).max(10.0).describe("P&O step growth while u_q' improves (> 1)"),
        po_shrink = real_parameter(0.5, "").min(0.01).max(0.99).describe("P&O step factor on a reversal, in (0, 1)"),
        po_cycles = integer_parameter(50).min(1.0).max(1e6).describe("Samples averaged per P&O observation of u_q'"),
        po_settle_cycles = integer_parameter(50).min(0.0).max(1e6).describe("Samples waited after each P&O move (speed loop settling)"),
        po_slew = real_parameter(20.0, "rad/s").min(1e-3).max(1e6).describe("Slew rate of theta_comp toward the P&O target (> 0)"),
        po_tol = real_parameter(0.2f64.to_radians(), "rad").min(0.0).max(PI).display("deg").describe("P&O converged when the probed optimum moves less than this"),
        po_probe_rounds = integer_parameter(8).min(1.0).max(1000.0).describe("Largest number of symmetric probe rounds"),
        po_timeout = real_parameter(1.0, "s").min(1e-3).max(1e6).describe("Time after t_terminal3 after which P&O stops at its best point"),
        i_max = real_parameter(15.0, "A").min(1e-3).max(1e5).tunable().describe("Over-current threshold on each measured phase current and on i_dc (> 0)"),
        los_speed_error = real_parameter(150.0, "rpm").min(1e-3).max(1e5).describe("Loss of synchronism: largest |speed_est - commanded speed|"),
        los_emf_ratio_min = real_parameter(0.5, "").min(0.0).max(100.0).describe("Loss of synchronism: least |e_est|/(psi_f_est |w_e_est|)"),
        los_emf_ratio_max = real_parameter(2.0, "").min(1e-3).max(1e3).describe("Loss of synchronism: largest |e_est|/(psi_f_est |w_e_est|)"),
        los_time = real_parameter(0.2, "s").min(1e-6).max(1e6).describe("Loss of synchronism: how long a violation must last"),
        los_min_speed = real_parameter(100.0, "rpm").min(0.0).max(1e5).describe("Loss-of-synchronism checks run only above this commanded speed"),
        i_a = real_input(0.0, "A").min(-MAX_CURRENT).max(MAX_CURRENT).describe("Measured line current into the cable, phase a (plant output i_a)"),
        i_b = real_input(0.0, "A").min(-MAX_CURRENT).max(MAX_CURRENT).describe("Measured line current, phase b"),
        i_c = real_input(0.0, "A").min(-MAX_CURRENT).max(MAX_CURRENT).describe("Measured line current, phase c"),
        v_a = real_input(0.0, "V").min(-MAX_VOLTAGE).max(MAX_VOLTAGE).describe("Measured filter capacitor voltage, phase a (plant output v_a)"),
        v_b = real_input(0.0, "V").min(-MAX_VOLTAGE).max(MAX_VOLTAGE).describe("Measured filter capacitor voltage, phase b"),
        v_c = real_input(0.0, "V").min(-MAX_VOLTAGE).max(MAX_VOLTAGE).describe("Measured filter capacitor voltage, phase c"),
        i_dc = real_input(0.0, "A").min(-MAX_CURRENT).max(MAX_CURRENT).describe("Measured DC-link current"),
        speed_ref = real_input(300.0, "rpm").min(-MAX_SPEED_REF).max(MAX_SPEED_REF).describe("Speed reference (closed loop)"),
        enable = boolean_input(true).describe("Run command: a rising edge starts from standstill (also after a fault); false stops"),
        m_a = discrete_real_output("").describe("CSI modulation, phase a"),
        m_b = discrete_real_output("").describe("CSI modulation, phase b"),
        m_c = discrete_real_output("").describe("CSI modulation, phase c"),
        duty_dc = discrete_real_output("").describe("DC-link H-bridge duty in [-1, 1]"),
        theta_est = discrete_real_output("rad").display("deg").describe("PLL angle estimate at the last sample, wrapped"),
        speed_est = discrete_real_output("rpm").describe("Speed estimate (mechanical)"),
        theta_ctrl = discrete_real_output("rad").display("deg").describe("Control-frame angle used at the last sample, wrapped"),
        theta_virtual = discrete_real_output("rad").display("deg").describe("Virtual I-f frame angle theta*, wrapped"),
        theta_comp = discrete_real_output("rad").display("deg").describe("Compensation angle, wrapped"),
        id_ctrl = discrete_real_output("A").describe("Measured d current in the control frame"),
        iq_ctrl = discrete_real_output("A").describe("Measured q current in the control frame"),
        iq_ref = discrete_real_output("A").describe("q current reference in the control frame"),
        i_dc_ref = discrete_real_output("A").describe("DC-link current reference"),
        mode = integer_output().describe("0 stopped, 1 align, 2 if, 3 compensate, 4 terminal2, 5 terminal3, 6 sensorless, 7 fault"),
        fault = integer_output().describe("0 none, 1 loss of synchronism, 2 over-current, 3 invalid input, 4 non-finite computation (see documentation)"),
        identify_r = boolean_parameter(true).describe("Identify R = R_s + R_c at standstill at the end of align and use it instead of R_est (observer, u_q')"),
        r_ident_window = real_parameter(0.1, "s").min(1e-4).max(1e4).describe("Last part of align over which R is fitted (<= t_align - t_align_ramp)"),
        r_ident_ratio_max = real_parameter(3.0, "").min(1.0).max(1e3).describe("An identified R is used only within [R_est/ratio, R_est*ratio]"),
        R_identified = discrete_real_output("Ohm").describe("Resistance identified at standstill in this start; 0 while none is (align not over, identification off, or refused)"),
        estimator = boolean_parameter(false).describe("Kalman filter of the measurements (i_abc, v_abc, i_dc) in front of the control law, for noisy sensors (see documentation)"),
        est_sigma_i = real_parameter(0.25, "A").min(1e-6).max(1e3).describe("Estimator: noise (standard deviation) of each current sensor, phases and DC link"),
        est_sigma_v = real_parameter(5.0, "V").min(1e-6).max(1e4).describe("Estimator: noise (standard deviation) of each voltage sensor"),
        est_q_iw = real_parameter(0.03, "A").min(1e-9).max(1e3).describe("Estimator: model error of the inverter current per sample"),
        est_q_e = real_parameter(0.002, "V").min(1e-9).max(1e4).describe("Estimator: change of the back-EMF per sample beyond its rotation"),
        est_q_dc = real_parameter(0.003, "V").min(1e-9).max(1e4).describe("Estimator: change of the DC-link voltage disturbance per sample"),
        f_grid_est = real_parameter(60.0, "Hz").min(1.0).max(1e4).describe("Estimator: grid frequency, for the rectifier ripple's 6th and 12th harmonics"),
        pll_bandwidth_sensorless = real_parameter(100.0, "rad/s").min(1e-3).max(1e6).tunable().describe("PLL natural frequency once sensorless (pll_bandwidth before)"),
        speed_filter_bandwidth_sensorless = real_parameter(100.0, "rad/s").min(1e-3).max(1e6).tunable().describe("Speed-estimate filter corner once sensorless (speed_filter_bandwidth before)"),
        align_first_offset = real_parameter(FRAC_PI_2, "rad").min(-PI).max(PI).display("deg").describe("Two-step alignment: the first align vector points at theta_align + this angle (0: one step at theta_align, the paper)"),
        t_align_first = real_parameter(0.15, "s").min(0.0).max(1e4).describe("Two-step alignment: end of the first align vector, from enable; the vector then turns to theta_align over t_align_slew"),
        t_align_slew = real_parameter(0.15, "s").min(0.0).max(1e4).describe("Two-step alignment: time over which the align vector turns from the first angle to theta_align"),
        align_first_current = real_parameter(0.5, "").min(0.01).max(1.0).describe("Two-step alignment: the align current until the vector has turned onto theta_align, as a fraction of i_start; then it ramps on to i_start"),
        align_damping = real_parameter(0.3, "A/V").min(0.0).max(100.0).describe("Align: d-axis current per volt of the EMF across the align vector, which damps the rotor's swing (0: none, the paper)"),
        align_damping_bandwidth = real_parameter(200.0, "rad/s").min(1e-3).max(1e6).describe("Align: low-pass corner of the EMF across the align vector (damping and park check)"),
        align_park_emf = real_parameter(3.0, "V").min(0.0).max(1e5).describe("Park check at the end of align: the rotor is at rest when the filtered EMF across the align vector is below this"),
        t_align_extend = real_parameter(0.5, "s").min(0.0).max(1e4).describe("Park check: align is held up to this long while the rotor still moves (the timeline after it moves with it)"),
        if_damping = real_parameter(0.03, "s").min(0.0).max(10.0).describe("I-f stabilizer: the control angle of terminal 1 is moved by -if_damping (w_est - w*), which damps the rotor's hunting (0: plain I-f, the paper)"),
        if_damping_speed = real_parameter(150.0, "rpm").min(1e-3).max(1e5).describe("I-f stabilizer: commanded speed from which it acts fully; it fades in from half of it (the PLL locks first)"),
        if_damping_bandwidth = real_parameter(1000.0, "rad/s").min(1e-3).max(1e6).describe("I-f stabilizer: low-pass corner of the PLL speed it uses"),
        terminal2_speed_kp = real_parameter(0.03, "A/rpm").min(0.0).max(1e3).describe("Terminal 2: q current per rpm of the observer's speed below the virtual one, divided by cos(theta_comp) (0: the paper's fixed iq* = i_start)"),
        po_accept = real_parameter(5f64.to_radians(), "rad").min(1e-6).max(FRAC_PI_2).display("deg").describe("Terminal 3 accepts the end of its search only where |u_d'| <= psi_f_est sin(po_accept); elsewhere it searches again from there"),
        po_guide = real_parameter(10f64.to_radians(), "rad").min(0.0).max(FRAC_PI_2).display("deg").describe("Terminal 3: while u_d' says the angle is more than this far off, the search walks against its sign instead of climbing on u_q' (0: the paper's plain climb)"),
        restart_attempts = integer_parameter(3).min(0.0).max(100.0).describe("Automatic restarts after a loss of synchronism or over-current before the fault stays latched (0: none)"),
        restart_delay = real_parameter(1.0, "s").min(0.0).max(1e4).describe("Time in the safe state before an automatic restart"),
        t_calibrate = real_parameter(0.02, "s").min(0.0).max(1e4).describe("Zero-current calibration at the start of align: offsets and noise of every measurement are taken (0: none)"),
        noise_threshold_i = real_parameter(0.05, "A").min(0.0).max(1e3).describe("Noise tuning: a measured current noise (standard deviation) above this turns the estimator on; also its floor for est_sigma_i"),
        noise_threshold_v = real_parameter(1.0, "V").min(0.0).max(1e4).describe("Noise tuning: a measured voltage noise above this turns the estimator on; also its floor for est_sigma_v"),
        pll_bandwidth_noisy = real_parameter(15.0, "rad/s").min(1e-3).max(1e6).tunable().describe("Noise tuning: PLL natural frequency once sensorless when the sensors are found noisy"),
        speed_filter_bandwidth_noisy = real_parameter(30.0, "rad/s").min(1e-3).max(1e6).tunable().describe("Noise tuning: speed-estimate filter corner once sensorless when the sensors are found noisy"),
        noise_tuning = boolean_parameter(true).describe("Measure the sensor noise in the zero-current calibration and choose estimator, est_sigma_i, est_sigma_v and the sensorless bandwidths from it (they are then ignored); false: use them as set"),
        restarts = integer_output().describe("Automatic restarts since enable went true"),
        noise_i_measured = discrete_real_output("A").describe("Current-sensor noise measured in the zero-current calibration (standard deviation, largest channel); 0 before"),
        noise_v_measured = discrete_real_output("V").describe("Voltage-sensor noise measured in the zero-current calibration (standard deviation, largest channel); 0 before"),
    }
}

pub const INFO: ModelInfo = ModelInfo {
    model_identifier: "CsiFocController",
    description: "Sensorless field-oriented controller of a CSI-fed surface PMSM submersible pump: I-f startup, \
                  compensator and three-terminal smooth transition (perturb-and-observe on theta_comp) to back-EMF \
                  observer + PLL control, DC-link current regulation, protection.",
    version: env!("CARGO_PKG_VERSION"),
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 5.0, step_size: 1e-4 },
    notes_html: notes,
};

const CONTROLLER_NOTES: &str = r#"<h2>Timing</h2>
<p>A sampled controller with period <code>Ts</code>. <code>fmi2DoStep(t, h)</code> runs every control cycle whose
sample instant t<sub>0</sub> + k&middot;Ts falls in [t, t+h), with the inputs as set before the step (the
measurements at t). Outputs change only at sample instants. The modulation and duty computed from the
measurements of sample k are always computed for application from sample k+1 on (one cycle of computation delay,
as on a DSP). <code>computation_delay</code> only decides when they become outputs: at sample k+1 (<code>true</code>,
default) or already at sample k (<code>false</code>). Angle outputs are those used at the last sample instant, so
they compare with the plant's <code>theta_e</code> at that instant.</p>
<h2>Connecting it</h2>
<p>Plant outputs <code>i_a i_b i_c v_a v_b v_c i_dc</code> connect to the inputs of the same names; the outputs
<code>m_a m_b m_c duty_dc</code> to the plant inputs of the same names. Gauss&ndash;Seidel, controller first, with
the communication step equal to <code>Ts</code>, reproduces the DSP timing. A Jacobi master (e.g. OSP libcosim's
fixed-step algorithm, ecos) hands every output to the other FMU one step later itself: set
<code>computation_delay = false</code> there, and the plant gets the same commands at the same times as with a
Gauss&ndash;Seidel master and <code>true</code>, so the plant's trajectory is the same, bit for bit.</p>
<h2>Startup sequence (output <code>mode</code>)</h2>
<p>Times from the rising edge of <code>enable</code>: 1 align (0 &rarr; t_align), 2 I-f terminal 1, 3 compensate (from
t_compensate), 4 terminal 2 (from t_terminal2), 5 terminal 3 (from t_terminal3: speed loop closed, perturb-and-observe
on theta_comp), 6 sensorless, 7 fault. A terminal switch whose precondition does not hold waits and says why in the
log (category <code>logEvents</code>). <code>transition = 1</code> is the baseline: straight from terminal 1 to closed-loop
sensorless control at t_terminal2.</p>
<h2>A start from any standstill (align, I-f stabilizer, restart)</h2>
<ul>
<li><b>Calibration</b> (<code>t_calibrate</code>, 20 ms): align begins with no current at all, DC link included; every
measurement then reads only its sensor's offset and noise. The offsets are subtracted from every later sample; the
noise sets the estimator (below). The outputs <code>noise_i_measured</code> and <code>noise_v_measured</code> give the
largest current and voltage noise found, and a <code>logEvents</code> line every offset. A calibration that reads more
than 20&nbsp;% of <code>i_start</code> on a current channel, or of <code>R_est</code>&middot;<code>i_start</code> on a voltage
channel, is refused and changes nothing; an automatic restart keeps the first start's.</li>
<li><b>Two-step alignment</b>: the current ramps (<code>t_align_ramp</code> to full current) to
<code>align_first_current</code>&middot;<code>i_start</code> at <code>theta_align + align_first_offset</code>; from
<code>t_align_first</code> the vector turns onto <code>theta_align</code> over <code>t_align_slew</code>, then the current ramps
on to <code>i_start</code>. No rotor stands opposite both vectors, where a single vector gives no torque.</li>
<li><b>Align damping</b>: the swinging rotor's EMF lies across the align vector; its low-passed value
e<sub>d</sub> = v<sub>d</sub> &minus; R&#770;&nbsp;i<sub>d</sub> (R&#770; the running standstill fit of v&middot;i/|i|&sup2;) sets a d
current &minus;<code>align_damping</code>&middot;e<sub>d</sub> that brakes the swing (until the resistance fit's window).</li>
<li><b>Park check</b>: at <code>t_align</code> the rotor counts as parked when |e<sub>d</sub>| &lt; <code>align_park_emf</code>; until
then align is held, up to <code>t_align_extend</code>, and the later timeline moves by the extension (logged). The same
check at <code>t_align_first</code> holds the first vector until the rotor has come to rest there, before the vector
turns.</li>
<li><b>I-f stabilizer</b>: in I-f and compensate the control angle is &theta;* &minus; <code>if_damping</code>&middot;(&omega;&#770;<sub>e</sub>
&minus; &omega;*), with the PLL's speed low-passed at <code>if_damping_bandwidth</code>, faded in from half of
<code>if_damping_speed</code>: it damps the rotor's hunting about the virtual frame, so terminal 2 switches at the mean
load angle and its fixed current is the torque the rotor needs. <code>if_damping = 0</code> is plain I-f.</li>
<li><b>Terminal 2 speed feedback</b>: iq* = <code>i_start</code> + <code>terminal2_speed_kp</code>&middot;(n* &minus; n&#770;)/cos
&theta;<sub>comp</sub>, so a rotor still hunting at the switch does not drift; 0 is the paper's fixed iq*.</li>
<li><b>Guided search</b>: while u<sub>d</sub>' says the angle is more than <code>po_guide</code> off, terminal 3 walks against
its sign instead of climbing on u<sub>q</sub>', then probes; 0 is the paper's plain climb.</li>
<li><b>Terminal 3 acceptance</b>: a search that ends where |u<sub>d</sub>'| &gt; <code>psi_f_est</code>&middot;sin(<code>po_accept</code>)
searches again from there (logged); the final probe averages over at least one period of the ripple at twice the
electrical frequency.</li>
<li><b>Automatic restart</b>: after fault 1 (loss of synchronism) or 2 (over-current) the safe outputs hold for
<code>restart_delay</code>, then the controller starts again, aligning 120&deg; further on, up to
<code>restart_attempts</code> times; the output <code>restarts</code> counts them and each is logged
(<code>logEvents</code>). A rising edge of <code>enable</code> resets the count.</li>
</ul>
<p>The paper's controller: <code>align_first_offset = 0</code>, <code>align_first_current = 1</code>,
<code>align_damping = 0</code>, <code>t_calibrate = 0</code>, <code>t_align_extend = 0</code>, <code>if_damping = 0</code>,
<code>terminal2_speed_kp = 0</code>, <code>cos_min = 0.2</code>, <code>t_align_ramp = 0.2</code>, <code>r_ident_window = 0.2</code>, <code>po_accept</code> = 90&deg;, <code>po_guide = 0</code>,
<code>restart_attempts = 0</code>, <code>noise_tuning = false</code>.</p>
<h2>Resistance identification (output <code>R_identified</code>)</h2>
<p>During align the rotor stands still and carries a constant current, so the surface voltage is the resistive
drop of motor and cable alone, v<sub>c</sub> = R i<sub>s</sub>. Over the last <code>r_ident_window</code> seconds of
align the controller fits R = &Sigma;(v&middot;i) / &Sigma;|i|&sup2; over the &alpha;&beta; samples (least squares,
which averages sensor noise: with N samples, align current |i| and noise &sigma;<sub>v</sub>, &sigma;<sub>i</sub> per phase,
the random error is about &sigma;<sub>v</sub>&radic;(2/3)/(|i|&radic;N) and the current noise biases R low by the factor
|i|&sup2;/(|i|&sup2; + 4&sigma;<sub>i</sub>&sup2;/3); with the defaults and 0.5&nbsp;% noise on 50&nbsp;A / 1000&nbsp;V full
scales, about 0.05&nbsp;&Omega; and 0.1&nbsp;%). At the end of align the identified R replaces <code>R_est</code> in the
back-EMF observer and in u<sub>q</sub>' for the rest of this start, and a <code>logEvents</code> line gives it. It is
refused, and <code>R_est</code> stays, when the align current was below half of <code>i_start</code> or R falls outside
[<code>R_est</code>/<code>r_ident_ratio_max</code>, <code>R_est</code>&middot;<code>r_ident_ratio_max</code>] (the log says
which). <code>identify_r = false</code> uses <code>R_est</code> throughout.</p>
<h2>Noisy sensors: the measurement estimator (parameters <code>noise_tuning</code>, <code>estimator</code>)</h2>
<p>With <code>noise_tuning = true</code> (default) the calibration's noise decides: above <code>noise_threshold_i</code> or
<code>noise_threshold_v</code> the estimator is on, with <code>est_sigma_i</code>, <code>est_sigma_v</code> set to the measured
noise (floored at the thresholds) and the gains computed at the end of the calibration, and once sensorless the PLL
and speed filter narrow to <code>pll_bandwidth_noisy</code> and <code>speed_filter_bandwidth_noisy</code>; quiet sensors
leave it off and the bandwidths at their <code>_sensorless</code> values. With <code>noise_tuning = false</code>,
<code>estimator</code>, <code>est_sigma_*</code> and the <code>_sensorless</code> bandwidths are used as set. When on, a
Kalman filter stands between the samples and the control law. The plant
between two samples is almost deterministic: the controller knows the modulation and the duty it applied and the
models of the drive, so two filters predict the measurements from those models and correct the prediction with
the samples by fixed (steady-state) gains. What the control law sees is the model's smooth estimate, pulled to
the sensors only as far as the model's uncertainty warrants.</p>
<ul>
<li><b>AC filter</b>, the same for &alpha; and &beta;: states v<sub>c</sub>, i<sub>s</sub> and the back-EMF e, with
C<sub>filter</sub>&nbsp;dv<sub>c</sub>/dt = i<sub>w</sub> &minus; i<sub>s</sub>,
L<sub>est</sub>&nbsp;di<sub>s</sub>/dt = v<sub>c</sub> &minus; R&nbsp;i<sub>s</sub> &minus; e, e turning at the PLL's
speed, the inverter current i<sub>w</sub> = m&nbsp;i<sub>dc</sub> of the interval, discretized exactly (zero-order
hold). R is <code>R_est</code>, then the identified R once there is one.</li>
<li><b>DC filter</b>: i<sub>dc</sub> and the voltage disturbance d of
L<sub>dc</sub>&nbsp;di<sub>dc</sub>/dt = duty&middot;v<sub>rect</sub> &minus; v<sub>inv</sub> &minus; R<sub>dc</sub>&nbsp;i<sub>dc</sub> + d:
a constant part and the 6-pulse rectifier's ripple at 6 and 12 &times; <code>f_grid_est</code> (phasors). The
estimated disturbance is also fed forward in the duty, which cancels the rectifier ripple in the true
i<sub>dc</sub>; the DC-link current predicted for the next sample (the instant a new modulation takes effect) is the
filter's own prediction.</li>
</ul>
<p>The gains are the limits of the Riccati equation at &omega; = 0, computed once at initialization (doubling
algorithm) from the sensor noise <code>est_sigma_i</code>, <code>est_sigma_v</code> (per phase) and the process noise
per sample <code>est_q_iw</code> (inverter current), <code>est_q_e</code> (back-EMF), <code>est_q_dc</code> (DC-link
disturbance). The current loop, the capacitor compensation, the modulation, the DC-link regulator and the outputs
<code>id_ctrl</code>, <code>iq_ctrl</code> use the estimates; the perturb and observe search uses the estimated current
and the sampled voltage (its observation windows average the voltage, and the estimated voltage carries the averaged
model's offset from a switched inverter, about 0.4&deg; in the angle found). The back-EMF observer and PLL, the
resistance fit and the over-current check use the samples themselves: the observer filters in its own synchronous
frame, and the filter's EMF turns at the PLL's own speed, a loop its gains were not computed for.</p>
<p>Once sensorless, the PLL and the speed filter narrow on noisy sensors: the transition needs a fast estimate,
steady running a quiet one. With 0.5&nbsp;% noise on 50&nbsp;A / 1000&nbsp;V sensors, the estimator and 15 / 30 rad/s
there take the motor-current ripple over [4.5, 5] s from 0.64&nbsp;A to about 0.07&nbsp;A peak to peak
(<code>scenarios/switched.toml</code>). On exact measurements it stays off: it gains nothing there and its model lag
costs a little in the transition.</p>
<h2>Retuning during a run (tunable parameters)</h2>
<p>The loop gains and limits a user retunes live are <code>variability="tunable"</code>: the observer, PLL and
speed-filter bandwidths and the PLL damping (also their <code>_sensorless</code> values), the current-loop, DC-link
and speed PI gains, <code>iq_max</code>, <code>i_max</code>, the speed-reference limits and rate, and the perturb and
observe steps <code>po_step</code>, <code>po_step_min</code>, <code>po_step_max</code>. Set between two
<code>fmi2DoStep</code> calls, a new value takes effect at the next sample; the regulators' states carry on (an
integrator keeps its value, so a new proportional gain moves its output by the change times the present error).
The whole parameter set is checked again at the set (ranges and the cross-checks below): a value that breaks one,
e.g. an <code>i_max</code> below <code>i_start</code>, is refused with <code>fmi2Error</code> and a log line that says
why, and every parameter keeps its value. All other parameters fix the timeline, the models or the estimator and
are refused after <code>fmi2ExitInitializationMode</code>.</p>
<h2>Faults (output <code>fault</code>)</h2>
{{FAULTS}}
<p>In fault the outputs go to a safe state: zero modulation, the DC-link current ramped down. After faults 1 and 2
the controller restarts by itself (above) while <code>restart_attempts</code> allow; otherwise the fault stays latched
until <code>enable</code> goes false; true again starts afresh from standstill. Each fault is logged as a
warning (<code>logStatusWarning</code>, <code>fmi2DoStep</code> returns <code>fmi2Warning</code>). A non-finite value set
on an input is refused with <code>fmi2Error</code> and drives the controller into fault 3 at its next sample.
The controller checks its own outputs at every sample: an output that is not finite (an overflow at the edge of
the ranges below) is fault 4 with the safe outputs, never a result.</p>
<h2>Ranges</h2>
<p>Every parameter has a declared range (<code>min</code>/<code>max</code> in the variable table) inside which every value
is workable on its own; <code>fmi2SetReal</code>/<code>fmi2SetInteger</code> refuse a value outside with
<code>fmi2Error</code> and a log line naming the parameter and its range, and store nothing. On top of that,
<code>fmi2ExitInitializationMode</code> cross-checks the parameters (e.g. <code>t_align_ramp &le; t_align</code>,
the startup times in order <code>t_align + if_speed/ramp_rate &le; t_compensate &le; t_terminal2 &le; t_terminal3</code>,
<code>i_start &lt; i_max</code>, the bandwidths below &pi;/(2&middot;Ts), <code>dc_kp&middot;Ts/L_dc_est &lt; 1</code>)
and refuses an inconsistent set with <code>fmi2Error</code> naming the parameter. The measurement inputs have
physical ranges: currents <code>i_a i_b i_c i_dc</code> within &plusmn;1e4 A, voltages <code>v_a v_b v_c</code> within
&plusmn;1e5 V, <code>speed_ref</code> within &plusmn;1e5 rpm; a value outside is refused by <code>fmi2SetReal</code> with
<code>fmi2Error</code> and the input keeps its value. A serialized state is checked as strictly when it is
deserialized (parameters, their cross-checks, the controller's state) and refused with <code>fmi2Error</code>
otherwise.</p>
<h2>Step size and time</h2>
<p>One <code>fmi2DoStep</code> call runs at most 1e6 control cycles (100 s with the default <code>Ts</code>): a longer
communication step returns <code>fmi2Discard</code> at once with a log line giving the step and the bound; nothing is
computed and the instance stays at the same communication point, ready for a shorter step (no
<code>fmi2SetFMUstate</code> needed). The controller counts its sample instants from <code>startTime</code>
(k&middot;Ts after it, with the time since the start summed from the communication steps), so its results do not
depend on the start time, however large; log lines show the absolute time.</p>"#;

/// The documentation fragment with the fault-code table.
fn notes() -> String {
    let mut rows = String::from("<table>\n<tr><th>code</th><th>meaning</th></tr>\n");
    for f in FaultCode::ALL {
        rows.push_str(&format!("<tr><td>{}</td><td>{}</td></tr>\n", f as i32, f.describe()));
    }
    rows.push_str("</table>");
    CONTROLLER_NOTES.replace("{{FAULTS}}", &rows)
}
