<?xml version="1.0" encoding="UTF-8"?>
<!-- The DC motor as an FMI 2.0 co-simulation FMU (fmus/build/dcmotor_fmi2.fmu): the same model
     (dcmotor.c), variables and value references as the FMI 3.0 build (modelDescription.xml),
     over fmus/common/fmi2_cosimulation.c. -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="DCMotor"
  guid="{6a0f1d3e-93c4-4b8e-a51d-2f7c9e04b6d8}"
  description="Armature-controlled DC motor driving a cart through a gear and a belt pulley: voltage in, force on the cart out; the armature current is integrated exactly with the inputs held over a step"
  generationTool="phydrl-bench fmus/build_fmu.py"
  version="1.0.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="DCMotor"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true">
    <SourceFiles>
      <File name="dcmotor.c"/>
      <File name="fmu.c"/>
      <File name="fmi2_cosimulation.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="H"><BaseUnit kg="1" m="2" s="-2" A="-2"/></Unit>
    <Unit name="N.m/A"><BaseUnit kg="1" m="2" s="-2" A="-1"/></Unit>
    <Unit name="V.s/rad"><BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors: invalid parameters, calls out of order, non-finite values"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.03333333333333333"/>

  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"
      description="Simulation time">
      <Real unit="s"/>
    </ScalarVariable>

    <ScalarVariable name="voltage" valueReference="1" causality="input" variability="continuous"
      description="Armature voltage (held constant over a communication step)">
      <Real start="0" unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="velocity" valueReference="2" causality="input" variability="continuous"
      description="Cart velocity, the belt speed; the motor turns at gear_ratio * velocity / pulley_radius">
      <Real start="0" unit="m/s"/>
    </ScalarVariable>

    <ScalarVariable name="force" valueReference="3" causality="output" variability="continuous" initial="calculated"
      description="Force on the cart: (gear_ratio / pulley_radius) * (torque_constant * current - viscous_loss * motor speed)">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="current" valueReference="4" causality="output" variability="continuous" initial="calculated"
      description="Armature current; with inductance 0 it follows the inputs at once">
      <Real unit="A"/>
    </ScalarVariable>

    <ScalarVariable name="resistance" valueReference="5" causality="parameter" variability="tunable"
      description="Armature resistance R (must be &gt; 0)">
      <Real start="1" unit="Ohm"/>
    </ScalarVariable>
    <ScalarVariable name="inductance" valueReference="6" causality="parameter" variability="tunable"
      description="Armature inductance L (must be &gt;= 0; 0: the current is algebraic)">
      <Real start="0.001" unit="H"/>
    </ScalarVariable>
    <ScalarVariable name="torque_constant" valueReference="7" causality="parameter" variability="tunable"
      description="Motor torque per armature current (must be &gt;= 0)">
      <Real start="0.02" unit="N.m/A"/>
    </ScalarVariable>
    <ScalarVariable name="back_emf_constant" valueReference="8" causality="parameter" variability="tunable"
      description="Back-EMF per motor speed (must be &gt;= 0); equal to torque_constant in SI units for a physical motor, 0 for an ideal actuator">
      <Real start="0.02" unit="V.s/rad"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio" valueReference="9" causality="parameter" variability="tunable"
      description="Motor turns per pulley turn (must be &gt; 0)">
      <Real start="5"/>
    </ScalarVariable>
    <ScalarVariable name="pulley_radius" valueReference="10" causality="parameter" variability="tunable"
      description="Radius of the belt pulley (must be &gt; 0)">
      <Real start="0.1" unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="viscous_loss" valueReference="11" causality="parameter" variability="tunable"
      description="Viscous friction torque per motor speed, motor shaft and gear (must be &gt;= 0)">
      <Real start="0.0001" unit="N.m.s/rad"/>
    </ScalarVariable>

    <ScalarVariable name="current0" valueReference="12" causality="parameter" variability="fixed"
      description="Initial armature current (ignored when inductance is 0)">
      <Real start="0" unit="A"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="2 3"/>
      <Unknown index="5" dependencies="2 3"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="5"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
