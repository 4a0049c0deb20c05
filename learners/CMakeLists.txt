# roar::learners: the relation tensor, homogeneity analysis, the tensor
# max-margin learner, metrics and evaluation; and the roar-learn program.
# Learners register themselves by name in their own .cc, so the archive is
# linked whole into every consumer (through the roar::learners interface
# target) and no registrar is dropped by the linker.
add_library(roar_learners_archive STATIC
  src/calibration.cc
  src/csv.cc
  src/datasets.cc
  src/evaluation.cc
  src/fit_support.cc
  src/homogeneity.cc
  src/kernels.cc
  src/learner.cc
  src/lexicon.cc
  src/max_margin.cc
  src/metrics.cc
  src/tensor.cc
)
target_include_directories(roar_learners_archive
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(roar_learners_archive
  PUBLIC roar::common absl::status absl::statusor
  PRIVATE roar::options Eigen3::Eigen Spectra::Spectra SuiteSparse::cholmod
          absl::strings Threads::Threads)
set_target_properties(roar_learners_archive PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(roar_learners INTERFACE)
add_library(roar::learners ALIAS roar_learners)
target_link_libraries(roar_learners INTERFACE
  "$<LINK_LIBRARY:WHOLE_ARCHIVE,roar_learners_archive>")

add_executable(roar-learn src/roar_learn.cc)
target_link_libraries(roar-learn PRIVATE roar::options roar::learners roar::common absl::strings
                      nlohmann_json::nlohmann_json)
