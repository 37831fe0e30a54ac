# sinav_agent4_movers with the planner under its subgoals giving way to tracked moving obstacles
# (its moving-obstacle guard), trained so: the agent learns with the safety layer it runs with
# (docs/training.md, "Moving obstacles in training").
name: sinav_agent4_movers_give_way
state_size: 26           # goal offset + 16 sector distances + 2 x (dx, dy, vx, vy)
sectors: 16
movers: 2
give_way: true           # the planner under the subgoals gives way to tracked moving obstacles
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
