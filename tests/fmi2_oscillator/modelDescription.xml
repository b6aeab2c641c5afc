<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Oscillator"
  guid="{5f3d8c2e-2b7a-4e61-9c0d-7a1e4b9f2c31}"
  description="Damped, driven linear oscillator x'' = (u - damping x' - stiffness x) / mass + d, integrated by fixed-step RK4 (20 substeps per doStep)"
  generationTool="phydrl-bench tests/test_fmi2_plant.py"
  version="1.0.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Oscillator"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"/>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
  </UnitDefinitions>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous"
        initial="calculated" description="position">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="v" valueReference="1" causality="output" variability="continuous"
        initial="calculated" description="velocity">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="u" valueReference="2" causality="input" variability="continuous"
        description="applied force">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="d" valueReference="3" causality="input" variability="continuous"
        description="additive disturbance acceleration">
      <Real unit="m/s2" start="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="mass" valueReference="4" causality="parameter" variability="fixed"
        initial="exact" description="mass, must be > 0">
      <Real unit="kg" start="1.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="stiffness" valueReference="5" causality="parameter" variability="fixed"
        initial="exact" description="spring constant">
      <Real unit="N/m" start="4.0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="damping" valueReference="6" causality="parameter" variability="fixed"
        initial="exact" description="viscous damping coefficient">
      <Real unit="N.s/m" start="0.5"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="x0" valueReference="7" causality="parameter" variability="fixed"
        initial="exact" description="initial position">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="v0" valueReference="8" causality="parameter" variability="fixed"
        initial="exact" description="initial velocity">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="8"/>
      <Unknown index="2" dependencies="9"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
