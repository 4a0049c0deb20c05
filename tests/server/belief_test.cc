// The belief rule: the C++ implementation agrees with the SQL view roar.facts
// on random evidence, and follows the documented formula (README
// "Confidence"): statements count once per site and source, every execution
// counts, repeated successes raise the confidence and a failure lowers it.
#include "read/belief.h"

#include <algorithm>
#include <cmath>
#include <pqxx/pqxx>
#include <random>

#include "roar/server/migrations.h"
#include "roar_testing.h"

namespace roar::server {
namespace {

// The README's formula: (1 - 2^(-W)) * (1 - 4 var).
double Documented(const std::vector<std::pair<double, double>>& score_weight) {
  double w = 0, ws = 0, wss = 0;
  for (auto [score, weight] : score_weight) {
    w += weight;
    ws += weight * score;
    wss += weight * score * score;
  }
  const double mean = ws / w, var = wss / w - mean * mean;
  return (1 - std::pow(2.0, -w)) * (1 - 4 * var);
}

TEST(Belief, StatementsCountOncePerSiteAndSourceExecutionsEveryTime) {
  std::vector<Evidence> ev = {
      {"a", Source::kImport, 1.0, 1.0, 100, 1},
      {"a", Source::kImport, 0.0, 1.0, 200, 2},  // supersedes id 1
      {"a", Source::kExecution, 0.5, 2.0, 150, 3},
      {"a", Source::kExecution, 1.0, 1.0, 160, 4},  // another trial: counts too
      {"b", Source::kImport, 1.0, 1.0, 50, 1},      // another site: counts
  };
  Belief b = ComputeBelief(ev);
  EXPECT_NEAR(b.score, (0.0 * 1 + 0.5 * 2 + 1.0 * 1 + 1.0 * 1) / 5, 1e-12);
  EXPECT_NEAR(b.confidence, Documented({{0, 1}, {0.5, 2}, {1, 1}, {1, 1}}), 1e-12);
  EXPECT_EQ(b.observation_count, 4u);
  EXPECT_EQ(b.per_source[static_cast<int>(Source::kImport)], 2);
  EXPECT_EQ(b.per_source[static_cast<int>(Source::kExecution)], 2);
  EXPECT_EQ(b.last_observed_us, 200);
}

TEST(Belief, RepeatedExecutionsRaiseTheConfidenceAndAFailureLowersIt) {
  std::vector<Evidence> ev = {{"a", Source::kImport, 1.0, 1.0, 100, 1}};
  double last = ComputeBelief(ev).confidence;
  EXPECT_DOUBLE_EQ(last, 0.5);
  for (int i = 0; i < 5; ++i) {
    ev.push_back({"a", Source::kExecution, 1.0, 1.0, 200 + i, 2 + i});
    const double now = ComputeBelief(ev).confidence;
    EXPECT_GT(now, last) << "execution " << i + 1;
    last = now;
  }
  EXPECT_NEAR(last, 1 - std::pow(2.0, -6), 1e-12) << "the README's 0.98";
  ev.push_back({"a", Source::kExecution, 0.0, 1.0, 300, 9});
  Belief failed = ComputeBelief(ev);
  EXPECT_LT(failed.confidence, last);
  EXPECT_LT(failed.score, 1.0);
  // The README's example: one import, two successes (0.875), then one failure.
  std::vector<Evidence> example = {{"a", Source::kImport, 1.0, 1.0, 1, 1},
                                   {"a", Source::kExecution, 1.0, 1.0, 2, 2},
                                   {"a", Source::kExecution, 1.0, 1.0, 3, 3}};
  EXPECT_NEAR(ComputeBelief(example).confidence, 0.875, 1e-12);
  example.push_back({"a", Source::kExecution, 0.0, 1.0, 4, 4});
  Belief b = ComputeBelief(example);
  EXPECT_NEAR(b.score, 0.75, 1e-12);
  EXPECT_NEAR(b.confidence, 0.9375 * 0.25, 1e-12);
  // Evidence split half and half: no confidence at all.
  EXPECT_NEAR(ComputeBelief({{"a", Source::kImport, 1.0, 1.0, 1, 1},
                             {"a", Source::kManual, 0.0, 1.0, 2, 2}})
                  .confidence,
              0.0, 1e-12);
}

// The read model loads all execution outcomes of a cell as one Evidence of
// their sums (roar.current_evidence): the belief is the same as from each.
TEST(Belief, ExecutionsFoldedIntoOneRowGiveTheSameBelief) {
  std::vector<Evidence> each;
  double w = 0, ws = 0, wss = 0;
  int64_t newest = 0;
  for (int i = 0; i < 7; ++i) {
    Evidence e;
    e.source = Source::kExecution;
    e.score = i % 3 == 0 ? 0.0 : 1.0;
    e.weight = 0.5 + i;
    e.observed_at_us = 1000 + i;
    each.push_back(e);
    w += e.weight, ws += e.weight * e.score, wss += e.weight * e.score * e.score;
    newest = std::max(newest, e.observed_at_us);
  }
  Evidence statement;
  statement.source = Source::kManual;
  statement.score = 0.8;
  each.push_back(statement);
  Evidence folded;
  folded.source = Source::kExecution;
  folded.weight = w;
  folded.score = ws / w;
  folded.mean_square = wss / w;
  folded.count = 7;
  folded.observed_at_us = newest;
  const Belief a = BeliefOfCurrent(each);
  const Belief b = BeliefOfCurrent({folded, statement});
  EXPECT_DOUBLE_EQ(a.score, b.score);
  EXPECT_DOUBLE_EQ(a.confidence, b.confidence);
  EXPECT_DOUBLE_EQ(a.total_weight, b.total_weight);
  EXPECT_EQ(a.observation_count, b.observation_count);
  EXPECT_EQ(a.per_source, b.per_source);
  EXPECT_EQ(a.last_observed_us, b.last_observed_us);
}

TEST(Belief, TiesInTimeAreBrokenByTheGreaterId) {
  Belief b = ComputeBelief(
      {{"a", Source::kManual, 0.2, 1, 100, 7}, {"a", Source::kManual, 0.9, 1, 100, 8}});
  EXPECT_DOUBLE_EQ(b.score, 0.9);
  EXPECT_EQ(b.observation_count, 1u);
}

TEST(Belief, AgreesWithTheSqlViewOnRandomEvidence) {
  std::string info = roar::testing::FreshDatabase();
  ROAR_ASSERT_OK(ApplyMigrations(info));
  pqxx::connection c(info);
  std::mt19937 rng(7);
  const char* sources[] = {"manual", "import", "execution"};
  std::map<std::pair<std::string, std::string>, std::vector<Evidence>> cells;
  {
    pqxx::work w(c);
    w.exec("INSERT INTO roar.actions(name) VALUES ('cut'), ('stir')");
    for (int o = 0; o < 20; ++o)
      w.exec("INSERT INTO roar.objects(name) VALUES ('o" + std::to_string(o) + "')");
    for (int i = 1; i <= 400; ++i) {
      std::string object = "o" + std::to_string(rng() % 20);
      std::string action = rng() % 2 ? "cut" : "stir";
      std::string site = rng() % 3 ? "s1" : "s2";
      const char* source = sources[rng() % 3];
      double score = (rng() % 1001) / 1000.0;
      double weight = 0.25 + (rng() % 8) * 0.5;
      int64_t t = 1700000000000000LL + static_cast<int64_t>(rng() % 50) * 1000000;
      w.exec_params(
          "INSERT INTO roar.observations(site, id, object, action, role, score, weight, source, "
          "observed_at) "
          "VALUES ($1, $2, $3, $4, 'with', $5, $6, $7, to_timestamp($8::float8 / 1e6))",
          site, i, object, action, score, weight, source, static_cast<double>(t));
      Source s;
      ASSERT_TRUE(ParseSource(source, &s));
      cells[{object, action}].push_back(Evidence{site, s, score, weight, t, i});
    }
    w.commit();
  }
  pqxx::work w(c);
  auto rows = w.exec("SELECT object, action, score, confidence, observation_count FROM roar.facts");
  ASSERT_EQ(rows.size(), cells.size());
  for (const auto& r : rows) {
    Belief b = ComputeBelief(cells.at({r[0].as<std::string>(), r[1].as<std::string>()}));
    EXPECT_NEAR(r[2].as<double>(), b.score, 1e-9);
    EXPECT_NEAR(r[3].as<double>(), b.confidence, 1e-9);
    EXPECT_EQ(r[4].as<uint32_t>(), b.observation_count);
  }
}

}  // namespace
}  // namespace roar::server
