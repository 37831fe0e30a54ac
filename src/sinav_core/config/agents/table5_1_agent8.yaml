# Thesis Table 5.1, agent 8. Fixed hyperparameters are the defaults
# of sinav_core.ddpg.AgentConfig: batch 64, buffer 50000, discount 0.99, tau 0.001, Adam 1e-3,
# OU noise sigma 0.008 / theta 0.15, 70 actions per episode, 1250 episodes.
name: table5_1_agent8
state_size: 8
batch_norm: true
collision_reward: -185
repulsion: 4        # the thesis' "gamma" (repulsive gain delta)
attraction: 100       # alpha
actor_hidden: [400, 400, 400]
critic_hidden: [600, 600, 600]
