# The project's improved agent 4 (not a thesis config): Table 5.2 agent 4's state, networks and batch
# normalisation with TD3's refinements, rewards scaled by 1/10 and decaying Gaussian exploration.
# Why each change: docs/training.md.
name: sinav_agent4
state_size: 14
batch_norm: true
actor_hidden: [400, 400, 400]
critic_hidden: [600, 600, 600]
attraction: 7            # thesis agent 4: 70, 18 and -200, all / 10
repulsion: 1.8
collision_reward: -20
goal_reward: 10
tau: 0.005
actor_lr: 0.0001
critic_lr: 0.001
twin_critics: true
policy_delay: 2
target_noise: 0.02
target_noise_clip: 0.05
noise: gaussian
noise_sigma: 0.1
noise_decay: 0.995
noise_min_sigma: 0.02
warmup_steps: 256
