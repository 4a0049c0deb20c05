// The registries of search algorithms and heuristics.
#include <utility>
#include <vector>

#include "roar/common/registry.h"
#include "roar/common/status.h"
#include "roar/planner/heuristic.h"
#include "roar/planner/search.h"

namespace roar::planner {
namespace {

// Registries live in functions so that registrars in other .cc files can use them at
// static-initialisation time; they are never destroyed.
common::Registry<SearchFactory>& Searches() {
  static auto* registry = new common::Registry<SearchFactory>("search");
  return *registry;
}

common::Registry<HeuristicFactory>& Heuristics() {
  static auto* registry = new common::Registry<HeuristicFactory>("heuristic");
  return *registry;
}

template <typename T>
std::vector<std::pair<std::string, std::string>> Summaries(const common::Registry<T>& r) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& e : r.Entries()) out.push_back({e.name, e.summary});
  return out;
}

}  // namespace

SearchRegistrar::SearchRegistrar(std::string name, std::string summary, SearchFactory factory) {
  common::Registrar<SearchFactory>(Searches(), std::move(name), std::move(summary), factory);
}

HeuristicRegistrar::HeuristicRegistrar(std::string name, std::string summary,
                                       HeuristicFactory factory) {
  common::Registrar<HeuristicFactory>(Heuristics(), std::move(name), std::move(summary), factory);
}

absl::StatusOr<std::unique_ptr<SearchEngine>> MakeSearch(const std::string& name,
                                                         const SearchOptions& options) {
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Searches().Find(name));
  if (!options.heuristic.empty()) {
    ROAR_RETURN_IF_ERROR(Heuristics().Find(options.heuristic).status());
  }
  return entry->value(options);
}

absl::StatusOr<std::unique_ptr<Heuristic>> MakeHeuristic(const std::string& name,
                                                         const Task& task) {
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Heuristics().Find(name));
  return entry->value(task);
}

std::vector<std::pair<std::string, std::string>> RegisteredSearches() {
  return Summaries(Searches());
}

std::vector<std::pair<std::string, std::string>> RegisteredHeuristics() {
  return Summaries(Heuristics());
}

}  // namespace roar::planner
