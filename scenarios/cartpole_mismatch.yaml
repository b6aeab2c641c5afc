# A design that is not enough on its own (issue "Faithful baselines", item 7). The bundled
# cart-pole (RK4, friction, the Beta disturbance) is controlled with the authors' shipped
# gain F_s and envelope P_s (METHOD §8) instead of the LMI design of METHOD §2, with the
# residual applying F_s s as it is (residual_gain 1). On the linear model F_s decays
# (smallest rate 0.976), but the plant is not the linear model: friction, the nonlinearity
# and the disturbance. So the model-based part alone (lmi) leaves part of Ω unsafe, and the
# question is what the learning agents do there. (Model-parameter mismatch alone, the LMI
# designed on a wrong mass, length or gravity, was tried: the LMI design stayed safe from
# its Ω or the LMI became infeasible, so it does not make this case.)
version: 1
name: cartpole_mismatch
description: Cart-pole controlled on the authors' F_s, P_s, a design that is not safe alone
plant: cartpole
design:
  fixed:
    F: [[8.25691599, 6.76016534, 40.12484514, 6.84742553]]
    P:
      - [4.6074554, 1.49740096, 5.80266046, 0.99189224]
      - [1.49740096, 0.81703147, 2.61779592, 0.51179642]
      - [5.80266046, 2.61779592, 11.29182733, 1.87117709]
      - [0.99189224, 0.51179642, 1.87117709, 0.37041435]
    box_check: report          # Ω reaches |theta| <= 0.8126, past the 0.8 rad bound
agents:
  - agent: phydrl
  - agent: drl
  - agent: lmi
# 6 seeds: with fewer, no paired comparison can reach the 5 % level (docs/metrics.md "Comparisons
# between agents": the smallest p of n paired seeds is 2/2^n)
seeds: [0, 1, 2, 3, 4, 5]
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
  terminate_on_violation: true
test:
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 80, steps: 150}
