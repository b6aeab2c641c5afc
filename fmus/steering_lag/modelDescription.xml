<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="SteeringLag"
  instantiationToken="{3c9e58a1-7d24-4f0b-b6e2-91a4d07c5f13}"
  description="Steering actuator as a first-order lag: commanded road-wheel angle in, actual angle out; integrated exactly with the command held over a step"
  generationTool="phydrl-bench fmus/build_fmu.py"
  version="1.0.0"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="SteeringLag"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    hasEventMode="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    providesIntermediateUpdate="false"/>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: invalid parameters, calls out of order, non-finite values"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.05"/>

  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"
      description="Simulation time"/>
    <Float64 name="command" valueReference="1" causality="input" variability="continuous" start="0" unit="rad"
      description="Commanded front road-wheel angle u (held constant over a communication step)"/>
    <Float64 name="angle" valueReference="2" causality="output" variability="continuous" initial="calculated" unit="rad"
      description="Actual front road-wheel angle delta: time_constant * d angle / dt = command - angle"/>
    <Float64 name="time_constant" valueReference="3" causality="parameter" variability="tunable" start="0.1" unit="s"
      description="Time constant tau of the lag (must be &gt; 0)"/>
    <Float64 name="angle0" valueReference="4" causality="parameter" variability="fixed" start="0" unit="rad"
      description="Initial road-wheel angle"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="2" dependencies=""/>
    <InitialUnknown valueReference="2" dependencies="4"/>
  </ModelStructure>

</fmiModelDescription>
