<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="SteeringLag" description="C99; link with -lm">
    <SourceFileSet language="C99">
      <SourceFile name="steering_lag.c"/>
      <SourceFile name="fmu.c"/>
      <SourceFile name="fmi3_cosimulation.c"/>
    </SourceFileSet>
    <Library name="m"/>
  </BuildConfiguration>
</fmiBuildDescription>
