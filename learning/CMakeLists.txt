# The simulation-and-learning side: environments, learners, rollout workers (clients of
# reward_server), the learner's pool, experts and imitation runs end to end.
add_subdirectory(sim)
add_subdirectory(rl)
add_subdirectory(workers)
add_subdirectory(learner)
add_subdirectory(experts)
add_subdirectory(imitation)
