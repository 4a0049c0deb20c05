// The registries of search algorithms and heuristics.
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/robot/pddl/heuristic.h"
#include "roar/robot/pddl/search.h"

namespace roar::robot::pddl {
namespace {

template <typename Factory>
struct Entry {
  std::string summary;
  Factory factory;
};

std::map<std::string, Entry<SearchFactory>>& Searches() {
  static std::map<std::string, Entry<SearchFactory>> registry;
  return registry;
}

std::map<std::string, Entry<HeuristicFactory>>& Heuristics() {
  static std::map<std::string, Entry<HeuristicFactory>> registry;
  return registry;
}

template <typename Map>
std::string Names(const Map& m) {
  std::vector<std::string> names;
  for (const auto& [name, e] : m) names.push_back(name);
  return absl::StrJoin(names, ", ");
}

}  // namespace

SearchRegistrar::SearchRegistrar(std::string name, std::string summary, SearchFactory factory) {
  Searches()[std::move(name)] = {std::move(summary), factory};
}

HeuristicRegistrar::HeuristicRegistrar(std::string name, std::string summary,
                                       HeuristicFactory factory) {
  Heuristics()[std::move(name)] = {std::move(summary), factory};
}

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeSearch(const std::string& name,
                                                         const SearchOptions& options) {
  auto it = Searches().find(name);
  if (it == Searches().end()) {
    return absl::NotFoundError(
        absl::StrCat("unknown search '", name, "' (known: ", Names(Searches()), ")"));
  }
  if (!options.heuristic.empty() && !Heuristics().count(options.heuristic)) {
    return absl::NotFoundError(absl::StrCat("unknown heuristic '", options.heuristic,
                                            "' (known: ", Names(Heuristics()), ")"));
  }
  return it->second.factory(options);
}

absl::StatusOr<std::unique_ptr<Heuristic>> MakeHeuristic(const std::string& name,
                                                         const Task& task) {
  auto it = Heuristics().find(name);
  if (it == Heuristics().end()) {
    return absl::NotFoundError(
        absl::StrCat("unknown heuristic '", name, "' (known: ", Names(Heuristics()), ")"));
  }
  return it->second.factory(task);
}

std::vector<std::pair<std::string, std::string>> RegisteredSearches() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [name, e] : Searches()) out.push_back({name, e.summary});
  return out;
}

std::vector<std::pair<std::string, std::string>> RegisteredHeuristics() {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [name, e] : Heuristics()) out.push_back({name, e.summary});
  return out;
}

}  // namespace roar::robot::pddl
