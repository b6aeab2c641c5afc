<?xml version="1.0" encoding="UTF-8"?>
<!-- The steering lag as an FMI 2.0 co-simulation FMU (fmus/build/steering_lag_fmi2.fmu): the same
     model (steering_lag.c), variables and value references as the FMI 3.0 build
     (modelDescription.xml), over fmus/common/fmi2_cosimulation.c. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="SteeringLag"
  guid="{3c9e58a1-7d24-4f0b-b6e2-91a4d07c5f13}"
  description="Steering actuator as a first-order lag: commanded road-wheel angle in, actual angle out; integrated exactly with the command held over a step"
  generationTool="phydrl-bench fmus/build_fmu.py"
  version="1.0.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="SteeringLag"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="steering_lag.c"/>
      <File name="fmu.c"/>
      <File name="fmi2_cosimulation.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: invalid parameters, calls out of order, non-finite values"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.05"/>

  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"
      description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="command" valueReference="1" causality="input" variability="continuous"
      description="Commanded front road-wheel angle u (held constant over a communication step)">
      <Real start="0" unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="angle" valueReference="2" causality="output" variability="continuous" initial="calculated"
      description="Actual front road-wheel angle delta: time_constant * d angle / dt = command - angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="time_constant" valueReference="3" causality="parameter" variability="tunable"
      description="Time constant tau of the lag (must be &gt; 0)">
      <Real start="0.1" unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="angle0" valueReference="4" causality="parameter" variability="fixed"
      description="Initial road-wheel angle">
      <Real start="0" unit="rad"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="3" dependencies="5"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
