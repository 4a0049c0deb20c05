// The store: everything the server asks PostgreSQL (libpqxx), behind an API
// without libpqxx types. Writes go through a pool of connections; the read
// model loads through a FeedConnection that also LISTENs for changes.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "absl/status/statusor.h"
#include "read/read_model.h"
#include "roar/v1/knowledge.pb.h"
#include "read/write_fence.h"

namespace roar::server {

// Predicate definitions: (action, role, name).
using PredicateRows = std::vector<std::tuple<std::string, std::string, std::string>>;

// One object's known facts, as the read model needs them.
struct LoadedObject {
  std::string name;
  std::vector<CellFact> facts;
};

// One cell of one object: (object, action, role).
struct ObjectCell {
  std::string object, action, role;
};

// Everything the read model holds, loaded at once.
struct FullLoad {
  std::vector<LoadedObject> objects;  // every object, with its facts
  PredicateRows predicates;
  int64_t model_version = 0;
  std::vector<CellPrediction> predictions;
};

// What the read model reloads of some objects: those that exist (in
// roar.objects) with their facts, and the active model's predictions of the
// named objects, read in one transaction.
struct ChangedLoad {
  std::vector<LoadedObject> objects;
  int64_t model_version = 0;  // the active model (0: none)
  std::vector<CellPrediction> predictions;
};

// The change notification channel of the schema.
inline constexpr const char* kChangeChannel = "roar_changes";

// A connection dedicated to the read model: it LISTENs on roar_changes and
// runs the loading queries. Not thread-safe; one user at a time.
class FeedConnection {
 public:
  // Connects and LISTENs. UNAVAILABLE if the database cannot be reached.
  static absl::StatusOr<std::unique_ptr<FeedConnection>> Open(const std::string& conninfo);
  ~FeedConnection();

  // The connection's socket, to wait for notifications on.
  int socket() const;
  // Notifications received so far (non-blocking). UNAVAILABLE if the
  // connection broke.
  absl::StatusOr<std::vector<std::string>> TakeNotifications();
  // Process id of the backend (to find it in pg_stat_activity).
  int backend_pid() const;

  // What LoadAll streams, in this order: the predicate definitions; the name
  // of every object in roar.objects; each object's facts (one call per object
  // that has any); the active model's version (0: none); and its
  // predictions, one call per object. All of one snapshot of the database,
  // fetched in chunks, so that the rows of a million objects are never all
  // in memory at once.
  struct LoadSink {
    std::function<void(PredicateRows&&)> predicates;
    std::function<void(std::string&&)> object;
    std::function<void(LoadedObject&&)> facts;
    std::function<void(int64_t)> model;
    std::function<void(std::vector<CellPrediction>&&)> predictions;
  };
  absl::Status LoadAll(const LoadSink& sink);
  // The same, collected.
  absl::StatusOr<FullLoad> LoadAll();
  // The named objects that exist, with their facts (unknown names are left
  // out), and the active model's predictions of the same objects.
  absl::StatusOr<ChangedLoad> LoadChanged(const std::vector<std::string>& names);
  // The current facts of the given cells only (one LoadedObject per object
  // with any; a cell without evidence is left out), read through each cell's
  // index (roar.current_evidence_of_cells, migration 012).
  absl::StatusOr<std::vector<LoadedObject>> LoadCells(const std::vector<ObjectCell>& cells);
  absl::StatusOr<PredicateRows> LoadPredicates();
  // Streams the active model: its version (0: none), then its predictions
  // one object at a time (in chunks, as LoadAll).
  absl::Status LoadModel(const std::function<void(int64_t)>& model,
                         const std::function<void(std::vector<CellPrediction>&&)>& predictions);

 private:
  struct Impl;
  explicit FeedConnection(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Settings of the store.
struct StoreOptions {
  // Connections of the write pool (each serves one call at a time).
  size_t connections = 4;
  // Most observations in one Observe request.
  size_t max_batch = 10000;
  // Where administration (redefining a predicate) connects; empty: the write
  // pool's connection string, raising its role to roar_admin per transaction.
  std::string admin_conninfo;
  // Read-your-writes (write_fence.h): when set, Observe NOTIFYs a mark in its
  // transaction and answers once the read model covers it, waiting at most
  // `served_wait` (or the call's deadline). nullptr: answers at commit.
  WriteFence* fence = nullptr;
  std::chrono::milliseconds served_wait{2000};
  // How long Observe keeps trying when the database cannot be reached (a
  // restart after a crash takes a second or two), before UNAVAILABLE; never
  // past the call's deadline. 0: fail at once.
  std::chrono::milliseconds write_retry{5000};
};

// Writes and administrative reads, on a pool of connections; thread-safe.
// Every call is one transaction: it commits entirely or not at all.
class Store {
 public:
  Store(std::string conninfo, StoreOptions options);
  ~Store();

  // Appends a batch of observations; entities are created on first use and
  // predicates defined where given. Idempotent per request id: a request id
  // already stored returns its first answer with `replayed` set.
  absl::StatusOr<v1::ObserveResponse> Observe(const v1::ObserveRequest& request,
                                              std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::SetFeaturesResponse> SetFeatures(
      const v1::SetFeaturesRequest& request, std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::GetFeaturesResponse> GetFeatures(
      const v1::GetFeaturesRequest& request, std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::DefinePredicateResponse> DefinePredicate(
      const v1::DefinePredicateRequest& request, std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::ListPredicatesResponse> ListPredicates(
      const v1::ListPredicatesRequest& request, std::chrono::system_clock::time_point deadline);
  absl::StatusOr<v1::ListEntitiesResponse> ListEntities(
      const v1::ListEntitiesRequest& request, std::chrono::system_clock::time_point deadline);

  // Backend process ids of the pool's open connections.
  std::vector<int> backend_pids();
  // Observe attempts made again because the database could not be reached
  // (or a deadlock or serialisation failure ended the attempt).
  uint64_t write_retries() const { return write_retries_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> write_retries_{0};
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<Impl> admin_;  // one connection, for administration
};

}  // namespace roar::server
