// The belief rule (see belief.h and sql/migrations/001_core.sql).
#include "read/belief.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>

namespace roar::server {

const char* SourceName(Source source) {
  switch (source) {
    case Source::kDomain:
      return "domain";
    case Source::kExecution:
      return "execution";
    case Source::kImport:
      return "import";
    case Source::kManual:
      return "manual";
    case Source::kText:
      return "text";
  }
  return "manual";
}

bool ParseSource(const std::string& name, Source* out) {
  for (int i = 0; i < kSourceCount; ++i) {
    auto s = static_cast<Source>(i);
    if (name == SourceName(s)) {
      *out = s;
      return true;
    }
  }
  return false;
}

Belief BeliefOfCurrent(const std::vector<Evidence>& current) {
  Belief b;
  double weighted = 0, squares = 0;
  for (const Evidence& e : current) {
    weighted += e.score * e.weight;
    squares += (e.mean_square < 0 ? e.score * e.score : e.mean_square) * e.weight;
    b.total_weight += e.weight;
    b.observation_count += e.count;
    auto& n = b.per_source[static_cast<int>(e.source)];
    n = static_cast<uint16_t>(std::min<uint32_t>(UINT16_MAX, n + e.count));
    b.last_observed_us = std::max(b.last_observed_us, e.observed_at_us);
  }
  if (b.total_weight > 0) {
    b.score = weighted / b.total_weight;
    const double var = std::max(0.0, squares / b.total_weight - b.score * b.score);
    b.confidence = (1.0 - std::pow(2.0, -b.total_weight)) * std::max(0.0, 1.0 - 4.0 * var);
  }
  return b;
}

Belief ComputeBelief(const std::vector<Evidence>& evidence) {
  std::map<std::pair<std::string, Source>, const Evidence*> newest;
  std::vector<Evidence> current;
  for (const Evidence& e : evidence) {
    if (e.source == Source::kExecution) {
      current.push_back(e);  // every execution is a trial of its own
      continue;
    }
    auto [it, inserted] = newest.try_emplace({e.site, e.source}, &e);
    const Evidence* cur = it->second;
    if (!inserted && (e.observed_at_us > cur->observed_at_us ||
                      (e.observed_at_us == cur->observed_at_us && e.id > cur->id))) {
      it->second = &e;
    }
  }
  for (const auto& [key, e] : newest) current.push_back(*e);
  return BeliefOfCurrent(current);
}

}  // namespace roar::server
