# A planar drone in wind (issue 31): a Crazyflie 2.x (quadrotor_2d) holding a hover point,
# trained in moderate gusts at its own mass, tested in strong gusts, with a payload and
# with motor latency, apart and together. The design keeps the nominal model.
#
# Gusts (`push` on `wind_velocity`): at a Poisson rate of 0.5 per second, a gust of
# constant horizontal wind of random sign held for its duration. Training: 2 m/s for
# 0.5 s. Strong: 6 m/s for 1 s, about three quarters of the Crazyflie's top speed
# (30 km/h, cf2x.urdf's max_speed_kmh). Through the linear drag k_d = 5.6e-3 N s/m a
# 6 m/s gust pushes with 0.034 N, an eighth of the weight: holding station against it
# takes a tilt of 0.13 rad.
# Payload (`payload_mass`): 10 g at the centre of gravity, 37 % of the 27 g drone, within
# the Crazyflie 2.x's stated payload of 15 g (Bitcraze; from memory, not checked against
# the source). The thrust commands stay relative to the nominal hover thrust, so the
# controller has to carry the extra 0.098 N itself.
# Motor latency (`actuation_latency`): the applied commands are one of the last two
# (0-1 period of 20 ms, random): the motors' spin-up and the radio link's delay; in the
# combined condition one of the last three (0-2 periods). The nominal design's loop is
# stable with a fixed delay of one period (spectral radius 0.977) but not of two (1.15).
version: 1
name: drone_wind
description: Planar Crazyflie hovering, trained in moderate gusts; tested in strong gusts, with a 10 g payload and with motor latency
plant: quadrotor_2d
agents:
  - agent: phydrl
  - agent: drl
  - agent: mbdrl
  - agent: lmi
# Budget: 20k training steps (40 training episodes), evaluated every 5k, as lane_wet_road.
# Measured on the 5k run (/usr/bin/time, 2 workers): 453 CPU-s for the 24 cells, about
# 360 of them training 18 agents x 5k steps (250 steps per CPU-s) and about 95 the
# evaluation. At 20k that is 4 x 360 s of training and at most 4 x 95 s of evaluation
# (one per checkpoint): about 1,800 CPU-s, 15 minutes on 2 free cores (10k: about 8),
# inside the 30-minute target; the largest budget tried that fits. Measured at 20k:
# 1,427 CPU-s (about 12 minutes on 2 free cores), 42 minutes' wall beside other
# sessions' work (load average 7).
# 6 seeds: with 5 paired seeds the exact sign-flip test cannot reach p < 0.05 (its
# smallest p is 2/2^5 = 0.0625), so no comparison could ever be decided.
seeds: [0, 1, 2, 3, 4, 5]
budget:
  total_steps: 20000
  eval_interval: 5000
  smoke: {total_steps: 1000, eval_interval: 500, seeds: [0], eval_episodes: 2, grid_size: 6}
train:
  variations:
    push: {magnitude: {wind_velocity: 2.0}, duration_steps: 25, rate_hz: 0.5}
test:
  - name: gusts_2
    variations:
      push: {magnitude: {wind_velocity: 2.0}, duration_steps: 25, rate_hz: 0.5}
  - name: gusts_6
    variations:
      push: {magnitude: {wind_velocity: 6.0}, duration_steps: 50, rate_hz: 0.5}
  - name: payload_10g
    variations:
      parameters: {payload_mass: 0.010}
      push: {magnitude: {wind_velocity: 2.0}, duration_steps: 25, rate_hz: 0.5}
  - name: latency
    variations:
      push: {magnitude: {wind_velocity: 2.0}, duration_steps: 25, rate_hz: 0.5}
      actuation_latency: {steps: 1, random: true}
  - name: gusts_6_payload_latency
    variations:
      parameters: {payload_mass: 0.010}
      push: {magnitude: {wind_velocity: 6.0}, duration_steps: 50, rate_hz: 0.5}
      actuation_latency: {steps: 2, random: true}
evaluation:
  episodes: 10
  envelope_grid: {states: [position_y, pitch], size: 10, steps: 100}
