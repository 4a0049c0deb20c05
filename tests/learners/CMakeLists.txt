# Tests of roar::learners, one file per source file, on small tensors with a
# known answer and on the real data sets copied into tests/data.
set(ROAR_LEARNERS_TEST_DEFS
  ROAR_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data"
  ROAR_LEARN_BINARY="$<TARGET_FILE:roar-learn>")
set(ROAR_LEARNERS_SRC "${PROJECT_SOURCE_DIR}/learners/src")

foreach(name tensor metrics calibration csv fit_support kernels learner lexicon homogeneity max_margin datasets
             evaluation roar_learn)
  roar_test(learners_${name}_test CORE SOURCES ${name}_test.cc
            DEPENDS roar::learners Eigen3::Eigen absl::strings
            INCLUDES ${ROAR_LEARNERS_SRC})
  target_compile_definitions(learners_${name}_test PRIVATE ${ROAR_LEARNERS_TEST_DEFS})
endforeach()
add_dependencies(learners_roar_learn_test roar-learn)
