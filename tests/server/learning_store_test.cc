// Models, jobs and predictions in PostgreSQL: SQL administration that the
// read model follows without a restart, which predictions are stored,
// retention, and jobs of servers that are gone.
#include <pqxx/pqxx>

#include "learning_helpers.h"

namespace roar::server {
namespace {
using roar::testing::ActiveVersion;
using roar::testing::FreshDatabase;
using roar::testing::InferredOf;
using roar::testing::LearningServerOptions;
using roar::testing::ModelOf;
using roar::testing::ObserveCells;
using roar::testing::Psql;
using roar::testing::StartServerWith;
using roar::testing::TestCell;
using roar::testing::ThorAffordances;
using roar::testing::Train;
using roar::testing::WaitFor;

// A server with learners on over a fresh database holding THOR_U's
// object-action relations.
struct Thor {
  explicit Thor(LearningOptions learning = {}) : db(FreshDatabase()) {
    auto options = LearningServerOptions(db, {"ha"});
    learning.learners = {"ha"};
    learning.retrain_after_observations = 0;
    learning.retrain_after = std::chrono::seconds(0);
    options.learning = learning;
    server = StartServerWith(options);
    if (server == nullptr) return;
    client = std::make_unique<Client>(ClientOptions{.address = server->address()});
    std::vector<TestCell> held_out;
    ThorAffordances(&cells, &held_out);
    for (const auto& c : cells) objects.insert(c.object);
    loaded = ObserveCells(*client, cells).ok();
  }
  // Trains ha; the model version (0 on failure).
  int64_t TrainHa() {
    auto job = Train(*client, "ha");
    return job.ok() && job->state() == v1::JOB_STATE_SUCCEEDED ? job->model_version() : 0;
  }
  bool Serves(int64_t version) {
    auto inferred = InferredOf(*client, objects);
    if (inferred.empty()) return false;
    for (const auto& [cell, value] : inferred) {
      if (value.second != version) return false;
    }
    return true;
  }
  std::string Sql(const std::string& sql) {
    auto r = Psql(db, sql);
    EXPECT_EQ(r.exit_code, 0) << sql << "\n" << r.err;
    return r.out;
  }

  std::string db;
  std::unique_ptr<Server> server;
  std::unique_ptr<Client> client;
  std::vector<TestCell> cells;
  std::set<std::string> objects;
  bool loaded = false;
};

TEST(LearningStore, ActivatingAModelInSqlTakesEffectWithoutARestart) {
  Thor t;
  ASSERT_TRUE(t.loaded);
  int64_t first = t.TrainHa(), second = t.TrainHa();
  ASSERT_GT(first, 0);
  ASSERT_GT(second, first);
  EXPECT_EQ(ModelOf(*t.client, second).status(), "promoted") << "the same fit is not worse";
  ASSERT_TRUE(WaitFor([&] { return t.Serves(second); }));

  t.Sql("SELECT roar.activate_model(" + std::to_string(first) + ")");
  ASSERT_TRUE(WaitFor([&] { return t.Serves(first); })) << "psql activation reaches the server";
  EXPECT_EQ(ActiveVersion(*t.client), first);
  t.Sql("SELECT roar.rollback_model()");
  ASSERT_TRUE(WaitFor([&] { return t.Serves(second); }));

  // Jobs, models and predictions are plain tables and views.
  EXPECT_EQ(t.Sql("SELECT count(*) FROM roar.training_jobs WHERE state = 'succeeded' "
                  "AND model_version IS NOT NULL AND finished_at >= started_at"),
            "2\n");
  EXPECT_EQ(t.Sql("SELECT count(*) = (SELECT prediction_count FROM roar.models WHERE version = " +
                  std::to_string(second) + ") FROM roar.predictions WHERE model_version = " +
                  std::to_string(second)),
            "t\n");
  EXPECT_EQ(t.Sql("SELECT count(DISTINCT model_version) FROM roar.affordances "
                  "WHERE provenance = 'inferred'"),
            "1\n");
  EXPECT_EQ(t.Sql("SELECT model_version FROM roar.affordances WHERE provenance = 'inferred' "
                  "LIMIT 1"),
            std::to_string(second) + "\n");
}

TEST(LearningStore, StoresTheConfidentUnknownCellsBoundedPerObject) {
  LearningOptions learning;
  learning.prediction_floor = 0.5;
  learning.prediction_min_score = 0.3;
  learning.predictions_per_object = 2;
  Thor t(learning);
  ASSERT_TRUE(t.loaded);
  int64_t v = t.TrainHa();
  ASSERT_GT(v, 0);
  const std::string where = " FROM roar.predictions WHERE model_version = " + std::to_string(v);
  EXPECT_EQ(t.Sql("SELECT count(*) > 0" + where), "t\n");
  EXPECT_EQ(t.Sql("SELECT coalesce(max(n), 0) <= 2 FROM (SELECT count(*) AS n" + where +
                  " GROUP BY object) c"),
            "t\n");
  EXPECT_EQ(t.Sql("SELECT bool_and(confidence >= 0.5 AND score >= 0.3)" + where), "t\n");
  // Never a cell with evidence, never a column nobody observed.
  EXPECT_EQ(t.Sql("SELECT count(*)" + where +
                  " AND EXISTS (SELECT 1 FROM roar.facts f WHERE (f.object, f.action, f.role) = "
                  "(predictions.object, predictions.action, predictions.role))"),
            "0\n");
  EXPECT_EQ(t.Sql("SELECT count(*)" + where +
                  " AND NOT EXISTS (SELECT 1 FROM roar.facts f WHERE (f.action, f.role) = "
                  "(predictions.action, predictions.role))"),
            "0\n");
}

TEST(LearningStore, RetentionPrunesOldPredictionsAndPrunedModelsCannotBeActivated) {
  LearningOptions learning;
  learning.model_retention = 2;
  Thor t(learning);
  ASSERT_TRUE(t.loaded);
  int64_t first = t.TrainHa();
  ASSERT_GT(first, 0);
  ASSERT_GT(t.TrainHa(), 0);
  int64_t third = t.TrainHa();
  ASSERT_GT(third, 0);
  v1::Model old = ModelOf(*t.client, first);
  EXPECT_TRUE(old.predictions_pruned());
  EXPECT_GT(old.prediction_count(), 0u) << "the row keeps what it had";
  EXPECT_EQ(t.Sql("SELECT count(*) FROM roar.predictions WHERE model_version = " +
                  std::to_string(first)),
            "0\n");
  EXPECT_FALSE(ModelOf(*t.client, third).predictions_pruned());
  EXPECT_EQ(t.client->ActivateModel(first).status().code(), absl::StatusCode::kFailedPrecondition);
  auto psql = Psql(t.db, "SELECT roar.activate_model(" + std::to_string(first) + ")");
  EXPECT_NE(psql.exit_code, 0);
  EXPECT_NE(psql.err.find("pruned"), std::string::npos) << psql.err;
  EXPECT_EQ(ActiveVersion(*t.client), third);
}

TEST(LearningStore, JobsOfAServerThatIsGoneAreMarkedInterrupted) {
  std::string db = FreshDatabase();
  {
    // Schema first (a server with learning off), then two unfinished jobs.
    auto options = roar::testing::ServerOptionsFor(db);
    auto s = StartServerWith(options);
    ASSERT_NE(s, nullptr);
  }
  ASSERT_EQ(Psql(db,
                 "INSERT INTO roar.training_jobs (learner, state, server_instance) "
                 "VALUES ('ha', 'running', 'gone'), ('ha', 'queued', 'alive')")
                .exit_code,
            0);
  // The server of instance 'alive' still has its learning connection.
  pqxx::connection alive(db);
  pqxx::nontransaction(alive).exec("SET application_name = 'roar-learning alive'");
  auto server = StartServerWith(LearningServerOptions(db, {"ha"}));
  ASSERT_NE(server, nullptr);
  EXPECT_EQ(Psql(db, "SELECT server_instance, state, error FROM roar.training_jobs ORDER BY id").out,
            "gone|failed|interrupted: its server (instance gone) stopped before it finished\n"
            "alive|queued|\n");
}

}  // namespace
}  // namespace roar::server
