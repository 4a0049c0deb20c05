# roar::exec: scene files and execution on the simulated arm (SECs, the action
# library, the FSM executor, DMPs, arm backends, videos, learning actions from
# demonstrations). Uses no client, planner or server.
#
# The action library (robot/actions/*.action.json) and the simulation models
# (robot/models/) are built into the library, so an installed roar-robot needs
# no source tree; --actions DIR / ROAR_ACTION_LIBRARY_DIR and --models DIR /
# ROAR_MODEL_DIR load other copies instead.
set(ROAR_ROBOT_DIR "${CMAKE_CURRENT_SOURCE_DIR}/..")
set(ROAR_EXEC_ACTION_FILES
  "${ROAR_ROBOT_DIR}/actions/pick_place.action.json"
  "${ROAR_ROBOT_DIR}/actions/take_down.action.json"
  "${ROAR_ROBOT_DIR}/actions/pour.action.json"
  "${ROAR_ROBOT_DIR}/actions/put_in.action.json"
  "${ROAR_ROBOT_DIR}/actions/cut.action.json"
  "${ROAR_ROBOT_DIR}/actions/drop.action.json"
  "${ROAR_ROBOT_DIR}/actions/stir.action.json"
  "${ROAR_ROBOT_DIR}/actions/push.action.json"
  "${ROAR_ROBOT_DIR}/actions/poke.action.json"
)
set(ROAR_EXEC_MODEL_FILES
  "${ROAR_ROBOT_DIR}/models/arm7.xml"
  "${ROAR_ROBOT_DIR}/models/objects.json"
)
roar_embed_files(roar_embedded_exec_cc NAME embedded_exec_files
  NAMESPACE roar::exec::embedded
  FILES ${ROAR_EXEC_ACTION_FILES} ${ROAR_EXEC_MODEL_FILES})

add_library(roar_exec STATIC
  src/scene.cc
  src/sec.cc
  src/dmp.cc
  src/arm.cc
  src/mujoco_world.cc
  src/mujoco_arm.cc
  src/mujoco_render.cc
  src/png.cc
  src/video.cc
  src/bitmap_font.cc
  src/execution_video.cc
  src/action_library.cc
  src/executor.cc
  src/effects.cc
  src/learn.cc
  "${roar_embedded_exec_cc}"
)
target_include_directories(roar_exec
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
# MuJoCo, Eigen, OSMesa, libpng and FFmpeg types stay out of the public headers.
target_link_libraries(roar_exec
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options absl::strings nlohmann_json::nlohmann_json mujoco::mujoco Eigen3::Eigen
          PkgConfig::OSMESA PNG::PNG PkgConfig::FFMPEG Threads::Threads)
set_target_properties(roar_exec PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Arm backends register themselves by name in their own .cc; consumers link
# the whole archive so that no registration is dropped.
add_library(roar_exec_whole INTERFACE)
target_link_libraries(roar_exec_whole INTERFACE "$<LINK_LIBRARY:WHOLE_ARCHIVE,roar_exec>")
add_library(roar::exec ALIAS roar_exec_whole)
