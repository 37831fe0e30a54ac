# Offline training from bags (`sinav train --from-bags ... --config sinav_offline --algorithm td3bc`):
# the shipped agent's state, reward and action bounds (sinav_agent4.yaml) with TD3+BC's networks and
# hyperparameters (Fujimoto & Gu 2021: 256 x 256, batch 256, learning rates 3e-4, target smoothing
# 0.2 / 0.5 x the action bound, actor every 2nd update). --algorithm sets the TD3 / BC switches
# (ddpg: one critic, no smoothing, no cloning; td3bc: bc_alpha 2.5 and dataset state normalisation).
# docs/training.md, "Offline training from bags".
name: sinav_offline
state_size: 18
sectors: 16
batch_norm: false
normalize_inputs: true
goal_direction: true
actor_hidden: [256, 256]
critic_hidden: [256, 256]
attraction: 7
repulsion: 1.8
collision_reward: -20
goal_reward: 10
step_reward: -0.2
tau: 0.005
actor_lr: 0.0003
critic_lr: 0.0003
batch_size: 256
twin_critics: true
policy_delay: 2
target_noise: 0.05
target_noise_clip: 0.125
bc_alpha: 2.5
