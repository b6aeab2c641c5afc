<?xml version="1.0" encoding="UTF-8"?>
<!-- The planar quadrotor as an FMI 2.0 co-simulation FMU (fmus/build/quadrotor_2d_fmi2.fmu): the same
     model (quadrotor_2d.c), variables and value references as the FMI 3.0 build (modelDescription.xml),
     over fmus/common/fmi2_cosimulation.c. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Quadrotor2D"
  guid="{9c3e7a1d-52b4-4f08-8e6a-1d7b3c5f9e24}"
  description="Planar quadrotor (Crazyflie 2.x of safe-control-gym) in a horizontal wind: two rotor-pair thrusts commanded relative to the hover thrust and kept in [0, max_thrust], linear drag on the velocity relative to the wind, a payload mass; integrated by fixed-step RK4"
  generationTool="phydrl-bench fmus/build_fmu.py"
  version="1.0.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Quadrotor2D"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="quadrotor_2d.c"/>
      <File name="fmu.c"/>
      <File name="fmi2_cosimulation.c"/>
    </SourceFiles>
  </CoSimulation>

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
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"
      description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="thrust1_offset" valueReference="1" causality="input" variability="continuous"
      description="Thrust command of rotor pair 1 (the side at +y) relative to hover_thrust; its thrust is clamp(hover_thrust + thrust1_offset, 0, max_thrust); held constant over a communication step">
      <Real start="0" unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="thrust2_offset" valueReference="2" causality="input" variability="continuous"
      description="Thrust command of rotor pair 2 (the side at -y) relative to hover_thrust; its thrust is clamp(hover_thrust + thrust2_offset, 0, max_thrust); held constant over a communication step">
      <Real start="0" unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="wind_velocity" valueReference="3" causality="input" variability="continuous"
      description="Horizontal wind velocity w along y: the drag is drag_coefficient (w - velocity_y); held constant over a communication step">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="position_y" valueReference="4" causality="output" variability="continuous" initial="calculated"
      description="Horizontal position y from the hover point">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="velocity_y" valueReference="5" causality="output" variability="continuous" initial="calculated"
      description="Horizontal velocity">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="position_z" valueReference="6" causality="output" variability="continuous" initial="calculated"
      description="Height z above the hover point">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="velocity_z" valueReference="7" causality="output" variability="continuous" initial="calculated"
      description="Vertical velocity">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="pitch" valueReference="8" causality="output" variability="continuous" initial="calculated"
      description="Pitch angle phi, positive tilting the thrust towards +y; not wrapped">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="pitch_rate" valueReference="9" causality="output" variability="continuous" initial="calculated"
      description="Pitch rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="10" causality="parameter" variability="tunable" initial="exact"
      description="Mass m of the drone without payload (must be &gt; 0)">
      <Real start="0.027" unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="payload_mass" valueReference="11" causality="parameter" variability="tunable" initial="exact"
      description="Payload m_p, a point mass at the centre of gravity: adds to the mass, not to the inertia (must be &gt;= 0)">
      <Real start="0" unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="arm_length" valueReference="12" causality="parameter" variability="tunable" initial="exact"
      description="Arm length L from the centre to a rotor; the lever about the pitch axis is L / sqrt(2) (X frame) (must be &gt; 0)">
      <Real start="0.0397" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="pitch_inertia" valueReference="13" causality="parameter" variability="tunable" initial="exact"
      description="Moment of inertia I_yy about the pitch axis (must be &gt; 0)">
      <Real start="1.4e-05" unit="kg.m2"/>
    </ScalarVariable>
    <ScalarVariable name="hover_thrust" valueReference="14" causality="parameter" variability="tunable" initial="exact"
      description="Trim thrust per rotor pair that the thrust commands are relative to, the nominal m g / 2 (must be &gt;= 0)">
      <Real start="0.132435" unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="max_thrust" valueReference="15" causality="parameter" variability="tunable" initial="exact"
      description="Largest thrust of a rotor pair (must be &gt;= 0)">
      <Real start="0.29798" unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="drag_coefficient" valueReference="16" causality="parameter" variability="tunable" initial="exact"
      description="Linear horizontal drag k_d on the velocity relative to the air (must be &gt;= 0)">
      <Real start="0.0056" unit="N.s/m"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="17" causality="parameter" variability="tunable" initial="exact"
      description="Gravitational acceleration g (must be &gt;= 0)">
      <Real start="9.81" unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="solver_step" valueReference="18" causality="parameter" variability="tunable" initial="exact"
      description="Largest internal RK4 step; a communication step h takes ceil(h/solver_step - 1e-9) equal substeps (must be &gt; 0)">
      <Real start="0.001" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="position_y0" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Initial horizontal position">
      <Real start="0" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="velocity_y0" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Initial horizontal velocity">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="position_z0" valueReference="21" causality="parameter" variability="fixed" initial="exact"
      description="Initial height">
      <Real start="0" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="velocity_z0" valueReference="22" causality="parameter" variability="fixed" initial="exact"
      description="Initial vertical velocity">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="pitch0" valueReference="23" causality="parameter" variability="fixed" initial="exact"
      description="Initial pitch">
      <Real start="0" unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="pitch_rate0" valueReference="24" causality="parameter" variability="fixed" initial="exact"
      description="Initial pitch rate">
      <Real start="0" unit="rad/s"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="20"/>
      <Unknown index="6" dependencies="21"/>
      <Unknown index="7" dependencies="22"/>
      <Unknown index="8" dependencies="23"/>
      <Unknown index="9" dependencies="24"/>
      <Unknown index="10" dependencies="25"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
