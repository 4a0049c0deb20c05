// The belief rule (see belief.h and sql/migrations/001_core.sql).
#include "belief.h"

#include <algorithm>
#include <cmath>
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
  double weighted = 0;
  for (const Evidence& e : current) {
    weighted += e.score * e.weight;
    b.total_weight += e.weight;
    ++b.observation_count;
    ++b.per_source[static_cast<int>(e.source)];
    b.last_observed_us = std::max(b.last_observed_us, e.observed_at_us);
  }
  if (b.total_weight > 0) {
    b.score = weighted / b.total_weight;
    b.confidence = 1.0 - std::pow(2.0, -b.total_weight);
  }
  return b;
}

Belief ComputeBelief(const std::vector<Evidence>& evidence) {
  std::map<std::pair<std::string, Source>, const Evidence*> newest;
  for (const Evidence& e : evidence) {
    auto [it, inserted] = newest.try_emplace({e.site, e.source}, &e);
    const Evidence* cur = it->second;
    if (!inserted && (e.observed_at_us > cur->observed_at_us ||
                      (e.observed_at_us == cur->observed_at_us && e.id > cur->id))) {
      it->second = &e;
    }
  }
  std::vector<Evidence> current;
  current.reserve(newest.size());
  for (const auto& [key, e] : newest) current.push_back(*e);
  return BeliefOfCurrent(current);
}

}  // namespace roar::server
