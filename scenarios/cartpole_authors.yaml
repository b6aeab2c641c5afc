# The authors' own cart-pole runs, reproduced (METHOD §7, §8; HP-CAO/phy_rl at c10355e,
# config/iclr_our.json and config/iclr_ubc.json). Everything here is theirs:
# * the plant file scenarios/plants/cartpole_authors.yaml: their resets, their episode end
#   (|x| >= 1.0 or theta_dot > 15, one-sided; leaving the safety box does not end it) and
#   their fixed design F_s, P_s with the residual 1.2 * F_s s;
# * one explicit Euler step per 1/30 s (integrator: 1), the Beta disturbance inside it, by
#   their law (law: authors, their get_unk_unk_dis): a, b redrawn every step, the Beta
#   draws of a generator seeded 1 made afresh every step (docs/scenarios.md);
# * 1000-step episodes, no exploration noise, target-policy smoothing on (the defaults);
# * Phy-DRL as they ran it: residual + safety-embedded reward with MLPs (both ICLR configs
#   set use_taylor_nn: false); pure DRL: u = 15 a, CLF reward sᵀP_s s - s'ᵀP_s s'.
# * their networks: fed the raw [x, x_dot, sin theta, cos theta, theta_dot] (input_scaling:
#   false) and started from Keras's Glorot-uniform weights with zero biases (initialisation:
#   glorot_uniform), for both rows of theirs (phydrl_mlp, drl). With our scaled inputs and
#   torch's initialisation drl never learned here (100 % unsafe on 6 seeds); the trial
#   scenarios/trials/drl_authors_networks.yaml isolates which of the two it is.
# What is not theirs: float16 network inputs (ours are float32), and the PhyN row (`phydrl`):
# their ICLR runs have no PhyN; it keeps our inputs and initialisation.
# Their figures from Ω's 1,590 grid starts at 50k steps (METHOD §7): Phy-DRL 0% unsafe and
# 97.9% stay in Ω; pure DRL 34-51% unsafe; F_s alone 39% unsafe (28% stay, 33% leave).
version: 1
name: cartpole_authors
description: Cart-pole exactly as the authors' code runs it (fixed F_s, P_s; Euler; their resets)
plant: plants/cartpole_authors.yaml
agents:
  - agent: phydrl
    label: phydrl_mlp             # the ICLR Phy-DRL row: residual + safety reward, MLPs
    options: {network: mlp, input_scaling: false, initialisation: glorot_uniform}
  - agent: phydrl                 # with PhyN (the paper's full method)
  - agent: drl
    options: {input_scaling: false, initialisation: glorot_uniform}
  - agent: lmi                    # their "F alone" row: F_s s without the 1.2 factor
    label: lmi_Fs
    options: {residual_gain: false}
  - agent: lmi                    # Phy-DRL's model-based part, 1.2 F_s s
    label: lmi_1.2Fs
# 6 seeds: with fewer, no paired comparison can reach the 5 % level (docs/metrics.md "Comparisons
# between agents": the smallest p of n paired seeds is 2/2^n)
seeds: [0, 1, 2, 3, 4, 5]
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0], law: authors}
    parameters: {integrator: 1}
  terminate_on_violation: false
test:
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0], law: authors}
      parameters: {integrator: 1}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 80, steps: 150}
  # Their test scripts load the `_best` weights (CartpoleDDPG.train): every 20 training
  # episodes one 1000-step episode from a random reset, scored by the mean of
  # exp(-5 |tip - upright tip|) (pole length 0.64 m), smoothed m <- 0.95 m + 0.05 score;
  # the rows `drl_best` and `phydrl_mlp_best` beside the last weights' rows.
  best_weights:
    agents: [phydrl_mlp, drl]
    every_episodes: 20
    smoothing: 0.95
    score: {position: x, angle: theta, length: 0.64, decay: 5.0}
