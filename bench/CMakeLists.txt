# Benchmarks; each program measures ROAR side by side with its named baseline.
add_executable(roar-bench-server server_bench.cc)
target_link_libraries(roar-bench-server PRIVATE roar::options roar::server roar::proto roar::common
                      gRPC::grpc++ PkgConfig::LIBPQ Threads::Threads)

add_executable(roar-bench-read-model read_model_bench.cc)
target_include_directories(roar-bench-read-model PRIVATE "${PROJECT_SOURCE_DIR}/server/src")
target_link_libraries(roar-bench-read-model PRIVATE roar::options roar::server roar::proto
                      benchmark::benchmark)

# roar-bench-snapshot: the read model at a million objects, in-process:
# incremental snapshots next to the full rebuild.
add_executable(roar-bench-snapshot snapshot_bench.cc)
target_include_directories(roar-bench-snapshot PRIVATE "${PROJECT_SOURCE_DIR}/server/src")
target_link_libraries(roar-bench-snapshot PRIVATE roar::options roar::server roar::proto
                      Threads::Threads)

# roar-bench-read-model-scale: a real server at N objects, commit -> served
# with the incremental read model next to the full rebuild.
add_executable(roar-bench-read-model-scale read_model_scale_bench.cc)
target_link_libraries(roar-bench-read-model-scale PRIVATE roar::options roar::server roar::client
                      roar::common PkgConfig::PQXX Threads::Threads absl::str_format)

include(execution.cmake)
include(planning.cmake)

# roar-bench-learners: both learners on planted synthetic tensors next to a
# dense SVD and a full-kernel dual solve (writes the table in RESULTS.md).
add_executable(roar-bench-learners learners_bench.cc)
target_link_libraries(roar-bench-learners PRIVATE roar::options roar::learners roar::common
                      absl::strings)

# roar-bench-name-index: named cells to ids (roar-learn predict), the name maps
# built once next to rebuilt per cell.
add_executable(roar-bench-name-index name_index_bench.cc)
target_link_libraries(roar-bench-name-index PRIVATE roar::options roar::learners
                      benchmark::benchmark)

# roar-bench-replication: lag and catch-up between two sites on loopback.
add_executable(roar-bench-replication replication_bench.cc)
target_link_libraries(roar-bench-replication PRIVATE roar::options roar::server roar::client
                      roar::common PkgConfig::PQXX Threads::Threads)

# What the benchmarks of a robot scenario share: a server started, the scenario's knowledge
# imported, its domain and problem loaded.
add_library(roar_bench_scenario STATIC scenario_util.cc)
target_link_libraries(roar_bench_scenario
  PUBLIC roar::robot roar::client roar::server absl::status absl::statusor
  PRIVATE roar::options roar::common)

# roar-bench-substitution: the salad experiments end to end against a server.
add_executable(roar-bench-substitution substitution_bench.cc)
target_compile_definitions(roar-bench-substitution PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(roar-bench-substitution PRIVATE roar::options roar_bench_scenario
                      roar::common Threads::Threads)

# roar-bench-learning: GetAffordances latency during training against without
# (same run), last observation to promoted model, predictions written per s.
add_executable(roar-bench-learning learning_bench.cc)
target_link_libraries(roar-bench-learning PRIVATE roar::options roar::server roar::client
                      roar::common PkgConfig::PQXX Threads::Threads)
# roar-bench-soak: a minute of mixed reads and writes against roar-server (run as a process of
# its own, from ../server next to it); errors and the server's RSS over time.
add_executable(roar-bench-soak soak_bench.cc)
target_link_libraries(roar-bench-soak PRIVATE roar::options roar::client roar::common
                      PkgConfig::PQXX gRPC::grpc++ Threads::Threads)
add_dependencies(roar-bench-soak roar-server)

# roar-bench-salad: the salad experiments 1-3 executed on the simulated arm against a server.
add_executable(roar-bench-salad salad_bench.cc)
target_compile_definitions(roar-bench-salad PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(roar-bench-salad PRIVATE roar::options roar_bench_scenario roar::common
                      Threads::Threads)

# roar-bench-faults: the closed loop on the salad fault scenes (recoveries, attempts, times), and
# experiments 1-3 closed-loop next to open-loop.
add_executable(roar-bench-faults faults_bench.cc)
target_compile_definitions(roar-bench-faults PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(roar-bench-faults PRIVATE roar::options roar_bench_scenario roar::common
                      Threads::Threads)

# roar-bench-substitution-quality: precision, recall and false substitutions of FindSubstitutes
# on RoboCSE THOR_U with withheld cells, known-only next to ha and mmr served by one server, and
# the calibration of the served predictions; the salad cases after training.
add_executable(roar-bench-substitution-quality substitution_quality_bench.cc)
target_compile_definitions(roar-bench-substitution-quality
                           PRIVATE ROAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(roar-bench-substitution-quality PRIVATE roar::options roar::server
                      roar::client roar::common absl::strings absl::str_format
                      nlohmann_json::nlohmann_json Threads::Threads)
