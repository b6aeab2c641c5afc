# The cart-pole exactly as the authors' code runs it (METHOD §8, HP-CAO/phy_rl at c10355e:
# lib/env/cart_pole.py, config/iclr_our.json, config/iclr_ubc.json). Same FMU and physics
# as the bundled `cartpole` plant; what differs is the task and the design:
# * resets x ~ U(±0.8), x_dot ~ U(±0.4), theta ~ U(±0.4), theta_dot ~ U(±0.5);
# * an episode ends only when their `failed` holds: |x| >= 1.0 or theta_dot > 15 (one-sided,
#   as written); leaving the safety box does not end it (the scenario sets
#   terminate_on_violation: false), and theta is wrapped into [-pi, pi), so a pole that
#   turned over goes on (unwrapped, it would leave the declared bounds: a plant failure);
# * the design is their fixed F_s and P_s, not the LMI of METHOD §2, and the residual applies
#   1.2 * F_s s. The rewards use A_bar = A + B F_s (their "S_matrix").
# The integrator (one explicit Euler step per period, their integrator) is a plant parameter
# set by the scenario (parameters: {integrator: 1}).
version: 1
name: cartpole_authors
description: Cart-pole with the authors' task (resets, episode end) and fixed design F_s, P_s
# The bundled cart-pole's knowledge and agent defaults: network features
# [x/5, x_dot/20, sin theta, cos theta, theta_dot/40], PhyN 64-64. Its odd symmetry does not
# carry over (the failure limit theta_dot > 15 is one-sided), so PhyN has no symmetry cuts here.
knowledge: cartpole
plant:
  type: fmu
  fmu: ../../fmus/build/cartpole.fmu
  control_period: 0.03333333333333333
  state:
    x: [-5.0, 5.0]            # m
    x_dot: [-20.0, 20.0]      # m/s
    theta: [-3.2, 3.2]        # rad, 0 upright; its error is wrapped into [-pi, pi) (task.wrap)
    theta_dot: [-40.0, 40.0]  # rad/s
  action:
    force: [-15.0, 15.0]      # N
  disturbance: [dist_x_acc, dist_theta_acc]
  initial_state: [x0, x_dot0, theta0, theta_dot0]
  parameters:
    mass_cart: [0.01, 100.0]
    mass_pole: [0.01, 100.0]
    length_pole: [0.05, 10.0]
    friction_cart: [0.0, 100.0]
    friction_pole: [0.0, 10.0]
    gravity: [0.0, 100.0]
    solver_step: [1.0e-5, 1.0]
    integrator: [0, 1]
task:
  safety_box: {x: 0.9, theta: 0.8}
  failure_box: {x: 1.0, theta_dot: [-.inf, 15.0]}
  reset:
    x: [-0.8, 0.8]
    x_dot: [-0.4, 0.4]
    theta: [-0.4, 0.4]
    theta_dot: [-0.5, 0.5]
  episode_steps: 1000
  tracked_state: x
  wrap: [theta]               # as their code: a pole that turned over counts from upright again
design:
  linear_model: cartpole
  residual_gain: 1.2
  fixed:
    F: [[8.25691599, 6.76016534, 40.12484514, 6.84742553]]
    P:
      - [4.6074554, 1.49740096, 5.80266046, 0.99189224]
      - [1.49740096, 0.81703147, 2.61779592, 0.51179642]
      - [5.80266046, 2.61779592, 11.29182733, 1.87117709]
      - [0.99189224, 0.51179642, 1.87117709, 0.37041435]
    # Their envelope reaches |theta| <= 0.8126, past the 0.8 rad safety bound: reported in
    # design.json (outside_box) instead of refused, so that their setting runs as it is.
    box_check: report
