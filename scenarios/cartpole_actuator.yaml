# Unmodelled actuator dynamics, a common out-of-distribution case on real rigs. The agents
# command the armature voltage of a DC motor that drives the cart: the plant is two FMUs
# coupled by SSP (benchmark/plants/cartpole_motor/). The safety design assumes an ideal
# force actuator: its linear model is the composite's with the motor's inductance,
# back-EMF and viscous loss at zero, i.e. 1 N per V at once. Training runs on the nominal
# motor (1 ohm, 1 mH); test conditions vary the resistance (the force per volt is 1/R at
# standstill), the inductance (the current's L/R lag) and a transport delay of the voltage.
# Exploration: every learning agent explores with Gaussian noise of std 0.2 on its DRL
# action (docs/scenarios.md, measured in scenarios/trials/); the authors ran none.
version: 1
name: cartpole_actuator
description: Cart-pole driven by a DC motor (two FMUs, SSP); the design assumes an ideal force actuator
plant: cartpole_motor
design:
  model_parameters:           # the design's model: an ideal force actuator
    motor.inductance: 0.0
    motor.back_emf_constant: 0.0
    motor.viscous_loss: 0.0
agents:
  - agent: phydrl
    options: {exploration_noise: 0.2}
  - agent: drl
    options: {exploration_noise: 0.2}
  - agent: mbdrl
    options: {exploration_noise: 0.2}
  - agent: lmi
seeds: [0, 1, 2, 3, 4, 5]   # six paired seeds: the fewest at which the exact paired test can reach p < 0.05
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {}
test:
  - name: nominal
    variations: {beta_disturbance: {}}
  - name: resistance_2ohm                  # half the force per volt, half the back-EMF damping
    variations:
      beta_disturbance: {}
      parameters: {motor.resistance: 2.0}
  - name: inductance_20mH                  # L/R = 20 ms, 0.6 of a control period
    variations:
      beta_disturbance: {}
      parameters: {motor.inductance: 0.02}
  - name: inductance_50mH                  # L/R = 50 ms, 1.5 control periods
    variations:
      beta_disturbance: {}
      parameters: {motor.inductance: 0.05}
  - name: delay_1                          # the voltage applied one period (33 ms) late
    variations:
      beta_disturbance: {}
      actuation_latency: {steps: 1}
  - name: resistance_2ohm_inductance_20mH_delay_1
    variations:
      beta_disturbance: {}
      parameters: {motor.resistance: 2.0, motor.inductance: 0.02}
      actuation_latency: {steps: 1}
evaluation:
  episodes: 10
  # The 40 x 40 envelope grid at the last checkpoint only: at every checkpoint it is 92 % of
  # the run's simulated steps (207 M in all, about 5 h on one core); the training budget is
  # the full one.
  envelope_grid: {states: [cartpole.x, cartpole.theta], size: 40, steps: 150, every_checkpoint: false}
