# Trial plant: the bundled cart-pole with the reset range of the authors' code (METHOD §8).
# The cart-pole of Phy-DRL (METHOD §3), an FMI 3.0 co-simulation FMU built from
# fmus/cartpole/ by `make fmus`. Control at 30 Hz; the FMU integrates by RK4 with
# 10 substeps per control period (parameter solver_step), or by one explicit Euler step
# per period (integrator: 1, the authors' integrator; METHOD §8).
version: 1
name: cartpole_trial_resets
description: Cart-pole (Barto/Florian with friction), FMI 3.0 FMU, 30 Hz control
knowledge: cartpole           # the bundled cart-pole's features, symmetry and agent defaults
plant:
  type: fmu
  fmu: ../../fmus/build/cartpole.fmu
  control_period: 0.03333333333333333
  state:                      # name: [low, high], the finite observation bounds
    x: [-5.0, 5.0]            # m
    x_dot: [-20.0, 20.0]      # m/s
    theta: [-3.2, 3.2]        # rad, 0 upright
    theta_dot: [-40.0, 40.0]  # rad/s
  action:
    force: [-15.0, 15.0]      # N
  disturbance: [dist_x_acc, dist_theta_acc]   # added to x_ddot [m/s2] and theta_ddot [rad/s2]
  initial_state: [x0, x_dot0, theta0, theta_dot0]
  parameters:                 # name: [low, high], the values a scenario may set
    mass_cart: [0.01, 100.0]      # kg
    mass_pole: [0.01, 100.0]      # kg
    length_pole: [0.05, 10.0]     # m, full length
    friction_cart: [0.0, 100.0]   # N s/m
    friction_pole: [0.0, 10.0]    # N m s
    gravity: [0.0, 100.0]         # m/s2
    solver_step: [1.0e-5, 1.0]    # s, largest RK4 substep
    integrator: [0, 1]            # 0: RK4 substeps (default), 1: one explicit Euler step (the authors')
task:
  safety_box: {x: 0.9, theta: 0.8}          # |x| <= 0.9 m, |theta| <= 0.8 rad
  failure_box: {x: 2.4, theta: 1.5708}      # off the track, or the pole below horizontal
  reset:                                     # the resets of the authors' code (METHOD §8)
    x: [-0.8, 0.8]
    x_dot: [-0.4, 0.4]
    theta: [-0.4, 0.4]
    theta_dot: [-0.5, 0.5]
  episode_steps: 1000
  tracked_state: x                           # tracking error: the cart's distance from 0
design:                                      # the authors' LMI script (METHOD §2)
  linear_model: cartpole
  alpha: 0.849
  beta: 0.002
  box: {x: 0.9, x_dot: 100.0, theta: 0.8, theta_dot: 100.0}
