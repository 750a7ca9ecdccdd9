<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="CsiFocController" instantiationToken="{471e7efe-3c68-be04-2757-dcb0952da26c}" description="Sensorless field-oriented controller of a CSI-fed surface PMSM submersible pump: I-f startup, compensator and three-terminal smooth transition (perturb-and-observe on theta_comp) to back-EMF observer + PLL control, DC-link current regulation, protection." version="0.1.0" generationTool="csifoc 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="CsiFocController" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" hasEventMode="false"/>
  <UnitDefinitions>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="H">
      <BaseUnit kg="1" m="2" s="-2" A="-2"/>
      <DisplayUnit name="mH" factor="1000"/>
    </Unit>
    <Unit name="F">
      <BaseUnit kg="-1" m="-2" s="4" A="2"/>
      <DisplayUnit name="uF" factor="1000000"/>
    </Unit>
    <Unit name="Wb">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="ms" factor="1000"/>
    </Unit>
    <Unit name="Hz">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="rpm">
      <BaseUnit s="-1" rad="1" factor="0.10471975511965977"/>
    </Unit>
    <Unit name="rpm/s">
      <BaseUnit s="-2" rad="1" factor="0.10471975511965977"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="A/s">
      <BaseUnit s="-1" A="1"/>
    </Unit>
    <Unit name="A/rpm">
      <BaseUnit s="1" A="1" rad="-1" factor="9.549296585513721"/>
    </Unit>
    <Unit name="A/(rpm.s)">
      <BaseUnit A="1" rad="-1" factor="9.549296585513721"/>
    </Unit>
    <Unit name="V/A">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="V/(A.s)">
      <BaseUnit kg="1" m="2" s="-4" A="-2"/>
    </Unit>
    <Unit name="A/V">
      <BaseUnit kg="-1" m="-2" s="3" A="2"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Model events: mode changes, guards that hold a switch back, limits reached"/>
    <Category name="logStatusWarning" description="Warnings (on unless switched off)"/>
    <Category name="logStatusError" description="Errors with their reason (on unless switched off)"/>
    <Category name="logCalls" description="Every FMI function call with its arguments"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.0001"/>
  <ModelVariables>
    <Float64 name="Ts" valueReference="0" description="Control period; one control cycle per sample instant k*Ts" causality="parameter" variability="fixed" initial="exact" unit="s" displayUnit="ms" min="1e-6" max="0.01" start="0.0001"/>
    <Int32 name="pole_pairs" valueReference="1" description="Motor pole pairs P" causality="parameter" variability="fixed" initial="exact" min="1" max="100" start="6"/>
    <Float64 name="R_est" valueReference="2" description="Lumped resistance R_s + R_c of motor and cable (observer, u_q')" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0" max="10000" start="13.92"/>
    <Float64 name="L_est" valueReference="3" description="Lumped inductance L_s + L_c of motor and cable (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="H" displayUnit="mH" min="1e-6" max="10" start="0.01426"/>
    <Float64 name="psi_f_est" valueReference="4" description="PM flux linkage estimate (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="Wb" min="0.001" max="100" start="0.7"/>
    <Float64 name="C_filter" valueReference="5" description="Output filter capacitance per phase (compensation i_w* = i_s* + j w C v)" causality="parameter" variability="fixed" initial="exact" unit="F" displayUnit="uF" min="0" max="0.1" start="5e-5"/>
    <Float64 name="v_rect_est" valueReference="6" description="Rectifier voltage estimate 1.35 V_grid (DC-link feed-forward, &gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="V" min="1" max="100000" start="648"/>
    <Float64 name="L_dc_est" valueReference="7" description="DC-link inductance estimate (delay compensation, &gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="H" displayUnit="mH" min="1e-6" max="10" start="0.01"/>
    <Float64 name="R_dc_est" valueReference="8" description="DC-link resistance estimate (feed-forward)" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0" max="1000" start="0.1"/>
    <Float64 name="i_start" valueReference="9" description="Align current and I-f q-axis current (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="A" min="0.001" max="10000" start="7"/>
    <Float64 name="t_align" valueReference="10" description="End of the align stage, from enable" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-6" max="10000" start="0.5"/>
    <Float64 name="t_align_ramp" valueReference="11" description="Duration of the align current ramp after the calibration (t_calibrate + t_align_ramp &lt;= t_align)" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-6" max="10000" start="0.2"/>
    <Float64 name="theta_align" valueReference="12" description="Electrical angle of the align current; the virtual frame starts 90 deg behind it" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="-6.283185307179586" max="6.283185307179586" start="0"/>
    <Float64 name="ramp_rate" valueReference="13" description="I-f speed ramp rate (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="rpm/s" min="0.001" max="1000000" start="200"/>
    <Float64 name="if_speed" valueReference="14" description="I-f final speed (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="rpm" min="1" max="100000" start="300"/>
    <Float64 name="t_compensate" valueReference="15" description="Start of the compensator (terminal 1), from enable" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="1000000" start="2.5"/>
    <Float64 name="t_terminal2" valueReference="16" description="Switch to terminal 2 (baseline: to closed-loop sensorless), from enable" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="1000000" start="3"/>
    <Float64 name="t_terminal3" valueReference="17" description="Switch to terminal 3, from enable" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="1000000" start="3.5"/>
    <Int32 name="transition" valueReference="18" description="0: the three-terminal smooth transition; 1: baseline, direct switch at t_terminal2" causality="parameter" variability="fixed" initial="exact" min="0" max="1" start="0"/>
    <Boolean name="computation_delay" valueReference="19" description="When the command computed at sample k becomes an output: true at k+1 (Gauss-Seidel masters), false already at k (Jacobi masters, which pass it on one step later themselves)" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="observer_bandwidth" valueReference="20" description="Back-EMF observer low-pass corner (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="1000"/>
    <Float64 name="pll_bandwidth" valueReference="21" description="PLL natural frequency (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="100"/>
    <Float64 name="pll_damping" valueReference="22" description="PLL damping ratio (&gt; 0)" causality="parameter" variability="tunable" initial="exact" min="0.01" max="100" start="1"/>
    <Float64 name="pll_e_floor" valueReference="23" description="EMF below which the PLL phase-detector gain is reduced in proportion" causality="parameter" variability="fixed" initial="exact" unit="V" min="1e-6" max="100000" start="5"/>
    <Float64 name="speed_filter_bandwidth" valueReference="24" description="Low-pass corner of speed_est (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="100"/>
    <Float64 name="current_kp" valueReference="25" description="Current-loop proportional gain, control frame [A/A]" causality="parameter" variability="tunable" initial="exact" min="0" max="100" start="0"/>
    <Float64 name="current_ki" valueReference="26" description="Current-loop integral gain, control frame" causality="parameter" variability="tunable" initial="exact" unit="1/s" min="0" max="1000000" start="100"/>
    <Float64 name="dc_kp" valueReference="27" description="DC-link current PI proportional gain" causality="parameter" variability="tunable" initial="exact" unit="V/A" min="0" max="10000" start="20"/>
    <Float64 name="dc_ki" valueReference="28" description="DC-link current PI integral gain" causality="parameter" variability="tunable" initial="exact" unit="V/(A.s)" min="0" max="100000000" start="2000"/>
    <Float64 name="m_target" valueReference="29" description="Target modulation depth: i_dc_ref = |i_w*|/m_target, in (0, 1]" causality="parameter" variability="fixed" initial="exact" min="0.01" max="1" start="0.85"/>
    <Float64 name="i_dc_min" valueReference="30" description="Floor of the DC-link current reference" causality="parameter" variability="fixed" initial="exact" unit="A" min="0.001" max="10000" start="1"/>
    <Float64 name="i_dc_ramp_down" valueReference="31" description="Ramp-down rate of the DC-link current on stop and fault (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="A/s" min="0.001" max="10000000" start="100"/>
    <Float64 name="i_dc_off" valueReference="32" description="DC-link current below which a stopped drive sets duty_dc = 0" causality="parameter" variability="fixed" initial="exact" unit="A" min="0" max="10000" start="0.05"/>
    <Float64 name="speed_kp" valueReference="33" description="Speed PI proportional gain" causality="parameter" variability="tunable" initial="exact" unit="A/rpm" min="0" max="1000" start="0.08"/>
    <Float64 name="speed_ki" valueReference="34" description="Speed PI integral gain" causality="parameter" variability="tunable" initial="exact" unit="A/(rpm.s)" min="0" max="100000" start="1"/>
    <Float64 name="iq_max" valueReference="35" description="Limit of the torque current and of iq_ref (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="A" min="0.001" max="10000" start="10"/>
    <Float64 name="cos_min" valueReference="36" description="Floor of cos(theta_comp) in iq* = i_T*/cos(theta_comp)" causality="parameter" variability="fixed" initial="exact" min="0.01" max="1" start="0.05"/>
    <Float64 name="speed_ref_min" valueReference="37" description="Lowest accepted speed reference (sensorless needs EMF; stop with enable)" causality="parameter" variability="tunable" initial="exact" unit="rpm" min="0.001" max="100000" start="100"/>
    <Float64 name="speed_ref_max" valueReference="38" description="Highest accepted speed reference" causality="parameter" variability="tunable" initial="exact" unit="rpm" min="0.001" max="100000" start="900"/>
    <Float64 name="speed_ref_rate" valueReference="39" description="Rate limit of the speed reference in closed loop (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rpm/s" min="0.001" max="10000000" start="200"/>
    <Float64 name="comp_gain" valueReference="40" description="Compensator gain: d(theta_comp)/dt = k wrap(theta* - theta_est - theta_comp)" causality="parameter" variability="fixed" initial="exact" unit="1/s" min="0.001" max="1000000" start="20"/>
    <Float64 name="comp_tol" valueReference="41" description="Terminal-2 guard: compensator error below this" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="1e-12" max="3.141592653589793" start="0.017453292519943295"/>
    <Float64 name="e_min_switch" valueReference="42" description="Terminal-switch guard: least estimated EMF magnitude" causality="parameter" variability="fixed" initial="exact" unit="V" min="0" max="100000" start="20"/>
    <Float64 name="po_step" valueReference="43" description="First perturb-and-observe step on theta_comp (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rad" displayUnit="deg" min="1e-6" max="3.141592653589793" start="0.06981317007977318"/>
    <Float64 name="po_step_min" valueReference="44" description="Smallest P&amp;O step and probe half-width (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="rad" displayUnit="deg" min="1e-6" max="3.141592653589793" start="0.017453292519943295"/>
    <Float64 name="po_step_max" valueReference="45" description="Largest P&amp;O step" causality="parameter" variability="tunable" initial="exact" unit="rad" displayUnit="deg" min="1e-6" max="3.141592653589793" start="0.4188790204786391"/>
    <Float64 name="po_grow" valueReference="46" description="P&amp;O step growth while u_q' improves (&gt; 1)" causality="parameter" variability="fixed" initial="exact" min="1" max="10" start="2"/>
    <Float64 name="po_shrink" valueReference="47" description="P&amp;O step factor on a reversal, in (0, 1)" causality="parameter" variability="fixed" initial="exact" min="0.01" max="0.99" start="0.5"/>
    <Int32 name="po_cycles" valueReference="48" description="Samples averaged per P&amp;O observation of u_q'" causality="parameter" variability="fixed" initial="exact" min="1" max="1000000" start="50"/>
    <Int32 name="po_settle_cycles" valueReference="49" description="Samples waited after each P&amp;O move (speed loop settling)" causality="parameter" variability="fixed" initial="exact" min="0" max="1000000" start="50"/>
    <Float64 name="po_slew" valueReference="50" description="Slew rate of theta_comp toward the P&amp;O target (&gt; 0)" causality="parameter" variability="fixed" initial="exact" unit="rad/s" min="0.001" max="1000000" start="20"/>
    <Float64 name="po_tol" valueReference="51" description="P&amp;O converged when the probed optimum moves less than this" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="0" max="3.141592653589793" start="0.003490658503988659"/>
    <Int32 name="po_probe_rounds" valueReference="52" description="Largest number of symmetric probe rounds" causality="parameter" variability="fixed" initial="exact" min="1" max="1000" start="8"/>
    <Float64 name="po_timeout" valueReference="53" description="Time after t_terminal3 after which P&amp;O stops at its best point" causality="parameter" variability="fixed" initial="exact" unit="s" min="0.001" max="1000000" start="1"/>
    <Float64 name="i_max" valueReference="54" description="Over-current threshold on each measured phase current and on i_dc (&gt; 0)" causality="parameter" variability="tunable" initial="exact" unit="A" min="0.001" max="100000" start="15"/>
    <Float64 name="los_speed_error" valueReference="55" description="Loss of synchronism: largest |speed_est - commanded speed|" causality="parameter" variability="fixed" initial="exact" unit="rpm" min="0.001" max="100000" start="150"/>
    <Float64 name="los_emf_ratio_min" valueReference="56" description="Loss of synchronism: least |e_est|/(psi_f_est |w_e_est|)" causality="parameter" variability="fixed" initial="exact" min="0" max="100" start="0.5"/>
    <Float64 name="los_emf_ratio_max" valueReference="57" description="Loss of synchronism: largest |e_est|/(psi_f_est |w_e_est|)" causality="parameter" variability="fixed" initial="exact" min="0.001" max="1000" start="2"/>
    <Float64 name="los_time" valueReference="58" description="Loss of synchronism: how long a violation must last" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-6" max="1000000" start="0.2"/>
    <Float64 name="los_min_speed" valueReference="59" description="Loss-of-synchronism checks run only above this commanded speed" causality="parameter" variability="fixed" initial="exact" unit="rpm" min="0" max="100000" start="100"/>
    <Float64 name="i_a" valueReference="60" description="Measured line current into the cable, phase a (plant output i_a)" causality="input" variability="continuous" unit="A" min="-10000" max="10000" start="0"/>
    <Float64 name="i_b" valueReference="61" description="Measured line current, phase b" causality="input" variability="continuous" unit="A" min="-10000" max="10000" start="0"/>
    <Float64 name="i_c" valueReference="62" description="Measured line current, phase c" causality="input" variability="continuous" unit="A" min="-10000" max="10000" start="0"/>
    <Float64 name="v_a" valueReference="63" description="Measured filter capacitor voltage, phase a (plant output v_a)" causality="input" variability="continuous" unit="V" min="-100000" max="100000" start="0"/>
    <Float64 name="v_b" valueReference="64" description="Measured filter capacitor voltage, phase b" causality="input" variability="continuous" unit="V" min="-100000" max="100000" start="0"/>
    <Float64 name="v_c" valueReference="65" description="Measured filter capacitor voltage, phase c" causality="input" variability="continuous" unit="V" min="-100000" max="100000" start="0"/>
    <Float64 name="i_dc" valueReference="66" description="Measured DC-link current" causality="input" variability="continuous" unit="A" min="-10000" max="10000" start="0"/>
    <Float64 name="speed_ref" valueReference="67" description="Speed reference (closed loop)" causality="input" variability="continuous" unit="rpm" min="-100000" max="100000" start="300"/>
    <Boolean name="enable" valueReference="68" description="Run command: a rising edge starts from standstill (also after a fault); false stops" causality="input" variability="discrete" start="true"/>
    <Float64 name="m_a" valueReference="69" description="CSI modulation, phase a" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="m_b" valueReference="70" description="CSI modulation, phase b" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="m_c" valueReference="71" description="CSI modulation, phase c" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="duty_dc" valueReference="72" description="DC-link H-bridge duty in [-1, 1]" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="theta_est" valueReference="73" description="PLL angle estimate at the last sample, wrapped" causality="output" variability="discrete" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="speed_est" valueReference="74" description="Speed estimate (mechanical)" causality="output" variability="discrete" initial="calculated" unit="rpm"/>
    <Float64 name="theta_ctrl" valueReference="75" description="Control-frame angle used at the last sample, wrapped" causality="output" variability="discrete" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="theta_virtual" valueReference="76" description="Virtual I-f frame angle theta*, wrapped" causality="output" variability="discrete" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="theta_comp" valueReference="77" description="Compensation angle, wrapped" causality="output" variability="discrete" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="id_ctrl" valueReference="78" description="Measured d current in the control frame" causality="output" variability="discrete" initial="calculated" unit="A"/>
    <Float64 name="iq_ctrl" valueReference="79" description="Measured q current in the control frame" causality="output" variability="discrete" initial="calculated" unit="A"/>
    <Float64 name="iq_ref" valueReference="80" description="q current reference in the control frame" causality="output" variability="discrete" initial="calculated" unit="A"/>
    <Float64 name="i_dc_ref" valueReference="81" description="DC-link current reference" causality="output" variability="discrete" initial="calculated" unit="A"/>
    <Int32 name="mode" valueReference="82" description="0 stopped, 1 align, 2 if, 3 compensate, 4 terminal2, 5 terminal3, 6 sensorless, 7 fault" causality="output" variability="discrete" initial="calculated"/>
    <Int32 name="fault" valueReference="83" description="0 none, 1 loss of synchronism, 2 over-current, 3 invalid input, 4 non-finite computation (see documentation)" causality="output" variability="discrete" initial="calculated"/>
    <Boolean name="identify_r" valueReference="84" description="Identify R = R_s + R_c at standstill at the end of align and use it instead of R_est (observer, u_q')" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="r_ident_window" valueReference="85" description="Last part of align over which R is fitted (&lt;= t_align - t_align_ramp)" causality="parameter" variability="fixed" initial="exact" unit="s" min="0.0001" max="10000" start="0.1"/>
    <Float64 name="r_ident_ratio_max" valueReference="86" description="An identified R is used only within [R_est/ratio, R_est*ratio]" causality="parameter" variability="fixed" initial="exact" min="1" max="1000" start="3"/>
    <Float64 name="R_identified" valueReference="87" description="Resistance identified at standstill in this start; 0 while none is (align not over, identification off, or refused)" causality="output" variability="discrete" initial="calculated" unit="Ohm"/>
    <Boolean name="estimator" valueReference="88" description="Kalman filter of the measurements (i_abc, v_abc, i_dc) in front of the control law, for noisy sensors (see documentation)" causality="parameter" variability="fixed" initial="exact" start="false"/>
    <Float64 name="est_sigma_i" valueReference="89" description="Estimator: noise (standard deviation) of each current sensor, phases and DC link" causality="parameter" variability="fixed" initial="exact" unit="A" min="1e-6" max="1000" start="0.25"/>
    <Float64 name="est_sigma_v" valueReference="90" description="Estimator: noise (standard deviation) of each voltage sensor" causality="parameter" variability="fixed" initial="exact" unit="V" min="1e-6" max="10000" start="5"/>
    <Float64 name="est_q_iw" valueReference="91" description="Estimator: model error of the inverter current per sample" causality="parameter" variability="fixed" initial="exact" unit="A" min="1e-9" max="1000" start="0.03"/>
    <Float64 name="est_q_e" valueReference="92" description="Estimator: change of the back-EMF per sample beyond its rotation" causality="parameter" variability="fixed" initial="exact" unit="V" min="1e-9" max="10000" start="0.002"/>
    <Float64 name="est_q_dc" valueReference="93" description="Estimator: change of the DC-link voltage disturbance per sample" causality="parameter" variability="fixed" initial="exact" unit="V" min="1e-9" max="10000" start="0.003"/>
    <Float64 name="f_grid_est" valueReference="94" description="Estimator: grid frequency, for the rectifier ripple's 6th and 12th harmonics" causality="parameter" variability="fixed" initial="exact" unit="Hz" min="1" max="10000" start="60"/>
    <Float64 name="pll_bandwidth_sensorless" valueReference="95" description="PLL natural frequency once sensorless (pll_bandwidth before)" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="100"/>
    <Float64 name="speed_filter_bandwidth_sensorless" valueReference="96" description="Speed-estimate filter corner once sensorless (speed_filter_bandwidth before)" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="100"/>
    <Float64 name="align_first_offset" valueReference="97" description="Two-step alignment: the first align vector points at theta_align + this angle (0: one step at theta_align, the paper)" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="-3.141592653589793" max="3.141592653589793" start="1.5707963267948966"/>
    <Float64 name="t_align_first" valueReference="98" description="Two-step alignment: end of the first align vector, from enable; the vector then turns to theta_align over t_align_slew" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10000" start="0.15"/>
    <Float64 name="t_align_slew" valueReference="99" description="Two-step alignment: time over which the align vector turns from the first angle to theta_align" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10000" start="0.15"/>
    <Float64 name="align_first_current" valueReference="100" description="Two-step alignment: the align current until the vector has turned onto theta_align, as a fraction of i_start; then it ramps on to i_start" causality="parameter" variability="fixed" initial="exact" min="0.01" max="1" start="0.5"/>
    <Float64 name="align_damping" valueReference="101" description="Align: d-axis current per volt of the EMF across the align vector, which damps the rotor's swing (0: none, the paper)" causality="parameter" variability="fixed" initial="exact" unit="A/V" min="0" max="100" start="0.3"/>
    <Float64 name="align_damping_bandwidth" valueReference="102" description="Align: low-pass corner of the EMF across the align vector (damping and park check)" causality="parameter" variability="fixed" initial="exact" unit="rad/s" min="0.001" max="1000000" start="200"/>
    <Float64 name="align_park_emf" valueReference="103" description="Park check at the end of align: the rotor is at rest when the filtered EMF across the align vector is below this" causality="parameter" variability="fixed" initial="exact" unit="V" min="0" max="100000" start="3"/>
    <Float64 name="t_align_extend" valueReference="104" description="Park check: align is held up to this long while the rotor still moves (the timeline after it moves with it)" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10000" start="0.5"/>
    <Float64 name="if_damping" valueReference="105" description="I-f stabilizer: the control angle of terminal 1 is moved by -if_damping (w_est - w*), which damps the rotor's hunting (0: plain I-f, the paper)" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10" start="0.03"/>
    <Float64 name="if_damping_speed" valueReference="106" description="I-f stabilizer: commanded speed from which it acts fully; it fades in from half of it (the PLL locks first)" causality="parameter" variability="fixed" initial="exact" unit="rpm" min="0.001" max="100000" start="150"/>
    <Float64 name="if_damping_bandwidth" valueReference="107" description="I-f stabilizer: low-pass corner of the PLL speed it uses" causality="parameter" variability="fixed" initial="exact" unit="rad/s" min="0.001" max="1000000" start="1000"/>
    <Float64 name="terminal2_speed_kp" valueReference="108" description="Terminal 2: q current per rpm of the observer's speed below the virtual one, divided by cos(theta_comp) (0: the paper's fixed iq* = i_start)" causality="parameter" variability="fixed" initial="exact" unit="A/rpm" min="0" max="1000" start="0.03"/>
    <Float64 name="po_accept" valueReference="109" description="Terminal 3 accepts the end of its search only where |u_d'| &lt;= psi_f_est sin(po_accept); elsewhere it searches again from there" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="1e-6" max="1.5707963267948966" start="0.08726646259971647"/>
    <Float64 name="po_guide" valueReference="110" description="Terminal 3: while u_d' says the angle is more than this far off, the search walks against its sign instead of climbing on u_q' (0: the paper's plain climb)" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="0" max="1.5707963267948966" start="0.17453292519943295"/>
    <Int32 name="restart_attempts" valueReference="111" description="Automatic restarts after a loss of synchronism or over-current before the fault stays latched (0: none)" causality="parameter" variability="fixed" initial="exact" min="0" max="100" start="3"/>
    <Float64 name="restart_delay" valueReference="112" description="Time in the safe state before an automatic restart" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10000" start="1"/>
    <Float64 name="t_calibrate" valueReference="113" description="Zero-current calibration at the start of align: offsets and noise of every measurement are taken (0: none)" causality="parameter" variability="fixed" initial="exact" unit="s" min="0" max="10000" start="0.02"/>
    <Float64 name="noise_threshold_i" valueReference="114" description="Noise tuning: a measured current noise (standard deviation) above this turns the estimator on; also its floor for est_sigma_i" causality="parameter" variability="fixed" initial="exact" unit="A" min="0" max="1000" start="0.05"/>
    <Float64 name="noise_threshold_v" valueReference="115" description="Noise tuning: a measured voltage noise above this turns the estimator on; also its floor for est_sigma_v" causality="parameter" variability="fixed" initial="exact" unit="V" min="0" max="10000" start="1"/>
    <Float64 name="pll_bandwidth_noisy" valueReference="116" description="Noise tuning: PLL natural frequency once sensorless when the sensors are found noisy" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="15"/>
    <Float64 name="speed_filter_bandwidth_noisy" valueReference="117" description="Noise tuning: speed-estimate filter corner once sensorless when the sensors are found noisy" causality="parameter" variability="tunable" initial="exact" unit="rad/s" min="0.001" max="1000000" start="30"/>
    <Boolean name="noise_tuning" valueReference="118" description="Measure the sensor noise in the zero-current calibration and choose estimator, est_sigma_i, est_sigma_v and the sensorless bandwidths from it (they are then ignored); false: use them as set" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Int32 name="restarts" valueReference="119" description="Automatic restarts since enable went true" causality="output" variability="discrete" initial="calculated"/>
    <Float64 name="noise_i_measured" valueReference="120" description="Current-sensor noise measured in the zero-current calibration (standard deviation, largest channel); 0 before" causality="output" variability="discrete" initial="calculated" unit="A"/>
    <Float64 name="noise_v_measured" valueReference="121" description="Voltage-sensor noise measured in the zero-current calibration (standard deviation, largest channel); 0 before" causality="output" variability="discrete" initial="calculated" unit="V"/>
    <Float64 name="time" valueReference="122" description="Simulation time (the independent variable FMI 3.0 requires)" causality="independent" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="69" dependencies=""/>
    <Output valueReference="70" dependencies=""/>
    <Output valueReference="71" dependencies=""/>
    <Output valueReference="72" dependencies=""/>
    <Output valueReference="73" dependencies=""/>
    <Output valueReference="74" dependencies=""/>
    <Output valueReference="75" dependencies=""/>
    <Output valueReference="76" dependencies=""/>
    <Output valueReference="77" dependencies=""/>
    <Output valueReference="78" dependencies=""/>
    <Output valueReference="79" dependencies=""/>
    <Output valueReference="80" dependencies=""/>
    <Output valueReference="81" dependencies=""/>
    <Output valueReference="82" dependencies=""/>
    <Output valueReference="83" dependencies=""/>
    <Output valueReference="87" dependencies=""/>
    <Output valueReference="119" dependencies=""/>
    <Output valueReference="120" dependencies=""/>
    <Output valueReference="121" dependencies=""/>
    <InitialUnknown valueReference="69"/>
    <InitialUnknown valueReference="70"/>
    <InitialUnknown valueReference="71"/>
    <InitialUnknown valueReference="72"/>
    <InitialUnknown valueReference="73"/>
    <InitialUnknown valueReference="74"/>
    <InitialUnknown valueReference="75"/>
    <InitialUnknown valueReference="76"/>
    <InitialUnknown valueReference="77"/>
    <InitialUnknown valueReference="78"/>
    <InitialUnknown valueReference="79"/>
    <InitialUnknown valueReference="80"/>
    <InitialUnknown valueReference="81"/>
    <InitialUnknown valueReference="82"/>
    <InitialUnknown valueReference="83"/>
    <InitialUnknown valueReference="87"/>
    <InitialUnknown valueReference="119"/>
    <InitialUnknown valueReference="120"/>
    <InitialUnknown valueReference="121"/>
  </ModelStructure>
</fmiModelDescription>
