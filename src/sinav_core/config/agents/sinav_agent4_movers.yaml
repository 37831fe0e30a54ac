# sinav_agent4 with motion in its state: the two nearest tracked moving obstacles' offsets and
# velocities (dx, dy, vx, vy each) after the sector state, trained among walking people
# (office_dynamic). Everything else is sinav_agent4's (docs/training.md, "Moving obstacles in training").
name: sinav_agent4_movers
state_size: 26           # goal offset + 16 sector distances + 2 x (dx, dy, vx, vy)
sectors: 16
movers: 2
world: office_dynamic
batch_norm: false
normalize_inputs: true
goal_direction: true
actor_hidden: [400, 400, 400]
critic_hidden: [600, 600, 600]
attraction: 7
repulsion: 1.8
collision_reward: -20
goal_reward: 10
step_reward: -0.2
tau: 0.005
actor_lr: 0.0001
critic_lr: 0.001
twin_critics: true
policy_delay: 2
target_noise: 0.02
target_noise_clip: 0.05
preactivation_penalty: 0.01
noise: gaussian
noise_sigma: 0.1
noise_decay: 0.995
noise_min_sigma: 0.02
warmup_steps: 256
updates_per_step: 2
