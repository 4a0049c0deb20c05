# roar_server_options: roar/server/options.h, the settings of a server, and
# their checks. Depends on nothing of the server (on roar::learners for the
# learners' names).
add_library(roar_server_options STATIC options.cc)
target_include_directories(roar_server_options PUBLIC "${ROAR_SERVER_INCLUDE}")
target_link_libraries(roar_server_options
  PUBLIC absl::status absl::statusor
  PRIVATE roar::options roar::common roar::learners absl::strings OpenSSL::Crypto)
