# Thesis Table 5.2, agent 3. Fixed hyperparameters are the defaults
# of sinav_core.ddpg.AgentConfig: batch 64, buffer 50000, discount 0.99, tau 0.001, Adam 1e-3,
# OU noise sigma 0.008 / theta 0.15, 70 actions per episode, 1250 episodes.
name: table5_2_agent3
state_size: 14
batch_norm: true
collision_reward: -200
repulsion: 18        # the thesis' "gamma" (repulsive gain delta)
attraction: 70       # alpha
actor_hidden: [600, 600, 600]
critic_hidden: [600, 600, 600]
