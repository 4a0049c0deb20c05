// The registries of search algorithms and heuristics.
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/common/status.h"
#include "roar/planner/heuristic.h"
#include "roar/planner/search.h"

namespace roar::planner {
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

// The entry called `name`, or NOT_FOUND listing the known ones.
template <typename Map>
absl::StatusOr<const typename Map::mapped_type*> Find(const Map& m, const std::string& kind,
                                                      const std::string& name) {
  auto it = m.find(name);
  if (it == m.end()) {
    return absl::NotFoundError(
        absl::StrCat("unknown ", kind, " '", name, "' (known: ", Names(m), ")"));
  }
  return &it->second;
}

template <typename Map>
std::vector<std::pair<std::string, std::string>> Summaries(const Map& m) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& [name, e] : m) out.push_back({name, e.summary});
  return out;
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
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Find(Searches(), "search", name));
  if (!options.heuristic.empty()) {
    ROAR_RETURN_IF_ERROR(Find(Heuristics(), "heuristic", options.heuristic).status());
  }
  return entry->factory(options);
}

absl::StatusOr<std::unique_ptr<Heuristic>> MakeHeuristic(const std::string& name,
                                                         const Task& task) {
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Find(Heuristics(), "heuristic", name));
  return entry->factory(task);
}

std::vector<std::pair<std::string, std::string>> RegisteredSearches() {
  return Summaries(Searches());
}

std::vector<std::pair<std::string, std::string>> RegisteredHeuristics() {
  return Summaries(Heuristics());
}

}  // namespace roar::planner
