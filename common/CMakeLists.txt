# roar::common: status macros, command-line parsing, registries and commands, structured
# logging and reliability-diagram PNGs shared by every module and program.
add_library(roar_common STATIC
  src/args.cc
  src/command.cc
  src/log.cc
  src/reliability_plot.cc
  src/status.cc
)
add_library(roar::common ALIAS roar_common)
target_include_directories(roar_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(roar_common
  PUBLIC absl::status absl::statusor absl::strings
  PRIVATE roar::options PNG::PNG)
set_target_properties(roar_common PROPERTIES POSITION_INDEPENDENT_CODE ON)
