//! The declarations of the `CsiPmsmPlant` FMU's interface: the variable table and the model
//! info. They are all the GUID depends on, so this file is included twice: by the crate
//! (`lib.rs`) and by its build script, which computes the GUID from it at build time
//! ([`csifoc_fmi2::description::guid_of`]).
//!
//! Owns: names, units, defaults and bounds of the variables, the model info. Must not use
//! anything but `csifoc_fmi2` and `csifoc_plant` (the build script's dependencies).

use csifoc_fmi2::{DefaultExperiment, ModelInfo, variables};
use csifoc_plant::ranges as R;

variables! {
    /// Variables of `CsiPmsmPlant`; the discriminant is the value reference. Parameter
    /// bounds are the plant's accepted ranges ([`csifoc_plant::ranges`]), except that the
    /// strictly positive physical quantities declare min = 0 (an inclusive bound cannot say
    /// "> 0"): the plant refuses them below their floor (in the description) at
    /// fmi2ExitInitializationMode, naming them.
    pub enum PlantVar {
        R_s = real_parameter(2.16, "Ohm").min(R::R_S.0).max(R::R_S.1).describe("Stator resistance per phase"),
        L_s = real_parameter(4.56e-3, "H").min(0.0).max(R::L_S.1).display("mH").describe("Stator inductance per phase (>= 1e-6 H)"),
        R_c = real_parameter(11.76, "Ohm").min(R::R_C.0).max(R::R_C.1).tunable().describe("Cable series resistance per phase (tunable: a new value applies from the next fmi2DoStep, e.g. a cable warming up)"),
        L_c = real_parameter(9.7e-3, "H").min(0.0).max(R::L_C.1).display("mH").describe("Cable series inductance per phase (>= 1e-6 H)"),
        C_c = real_parameter(111e-9, "F").min(R::C_C.0).max(R::C_C.1).display("uF").describe("Cable shunt capacitance per phase (pi section: half at each end; > 0 with cable_model = 1)"),
        pole_pairs = integer_parameter(6).min(R::POLE_PAIRS.0).max(R::POLE_PAIRS.1).describe("Motor pole pairs P"),
        V_grid = real_parameter(480.0, "V").min(0.0).max(R::V_GRID.1).describe("Grid line-to-line rms voltage; v_rect = 1.35 V_grid (>= 1 V)"),
        f_grid = real_parameter(60.0, "Hz").min(0.0).max(R::F_GRID.1).describe("Grid frequency (>= 1 Hz)"),
        L_dc = real_parameter(10e-3, "H").min(0.0).max(R::L_DC.1).display("mH").describe("DC-link inductance (>= 1e-6 H)"),
        C_o = real_parameter(50e-6, "F").min(0.0).max(R::C_O.1).display("uF").describe("CSI output filter capacitance per phase, Y-equivalent (>= 1e-9 F)"),
        psi_f = real_parameter(0.7, "Wb").min(0.0).max(R::PSI_F.1).describe("Permanent-magnet flux linkage (>= 1e-4 Wb)"),
        J = real_parameter(0.08, "kg.m2").min(0.0).max(R::J.1).describe("Rotor plus pump inertia (>= 1e-6 kg.m2)"),
        B = real_parameter(0.005, "N.m.s/rad").min(R::B.0).max(R::B.1).describe("Viscous friction"),
        k_pump = real_parameter(0.011, "N.m.s2/rad2").min(R::K_PUMP.0).max(R::K_PUMP.1).describe("Pump load coefficient: T = k_pump w|w|"),
        T_break = real_parameter(2.2, "N.m").min(R::T_BREAK.0).max(R::T_BREAK.1).tunable().describe("Breakaway (Coulomb) friction torque (tunable: a new value applies from the next fmi2DoStep, where a rotor held at standstill breaks away if |T_e - load_torque| exceeds it)"),
        R_dc = real_parameter(0.1, "Ohm").min(R::R_DC.0).max(R::R_DC.1).describe("DC-link resistance"),
        theta0 = real_parameter(0.3, "rad").min(R::THETA0.0).max(R::THETA0.1).display("deg").describe("Initial electrical rotor angle"),
        cable_model = integer_parameter(0).min(0.0).max(1.0).describe("0: series R-L cable; 1: one pi section"),
        h_max = real_parameter(1e-4, "s").min(R::H_MAX.0).max(R::H_MAX.1).describe("Upper bound on the internal step: ceil(h/h_int) equal steps per communication step h, h_int = min(h_max, 3/2 of a period of the fastest filter/cable mode), shorter ones around stick/slip and diode events"),
        m_a = real_input(0.0, "").describe("CSI modulation, phase a (any finite value: common mode removed, |m_alphabeta| limited to 1)"),
        m_b = real_input(0.0, "").describe("CSI modulation, phase b"),
        m_c = real_input(0.0, "").describe("CSI modulation, phase c"),
        duty_dc = real_input(0.0, "").min(-1.0).max(1.0).describe("Duty of the asymmetric H-bridge on the DC link"),
        load_torque = real_input(0.0, "N.m").describe("Additional load torque on the shaft"),
        i_a = real_output("A").initially_depends_on(&["offset_i_a", "noise_i", "noise_seed", "adc_bits", "i_fs"]).describe("Line current into the cable, phase a, after the filter capacitors"),
        i_b = real_output("A").initially_depends_on(&["offset_i_b", "noise_i", "noise_seed", "adc_bits", "i_fs"]).describe("Line current into the cable, phase b"),
        i_c = real_output("A").initially_depends_on(&["offset_i_c", "noise_i", "noise_seed", "adc_bits", "i_fs"]).describe("Line current into the cable, phase c"),
        v_a = real_output("V").initially_depends_on(&["offset_v_a", "noise_v", "noise_seed", "adc_bits", "v_fs"]).describe("Filter capacitor phase voltage, phase a"),
        v_b = real_output("V").initially_depends_on(&["offset_v_b", "noise_v", "noise_seed", "adc_bits", "v_fs"]).describe("Filter capacitor phase voltage, phase b"),
        v_c = real_output("V").initially_depends_on(&["offset_v_c", "noise_v", "noise_seed", "adc_bits", "v_fs"]).describe("Filter capacitor phase voltage, phase c"),
        i_dc = real_output("A").initially_depends_on(&["offset_i_dc", "noise_i", "noise_seed", "adc_bits", "i_fs"]).describe("DC-link current"),
        theta_e = real_output("rad").display("deg").initially_depends_on(&["theta0"]).describe("True electrical rotor angle, wrapped to [-pi, pi) (verification only)"),
        speed = real_output("rpm").initially_depends_on(&[]).describe("True mechanical speed (verification only)"),
        torque = real_output("N.m").initially_depends_on(&[]).describe("Electromagnetic torque (verification only)"),
        i_d = real_output("A").initially_depends_on(&[]).describe("True motor current, rotor d axis (verification only)"),
        i_q = real_output("A").initially_depends_on(&[]).describe("True motor current, rotor q axis (verification only)"),
        v_dc = real_output("V").initially_depends_on(&[]).describe("CSI DC-side voltage v_inv = 1.5 (m_alpha v_alpha + m_beta v_beta); with inverter_model = 1, m_alphabeta is the switching vector of the segment the last step ended in"),
        m_limited = boolean_output().initially_depends_on(&[]).describe("True when |m_alphabeta| exceeded 1 and was limited in the last step"),
        inverter_model = integer_parameter(0).min(R::INVERTER_MODEL.0).max(R::INVERTER_MODEL.1).describe("0: averaged CSI; 1: switched CSI, symmetric 7-segment space-vector modulation with period T_sw"),
        T_sw = real_parameter(1e-4, "s").min(R::T_SW.0).max(R::T_SW.1).describe("Switching period of the switched CSI (inverter_model = 1); periods start at the experiment's start time"),
        rectifier_model = integer_parameter(0).min(R::RECTIFIER_MODEL.0).max(R::RECTIFIER_MODEL.1).describe("0: constant v_rect = 1.35 V_grid; 1: 6-pulse diode rectifier, v_rect = sqrt(2) V_grid cos(mod(2 pi f_grid (t - t_start) + pi/6, pi/3) - pi/6)"),
        noise_i = real_parameter(0.0, "A").min(R::NOISE_I.0).max(R::NOISE_I.1).describe("Standard deviation of the Gaussian noise on i_a, i_b, i_c, i_dc (a new sample per output per communication point)"),
        noise_v = real_parameter(0.0, "V").min(R::NOISE_V.0).max(R::NOISE_V.1).describe("Standard deviation of the Gaussian noise on v_a, v_b, v_c"),
        adc_bits = integer_parameter(0).min(R::ADC_BITS.0).max(R::ADC_BITS.1).describe("ADC resolution of the measurements i_a..v_c, i_dc (0: ideal): 2^adc_bits codes over [-fs, fs), clamped"),
        i_fs = real_parameter(50.0, "A").min(R::I_FS.0).max(R::I_FS.1).describe("Full scale of the current ADC: it covers [-i_fs, i_fs)"),
        v_fs = real_parameter(1000.0, "V").min(R::V_FS.0).max(R::V_FS.1).describe("Full scale of the voltage ADC: it covers [-v_fs, v_fs)"),
        noise_seed = integer_parameter(0).min(R::NOISE_SEED.0).max(R::NOISE_SEED.1).describe("Seed of the measurement noise (the same seed gives the same noise on every platform)"),
        gain_error_i_a = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error g of the i_a sensor, i_a = ADC((1 + g) x + offset_i_a + noise) (0.02: +2 %)"),
        gain_error_i_b = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the i_b sensor"),
        gain_error_i_c = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the i_c sensor"),
        gain_error_v_a = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the v_a sensor"),
        gain_error_v_b = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the v_b sensor"),
        gain_error_v_c = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the v_c sensor"),
        gain_error_i_dc = real_parameter(0.0, "").min(R::GAIN_ERROR.0).max(R::GAIN_ERROR.1).describe("Relative gain error of the i_dc sensor"),
        offset_i_a = real_parameter(0.0, "A").min(R::OFFSET_I.0).max(R::OFFSET_I.1).describe("Offset of the i_a sensor, added after the gain error and before the noise"),
        offset_i_b = real_parameter(0.0, "A").min(R::OFFSET_I.0).max(R::OFFSET_I.1).describe("Offset of the i_b sensor"),
        offset_i_c = real_parameter(0.0, "A").min(R::OFFSET_I.0).max(R::OFFSET_I.1).describe("Offset of the i_c sensor"),
        offset_v_a = real_parameter(0.0, "V").min(R::OFFSET_V.0).max(R::OFFSET_V.1).describe("Offset of the v_a sensor"),
        offset_v_b = real_parameter(0.0, "V").min(R::OFFSET_V.0).max(R::OFFSET_V.1).describe("Offset of the v_b sensor"),
        offset_v_c = real_parameter(0.0, "V").min(R::OFFSET_V.0).max(R::OFFSET_V.1).describe("Offset of the v_c sensor"),
        offset_i_dc = real_parameter(0.0, "A").min(R::OFFSET_I.0).max(R::OFFSET_I.1).describe("Offset of the i_dc sensor"),
    }
}

pub const INFO: ModelInfo = ModelInfo {
    model_identifier: "CsiPmsmPlant",
    description: "CSI-fed surface PMSM submersible-pump drive: diode front end with asymmetric H-bridge, DC-link \
                  inductor, averaged current-source inverter, output filter capacitors, long cable (series R-L or \
                  one pi section), SPMSM and pump load with breakaway friction.",
    version: env!("CARGO_PKG_VERSION"),
    default_experiment: DefaultExperiment { start_time: 0.0, stop_time: 5.0, step_size: 1e-4 },
    notes_html: || PLANT_NOTES.to_string(),
};

pub const PLANT_NOTES: &str = r#"<h2>Conventions</h2>
<ul>
<li>Three-phase quantities are phase values (to the neutral). Amplitude-invariant Clarke:
x<sub>&alpha;</sub> = (2x<sub>a</sub> &minus; x<sub>b</sub> &minus; x<sub>c</sub>)/3, x<sub>&beta;</sub> = (x<sub>b</sub> &minus; x<sub>c</sub>)/&radic;3.</li>
<li>Electrical angle &theta;<sub>e</sub> of the rotor d axis (PM flux) from phase a, wrapped to [&minus;&pi;, &pi;);
speed is mechanical, in rpm; &omega;<sub>e</sub> = P&omega;<sub>m</sub>.</li>
<li>The averaged CSI removes the common mode of m<sub>abc</sub> and limits |m<sub>&alpha;&beta;</sub>| to 1
(output <code>m_limited</code>, and a <code>logEvents</code> line when it starts).</li>
<li>Inputs are held constant over each communication step. Outputs depend only on the state
(no direct feedthrough), so the plant can be stepped in any order.</li>
<li>Integration: each <code>fmi2DoStep</code> of size h is cut into ceil(h/h<sub>int</sub>) equal internal
steps. <code>h_max</code> is an upper bound on the internal step, not the step the plant must use:
h<sub>int</sub> = min(h_max, 3/2 of a period of the fastest filter/cable mode) &mdash; 1e-4 s (the default h_max) for
cable_model = 0 and for cable_model = 1 with the defaults (whose own bound is 1.07e-4 s), so a 100 &micro;s step takes one
internal step &mdash; and the plant goes below it around events. Each internal step propagates the linear filter/cable network exactly (its matrix exponential)
and the DC link, back-EMF, torque and mechanics by an explicit 4th-order exponential Runge&ndash;Kutta scheme (Krogstad's ETDRK4-B).
A step across an event &mdash; the speed crossing zero, a stuck rotor breaking away, i_dc reaching 0 (diode
clamp), a blocked DC link starting to conduct &mdash; is redone in short RK4 pieces, cut at the event (located
to machine precision); the event's variable is set exactly and the regime is decided again there.
Any communication step size is accepted; equal internal steps give the same results whatever the
communication steps (an importer stepping by h/2 gets the trajectory of steps h when h_max &le; h/2).</li>
<li>h_max is accepted within [1e-7, 1e-3] s (the lower bound bounds the work of a step); at initialization it
is also refused, with the largest workable value in the message, when the explicit part would be unstable at
h<sub>int</sub>.</li>
<li>Every parameter has a declared range (min/max); values outside it are refused by fmi2SetReal/Integer, and
fmi2ExitInitializationMode refuses a parameter set that is not workable or whose initial outputs are not
finite, naming the parameters. Inputs must be finite; m_a, m_b, m_c may have any magnitude.</li>
<li>cable_model = 1 (one &pi; section): the sending-end half of C_c is lumped with C_o on the surface side of
the current sensor, so i_a, i_b, i_c are the currents in the cable's series branch; i_d, i_q and torque use the
motor current after the motor-end half of C_c.</li>
<li>Breakaway (stick/slip): at standstill the rotor stays exactly at rest while |T_e &minus; load_torque| &le;
T_break and breaks away, with T_break opposing it, when the net torque exceeds T_break. Within an internal step
the friction sign is that of the motion at its start; a zero crossing of the speed ends the step there and stick
or slip is decided again (a decelerating rotor stops and stays stopped). T_break is tunable: a new value applies from
the next fmi2DoStep, whose start decides stick or slip with it (a rotor held at standstill breaks away there when
|T_e &minus; load_torque| exceeds the new T_break).</li>
</ul>
<h2>Switched CSI (inverter_model = 1)</h2>
<ul>
<li>The reference is the limited m<sub>&alpha;&beta;</sub> of the averaged model (common mode removed, |m| &le; 1).
Active vector I<sub>k</sub> (k = 0..5): upper switch of leg x and lower switch of leg y conducting, of magnitude
2/&radic;3 per unit i_dc at k&middot;60&deg; &minus; 30&deg;: I<sub>0</sub> = (a+, b&minus;), I<sub>1</sub> = (a+, c&minus;),
I<sub>2</sub> = (b+, c&minus;), I<sub>3</sub> = (b+, a&minus;), I<sub>4</sub> = (c+, a&minus;), I<sub>5</sub> = (c+, b&minus;);
the zero (bypass) vector carries no inverter current.</li>
<li>Sector k: the angle &phi; of m<sub>&alpha;&beta;</sub> in [k&middot;60&deg; &minus; 30&deg;, k&middot;60&deg; + 30&deg;)
(&phi; in [&minus;30&deg;, 330&deg;)), &theta;<sub>s</sub> = &phi; &minus; (k&middot;60&deg; &minus; 30&deg;). Dwell fractions
d1 = |m| sin(60&deg; &minus; &theta;<sub>s</sub>) (I<sub>k</sub>), d2 = |m| sin &theta;<sub>s</sub> (I<sub>k+1 mod 6</sub>),
d0 = 1 &minus; d1 &minus; d2 (zero vector); m = 0 is the zero vector for the whole period.</li>
<li>Switching periods start at t_start + n&middot;T_sw (t_start: the start time of fmi2SetupExperiment). Each period is
the symmetric sequence Z (d0/4) &middot; I<sub>k</sub> (d1/2) &middot; I<sub>k+1</sub> (d2/2) &middot; Z (d0/2) &middot;
I<sub>k+1</sub> (d2/2) &middot; I<sub>k</sub> (d1/2) &middot; Z (d0/4), each times T_sw. The dwell times are latched at the
period's start from the inputs held at that instant; a communication step that starts inside a period keeps the dwell
times the period latched.</li>
<li>During a segment with switching vector s: i<sub>w</sub> = s&middot;i_dc into the filter capacitors (current pulses) and
v<sub>inv</sub> = 1.5 (s<sub>&alpha;</sub> v<sub>&alpha;</sub> + s<sub>&beta;</sub> v<sub>&beta;</sub>) on the DC side
(for I<sub>0</sub>: v<sub>a</sub> &minus; v<sub>b</sub>).</li>
<li>Integration: segment boundaries, and with rectifier_model = 1 the kinks of the rectifier's envelope, are integration
events (no internal step crosses one). A communication point within 10<sup>&minus;9</sup> T_sw of a boundary, plus the bound
on the rounding drift of the elapsed time (a sum of the steps: n&middot;t&middot;&epsilon; after n steps), counts as on it,
and a shorter segment is skipped. Each span is integrated by classic RK4 in equal pieces of at most
min(h_int, 2.5/&omega;<sub>fast</sub>) (1e-4 s for cable_model = 0, 2.8e-5 s for cable_model = 1 with the defaults), cut at
stick/slip and diode events as above.</li>
<li>Outputs are the state at the communication point: with a communication step equal to T_sw and aligned periods that is
the start of a period, as a DSP's synchronous sampling sees it. <code>v_dc</code> is v<sub>inv</sub> of the segment the
step ended in (at a period's start: the last zero segment of the period that ended, so 0 unless d0 = 0).</li>
</ul>
<h2>Rectifier (rectifier_model = 1)</h2>
<ul>
<li>Ideal diodes, no overlap: v<sub>rect</sub>(t) = &radic;2 V_grid cos(mod(2&pi; f_grid (t &minus; t_start) + &pi;/6, &pi;/3)
&minus; &pi;/6), the envelope of the six line-to-line voltages: peak at t_start, mean 1.35 V_grid, ripple at 6 f_grid.
u<sub>dc</sub> = duty_dc&middot;v<sub>rect</sub>(t) enters the DC link. The integrator evaluates it at each stage time (the
exponential RK4 at the start, middle and end of an internal step; RK4 pieces at theirs; the diode events at the times they
are tested).</li>
</ul>
<h2>Sensors (gain_error_*, offset_*, noise_i, noise_v, adc_bits)</h2>
<ul>
<li>Applied to the measurement outputs i_a, i_b, i_c, v_a, v_b, v_c, i_dc only (never to theta_e, speed, torque, i_d, i_q,
v_dc, nor to the state), per channel x: y = ADC((1 + g)&middot;x + o + &sigma;&middot;n). First the channel's gain error
g = gain_error_x (relative: 0.02 is +2 %, within [&minus;0.5, 0.5]) and offset o = offset_x (within &plusmn;100 A for i_a,
i_b, i_c, i_dc, &plusmn;2000 V for v_a, v_b, v_c); both default to 0, and a channel with g = o = 0 is bit-identical to a
sensor without them. Then noise &sigma;&middot;n (&sigma; = noise_i for currents, noise_v for voltages), then, with
adc_bits = b &gt; 0, a bipolar mid-tread ADC of 2<sup>b</sup> codes over [&minus;fs, fs): q = fs/2<sup>b&minus;1</sup>,
x &#8614; q&middot;clamp(round(x/q), &minus;2<sup>b&minus;1</sup>, 2<sup>b&minus;1</sup> &minus; 1) (fs = i_fs or v_fs; round half away
from zero). The plant starts at rest, so the initial measurements (also in initialization mode) are ADC(o + &sigma;&middot;n).</li>
<li>A new sample per output per communication point: the outputs after the k-th fmi2DoStep carry sample k, the initial
outputs sample 0. n is standard normal from a counter-based generator: key = SplitMix64(SplitMix64(SplitMix64(noise_seed)
&oplus; k) &oplus; channel) with channel 0..6 = i_a, i_b, i_c, v_a, v_b, v_c, i_dc, and n drawn by the ziggurat method
(Marsaglia and Tsang, 256 layers, R = 3.6541528853610088) from the SplitMix64 stream seeded with the key: its first word
w gives the layer (w mod 256), the sign (bit 8) and u = &lfloor;w/2<sup>11</sup>&rfloor;&middot;2<sup>&minus;53</sup>; the
wedges and the tail beyond R take further words. The counter is part of the FMU state, so
fmi2GetFMUstate/SetFMUstate and serialization reproduce the noise exactly, on every platform.</li>
</ul>"#;
