<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="Quadrotor2D" description="C99; link with -lm">
    <SourceFileSet language="C99">
      <SourceFile name="quadrotor_2d.c"/>
      <SourceFile name="fmu.c"/>
      <SourceFile name="fmi3_cosimulation.c"/>
    </SourceFileSet>
    <Library name="m"/>
  </BuildConfiguration>
</fmiBuildDescription>
