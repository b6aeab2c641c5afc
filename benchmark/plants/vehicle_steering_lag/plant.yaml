# The lane-keeping vehicle (benchmark/plants/vehicle_lateral/) behind a steering actuator lag
# (fmus/steering_lag/, a first-order lag of 0.1 s): two FMUs coupled by the SSP system
# structure vehicle_steering_lag.ssd. The agent commands the road-wheel angle; the wheels
# follow it with the lag. Control at 20 Hz, co-simulated at 40 Hz. Its first use is the check
# of the SSP master against independent ones (tests/test_ssp_crosscheck.py).
version: 1
name: vehicle_steering_lag
description: Lane keeping behind a lagging steering actuator, two FMUs coupled by SSP, 20 Hz control
knowledge: vehicle_steering_lag   # this folder's bundle: the generic features
plant:
  type: ssp
  ssd: vehicle_steering_lag.ssd
  master: gauss_seidel          # the actuator, then the vehicle (benchmark/plants/composite.py)
  communication_step: 0.025     # two communication steps per control period
  control_period: 0.05
  state:                        # component.variable: [low, high]
    vehicle.lateral_offset: [-5.0, 5.0]       # m, from the lane centre
    vehicle.heading_error: [-1.6, 1.6]        # rad
    vehicle.lateral_velocity: [-10.0, 10.0]   # m/s, body frame
    vehicle.yaw_rate: [-3.0, 3.0]             # rad/s
    actuator.angle: [-0.1, 0.1]               # rad, the road-wheel angle
  action:
    actuator.command: [-0.1, 0.1]             # rad, the commanded road-wheel angle
  disturbance: [vehicle.dist_lateral_acc, vehicle.dist_yaw_acc]
  initial_state: [vehicle.lateral_offset0, vehicle.heading_error0, vehicle.lateral_velocity0, vehicle.yaw_rate0, actuator.angle0]
  parameters:
    actuator.time_constant: [0.01, 1.0]       # s
    vehicle.mass: [500.0, 5000.0]             # kg
    vehicle.friction: [0.05, 1.2]             # mu
    vehicle.speed: [5.0, 50.0]                # m/s
task:
  safety_box: {vehicle.lateral_offset: 0.9, vehicle.heading_error: 0.15}
  failure_box: {vehicle.lateral_offset: 1.75, vehicle.heading_error: 0.5}
  reset:
    vehicle.lateral_offset: [-0.6, 0.6]
    vehicle.heading_error: [-0.05, 0.05]
    vehicle.lateral_velocity: [-0.2, 0.2]
    vehicle.yaw_rate: [-0.05, 0.05]
    actuator.angle: [-0.02, 0.02]
  episode_steps: 400            # 20 s
  tracked_state: vehicle.lateral_offset
design:                         # the LMI on the composite: its one-period finite differences
  linear_model: finite_difference
  alpha: 0.9
  beta: 100.0                   # |F s| <= 0.1 rad on the envelope: the steering range
  box: {vehicle.lateral_offset: 0.9, vehicle.heading_error: 0.15, vehicle.lateral_velocity: 2.0, vehicle.yaw_rate: 1.0, actuator.angle: 0.1}
