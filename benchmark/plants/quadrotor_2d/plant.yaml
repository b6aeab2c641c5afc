# A planar quadrotor (the Crazyflie 2.x of safe-control-gym) hovering in a horizontal
# wind, an FMI 3.0 co-simulation FMU built from fmus/quadrotor_2d/ by `make fmus` (its
# header gives the equations and the source of every default: safe-control-gym's
# cf2x.urdf). The agent commands the two rotor pairs' thrusts relative to the hover
# thrust m g / 2; the FMU keeps each thrust in [0, max_thrust]. Control at 50 Hz, RK4
# with 20 substeps per period.
#
# Knowledge: generic. The plant's symmetry is the mirror y -> -y: (y, v_y, phi, q, w) ->
# -(y, v_y, phi, q, w) with z, v_z kept and the two rotors swapped (u_1 <-> u_2). That is
# not the (s, a) -> (-s, -a) that PhyN's parity edits need: flipping both thrust commands
# turns a climb into a descent, and gravity does not flip. So the networks get the scaled
# state errors and no symmetry edits.
version: 1
name: quadrotor_2d
description: Planar quadrotor (Crazyflie 2.x, safe-control-gym's parameters) in a horizontal wind, FMI 3.0 FMU, 50 Hz control
knowledge: generic
plant:
  type: fmu
  fmu: ../../../fmus/build/quadrotor_2d.fmu
  control_period: 0.02
  state:                              # name: [low, high], the finite observation bounds
    position_y: [-3.0, 3.0]           # m, from the hover point
    velocity_y: [-5.0, 5.0]           # m/s
    position_z: [-3.0, 3.0]           # m, above the hover point
    velocity_z: [-5.0, 5.0]           # m/s
    pitch: [-1.6, 1.6]                # rad
    pitch_rate: [-30.0, 30.0]         # rad/s
  action:                             # N, relative to hover_thrust: each thrust in [0, 2 m g / 2]
    thrust1_offset: [-0.132435, 0.132435]
    thrust2_offset: [-0.132435, 0.132435]
  disturbance: [wind_velocity]        # m/s, horizontal wind along y
  initial_state: [position_y0, velocity_y0, position_z0, velocity_z0, pitch0, pitch_rate0]
  parameters:                         # name: [low, high], the values a scenario may set
    mass: [0.01, 0.2]                 # kg (Crazyflie 2.x: 0.027)
    payload_mass: [0.0, 0.05]         # kg, at the centre of gravity (0)
    arm_length: [0.01, 0.3]           # m (0.0397)
    pitch_inertia: [1.0e-6, 1.0e-3]   # kg m^2 (1.4e-5)
    hover_thrust: [0.0, 1.0]          # N per rotor pair, the trim (m g / 2 = 0.132435)
    max_thrust: [0.0, 2.0]            # N per rotor pair (2.25 m g / 2 = 0.29798)
    drag_coefficient: [0.0, 0.05]     # N s/m, horizontal (5.6e-3)
    gravity: [9.0, 10.0]              # m/s^2
    solver_step: [1.0e-5, 0.02]       # s, largest RK4 substep
task:
  # A flight corridor of +-0.5 m about the hover point, tilted at most 0.5 rad (29 deg).
  safety_box: {position_y: 0.5, position_z: 0.5, pitch: 0.5}
  # Beyond these the drone has left its flight space or tipped past recovery on thrust.
  failure_box: {position_y: 1.0, position_z: 1.0, pitch: 1.2}
  reset:                              # random starts near the hover point
    position_y: [-0.3, 0.3]
    velocity_y: [-0.3, 0.3]
    position_z: [-0.3, 0.3]
    velocity_z: [-0.3, 0.3]
    pitch: [-0.2, 0.2]
    pitch_rate: [-0.5, 0.5]
  episode_steps: 500                  # 10 s
  tracked_state: position_z
design:                               # the LMI on the FMU's one-period finite differences at hover
  linear_model: finite_difference     # about the zero state with both commands 0 (hover thrust)
  alpha: 0.95
  beta: 57.0                          # |F s| <= 1 / sqrt(beta) = 0.1325 N on the envelope: the command range
  box: {position_y: 0.5, velocity_y: 2.0, position_z: 0.5, velocity_z: 2.0, pitch: 0.5, pitch_rate: 10.0}
