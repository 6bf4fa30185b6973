# The libraries that several roles share, one CMake target per concern. Arrows run one way:
#   config <- base <- observation <- task
#   base <- nn <- io <- policy              (no Box2D, no learner)
#   observation, task <- sim (Box2D)  <- report (Cairo)
#   nn, io <- dds (Fast DDS)
# docs/ARCHITECTURE.md has the whole picture.
add_subdirectory(config)
add_subdirectory(base)
add_subdirectory(observation)
add_subdirectory(task)
add_subdirectory(nn)
add_subdirectory(io)
add_subdirectory(policy)
add_subdirectory(roles)
add_subdirectory(sim)
add_subdirectory(dds)
add_subdirectory(report)
add_subdirectory(security)
add_subdirectory(metrics)
