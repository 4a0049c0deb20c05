# Background learning: roar_server_learning runs training jobs (schedule,
# validation gate, promotion, model administration) on options, read and db;
# their learning runs in the training worker, roar-train-worker
# (roar_training_worker: both ends of its socket, whose messages are
# proto/roar/worker/training_worker.proto), which needs no database.

add_library(roar_training_worker STATIC training_worker.cc)
target_include_directories(roar_training_worker PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar_training_worker
  PUBLIC roar_server_read roar_server_options roar::common absl::status absl::statusor
  PRIVATE roar::options roar::proto roar::learners absl::strings absl::str_format
          nlohmann_json::nlohmann_json)
# Where the build tree's worker is, for programs run from the build tree
# (tests, benchmarks); an installed roar-server finds the one next to it.
target_compile_definitions(roar_training_worker PRIVATE
  ROAR_TRAIN_WORKER_BUILD_PATH="$<TARGET_FILE:roar-train-worker>")

add_executable(roar-train-worker train_worker_main.cc)
target_include_directories(roar-train-worker PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar-train-worker PRIVATE roar::options roar_training_worker)

add_library(roar_server_learning STATIC learning.cc)
target_include_directories(roar_server_learning PRIVATE "${ROAR_SERVER_SRC}")
target_link_libraries(roar_server_learning
  PUBLIC roar_server_db roar_server_options roar_training_worker roar::proto absl::status
         absl::statusor
  PRIVATE roar::options roar::common roar::learners absl::strings absl::str_format
          nlohmann_json::nlohmann_json Boost::headers Threads::Threads)
# Whatever runs jobs runs them in the worker: it is built with the library.
add_dependencies(roar_server_learning roar-train-worker)
