# Experiment (not a thesis config): Table 5.2 agent 4 networks with rewards scaled by 1/10, tau 0.01
# and Gaussian exploration 0.1 in the office (docs/benchmarks.md).
name: agent4_scaled
state_size: 14
batch_norm: true
actor_hidden: [400, 400, 400]
critic_hidden: [600, 600, 600]
noise: gaussian
noise_sigma: 0.1
noise_decay: 0.99
tau: 0.01
attraction: 7
repulsion: 1.8
collision_reward: -20
goal_reward: 10
warmup_steps: 256
