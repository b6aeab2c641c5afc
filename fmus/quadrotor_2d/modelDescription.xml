<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="Quadrotor2D"
  instantiationToken="{9c3e7a1d-52b4-4f08-8e6a-1d7b3c5f9e24}"
  description="Planar quadrotor (Crazyflie 2.x of safe-control-gym) in a horizontal wind: two rotor-pair thrusts commanded relative to the hover thrust and kept in [0, max_thrust], linear drag on the velocity relative to the wind, a payload mass; integrated by fixed-step RK4"
  generationTool="phydrl-bench fmus/build_fmu.py"
  version="1.0.0"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="Quadrotor2D"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    hasEventMode="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    providesIntermediateUpdate="false"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: invalid parameters, calls out of order, non-finite states"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.02"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
      description="Simulation time"/>
    <Float64 name="thrust1_offset" valueReference="1" causality="input" variability="continuous" start="0" unit="N"
      description="Thrust command of rotor pair 1 (the side at +y) relative to hover_thrust; its thrust is clamp(hover_thrust + thrust1_offset, 0, max_thrust); held constant over a communication step"/>
    <Float64 name="thrust2_offset" valueReference="2" causality="input" variability="continuous" start="0" unit="N"
      description="Thrust command of rotor pair 2 (the side at -y) relative to hover_thrust; its thrust is clamp(hover_thrust + thrust2_offset, 0, max_thrust); held constant over a communication step"/>
    <Float64 name="wind_velocity" valueReference="3" causality="input" variability="continuous" start="0" unit="m/s"
      description="Horizontal wind velocity w along y: the drag is drag_coefficient (w - velocity_y); held constant over a communication step"/>
    <Float64 name="position_y" valueReference="4" causality="output" variability="continuous" initial="calculated" unit="m"
      description="Horizontal position y from the hover point"/>
    <Float64 name="velocity_y" valueReference="5" causality="output" variability="continuous" initial="calculated" unit="m/s"
      description="Horizontal velocity"/>
    <Float64 name="position_z" valueReference="6" causality="output" variability="continuous" initial="calculated" unit="m"
      description="Height z above the hover point"/>
    <Float64 name="velocity_z" valueReference="7" causality="output" variability="continuous" initial="calculated" unit="m/s"
      description="Vertical velocity"/>
    <Float64 name="pitch" valueReference="8" causality="output" variability="continuous" initial="calculated" unit="rad"
      description="Pitch angle phi, positive tilting the thrust towards +y; not wrapped"/>
    <Float64 name="pitch_rate" valueReference="9" causality="output" variability="continuous" initial="calculated" unit="rad/s"
      description="Pitch rate"/>
    <Float64 name="mass" valueReference="10" causality="parameter" variability="tunable" start="0.027" unit="kg"
      description="Mass m of the drone without payload (must be &gt; 0)"/>
    <Float64 name="payload_mass" valueReference="11" causality="parameter" variability="tunable" start="0" unit="kg"
      description="Payload m_p, a point mass at the centre of gravity: adds to the mass, not to the inertia (must be &gt;= 0)"/>
    <Float64 name="arm_length" valueReference="12" causality="parameter" variability="tunable" start="0.0397" unit="m"
      description="Arm length L from the centre to a rotor; the lever about the pitch axis is L / sqrt(2) (X frame) (must be &gt; 0)"/>
    <Float64 name="pitch_inertia" valueReference="13" causality="parameter" variability="tunable" start="1.4e-05" unit="kg.m2"
      description="Moment of inertia I_yy about the pitch axis (must be &gt; 0)"/>
    <Float64 name="hover_thrust" valueReference="14" causality="parameter" variability="tunable" start="0.132435" unit="N"
      description="Trim thrust per rotor pair that the thrust commands are relative to, the nominal m g / 2 (must be &gt;= 0)"/>
    <Float64 name="max_thrust" valueReference="15" causality="parameter" variability="tunable" start="0.29798" unit="N"
      description="Largest thrust of a rotor pair (must be &gt;= 0)"/>
    <Float64 name="drag_coefficient" valueReference="16" causality="parameter" variability="tunable" start="0.0056" unit="N.s/m"
      description="Linear horizontal drag k_d on the velocity relative to the air (must be &gt;= 0)"/>
    <Float64 name="gravity" valueReference="17" causality="parameter" variability="tunable" start="9.81" unit="m/s2"
      description="Gravitational acceleration g (must be &gt;= 0)"/>
    <Float64 name="solver_step" valueReference="18" causality="parameter" variability="tunable" start="0.001" unit="s"
      description="Largest internal RK4 step; a communication step h takes ceil(h/solver_step - 1e-9) equal substeps (must be &gt; 0)"/>
    <Float64 name="position_y0" valueReference="19" causality="parameter" variability="fixed" start="0" unit="m"
      description="Initial horizontal position"/>
    <Float64 name="velocity_y0" valueReference="20" causality="parameter" variability="fixed" start="0" unit="m/s"
      description="Initial horizontal velocity"/>
    <Float64 name="position_z0" valueReference="21" causality="parameter" variability="fixed" start="0" unit="m"
      description="Initial height"/>
    <Float64 name="velocity_z0" valueReference="22" causality="parameter" variability="fixed" start="0" unit="m/s"
      description="Initial vertical velocity"/>
    <Float64 name="pitch0" valueReference="23" causality="parameter" variability="fixed" start="0" unit="rad"
      description="Initial pitch"/>
    <Float64 name="pitch_rate0" valueReference="24" causality="parameter" variability="fixed" start="0" unit="rad/s"
      description="Initial pitch rate"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="4" dependencies=""/>
    <Output valueReference="5" dependencies=""/>
    <Output valueReference="6" dependencies=""/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="9" dependencies=""/>
    <InitialUnknown valueReference="4" dependencies="19"/>
    <InitialUnknown valueReference="5" dependencies="20"/>
    <InitialUnknown valueReference="6" dependencies="21"/>
    <InitialUnknown valueReference="7" dependencies="22"/>
    <InitialUnknown valueReference="8" dependencies="23"/>
    <InitialUnknown valueReference="9" dependencies="24"/>
  </ModelStructure>

</fmiModelDescription>
