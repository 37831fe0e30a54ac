# The project's improved agent 4 (not a thesis config): Table 5.2 agent 4's networks with TD3's
# refinements, the sector state (plus the goal's direction), scaled rewards and decaying Gaussian
# exploration.
# Why each change (with the runs that show it): docs/training.md.
name: sinav_agent4
state_size: 18           # goal offset + 16 sector distances (the thesis' agent 4: 14, clusters)
sectors: 16
batch_norm: false        # thesis agent 4: true; with BN the agent stayed below 20 % goals
normalize_inputs: true
goal_direction: true     # the goal's unit vector as a network input too: without it the agent dithered near goals
actor_hidden: [400, 400, 400]
critic_hidden: [600, 600, 600]
attraction: 7            # thesis agent 4: 70, 18 and -200, all / 10
repulsion: 1.8
collision_reward: -20
goal_reward: 10
step_reward: -0.2        # a time cost per action (the thesis: none); without it the agent hovered near goals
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
updates_per_step: 2       # two gradient updates per subgoal action (sample efficiency; 83 % vs 67 % goals at episode 200)
