// The in-memory read model: an immutable snapshot of every object's known
// facts and the active model's predictions, derived incrementally (sharded
// copy-on-write) and swapped atomically, so that reads never wait on the
// database and never take a lock.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/inlined_vector.h"
#include "read/belief.h"

namespace roar::server {

// Dense id of an (action, role) column; ids only grow.
using ColumnId = uint32_t;

// The (action, role) pairs seen so far, and their predicate names.
struct ColumnTable {
  std::vector<std::pair<std::string, std::string>> columns;  // id -> (action, role)
  std::unordered_map<std::string, ColumnId> by_key;          // action '\0' role -> id
  std::vector<std::string> predicate;                        // id -> name ("" if none)
  std::unordered_map<std::string, ColumnId> by_predicate;    // name -> id

  // Id of (action, role), or -1 when unknown.
  int64_t Find(const std::string& action, const std::string& role) const;
  // Id of a predicate name, or -1 when unknown.
  int64_t FindPredicate(const std::string& name) const;
  static std::string Key(const std::string& action, const std::string& role) {
    return action + '\0' + role;
  }
};

// A known fact of one object.
struct Fact {
  ColumnId column;
  Belief belief;
};

// A prediction of the active model for a cell without facts.
struct Inferred {
  ColumnId column;
  double score;
  double confidence;
};

// Everything the read model holds about one object. Immutable once it is in
// a snapshot (but for its reply cache).
struct ObjectEntry {
  ObjectEntry() = default;
  // Copies everything but the reply cache (a copy is about to change).
  ObjectEntry(const ObjectEntry& other)
      : name(other.name),
        id(other.id),
        facts(other.facts),
        fact_columns(other.fact_columns),
        inferred(other.inferred),
        inferred_columns(other.inferred_columns) {}
  ObjectEntry& operator=(const ObjectEntry&) = delete;

  std::string name;
  // Dense id, the same in every snapshot while the object lives (also across
  // reloads, which build on the current snapshot).
  uint32_t id = 0;
  std::vector<Fact> facts;  // sorted by column
  // facts[i].column, inline in the entry: a candidate is checked with one
  // memory access fewer.
  absl::InlinedVector<ColumnId, 24> fact_columns;
  // Every prediction of the active model for the object, sorted by column.
  // Facts win: a prediction for a cell with a fact is never served.
  std::vector<Inferred> inferred;
  absl::InlinedVector<ColumnId, 8> inferred_columns;

  // The serialised default GetAffordances reply (without its revision),
  // built by the first query that needs it. Valid for the entry's lifetime:
  // an entry is replaced whenever its facts, the model or the predicate names
  // change.
  mutable std::atomic<std::shared_ptr<const std::string>> reply_cache;

  const Fact* FindFact(ColumnId column) const;
  const Inferred* FindInferred(ColumnId column) const;
  // Fills the *_columns arrays from facts and inferred.
  void Index();
};

// The read model is sharded so that a change copies only what it touches: a
// snapshot is a few tables of pointers to immutable shards, and a new
// snapshot shares every shard it did not change with the one before
// (copy-on-write, structural sharing).
//  * objects by name: kObjectShards small hash maps, by NameHash(name), in
//    groups of kShardGroup (a change copies the group table and one map);
//  * objects by dense id (ObjectEntry::id): chunks of kIdChunk pointers;
//  * per column, the ids of the objects with a fact or a prediction in it, in
//    sorted shards of kIdsPerPostingShard consecutive ids. Postings hold ids,
//    not entries, so that new evidence for a cell an object already has (the
//    common change) leaves every posting list as it is.
inline constexpr size_t kObjectShards = 65536;
inline constexpr size_t kShardGroup = 64;  // object shards per group (two-level table)
inline constexpr size_t kIdChunk = 256;
inline constexpr size_t kIdsPerPostingShard = 16384;

// Hash of a name that picks its shard (not the maps' own hash).
size_t NameHash(std::string_view name);

using ObjectMap = absl::flat_hash_map<std::string, std::shared_ptr<const ObjectEntry>>;
using IdChunk = std::array<const ObjectEntry*, kIdChunk>;
using PostingShard = std::vector<uint32_t>;  // sorted object ids

struct ShardGroup {
  std::array<std::shared_ptr<const ObjectMap>, kShardGroup> maps;
};

// The objects with a fact or a prediction in one column.
struct Posting {
  std::vector<std::shared_ptr<const PostingShard>> shards;  // by id / kIdsPerPostingShard
  size_t size = 0;
};

// One immutable version of the read model.
struct Snapshot {
  Snapshot() : groups(kObjectShards / kShardGroup) {}

  // Increases with every change this server applied.
  uint64_t revision = 0;
  // Version of the active model (0: none).
  int64_t model_version = 0;
  std::shared_ptr<const ColumnTable> columns = std::make_shared<ColumnTable>();
  // The object maps, NameHash(name) % kObjectShards, in groups (nullptr: empty).
  std::vector<std::shared_ptr<const ShardGroup>> groups;
  const ObjectMap* Shard(size_t i) const {
    const auto& g = groups[i / kShardGroup];
    return g ? g->maps[i % kShardGroup].get() : nullptr;
  }
  // Entries by id (nullptr: no such object); the entries are owned by the maps.
  std::vector<std::shared_ptr<const IdChunk>> by_id;
  uint32_t next_id = 0;
  size_t object_count = 0;
  // Per column (nullptr: nobody has anything in it).
  std::vector<std::shared_ptr<const Posting>> postings;

  // The entry of an object, or nullptr.
  const ObjectEntry* Find(const std::string& name) const;
  // The same, shared: it outlives the snapshot.
  std::shared_ptr<const ObjectEntry> FindShared(const std::string& name) const;
  const ObjectEntry* ById(uint32_t id) const {
    size_t chunk = id / kIdChunk;
    return chunk < by_id.size() && by_id[chunk] ? (*by_id[chunk])[id % kIdChunk] : nullptr;
  }
  // Starts fetching what Find(name) reads.
  void Prefetch(const std::string& name) const;
  size_t size() const { return object_count; }
  // Objects with something in column c.
  size_t PostedCount(size_t c) const {
    return c < postings.size() && postings[c] ? postings[c]->size : 0;
  }
  template <typename F>
  void ForEachPosted(size_t c, F&& f) const {
    if (c >= postings.size() || !postings[c]) return;
    for (const auto& shard : postings[c]->shards) {
      if (!shard) continue;
      for (uint32_t id : *shard) {
        if (const ObjectEntry* e = ById(id)) f(e);
      }
    }
  }
  template <typename F>
  void ForEachObject(F&& f) const {
    for (const auto& g : groups) {
      if (!g) continue;
      for (const auto& m : g->maps) {
        if (m)
          for (const auto& [name, e] : *m) f(*e);
      }
    }
  }

 private:
  // Where the map holds an object's entry, or nullptr.
  const std::shared_ptr<const ObjectEntry>* Slot(const std::string& name) const;
};

// A cell's belief as loaded from the database.
struct CellFact {
  std::string action;
  std::string role;
  Belief belief;
};

// A stored prediction as loaded from the database.
struct CellPrediction {
  std::string object;
  std::string action;
  std::string role;
  double score;
  double confidence;
};

// One known cell as training data: the belief of the facts view.
struct TrainingFact {
  std::string object, action, role;
  double score = 0;
  double weight = 0;  // the cell's total evidence weight
};

// One object feature as training data.
struct TrainingFeature {
  std::string object, feature;
  double value = 0;
};

// Derives a new snapshot from a base one by replacing parts of it. Untouched
// objects, object shards, columns and posting shards are shared with the
// base, so that a change costs in proportion to the objects it touches, not
// to the size of the knowledge (but for a model activation, which changes
// every object's predictions).
class SnapshotBuilder {
 public:
  explicit SnapshotBuilder(std::shared_ptr<const Snapshot> base);

  // Declares an object (no-op if known).
  void AddObject(const std::string& name);
  // Replaces every known fact of an object (creating it if new).
  void SetFacts(const std::string& object, std::vector<CellFact> facts);
  // Replaces the facts of some cells of an object (creating it if new): each
  // (action, role) in `cells` gets its fact in `facts`, or none if `facts`
  // has none for it; the object's other facts stay.
  void SetCells(const std::string& object,
                const std::set<std::pair<std::string, std::string>>& cells,
                std::vector<CellFact> facts);
  // Replaces the active model's predictions of one object (creating it if
  // new); ignored when SetModel is called too.
  void SetPredictions(const std::string& object, std::vector<CellPrediction> predictions);
  // Removes an object (no-op if unknown).
  void RemoveObject(const std::string& name);
  // Replaces the predicate names: (action, role, name) triples.
  void SetPredicates(std::vector<std::tuple<std::string, std::string, std::string>> predicates);
  // Replaces the active model and all its predictions (version 0: none).
  void SetModel(int64_t version, std::vector<CellPrediction> predictions);
  // After SetModel: more of the new model's predictions, of one object, so
  // that a model can be streamed in without holding all of its rows.
  void AddModelPredictions(const std::string& object, std::vector<CellPrediction> predictions);
  // Rebuilds every shard and posting instead of only those a change touches
  // (the baseline the benchmark compares against; costs the whole snapshot).
  void set_full_rebuild(bool full) { full_rebuild_ = full; }

  // The new snapshot with the given revision (still mutable for the caller,
  // e.g. to set the revision once the changes are counted).
  std::shared_ptr<Snapshot> Build(uint64_t revision);

 private:
  ColumnId Intern(const std::string& action, const std::string& role);
  ColumnTable& MutableColumns();
  ObjectEntry& Mutable(const std::string& object);

  std::shared_ptr<const Snapshot> base_;
  std::shared_ptr<ColumnTable> columns_;  // set once the table changes
  std::unordered_map<std::string, std::shared_ptr<ObjectEntry>> changed_;
  std::unordered_map<std::string, std::vector<Inferred>> object_predictions_;
  std::set<std::string> removed_;
  bool model_changed_ = false;
  bool full_rebuild_ = false;
  int64_t model_version_ = 0;
  std::unordered_map<std::string, std::vector<Inferred>> model_predictions_;
};

// Holds the current snapshot; readers take it without locks on the write path.
class SnapshotHolder {
 public:
  SnapshotHolder() : current_(std::make_shared<const Snapshot>()) {}
  std::shared_ptr<const Snapshot> Get() const { return current_.load(std::memory_order_acquire); }
  void Set(std::shared_ptr<const Snapshot> s) {
    current_.store(std::move(s), std::memory_order_release);
    set_at_.store(std::chrono::steady_clock::now().time_since_epoch().count(),
                  std::memory_order_relaxed);
  }
  // When the current snapshot was set (steady clock).
  std::chrono::steady_clock::time_point set_at() const {
    return std::chrono::steady_clock::time_point(
        std::chrono::steady_clock::duration(set_at_.load(std::memory_order_relaxed)));
  }

 private:
  std::atomic<std::shared_ptr<const Snapshot>> current_;
  std::atomic<std::chrono::steady_clock::rep> set_at_{
      std::chrono::steady_clock::now().time_since_epoch().count()};
};

}  // namespace roar::server
