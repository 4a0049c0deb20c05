// Search over ground tasks: an interface with a termination condition and a
// status result, and a registry in which each algorithm registers itself by
// name from its own .cc ("gbfs-ff", "astar", ...).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/planner/limits.h"
#include "roar/planner/task.h"

namespace roar::planner {

// Counters of one search run.
struct SearchStatistics {
  int64_t expanded = 0;   // states whose successors were generated
  int64_t generated = 0;  // successor states produced
  int64_t evaluated = 0;  // heuristic evaluations
  int64_t reopened = 0;   // known states reached again on a cheaper path (A*)
  int64_t stored_states = 0;
  // Bytes the state registry allocated (packed states, hash index, parent
  // links, g values), including the unused tail of its last chunks.
  int64_t registry_bytes = 0;
  // Bytes per stored state that the representation needs: packed state,
  // parent link, g value (A* only) and the state's share of the hash index.
  double bytes_per_state = 0;
  // registry_bytes per stored state (approaches bytes_per_state as the search grows).
  double allocated_bytes_per_state = 0;
  // Bytes of one packed state: ceil(facts / 8).
  int64_t packed_state_bytes = 0;
  int64_t initial_h = -1;
  double seconds = 0;
  // Anytime searches ("lama"): the first plan's cost, length, and the
  // seconds and expansions it took; how many cheaper plans followed.
  int64_t first_cost = -1;
  int64_t first_length = -1;
  double first_seconds = 0;
  int64_t first_expanded = 0;
  int improvements = 0;
  // States the plan neighbourhoods stored (PNGS), summed over the anytime
  // phase; each counts as an expansion against the expansion budget.
  int64_t improvement_states = 0;
  // Symmetry: swaps of interchangeable objects the search used, and how
  // many objects belong to a class of interchangeable ones (0: none used).
  int symmetry_generators = 0;
  int symmetric_objects = 0;
  // Whether the search proved its plan optimal (A*, or an anytime search
  // that exhausted every state cheaper than its plan).
  bool proved_optimal = false;
};

// The outcome of a search: a status, and the plan when solved.
struct SearchResult {
  SearchStatus status = SearchStatus::kUnsolvable;
  // Operator ids of the task, in order (artificial ones excluded).
  std::vector<int> plan;
  int64_t cost = 0;
  SearchStatistics stats;
};

// Options every algorithm understands.
struct SearchOptions {
  // The heuristic by registered name; empty means the algorithm's default.
  std::string heuristic;
  // Anytime searches: seconds spent improving the first plan (the
  // termination condition still applies); infinity: until proven optimal.
  double anytime_seconds = 10;
  // Store one state per set of states that swapping interchangeable
  // objects connects (symmetry.h); off: every state as it is.
  bool symmetry = true;
};

// A search algorithm. Search() never runs past the termination condition;
// proving that no plan exists is a result (kUnsolvable), not an error.
class SearchEngine {
 public:
  virtual ~SearchEngine() = default;
  virtual absl::StatusOr<SearchResult> Search(const Task& task,
                                              const TerminationCondition& stop) = 0;
};

// Creates an engine with the given options; errors for unknown heuristics.
using SearchFactory = absl::StatusOr<std::unique_ptr<SearchEngine>> (*)(const SearchOptions&);

// Registers a search algorithm at static-initialisation time, in its own .cc.
class SearchRegistrar {
 public:
  SearchRegistrar(std::string name, std::string summary, SearchFactory factory);
};

// Creates the algorithm called `name`; NOT_FOUND names the known ones.
absl::StatusOr<std::unique_ptr<SearchEngine>> MakeSearch(const std::string& name,
                                                         const SearchOptions& options = {});

// (name, summary) of every registered algorithm, ordered by name.
std::vector<std::pair<std::string, std::string>> RegisteredSearches();

}  // namespace roar::planner
