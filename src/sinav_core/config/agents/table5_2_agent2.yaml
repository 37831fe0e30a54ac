# Thesis Table 5.2, agent 2. Fixed hyperparameters are the defaults
# of sinav_core.ddpg.AgentConfig: batch 64, buffer 50000, discount 0.99, tau 0.001, Adam 1e-3,
# OU noise sigma 0.008 / theta 0.15, 70 actions per episode, 1250 episodes.
name: table5_2_agent2
state_size: 14
batch_norm: true
collision_reward: -200
repulsion: 16        # the thesis' "gamma" (repulsive gain delta)
attraction: 60       # alpha
actor_hidden: [800, 600, 400]
critic_hidden: [600, 600, 600]
