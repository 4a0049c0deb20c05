// The belief rule: how the evidence for one (object, action, role) cell
// becomes its score and confidence. Same rule as the SQL view roar.facts.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace roar::server {

// Evidence sources, in the order of their SQL names (alphabetical).
enum class Source : uint8_t { kDomain, kExecution, kImport, kManual, kText };
inline constexpr int kSourceCount = 5;

// The SQL name of a source ("manual", ...).
const char* SourceName(Source source);
// Parses a SQL source name; false if unknown.
bool ParseSource(const std::string& name, Source* out);

// One observation of a cell, as the rule needs it — or, as the read model
// loads executions, all the execution outcomes of a cell in one: their total
// weight, weighted mean score and weighted mean square score, their number
// and the newest time (the rule needs only these sums, so that loading a cell
// costs one row however many times it was executed).
struct Evidence {
  std::string site;
  Source source = Source::kManual;
  double score = 0;
  double weight = 1;
  int64_t observed_at_us = 0;  // microseconds since the Unix epoch
  int64_t id = 0;
  // Weighted mean of the squared scores; < 0: score² (one observation).
  double mean_square = -1;
  // Observations this stands for.
  uint32_t count = 1;
};

// The belief of one cell.
struct Belief {
  // Weighted mean of the current observations' scores.
  double score = 0;
  // (1 - 2^(-total weight)) * (1 - 4 * weighted variance of the scores).
  double confidence = 0;
  // Sum of the current observations' weights.
  double total_weight = 0;
  // Number of current observations.
  uint32_t observation_count = 0;
  // Current observations per source (indexed by Source; saturates at 65535).
  std::array<uint16_t, kSourceCount> per_source{};
  // Newest observation time (microseconds since the epoch).
  int64_t last_observed_us = 0;

  bool operator==(const Belief&) const = default;
};

// The rule (sql/migrations/006_calibrated_knowledge.sql). The current
// observations of a cell are, for each (site, source) of a statement (every
// source but execution), its newest one (greatest observed_at, then greatest
// id), and every execution outcome. Then
//   score      = sum(w_i * s_i) / sum(w_i)
//   confidence = (1 - 2^(-sum(w_i))) * (1 - 4 * var),
//   var        = sum(w_i * s_i^2) / sum(w_i) - score^2
// `evidence` may hold superseded statements; they are ignored.
Belief ComputeBelief(const std::vector<Evidence>& evidence);

// The same rule for evidence that is already current (as
// roar.current_observations returns it).
Belief BeliefOfCurrent(const std::vector<Evidence>& current);

}  // namespace roar::server
