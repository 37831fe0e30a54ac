# sinav_agent4 with 15 % of training goals drawn like test goals (no reachability check): the agent
# also learns to stop short of goals on obstacles. A shared-intelligence RL policy (RLP3,
# docs/shared_intelligence.md); on its own it trades office goals for safety (docs/training.md).
name: sinav_agent4_unchecked
state_size: 18
sectors: 16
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
unchecked_goals: 0.15
