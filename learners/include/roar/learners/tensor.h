// The sparse relation tensor the learners train on: three modes (object,
// action, role — or head, relation, tail) with dictionaries, known cells with
// score and weight, and optional named feature vectors per object.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace roar::learners {

// What the three modes mean. In a knowledge graph heads and tails are the same
// entities, so the object and role modes share one dictionary.
enum class TensorKind {
  // (object, action, role): three separate dictionaries.
  kAffordance,
  // (head, relation, tail): heads and tails are one entity dictionary.
  kGraph,
};

// Names <-> dense ids, in insertion order.
class Dictionary {
 public:
  // The id of `name`, adding it if new.
  int32_t Intern(std::string_view name);
  // The id of `name`, or -1 if unknown.
  int32_t Find(std::string_view name) const;
  // The name of `id` (0 <= id < size()).
  const std::string& Name(int32_t id) const { return names_[static_cast<size_t>(id)]; }
  int32_t size() const { return static_cast<int32_t>(names_.size()); }
  const std::vector<std::string>& names() const { return names_; }

 private:
  std::vector<std::string> names_;
  std::unordered_map<std::string, int32_t> ids_;
};

// The three mode ids of one cell.
struct CellKey {
  int32_t object = 0;
  int32_t action = 0;
  int32_t role = 0;
  friend bool operator==(const CellKey&, const CellKey&) = default;
};

// A known cell: score in [0, 1] (1 = the relation holds), weight > 0.
struct Cell {
  CellKey key;
  double score = 1.0;
  double weight = 1.0;
};

// Packs a cell key into one integer (for hash sets of known cells).
inline uint64_t PackKey(const CellKey& k) {
  return (static_cast<uint64_t>(static_cast<uint32_t>(k.object)) << 40) ^
         (static_cast<uint64_t>(static_cast<uint32_t>(k.action)) << 20) ^
         static_cast<uint64_t>(static_cast<uint32_t>(k.role));
}

// A sparse three-mode relation tensor. Adding the same cell twice keeps the
// weighted mean of the scores and the sum of the weights.
class RelationTensor {
 public:
  explicit RelationTensor(TensorKind kind = TensorKind::kAffordance);

  TensorKind kind() const { return kind_; }

  // Adds evidence for (object, action, role). INVALID_ARGUMENT for an empty
  // name, a score outside [0, 1] or not finite, a weight <= 0 or not finite.
  absl::Status Add(std::string_view object, std::string_view action, std::string_view role,
                   double score = 1.0, double weight = 1.0);
  // Same with ids that already exist in the dictionaries.
  absl::Status AddIds(const CellKey& key, double score = 1.0, double weight = 1.0);
  // Sets a named numeric feature of an object (adding the object if new).
  // INVALID_ARGUMENT for an empty name or a value that is not finite.
  absl::Status SetFeature(std::string_view object, std::string_view feature, double value);

  // Adds entities without cells (e.g. candidate objects known only by features).
  int32_t AddObject(std::string_view name) { return objects().Intern(name); }
  int32_t AddAction(std::string_view name) { return actions_.Intern(name); }
  int32_t AddRole(std::string_view name) { return roles().Intern(name); }

  // Dictionaries. In a kGraph tensor objects() and roles() are the same one.
  Dictionary& objects() { return entities_; }
  const Dictionary& objects() const { return entities_; }
  Dictionary& actions() { return actions_; }
  const Dictionary& actions() const { return actions_; }
  Dictionary& roles() { return kind_ == TensorKind::kGraph ? entities_ : roles_; }
  const Dictionary& roles() const { return kind_ == TensorKind::kGraph ? entities_ : roles_; }
  // Feature names.
  const Dictionary& features() const { return features_; }

  // Known cells, in first-insertion order.
  const std::vector<Cell>& cells() const { return cells_; }
  // The known cell at `key`, or nullptr.
  const Cell* Find(const CellKey& key) const;
  // Feature values of an object as (feature id, value), possibly empty.
  const std::vector<std::pair<int32_t, double>>& FeaturesOf(int32_t object) const;

 private:
  TensorKind kind_;
  Dictionary entities_, actions_, roles_, features_;
  std::vector<Cell> cells_;
  std::unordered_map<uint64_t, size_t> index_;
  std::vector<std::vector<std::pair<int32_t, double>>> object_features_;
};

}  // namespace roar::learners
