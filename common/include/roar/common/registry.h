// A name -> value registry filled at static-initialisation time, one rule for every kind of
// registered implementation (commands, learners, planner searches and heuristics, arm backends).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace roar::common {

// Values of one kind by name, each with a one-line summary. Names are unique: the first
// registration of a name stays. Safe to use from several threads.
//
// A registry must exist before the first registrar runs, so it lives in a function:
//   Registry<LearnerFactory>& Learners() {
//     static auto* registry = new Registry<LearnerFactory>("learner");
//     return *registry;
//   }
template <typename T>
class Registry {
 public:
  // One registered value.
  struct Entry {
    std::string name;
    std::string summary;
    T value;
  };

  // `kind` names the registry in errors, e.g. "learner" in "unknown learner 'svm'".
  explicit Registry(std::string kind) : kind_(std::move(kind)) {}

  // Adds `value` as `name`. INVALID_ARGUMENT for an empty name, ALREADY_EXISTS when the
  // name is taken (the registered value stays).
  absl::Status Add(std::string name, std::string summary, T value) {
    if (name.empty()) return absl::InvalidArgumentError(absl::StrCat("a ", kind_, " needs a name"));
    std::lock_guard lock(mu_);
    auto [it, added] =
        entries_.try_emplace(name, Entry{name, std::move(summary), std::move(value)});
    if (!added) {
      return absl::AlreadyExistsError(absl::StrCat(kind_, " '", name, "' is registered twice"));
    }
    return absl::OkStatus();
  }

  // The entry registered as `name`; NOT_FOUND "unknown KIND 'NAME' (known: A, B)". Entries
  // are never removed, so the pointer stays valid.
  absl::StatusOr<const Entry*> Find(std::string_view name) const {
    std::lock_guard lock(mu_);
    auto it = entries_.find(std::string(name));
    if (it == entries_.end()) {
      return absl::NotFoundError(absl::StrCat("unknown ", kind_, " '", std::string(name),
                                              "' (known: ", absl::StrJoin(NamesLocked(), ", "),
                                              ")"));
    }
    return &it->second;
  }

  // The registered names, sorted.
  std::vector<std::string> Names() const {
    std::lock_guard lock(mu_);
    return NamesLocked();
  }

  // Every entry, sorted by name.
  std::vector<Entry> Entries() const {
    std::lock_guard lock(mu_);
    std::vector<Entry> out;
    for (const auto& [name, e] : entries_) out.push_back(e);
    return out;
  }

  // What the registry holds, as errors name it ("learner").
  const std::string& kind() const { return kind_; }

 private:
  std::vector<std::string> NamesLocked() const {
    std::vector<std::string> names;
    for (const auto& [name, e] : entries_) names.push_back(name);
    return names;
  }

  const std::string kind_;
  mutable std::mutex mu_;
  std::map<std::string, Entry> entries_;
};

// Adds a value to a registry at static-initialisation time, in the implementation's own .cc:
//   const Registrar<LearnerFactory> kHa(Learners(), "ha", "homogeneity analysis", &MakeHa);
// A second registration of a name is a programmer error: it names the name and aborts.
template <typename T>
class Registrar {
 public:
  Registrar(Registry<T>& registry, std::string name, std::string summary, T value) {
    if (absl::Status s = registry.Add(std::move(name), std::move(summary), std::move(value));
        !s.ok()) {
      std::fprintf(stderr, "%s\n", std::string(s.message()).c_str());
      std::abort();
    }
  }
};

}  // namespace roar::common
