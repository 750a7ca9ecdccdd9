<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CsiPmsmPlant" guid="{1b1206cf-7e8d-bc52-58e0-8c08e26d1fd5}" description="CSI-fed surface PMSM submersible-pump drive: diode front end with asymmetric H-bridge, DC-link inductor, averaged current-source inverter, output filter capacitors, long cable (series R-L or one pi section), SPMSM and pump load with breakaway friction." version="0.1.0" generationTool="csifoc 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="CsiPmsmPlant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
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
    <ScalarVariable name="R_s" valueReference="0" description="Stator resistance per phase" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" start="2.16" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="L_s" valueReference="1" description="Stator inductance per phase (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="H" displayUnit="mH" start="0.00456" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="R_c" valueReference="2" description="Cable series resistance per phase (tunable: a new value applies from the next fmi2DoStep, e.g. a cable warming up)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Ohm" start="11.76" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="L_c" valueReference="3" description="Cable series inductance per phase (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="H" displayUnit="mH" start="0.0097" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="C_c" valueReference="4" description="Cable shunt capacitance per phase (pi section: half at each end; &gt; 0 with cable_model = 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="F" displayUnit="uF" start="1.11e-7" min="0" max="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="pole_pairs" valueReference="5" description="Motor pole pairs P" causality="parameter" variability="fixed" initial="exact">
      <Integer start="6" min="1" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="V_grid" valueReference="6" description="Grid line-to-line rms voltage; v_rect = 1.35 V_grid (&gt;= 1 V)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="480" min="0" max="100000"/>
    </ScalarVariable>
    <ScalarVariable name="f_grid" valueReference="7" description="Grid frequency (&gt;= 1 Hz)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Hz" start="60" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="L_dc" valueReference="8" description="DC-link inductance (&gt;= 1e-6 H)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="H" displayUnit="mH" start="0.01" min="0" max="10"/>
    </ScalarVariable>
    <ScalarVariable name="C_o" valueReference="9" description="CSI output filter capacitance per phase, Y-equivalent (&gt;= 1e-9 F)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="F" displayUnit="uF" start="5e-5" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="psi_f" valueReference="10" description="Permanent-magnet flux linkage (&gt;= 1e-4 Wb)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Wb" start="0.7" min="0" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="J" valueReference="11" description="Rotor plus pump inertia (&gt;= 1e-6 kg.m2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="0.08" min="0" max="10000"/>
    </ScalarVariable>
    <ScalarVariable name="B" valueReference="12" description="Viscous friction" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="0.005" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="k_pump" valueReference="13" description="Pump load coefficient: T = k_pump w|w|" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s2/rad2" start="0.011" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="T_break" valueReference="14" description="Breakaway (Coulomb) friction torque (tunable: a new value applies from the next fmi2DoStep, where a rotor held at standstill breaks away if |T_e - load_torque| exceeds it)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m" start="2.2" min="0" max="100000"/>
    </ScalarVariable>
    <ScalarVariable name="R_dc" valueReference="15" description="DC-link resistance" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" start="0.1" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="theta0" valueReference="16" description="Initial electrical rotor angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.3" min="-1000" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="cable_model" valueReference="17" description="0: series R-L cable; 1: one pi section" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="h_max" valueReference="18" description="Upper bound on the internal step: ceil(h/h_int) equal steps per communication step h, h_int = min(h_max, 3/2 of a period of the fastest filter/cable mode), shorter ones around stick/slip and diode events" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.0001" min="1e-7" max="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="m_a" valueReference="19" description="CSI modulation, phase a (any finite value: common mode removed, |m_alphabeta| limited to 1)" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="m_b" valueReference="20" description="CSI modulation, phase b" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="m_c" valueReference="21" description="CSI modulation, phase c" causality="input" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
    <ScalarVariable name="duty_dc" valueReference="22" description="Duty of the asymmetric H-bridge on the DC link" causality="input" variability="continuous">
      <Real start="0" min="-1" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="load_torque" valueReference="23" description="Additional load torque on the shaft" causality="input" variability="continuous">
      <Real unit="N.m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="i_a" valueReference="24" description="Line current into the cable, phase a, after the filter capacitors" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_b" valueReference="25" description="Line current into the cable, phase b" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_c" valueReference="26" description="Line current into the cable, phase c" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="v_a" valueReference="27" description="Filter capacitor phase voltage, phase a" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="v_b" valueReference="28" description="Filter capacitor phase voltage, phase b" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="v_c" valueReference="29" description="Filter capacitor phase voltage, phase c" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="i_dc" valueReference="30" description="DC-link current" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="theta_e" valueReference="31" description="True electrical rotor angle, wrapped to [-pi, pi) (verification only)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="32" description="True mechanical speed (verification only)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rpm"/>
    </ScalarVariable>
    <ScalarVariable name="torque" valueReference="33" description="Electromagnetic torque (verification only)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="i_d" valueReference="34" description="True motor current, rotor d axis (verification only)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_q" valueReference="35" description="True motor current, rotor q axis (verification only)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="v_dc" valueReference="36" description="CSI DC-side voltage v_inv = 1.5 (m_alpha v_alpha + m_beta v_beta); with inverter_model = 1, m_alphabeta is the switching vector of the segment the last step ended in" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="m_limited" valueReference="37" description="True when |m_alphabeta| exceeded 1 and was limited in the last step" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="inverter_model" valueReference="38" description="0: averaged CSI; 1: switched CSI, symmetric 7-segment space-vector modulation with period T_sw" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="T_sw" valueReference="39" description="Switching period of the switched CSI (inverter_model = 1); periods start at the experiment's start time" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="0.0001" min="1e-5" max="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rectifier_model" valueReference="40" description="0: constant v_rect = 1.35 V_grid; 1: 6-pulse diode rectifier, v_rect = sqrt(2) V_grid cos(mod(2 pi f_grid (t - t_start) + pi/6, pi/3) - pi/6)" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="noise_i" valueReference="41" description="Standard deviation of the Gaussian noise on i_a, i_b, i_c, i_dc (a new sample per output per communication point)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0" min="0" max="1000"/>
    </ScalarVariable>
    <ScalarVariable name="noise_v" valueReference="42" description="Standard deviation of the Gaussian noise on v_a, v_b, v_c" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="0" min="0" max="10000"/>
    </ScalarVariable>
    <ScalarVariable name="adc_bits" valueReference="43" description="ADC resolution of the measurements i_a..v_c, i_dc (0: ideal): 2^adc_bits codes over [-fs, fs), clamped" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="24"/>
    </ScalarVariable>
    <ScalarVariable name="i_fs" valueReference="44" description="Full scale of the current ADC: it covers [-i_fs, i_fs)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="50" min="0.001" max="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="v_fs" valueReference="45" description="Full scale of the voltage ADC: it covers [-v_fs, v_fs)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="1000" min="0.001" max="10000000"/>
    </ScalarVariable>
    <ScalarVariable name="noise_seed" valueReference="46" description="Seed of the measurement noise (the same seed gives the same noise on every platform)" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0" min="0" max="2147483647"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_i_a" valueReference="47" description="Relative gain error g of the i_a sensor, i_a = ADC((1 + g) x + offset_i_a + noise) (0.02: +2 %)" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_i_b" valueReference="48" description="Relative gain error of the i_b sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_i_c" valueReference="49" description="Relative gain error of the i_c sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_v_a" valueReference="50" description="Relative gain error of the v_a sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_v_b" valueReference="51" description="Relative gain error of the v_b sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_v_c" valueReference="52" description="Relative gain error of the v_c sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="gain_error_i_dc" valueReference="53" description="Relative gain error of the i_dc sensor" causality="parameter" variability="fixed" initial="exact">
      <Real start="0" min="-0.5" max="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="offset_i_a" valueReference="54" description="Offset of the i_a sensor, added after the gain error and before the noise" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0" min="-100" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="offset_i_b" valueReference="55" description="Offset of the i_b sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0" min="-100" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="offset_i_c" valueReference="56" description="Offset of the i_c sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0" min="-100" max="100"/>
    </ScalarVariable>
    <ScalarVariable name="offset_v_a" valueReference="57" description="Offset of the v_a sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="0" min="-2000" max="2000"/>
    </ScalarVariable>
    <ScalarVariable name="offset_v_b" valueReference="58" description="Offset of the v_b sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="0" min="-2000" max="2000"/>
    </ScalarVariable>
    <ScalarVariable name="offset_v_c" valueReference="59" description="Offset of the v_c sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="0" min="-2000" max="2000"/>
    </ScalarVariable>
    <ScalarVariable name="offset_i_dc" valueReference="60" description="Offset of the i_dc sensor" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0" min="-100" max="100"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="25" dependencies=""/>
      <Unknown index="26" dependencies=""/>
      <Unknown index="27" dependencies=""/>
      <Unknown index="28" dependencies=""/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies=""/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="25" dependencies="42 44 45 47 55"/>
      <Unknown index="26" dependencies="42 44 45 47 56"/>
      <Unknown index="27" dependencies="42 44 45 47 57"/>
      <Unknown index="28" dependencies="43 44 46 47 58"/>
      <Unknown index="29" dependencies="43 44 46 47 59"/>
      <Unknown index="30" dependencies="43 44 46 47 60"/>
      <Unknown index="31" dependencies="42 44 45 47 61"/>
      <Unknown index="32" dependencies="17"/>
      <Unknown index="33" dependencies=""/>
      <Unknown index="34" dependencies=""/>
      <Unknown index="35" dependencies=""/>
      <Unknown index="36" dependencies=""/>
      <Unknown index="37" dependencies=""/>
      <Unknown index="38" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
