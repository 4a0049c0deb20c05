// The relation tensor: dictionaries, known cells and object features.
#include "roar/learners/tensor.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace roar::learners {

int32_t Dictionary::Intern(std::string_view name) {
  auto it = ids_.find(std::string(name));
  if (it != ids_.end()) return it->second;
  const auto id = static_cast<int32_t>(names_.size());
  names_.emplace_back(name);
  ids_.emplace(names_.back(), id);
  return id;
}

int32_t Dictionary::Find(std::string_view name) const {
  auto it = ids_.find(std::string(name));
  return it == ids_.end() ? -1 : it->second;
}

RelationTensor::RelationTensor(TensorKind kind) : kind_(kind) {}

absl::Status RelationTensor::Add(std::string_view object, std::string_view action,
                                 std::string_view role, double score, double weight) {
  if (object.empty() || action.empty() || role.empty()) {
    return absl::InvalidArgumentError("a cell needs non-empty object, action and role names");
  }
  if (!std::isfinite(score) || !std::isfinite(weight)) {
    return absl::InvalidArgumentError(absl::StrCat("cell (", std::string(object), ", ",
                                                   std::string(action), ", ", std::string(role),
                                                   "): score and weight must be finite"));
  }
  CellKey key{objects().Intern(object), actions_.Intern(action), roles().Intern(role)};
  return AddIds(key, score, weight);
}

absl::Status RelationTensor::AddIds(const CellKey& key, double score, double weight) {
  if (!std::isfinite(score) || score < 0.0 || score > 1.0) {
    return absl::InvalidArgumentError(absl::StrCat("score ", score, " is not in [0, 1]"));
  }
  if (!std::isfinite(weight) || weight <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat("weight ", weight, " is not positive"));
  }
  if (key.object < 0 || key.object >= objects().size() || key.action < 0 ||
      key.action >= actions_.size() || key.role < 0 || key.role >= roles().size()) {
    return absl::InvalidArgumentError("cell ids outside the dictionaries");
  }
  const uint64_t packed = PackKey(key);
  auto it = index_.find(packed);
  if (it == index_.end()) {
    index_.emplace(packed, cells_.size());
    cells_.push_back(Cell{key, score, weight});
  } else {
    Cell& c = cells_[it->second];
    c.score = (c.score * c.weight + score * weight) / (c.weight + weight);
    c.weight += weight;
  }
  return absl::OkStatus();
}

absl::Status RelationTensor::SetFeature(std::string_view object, std::string_view feature,
                                        double value) {
  if (object.empty() || feature.empty()) {
    return absl::InvalidArgumentError("a feature needs non-empty object and feature names");
  }
  if (!std::isfinite(value)) {
    return absl::InvalidArgumentError(absl::StrCat("feature ", std::string(feature), " of ",
                                                   std::string(object), " is not finite"));
  }
  const auto o = static_cast<size_t>(objects().Intern(object));
  const int32_t f = features_.Intern(feature);
  if (object_features_.size() <= o) object_features_.resize(o + 1);
  for (auto& [id, v] : object_features_[o]) {
    if (id == f) {
      v = value;
      return absl::OkStatus();
    }
  }
  object_features_[o].emplace_back(f, value);
  return absl::OkStatus();
}

const Cell* RelationTensor::Find(const CellKey& key) const {
  auto it = index_.find(PackKey(key));
  return it == index_.end() ? nullptr : &cells_[it->second];
}

const std::vector<std::pair<int32_t, double>>& RelationTensor::FeaturesOf(int32_t object) const {
  static const std::vector<std::pair<int32_t, double>> kNone;
  const auto o = static_cast<size_t>(object);
  return o < object_features_.size() ? object_features_[o] : kNone;
}

}  // namespace roar::learners
