# Experiment (not a thesis config): tiny networks on static_1 with scaled rewards, tau 0.01 and
# Gaussian exploration 0.1 - checks that the training loop learns at all (docs/benchmarks.md).
name: easy2
state_size: 14
actor_hidden: [64, 64]
critic_hidden: [64, 64]
max_actions: 20
warmup_steps: 128
batch_size: 64
noise: gaussian
noise_sigma: 0.1
noise_decay: 0.98
tau: 0.01
attraction: 10
repulsion: 1
collision_reward: -20
goal_reward: 10
world: static_1
