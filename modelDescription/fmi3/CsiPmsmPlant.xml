<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="CsiPmsmPlant" instantiationToken="{d39c2e06-53df-a13b-c717-dd8e8d315799}" description="CSI-fed surface PMSM submersible-pump drive: diode front end with asymmetric H-bridge, DC-link inductor, averaged current-source inverter, output filter capacitors, long cable (series R-L or one pi section), SPMSM and pump load with breakaway friction." version="0.1.0" generationTool="csifoc 0.1.0" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="CsiPmsmPlant" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" mightReturnEarlyFromDoStep="false" hasEventMode="false"/>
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
    <Unit name="rpm">
      <BaseUnit s="-1" rad="1" factor="0.10471975511965977"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="N.m.s2/rad2">
      <BaseUnit kg="1" m="2" rad="-2"/>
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
    <Float64 name="R_s" valueReference="0" description="Stator resistance per phase" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0" max="1000" start="2.16"/>
    <Float64 name="L_s" valueReference="1" description="Stator inductance per phase (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact" unit="H" displayUnit="mH" min="0" max="10" start="0.00456"/>
    <Float64 name="R_c" valueReference="2" description="Cable series resistance per phase (tunable: a new value applies from the next fmi2DoStep, e.g. a cable warming up)" causality="parameter" variability="tunable" initial="exact" unit="Ohm" min="0" max="1000" start="11.76"/>
    <Float64 name="L_c" valueReference="3" description="Cable series inductance per phase (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact" unit="H" displayUnit="mH" min="0" max="10" start="0.0097"/>
    <Float64 name="C_c" valueReference="4" description="Cable shunt capacitance per phase (pi section: half at each end; &gt; 0 with cable_model = 1)" causality="parameter" variability="fixed" initial="exact" unit="F" displayUnit="uF" min="0" max="0.001" start="1.11e-7"/>
    <Int32 name="pole_pairs" valueReference="5" description="Motor pole pairs P" causality="parameter" variability="fixed" initial="exact" min="1" max="100" start="6"/>
    <Float64 name="V_grid" valueReference="6" description="Grid line-to-line rms voltage; v_rect = 1.35 V_grid (&gt;= 1 V)" causality="parameter" variability="fixed" initial="exact" unit="V" min="0" max="100000" start="480"/>
    <Float64 name="f_grid" valueReference="7" description="Grid frequency (&gt;= 1 Hz)" causality="parameter" variability="fixed" initial="exact" unit="Hz" min="0" max="1000" start="60"/>
    <Float64 name="L_dc" valueReference="8" description="DC-link inductance (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact" unit="H" displayUnit="mH" min="0" max="10" start="0.01"/>
    <Float64 name="C_o" valueReference="9" description="CSI output filter capacitance per phase, Y-equivalent (&gt;= 1e-9 F)" causality="parameter" variability="fixed" initial="exact" unit="F" displayUnit="uF" min="0" max="1" start="5e-5"/>
    <Float64 name="psi_f" valueReference="10" description="Permanent-magnet flux linkage (&gt;= 1e-4 Wb)" causality="parameter" variability="fixed" initial="exact" unit="Wb" min="0" max="100" start="0.7"/>
    <Float64 name="J" valueReference="11" description="Rotor plus pump inertia (&gt;= 1e-6 kg.m2)" causality="parameter" variability="fixed" initial="exact" unit="kg.m2" min="0" max="10000" start="0.08"/>
    <Float64 name="B" valueReference="12" description="Viscous friction" causality="parameter" variability="fixed" initial="exact" unit="N.m.s/rad" min="0" max="1000" start="0.005"/>
    <Float64 name="k_pump" valueReference="13" description="Pump load coefficient: T = k_pump w|w|" causality="parameter" variability="fixed" initial="exact" unit="N.m.s2/rad2" min="0" max="1000" start="0.011"/>
    <Float64 name="T_break" valueReference="14" description="Breakaway (Coulomb) friction torque (tunable: a new value applies from the next fmi2DoStep, where a rotor held at standstill breaks away if |T_e - load_torque| exceeds it)" causality="parameter" variability="tunable" initial="exact" unit="N.m" min="0" max="100000" start="2.2"/>
    <Float64 name="R_dc" valueReference="15" description="DC-link resistance" causality="parameter" variability="fixed" initial="exact" unit="Ohm" min="0" max="1000" start="0.1"/>
    <Float64 name="theta0" valueReference="16" description="Initial electrical rotor angle" causality="parameter" variability="fixed" initial="exact" unit="rad" displayUnit="deg" min="-1000" max="1000" start="0.3"/>
    <Int32 name="cable_model" valueReference="17" description="0: series R-L cable; 1: one pi section" causality="parameter" variability="fixed" initial="exact" min="0" max="1" start="0"/>
    <Float64 name="h_max" valueReference="18" description="Upper bound on the internal step: ceil(h/h_int) equal steps per communication step h, h_int = min(h_max, 3/2 of a period of the fastest filter/cable mode), shorter ones around stick/slip and diode events" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-7" max="0.001" start="0.0001"/>
    <Float64 name="m_a" valueReference="19" description="CSI modulation, phase a (any finite value: common mode removed, |m_alphabeta| limited to 1)" causality="input" variability="continuous" start="0"/>
    <Float64 name="m_b" valueReference="20" description="CSI modulation, phase b" causality="input" variability="continuous" start="0"/>
    <Float64 name="m_c" valueReference="21" description="CSI modulation, phase c" causality="input" variability="continuous" start="0"/>
    <Float64 name="duty_dc" valueReference="22" description="Duty of the asymmetric H-bridge on the DC link" causality="input" variability="continuous" min="-1" max="1" start="0"/>
    <Float64 name="load_torque" valueReference="23" description="Additional load torque on the shaft" causality="input" variability="continuous" unit="N.m" start="0"/>
    <Float64 name="i_a" valueReference="24" description="Line current into the cable, phase a, after the filter capacitors" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="i_b" valueReference="25" description="Line current into the cable, phase b" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="i_c" valueReference="26" description="Line current into the cable, phase c" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="v_a" valueReference="27" description="Filter capacitor phase voltage, phase a" causality="output" variability="continuous" initial="calculated" unit="V"/>
    <Float64 name="v_b" valueReference="28" description="Filter capacitor phase voltage, phase b" causality="output" variability="continuous" initial="calculated" unit="V"/>
    <Float64 name="v_c" valueReference="29" description="Filter capacitor phase voltage, phase c" causality="output" variability="continuous" initial="calculated" unit="V"/>
    <Float64 name="i_dc" valueReference="30" description="DC-link current" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="theta_e" valueReference="31" description="True electrical rotor angle, wrapped to [-pi, pi) (verification only)" causality="output" variability="continuous" initial="calculated" unit="rad" displayUnit="deg"/>
    <Float64 name="speed" valueReference="32" description="True mechanical speed (verification only)" causality="output" variability="continuous" initial="calculated" unit="rpm"/>
    <Float64 name="torque" valueReference="33" description="Electromagnetic torque (verification only)" causality="output" variability="continuous" initial="calculated" unit="N.m"/>
    <Float64 name="i_d" valueReference="34" description="True motor current, rotor d axis (verification only)" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="i_q" valueReference="35" description="True motor current, rotor q axis (verification only)" causality="output" variability="continuous" initial="calculated" unit="A"/>
    <Float64 name="v_dc" valueReference="36" description="CSI DC-side voltage v_inv = 1.5 (m_alpha v_alpha + m_beta v_beta); with inverter_model = 1, m_alphabeta is the switching vector of the segment the last step ended in" causality="output" variability="continuous" initial="calculated" unit="V"/>
    <Boolean name="m_limited" valueReference="37" description="True when |m_alphabeta| exceeded 1 and was limited in the last step" causality="output" variability="discrete" initial="calculated"/>
    <Int32 name="inverter_model" valueReference="38" description="0: averaged CSI; 1: switched CSI, symmetric 7-segment space-vector modulation with period T_sw" causality="parameter" variability="fixed" initial="exact" min="0" max="1" start="0"/>
    <Float64 name="T_sw" valueReference="39" description="Switching period of the switched CSI (inverter_model = 1); periods start at the experiment's start time" causality="parameter" variability="fixed" initial="exact" unit="s" min="1e-5" max="0.01" start="0.0001"/>
    <Int32 name="rectifier_model" valueReference="40" description="0: constant v_rect = 1.35 V_grid; 1: 6-pulse diode rectifier, v_rect = sqrt(2) V_grid cos(mod(2 pi f_grid (t - t_start) + pi/6, pi/3) - pi/6)" causality="parameter" variability="fixed" initial="exact" min="0" max="1" start="0"/>
    <Float64 name="noise_i" valueReference="41" description="Standard deviation of the Gaussian noise on i_a, i_b, i_c, i_dc (a new sample per output per communication point)" causality="parameter" variability="fixed" initial="exact" unit="A" min="0" max="1000" start="0"/>
    <Float64 name="noise_v" valueReference="42" description="Standard deviation of the Gaussian noise on v_a, v_b, v_c" causality="parameter" variability="fixed" initial="exact" unit="V" min="0" max="10000" start="0"/>
    <Int32 name="adc_bits" valueReference="43" description="ADC resolution of the measurements i_a..v_c, i_dc (0: ideal): 2^adc_bits codes over [-fs, fs), clamped" causality="parameter" variability="fixed" initial="exact" min="0" max="24" start="0"/>
    <Float64 name="i_fs" valueReference="44" description="Full scale of the current ADC: it covers [-i_fs, i_fs)" causality="parameter" variability="fixed" initial="exact" unit="A" min="0.001" max="1000000" start="50"/>
    <Float64 name="v_fs" valueReference="45" description="Full scale of the voltage ADC: it covers [-v_fs, v_fs)" causality="parameter" variability="fixed" initial="exact" unit="V" min="0.001" max="10000000" start="1000"/>
    <Int32 name="noise_seed" valueReference="46" description="Seed of the measurement noise (the same seed gives the same noise on every platform)" causality="parameter" variability="fixed" initial="exact" min="0" max="2147483647" start="0"/>
    <Float64 name="gain_error_i_a" valueReference="47" description="Relative gain error g of the i_a sensor, i_a = ADC((1 + g) x + offset_i_a + noise) (0.02: +2 %)" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_i_b" valueReference="48" description="Relative gain error of the i_b sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_i_c" valueReference="49" description="Relative gain error of the i_c sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_v_a" valueReference="50" description="Relative gain error of the v_a sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_v_b" valueReference="51" description="Relative gain error of the v_b sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_v_c" valueReference="52" description="Relative gain error of the v_c sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="gain_error_i_dc" valueReference="53" description="Relative gain error of the i_dc sensor" causality="parameter" variability="fixed" initial="exact" min="-0.5" max="0.5" start="0"/>
    <Float64 name="offset_i_a" valueReference="54" description="Offset of the i_a sensor, added after the gain error and before the noise" causality="parameter" variability="fixed" initial="exact" unit="A" min="-100" max="100" start="0"/>
    <Float64 name="offset_i_b" valueReference="55" description="Offset of the i_b sensor" causality="parameter" variability="fixed" initial="exact" unit="A" min="-100" max="100" start="0"/>
    <Float64 name="offset_i_c" valueReference="56" description="Offset of the i_c sensor" causality="parameter" variability="fixed" initial="exact" unit="A" min="-100" max="100" start="0"/>
    <Float64 name="offset_v_a" valueReference="57" description="Offset of the v_a sensor" causality="parameter" variability="fixed" initial="exact" unit="V" min="-2000" max="2000" start="0"/>
    <Float64 name="offset_v_b" valueReference="58" description="Offset of the v_b sensor" causality="parameter" variability="fixed" initial="exact" unit="V" min="-2000" max="2000" start="0"/>
    <Float64 name="offset_v_c" valueReference="59" description="Offset of the v_c sensor" causality="parameter" variability="fixed" initial="exact" unit="V" min="-2000" max="2000" start="0"/>
    <Float64 name="offset_i_dc" valueReference="60" description="Offset of the i_dc sensor" causality="parameter" variability="fixed" initial="exact" unit="A" min="-100" max="100" start="0"/>
    <Float64 name="time" valueReference="61" description="Simulation time (the independent variable FMI 3.0 requires)" causality="independent" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="24" dependencies=""/>
    <Output valueReference="25" dependencies=""/>
    <Output valueReference="26" dependencies=""/>
    <Output valueReference="27" dependencies=""/>
    <Output valueReference="28" dependencies=""/>
    <Output valueReference="29" dependencies=""/>
    <Output valueReference="30" dependencies=""/>
    <Output valueReference="31" dependencies=""/>
    <Output valueReference="32" dependencies=""/>
    <Output valueReference="33" dependencies=""/>
    <Output valueReference="34" dependencies=""/>
    <Output valueReference="35" dependencies=""/>
    <Output valueReference="36" dependencies=""/>
    <Output valueReference="37" dependencies=""/>
    <InitialUnknown valueReference="24" dependencies="41 43 44 46 54"/>
    <InitialUnknown valueReference="25" dependencies="41 43 44 46 55"/>
    <InitialUnknown valueReference="26" dependencies="41 43 44 46 56"/>
    <InitialUnknown valueReference="27" dependencies="42 43 45 46 57"/>
    <InitialUnknown valueReference="28" dependencies="42 43 45 46 58"/>
    <InitialUnknown valueReference="29" dependencies="42 43 45 46 59"/>
    <InitialUnknown valueReference="30" dependencies="41 43 44 46 60"/>
    <InitialUnknown valueReference="31" dependencies="16"/>
    <InitialUnknown valueReference="32" dependencies=""/>
    <InitialUnknown valueReference="33" dependencies=""/>
    <InitialUnknown valueReference="34" dependencies=""/>
    <InitialUnknown valueReference="35" dependencies=""/>
    <InitialUnknown valueReference="36" dependencies=""/>
    <InitialUnknown valueReference="37" dependencies=""/>
  </ModelStructure>
</fmiModelDescription>
