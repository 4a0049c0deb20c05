# Fuzz targets (libFuzzer, Clang only): configured by `-DROAR_FUZZ=ON` in a
# build of their own (scripts/fuzz). Each target compiles just the sources
# under test, instrumented; CTest runs each for ROAR_FUZZ_SECONDS from the
# corpus kept in corpus/NAME (new inputs go to the build tree), and replays
# corpus/NAME plus regressions/NAME (inputs that once crashed) once each.
set(ROAR_FUZZ_SECONDS 60 CACHE STRING "Most seconds each fuzz target runs in the test suite")
# With a fixed seed, a fixed number of inputs makes the run the same on every
# machine (a time limit alone would explore further on a faster one).
set(ROAR_FUZZ_RUNS 50000 CACHE STRING "Inputs each fuzz target tries in the test suite")
# A fixed seed makes the suite's runs repeatable; 0 lets libFuzzer pick one.
set(ROAR_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed of the suite's runs (0: random)")
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined)

function(roar_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS;INCLUDES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer-no-link ${sanitizers} -g -O1)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${sanitizers})
  target_link_libraries(${name} PRIVATE roar::options ${ARG_DEPENDS})
  target_include_directories(${name} PRIVATE ${ARG_INCLUDES})
  set(corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  set(regressions "${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}")
  set(work "${CMAKE_CURRENT_BINARY_DIR}/work/${name}")
  add_test(NAME Fuzz.${name}
           COMMAND sh -c "rm -rf '${work}' && mkdir -p '${work}' && exec \"$0\" -runs=${ROAR_FUZZ_RUNS} -max_total_time=${ROAR_FUZZ_SECONDS} -seed=${ROAR_FUZZ_SEED} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix='${work}/' '${work}' '${corpus}'"
                   $<TARGET_FILE:${name}>)
  add_test(NAME FuzzReplay.${name}
           COMMAND $<TARGET_FILE:${name}> -runs=0 -timeout=10 "${corpus}" "${regressions}")
  set_tests_properties(Fuzz.${name} FuzzReplay.${name} PROPERTIES TIMEOUT 300)
endfunction()

set(src "${PROJECT_SOURCE_DIR}")
roar_fuzzer(pddl_fuzz
  SOURCES pddl_fuzz.cc "${src}/planner/src/parser.cc" "${src}/planner/src/ast.cc"
  INCLUDES "${src}/planner/include"
  DEPENDS roar::common absl::statusor absl::strings)
roar_fuzzer(scene_fuzz
  SOURCES scene_fuzz.cc "${src}/robot/exec/src/scene.cc"
  INCLUDES "${src}/robot/exec/include"
  DEPENDS roar::common absl::statusor absl::strings)
roar_fuzzer(csv_fuzz
  SOURCES csv_fuzz.cc "${src}/client/src/cli_util.cc"
  INCLUDES "${src}/client/src"
  DEPENDS roar::common absl::statusor absl::strings protobuf::libprotobuf)
roar_fuzzer(learn_csv_fuzz
  SOURCES learn_csv_fuzz.cc "${src}/learners/src/csv.cc"
  INCLUDES "${src}/learners/src"
  DEPENDS roar::common absl::statusor absl::strings nlohmann_json::nlohmann_json)
roar_fuzzer(queries_fuzz
  SOURCES queries_fuzz.cc "${src}/server/src/read/affordance_queries.cc"
          "${src}/server/src/read/read_model.cc" "${src}/server/src/read/belief.cc"
          "${src}/server/src/read/source_proto.cc" "${src}/server/src/read/validation.cc"
          "${src}/server/src/read/lexical_inference.cc" "${src}/learners/src/lexicon.cc"
          "${src}/learners/src/tensor.cc"
  INCLUDES "${src}/server/src" "${src}/learners/include"
  DEPENDS roar::proto roar::common absl::statusor absl::strings absl::str_format
          absl::flat_hash_map)
