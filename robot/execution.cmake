# Sources of execution (SECs, action library, FSM, DMPs, arm backends; part of
# roar::robot) and its roar-robot commands. The action library
# (robot/actions/*.action.json) and the simulation models (robot/models/) are
# built into the library, so an installed roar-robot needs no source tree;
# --actions DIR / ROAR_ACTION_LIBRARY_DIR and --models DIR / ROAR_MODEL_DIR
# load other copies instead.
set(ROAR_ROBOT_ACTION_FILES
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/pick_place.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/take_down.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/pour.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/put_in.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/cut.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/drop.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/stir.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/push.action.json"
  "${CMAKE_CURRENT_SOURCE_DIR}/actions/poke.action.json"
)
set(ROAR_ROBOT_MODEL_FILES
  "${CMAKE_CURRENT_SOURCE_DIR}/models/arm7.xml"
  "${CMAKE_CURRENT_SOURCE_DIR}/models/objects.json"
)
roar_embed_files(roar_embedded_exec_cc NAME embedded_exec_files
  NAMESPACE roar::robot::exec::embedded
  FILES ${ROAR_ROBOT_ACTION_FILES} ${ROAR_ROBOT_MODEL_FILES})

set(ROAR_ROBOT_EXECUTION_SOURCES
  src/exec/sec.cc
  src/exec/dmp.cc
  src/exec/arm.cc
  src/exec/mujoco_world.cc
  src/exec/mujoco_arm.cc
  src/exec/mujoco_render.cc
  src/exec/png.cc
  src/exec/video.cc
  src/exec/bitmap_font.cc
  src/exec/execution_video.cc
  src/exec/action_library.cc
  src/exec/executor.cc
  src/exec/effects.cc
  src/exec/learn.cc
  "${roar_embedded_exec_cc}"
)
set(ROAR_ROBOT_EXECUTION_CLI_SOURCES
  src/cli/exec_command.cc
  src/cli/run_command.cc
  src/cli/learn_command.cc
  src/cli/video_option.cc
)
# Extra libraries of roar_robot (private: MuJoCo, Eigen, OSMesa, libpng and FFmpeg types
# stay out of the public headers).
set(ROAR_ROBOT_EXECUTION_LIBS mujoco::mujoco Eigen3::Eigen PkgConfig::OSMESA PNG::PNG
    PkgConfig::FFMPEG Threads::Threads)
