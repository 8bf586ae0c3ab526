# evb_sim: the MuJoCo locomotion environments (Hopper, Walker2d, HalfCheetah), their one-step
# fidelity check against the bundled expert rows, and the sim_fidelity tool.
find_package(mujoco 2.2.2 REQUIRED)  # Debian libmujoco-dev ships mujocoConfig.cmake: mujoco::mujoco
# Debian's 2.2.2-3 package lists /usr/include/libqhull_r/ in the target's include directories
# (libqhull-dev, which MuJoCo's public headers never include); CMake refuses a missing path, so
# keep only the directories that exist.
get_target_property(evb_mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
set(evb_mujoco_existing)
foreach(dir ${evb_mujoco_includes})
  if(EXISTS ${dir})
    list(APPEND evb_mujoco_existing ${dir})
  endif()
endforeach()
set_target_properties(mujoco::mujoco PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${evb_mujoco_existing}")

# The model files are compiled into the library as text (a generated .cc), loaded through a
# MuJoCo VFS: binaries need neither the source tree nor an install path at run time.
set(EVB_SIM_MODELS
  ${CMAKE_CURRENT_SOURCE_DIR}/models/hopper.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/walker2d.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/half_cheetah.xml)
set(EVB_SIM_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/embedded_models.cc)
add_custom_command(
  OUTPUT ${EVB_SIM_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${EVB_SIM_EMBEDDED} "-DINPUTS=${EVB_SIM_MODELS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_models.cmake
  DEPENDS ${EVB_SIM_MODELS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_models.cmake
  COMMENT "embedding sim/models/*.xml"
  VERBATIM)

evb_library(sim
  SOURCES
  model.cc
  mujoco_environment.cc
  locomotion.cc
  fidelity.cc
  ${EVB_SIM_EMBEDDED}
  DEPS evb::base Eigen3::Eigen mujoco::mujoco Threads::Threads
)
# The source copies, for tests that check the embedded text against them.
target_compile_definitions(evb_sim PUBLIC EVB_SIM_MODEL_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")

# the tool: logic in evb_sim_tools (tests call RunSimFidelity in-process), thin main
evb_library(sim_tools SOURCES fidelity_tool.cc DEPS evb::sim evb::io evb::cli)
add_executable(sim_fidelity sim_fidelity_main.cc)
target_link_libraries(sim_fidelity PRIVATE evb::sim_tools)
evb_set_warnings(sim_fidelity)
