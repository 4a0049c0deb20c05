// Tests of the schema: migrations, constraints (by SQLSTATE), the belief rule
// in SQL, models and the affordance view, notifications, roles, sites.
#include "roar/server/migrations.h"

#include <pqxx/pqxx>
#include <algorithm>
#include <chrono>
#include <optional>
#include <thread>
#include <tuple>

#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::SqlStateOf;

class Schema : public ::testing::Test {
 protected:
  void SetUp() override {
    auto r = ApplyMigrations(info_);
    ASSERT_TRUE(r.ok()) << r.status();
    conn_ = std::make_unique<pqxx::connection>(info_);
    pqxx::work w(*conn_);
    w.exec("INSERT INTO roar.objects(name) VALUES ('knife'), ('spoon') ON CONFLICT DO NOTHING");
    w.exec("INSERT INTO roar.actions(name) VALUES ('cut'), ('stir') ON CONFLICT DO NOTHING");
    w.commit();
  }
  // Runs one statement in its own transaction.
  void Exec(const std::string& sql) {
    pqxx::work w(*conn_);
    w.exec(sql);
    w.commit();
  }
  std::string StateOf(const std::string& sql) {
    return SqlStateOf([&] { Exec(sql); });
  }
  // Writes one prediction of `model` with COPY, as `role` when one is given;
  // the SQLSTATE it ends with ("" for success).
  std::string StateOfCopy(int64_t model, const std::string& object, const std::string& role = "") {
    return SqlStateOf([&] {
      pqxx::work w(*conn_);
      if (!role.empty()) w.exec("SET LOCAL ROLE " + w.quote_name(role));
      pqxx::stream_to copy(w, "roar.predictions");
      copy << std::make_tuple(model, object, "stir", "with", 0.5, 0.5);
      copy.complete();
      w.commit();
    });
  }
  // The predictions stored: of one model, or of all.
  int Predictions(std::optional<int64_t> model = std::nullopt) {
    pqxx::work w(*conn_);
    return (model ? w.exec_params1("SELECT count(*) FROM roar.predictions WHERE model_version = $1",
                                   *model)
                  : w.exec1("SELECT count(*) FROM roar.predictions"))[0]
        .as<int>();
  }
  std::string info_ = roar::testing::FreshDatabase();
  std::unique_ptr<pqxx::connection> conn_;
};

TEST(Migrations, BuiltinMigrationsAreNumberedWithoutGaps) {
  const auto& all = BuiltinMigrations();
  ASSERT_FALSE(all.empty());
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(all[i].version, static_cast<int>(i + 1)) << all[i].name;
    EXPECT_FALSE(all[i].sql.empty());
  }
}

TEST(Migrations, ApplyAllOnceThenNothing) {
  std::string info = roar::testing::FreshDatabase();
  auto first = ApplyMigrations(info);
  ROAR_ASSERT_OK(first);
  EXPECT_EQ(first->applied.size(), BuiltinMigrations().size());
  auto second = ApplyMigrations(info);
  ROAR_ASSERT_OK(second);
  EXPECT_TRUE(second->applied.empty());
  EXPECT_EQ(second->version, BuiltinMigrations().back().version);
  pqxx::connection c(info);
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT count(*) FROM roar.schema_migrations")[0].as<size_t>(),
            BuiltinMigrations().size());
}

TEST(Migrations, ConcurrentServersApplyThemOnce) {
  std::string info = roar::testing::FreshDatabase();
  std::vector<absl::StatusOr<MigrationReport>> results(3, absl::UnknownError("not run"));
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) {
    threads.emplace_back([&, i] { results[i] = ApplyMigrations(info); });
  }
  for (auto& t : threads) t.join();
  size_t applied = 0;
  for (const auto& r : results) {
    ROAR_ASSERT_OK(r);
    applied += r->applied.size();
  }
  EXPECT_EQ(applied, BuiltinMigrations().size());
}

TEST(Migrations, AChangedReleasedMigrationIsRefused) {
  std::string info = roar::testing::FreshDatabase();
  ROAR_ASSERT_OK(ApplyMigrations(info));
  {
    pqxx::connection c(info);
    pqxx::work w(c);
    w.exec("UPDATE roar.schema_migrations SET checksum = 'edited' WHERE version = 1");
    w.commit();
  }
  auto r = ApplyMigrations(info);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("001_core.sql"), std::string::npos) << r.status();
}

// A database a newer release migrated is refused, naming its migration:
// this release would not read what that schema's triggers notify.
TEST(Migrations, ASchemaNewerThanTheServerIsRefused) {
  std::string info = roar::testing::FreshDatabase();
  ROAR_ASSERT_OK(ApplyMigrations(info));
  {
    pqxx::connection c(info);
    pqxx::work w(c);
    w.exec_params(
        "INSERT INTO roar.schema_migrations (version, name, checksum) VALUES ($1, $2, 'x')",
        BuiltinMigrations().back().version + 1, "999_from_the_future.sql");
    w.commit();
  }
  auto r = ApplyMigrations(info);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("999_from_the_future.sql"), std::string::npos) << r.status();
  EXPECT_NE(r.status().message().find(BuiltinMigrations().back().name), std::string::npos)
      << r.status();
}

TEST_F(Schema, AValidObservationIsStoredWithSiteAndId) {
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'manual')");
  pqxx::work w(*conn_);
  auto row = w.exec1("SELECT site, id, author FROM roar.observations");
  EXPECT_EQ(row[0].as<std::string>(), "local");
  EXPECT_GT(row[1].as<long>(), 0);
  EXPECT_EQ(row[2].as<std::string>(), "postgres");
}

TEST_F(Schema, ScoresOutsideTheUnitIntervalOrNaNAreCheckViolations) {
  for (const char* score : {"1.5", "-0.1", "'NaN'", "'Infinity'"}) {
    EXPECT_EQ(
        StateOf(std::string("INSERT INTO roar.observations(object, action, role, score, source) "
                            "VALUES ('knife', 'cut', 'with', ") +
                score + ", 'manual')"),
        "23514")
        << score;
  }
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(object, action, role, score, weight, source) "
                    "VALUES ('knife', 'cut', 'with', 1, 0, 'manual')"),
            "23514")
      << "weight must be positive";
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('knife', 'cut', 'with', 1, 'rumour')"),
            "23514")
      << "unknown source";
}

TEST_F(Schema, AnObservationForAnUnknownEntityIsAForeignKeyViolation) {
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('unicorn', 'cut', 'with', 1, 'manual')"),
            "23503");
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('knife', 'juggle', 'with', 1, 'manual')"),
            "23503");
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('knife', 'cut', 'beneath', 1, 'manual')"),
            "23503");
}

TEST_F(Schema, ADuplicateSiteAndIdIsAUniqueViolation) {
  Exec(
      "INSERT INTO roar.observations(site, id, object, action, role, score, source) "
      "VALUES ('lab-a', 7, 'knife', 'cut', 'with', 1, 'manual')");
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(site, id, object, action, role, score, source) "
                    "VALUES ('lab-a', 7, 'spoon', 'stir', 'with', 1, 'manual')"),
            "23505");
  // The same id at another site is another observation.
  EXPECT_EQ(StateOf("INSERT INTO roar.observations(site, id, object, action, role, score, source) "
                    "VALUES ('lab-b', 7, 'spoon', 'stir', 'with', 1, 'manual')"),
            "");
}

TEST_F(Schema, ObservationsAreAppendOnly) {
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'manual')");
  EXPECT_EQ(StateOf("UPDATE roar.observations SET score = 0"), "0A000");
}

TEST_F(Schema, BadNamesAreCheckViolations) {
  EXPECT_EQ(StateOf("INSERT INTO roar.objects(name) VALUES ('')"), "23514");
  EXPECT_EQ(StateOf("INSERT INTO roar.objects(name) VALUES (' padded ')"), "23514");
  EXPECT_EQ(StateOf("INSERT INTO roar.objects(name) VALUES (repeat('x', 201))"), "23514");
  EXPECT_EQ(StateOf("INSERT INTO roar.objects(name) VALUES ('knife')"), "23505");
  EXPECT_EQ(StateOf("INSERT INTO roar.object_features(object, feature, value) "
                    "VALUES ('knife', 'sharp', 'NaN')"),
            "23514");
}

TEST_F(Schema, TheMainRoleIsARealRoleNamedNull) {
  pqxx::work w(*conn_);
  EXPECT_EQ(w.exec1("SELECT count(*) FROM roar.roles WHERE name = 'null'")[0].as<int>(), 1);
}

TEST_F(Schema, FactsFollowTheBeliefRule) {
  // Two sources for one cell: the weighted mean of the manual source's newest
  // and the execution; confidence = amount x consistency (006).
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, weight, source, observed_at) "
      "VALUES ('knife', 'stir', 'with', 0.0, 1, 'manual', now() - interval '1 hour'),"
      "       ('knife', 'stir', 'with', 1.0, 1, 'manual', now()),"  // supersedes the first
      "       ('knife', 'stir', 'with', 0.5, 2, 'execution', now())");
  pqxx::work w(*conn_);
  auto f = w.exec1(
      "SELECT score, confidence, total_weight, observation_count, sources FROM roar.facts "
      "WHERE object = 'knife' AND action = 'stir' AND role = 'with'");
  EXPECT_NEAR(f[0].as<double>(), (1.0 * 1 + 0.5 * 2) / 3, 1e-12);
  const double mean = 2.0 / 3, var = (1.0 * 1 + 0.25 * 2) / 3 - mean * mean;
  EXPECT_NEAR(f[1].as<double>(), (1 - std::pow(2.0, -3.0)) * (1 - 4 * var), 1e-12);
  EXPECT_DOUBLE_EQ(f[2].as<double>(), 3.0);
  EXPECT_EQ(f[3].as<int>(), 2);
  EXPECT_EQ(f[4].as<std::string>(), "{execution,manual}");
}

// The execution totals (011) always equal the sums over roar.observations:
// after local inserts, replicated rows, deletes and a truncate.
TEST_F(Schema, ExecutionTotalsFollowEveryChangeOfTheExecutions) {
  // Cells whose totals differ from the rows (or exist on one side only).
  auto mismatches = [&] {
    pqxx::work w(*conn_);
    return w.exec1(
        "WITH rows AS (SELECT object, action, role, sum(weight) AS w, sum(weight * score) AS ws,"
        "                     sum(weight * score * score) AS wss, count(*) AS n,"
        "                     max(observed_at) AS newest"
        "                FROM roar.observations WHERE source = 'execution'"
        "               GROUP BY object, action, role)"
        "SELECT count(*) FROM rows r FULL JOIN roar.execution_totals t USING (object, action, role)"
        " WHERE r.n IS NULL OR t.observations IS NULL OR r.n <> t.observations"
        "    OR abs(r.w - t.weight) > 1e-9 OR abs(r.ws - t.weighted_score) > 1e-9"
        "    OR abs(r.wss - t.weighted_square) > 1e-9 OR r.newest <> t.newest")[0]
        .as<int>();
  };
  auto totals = [&] {
    pqxx::work w(*conn_);
    return w.exec1("SELECT count(*) FROM roar.execution_totals")[0].as<int>();
  };
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, weight, source) "
      "VALUES ('knife', 'cut', 'with', 1, 1, 'execution'), ('knife', 'cut', 'with', 0, 2, "
      "'execution'), ('spoon', 'stir', 'with', 0.5, 1, 'execution'), "
      "('spoon', 'cut', 'with', 1, 1, 'manual')");
  EXPECT_EQ(totals(), 2) << "one row per executed cell; statements have none";
  // Two statements in one transaction, and a COPY.
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "SELECT 'knife', 'cut', 'with', (i % 2)::float8, 'execution' FROM generate_series(1, 50) i;"
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'stir', 'with', 0.25, 'execution')");
  {
    pqxx::work w(*conn_);
    pqxx::stream_to copy(w, "roar.observations", std::vector<std::string>{"object", "action",
                                                                        "role", "score", "source"});
    for (int i = 0; i < 10; ++i)
      copy << std::make_tuple("spoon", "stir", "with", 0.75, "execution");
    copy.complete();
    w.commit();
  }
  // Rows applied by replication (row triggers only).
  Exec("SET LOCAL session_replication_role = replica; "
       "INSERT INTO roar.observations(site, id, object, action, role, score, source) "
       "VALUES ('peer', 1, 'knife', 'cut', 'with', 1, 'execution'),"
       "       ('peer', 2, 'ladle', 'stir', 'with', 0.5, 'execution')");
  EXPECT_EQ(totals(), 4);
  EXPECT_EQ(mismatches(), 0);
  {
    pqxx::work w(*conn_);
    auto e = w.exec1(
        "SELECT score, weight, mean_square, observations FROM roar.current_evidence"
        " WHERE object = 'knife' AND action = 'cut' AND role = 'with' AND source = 'execution'");
    // 1 x 1, 0 x 2, 25 x 1 and 25 x 0 (weight 1 each), the peer's 1 x 1.
    EXPECT_NEAR(e[0].as<double>(), 27.0 / 54, 1e-12);
    EXPECT_DOUBLE_EQ(e[1].as<double>(), 54.0);
    EXPECT_NEAR(e[2].as<double>(), 27.0 / 54, 1e-12);
    EXPECT_EQ(e[3].as<int>(), 53);
  }
  // Deletes: some rows of a cell, then every row of another.
  Exec("DELETE FROM roar.observations WHERE object = 'knife' AND action = 'cut' AND score = 0");
  Exec("DELETE FROM roar.observations WHERE object = 'ladle'");
  Exec("SET LOCAL session_replication_role = replica; "
       "DELETE FROM roar.observations WHERE object = 'knife' AND action = 'stir'");
  EXPECT_EQ(totals(), 2);
  EXPECT_EQ(mismatches(), 0);
  {
    pqxx::work w(*conn_);
    auto f = w.exec1(
        "SELECT score, observation_count FROM roar.facts"
        " WHERE object = 'knife' AND action = 'cut' AND role = 'with'");
    EXPECT_DOUBLE_EQ(f[0].as<double>(), 1.0) << "only the successes are left";
    EXPECT_EQ(f[1].as<int>(), 27);
  }
  // A row trigger whose mode an administrator reset (ENABLE TRIGGER makes it
  // ORIGIN, so it fires beside the statement trigger) still counts once.
  Exec("ALTER TABLE roar.observations ENABLE TRIGGER observations_execution_totals_insert_row");
  Exec("INSERT INTO roar.observations(object, action, role, score, source) "
       "VALUES ('spoon', 'stir', 'with', 1, 'execution')");
  EXPECT_EQ(mismatches(), 0) << "counted twice";
  Exec("ALTER TABLE roar.observations ENABLE REPLICA TRIGGER observations_execution_totals_insert_row");
  // Nobody but the schema's owner can make the trigger functions run: not
  // on a table of one's own either.
  ASSERT_EQ(StateOf("SET LOCAL ROLE roar_reader; CREATE TEMP TABLE any_reader_may (x int)"), "");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_reader; "
                    "CREATE TEMP TABLE mine (object text, action text, role text, weight float8,"
                    " score float8, source text, observed_at timestamptz);"
                    "CREATE TRIGGER t AFTER TRUNCATE ON mine FOR EACH STATEMENT"
                    " EXECUTE FUNCTION roar.execution_totals_truncate()"),
            "42501");
  // An update can only come from a replica-mode session (append-only
  // elsewhere); its cell is recomputed too.
  Exec("SET LOCAL session_replication_role = replica; "
       "UPDATE roar.observations SET score = 0 WHERE object = 'knife' AND site = 'peer'");
  EXPECT_EQ(mismatches(), 0);
  Exec("TRUNCATE roar.observations");
  EXPECT_EQ(totals(), 0);
  // With the triggers off the totals go stale; the administrator's rebuild
  // computes them again.
  Exec("ALTER TABLE roar.observations DISABLE TRIGGER observations_execution_totals_insert");
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'execution'), ('spoon', 'cut', 'with', 0, 'execution')");
  Exec("ALTER TABLE roar.observations ENABLE TRIGGER observations_execution_totals_insert");
  EXPECT_EQ(totals(), 0);
  {
    pqxx::work w(*conn_);
    w.exec("SET LOCAL ROLE roar_admin");
    EXPECT_EQ(w.exec1("SELECT roar.rebuild_execution_totals()")[0].as<int>(), 2);
    w.commit();
  }
  EXPECT_EQ(mismatches(), 0);
}

TEST_F(Schema, AffordancesShowFactsThenTheActiveModelsPredictions) {
  Exec(
      "INSERT INTO roar.predicates(action, role, name) VALUES ('cut', 'with', 'cutWith'), "
      "('stir', 'with', 'stirWith')");
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'import')");
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha'), (2, 'mmr')");
  // Model 1 predicts a known cell (hidden by the fact) and an unknown one.
  Exec(
      "INSERT INTO roar.predictions VALUES (1, 'knife', 'cut', 'with', 0.2, 0.9), "
      "(1, 'knife', 'stir', 'with', 0.8, 0.7), (2, 'knife', 'stir', 'with', 0.3, 0.6)");
  auto rows = [&] {
    pqxx::work w(*conn_);
    return w.exec(
        "SELECT predicate, provenance, score, coalesce(model_version, 0) FROM roar.affordances "
        "WHERE object = 'knife' ORDER BY provenance = 'inferred', predicate");
  };
  EXPECT_EQ(rows().size(), 1u) << "no active model: facts only";
  Exec("SELECT roar.activate_model(1)");
  auto r = rows();
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0][0].as<std::string>(), "cutWith");
  EXPECT_EQ(r[0][1].as<std::string>(), "known");
  EXPECT_DOUBLE_EQ(r[0][2].as<double>(), 1.0);
  EXPECT_EQ(r[1][0].as<std::string>(), "stirWith");
  EXPECT_EQ(r[1][1].as<std::string>(), "inferred");
  EXPECT_EQ(r[1][3].as<int>(), 1);
  Exec("SELECT roar.activate_model(2)");
  EXPECT_DOUBLE_EQ(rows()[1][2].as<double>(), 0.3);
  // Rollback is one statement and restores model 1's answers.
  {
    pqxx::work w(*conn_);
    EXPECT_EQ(w.exec1("SELECT roar.rollback_model()")[0].as<int>(), 1);
    w.commit();
  }
  EXPECT_DOUBLE_EQ(rows()[1][2].as<double>(), 0.8);
  EXPECT_EQ(StateOf("SELECT roar.rollback_model()"), "P0002") << "nothing earlier than model 1";
  EXPECT_EQ(StateOf("UPDATE roar.models SET active = true WHERE version = 2"), "23505")
      << "at most one active model";
  EXPECT_EQ(StateOf("SELECT roar.activate_model(99)"), "P0002");
}

TEST_F(Schema, PredictionsNameAnExistingModelAndGoWithIt) {
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha'), (2, 'mmr')");
  EXPECT_EQ(StateOf("INSERT INTO roar.predictions VALUES (7, 'knife', 'stir', 'with', 0.5, 0.5)"),
            "23503")
      << "model 7 does not exist";
  EXPECT_EQ(StateOf("INSERT INTO roar.predictions VALUES (1, 'knife', 'stir', 'with', 0.5, 0.5), "
                    "(7, 'spoon', 'stir', 'with', 0.5, 0.5)"),
            "23503")
      << "one row of the statement names a missing model: nothing is written";
  // COPY is checked the same way.
  EXPECT_EQ(StateOfCopy(9, "knife"), "23503");
  Exec("INSERT INTO roar.predictions VALUES (1, 'knife', 'stir', 'with', 0.8, 0.7), "
       "(1, 'spoon', 'cut', 'with', 0.4, 0.6), (2, 'knife', 'stir', 'with', 0.3, 0.6)");
  EXPECT_EQ(StateOf("UPDATE roar.predictions SET model_version = 8 WHERE model_version = 2"),
            "23503");
  EXPECT_EQ(StateOf("UPDATE roar.models SET version = 5 WHERE version = 1"), "23503")
      << "a model with predictions keeps its version";
  EXPECT_EQ(Predictions(1), 2);
  Exec("DELETE FROM roar.models WHERE version = 1");
  EXPECT_EQ(Predictions(1), 0) << "deleting a model deletes its predictions";
  EXPECT_EQ(Predictions(2), 1) << "and only its own";
}

TEST_F(Schema, AModelBeingWrittenToIsDeletedOnlyWithWhatWasWritten) {
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha')");
  pqxx::connection writer(info_);
  {
    pqxx::work w(writer);
    w.exec("INSERT INTO roar.predictions VALUES (1, 'knife', 'stir', 'with', 0.8, 0.7)");
    // The writer holds the model FOR KEY SHARE: a DELETE from another session
    // waits for it (lock_timeout turns the wait into an error here).
    EXPECT_EQ(StateOf("SET LOCAL lock_timeout = '200ms'; DELETE FROM roar.models WHERE version = 1"),
              "55P03");
    // A DELETE that waits goes on when the writer commits, and deletes what it wrote.
    std::string deleted;
    std::thread deleter([&] {
      deleted = SqlStateOf([&] {
        pqxx::connection c(info_);
        pqxx::work d(c);
        d.exec("DELETE FROM roar.models WHERE version = 1");
        d.commit();
      });
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    w.commit();
    deleter.join();
    EXPECT_EQ(deleted, "");
  }
  EXPECT_EQ(Predictions(), 0) << "the committed prediction went with its model";

  // The other order: a writer that waits for an uncommitted DELETE of its
  // model fails once the DELETE commits.
  Exec("INSERT INTO roar.models(version, learner) VALUES (2, 'ha')");
  pqxx::connection admin(info_);
  pqxx::work d(admin);
  d.exec("DELETE FROM roar.models WHERE version = 2");
  std::string wrote;
  std::thread late([&] {
    wrote = SqlStateOf([&] {
      pqxx::work w(writer);
      w.exec("INSERT INTO roar.predictions VALUES (2, 'knife', 'stir', 'with', 0.8, 0.7)");
      w.commit();
    });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  d.commit();
  late.join();
  EXPECT_EQ(wrote, "23503");
  EXPECT_EQ(Predictions(), 0);
}

TEST_F(Schema, ModelsAreDeletedOrRenumberedAtReadCommittedOnly) {
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha'), (2, 'ha')");
  Exec("INSERT INTO roar.predictions VALUES (1, 'knife', 'stir', 'with', 0.8, 0.7)");
  for (const std::string level : {"REPEATABLE READ", "SERIALIZABLE"}) {
    EXPECT_EQ(StateOf("SET TRANSACTION ISOLATION LEVEL " + level +
                      "; DELETE FROM roar.models WHERE version = 1"),
              "0A000")
        << level;
    EXPECT_EQ(StateOf("SET TRANSACTION ISOLATION LEVEL " + level +
                      "; UPDATE roar.models SET version = 9 WHERE version = 2"),
              "0A000")
        << level;
  }
  // TRUNCATE ... CASCADE empties the predictions as the key's cascade did.
  Exec("TRUNCATE roar.models CASCADE");
  EXPECT_EQ(Predictions(), 0);
}

TEST_F(Schema, TheAdministratorRoleWritesAndDeletesPredictions) {
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha')");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_admin; "
                    "INSERT INTO roar.predictions VALUES (1, 'knife', 'stir', 'with', 0.8, 0.7)"),
            "");
  EXPECT_EQ(StateOfCopy(1, "spoon", "roar_admin"), "");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_admin; "
                    "INSERT INTO roar.predictions VALUES (5, 'knife', 'cut', 'with', 0.8, 0.7)"),
            "23503");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_admin; DELETE FROM roar.models WHERE version = 1"), "");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_writer; "
                    "INSERT INTO roar.predictions VALUES (1, 'knife', 'cut', 'with', 0.8, 0.7)"),
            "42501")
      << "writing predictions stays an administrator's";
  EXPECT_EQ(Predictions(), 0);
}

TEST_F(Schema, EveryChangeNotifiesIncludingReplicatedRows) {
  pqxx::connection listener(info_);
  struct Receiver : pqxx::notification_receiver {
    using pqxx::notification_receiver::notification_receiver;
    void operator()(const std::string& payload, int) override { payloads.push_back(payload); }
    std::vector<std::string> payloads;
  } receiver(listener, "roar_changes");
  listener.get_notifs();
  Exec("INSERT INTO roar.objects(name) VALUES ('bowl')");
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'manual'), ('knife', 'stir', 'with', 1, 'manual')");
  Exec("INSERT INTO roar.predicates(action, role, name) VALUES ('cut', 'null', 'cutObj')");
  Exec("INSERT INTO roar.object_features(object, feature, value) VALUES ('bowl', 'mass', 0.3)");
  for (int i = 0; i < 100 && receiver.payloads.size() < 5; ++i)
    listener.await_notification(0, 50000);
  // New evidence names its cells (012), separated by U+001F.
  EXPECT_EQ(receiver.payloads,
            (std::vector<std::string>{"object:bowl",
                                      "cell:knife\x1f"
                                      "cut\x1fwith",
                                      "cell:knife\x1fstir\x1fwith", "predicates", "features:bowl"}))
      << "equal notifications of one transaction are folded";
  // Rows applied by logical replication (the apply worker runs with
  // session_replication_role = replica and fires row triggers only) notify
  // too: the new object and its evidence.
  receiver.payloads.clear();
  Exec("SET LOCAL session_replication_role = replica; "
       "INSERT INTO roar.observations(site, id, object, action, role, score, source) "
       "VALUES ('peer', 1, 'ladle', 'stir', 'with', 1, 'manual')");
  for (int i = 0; i < 100 && receiver.payloads.size() < 2; ++i)
    listener.await_notification(0, 50000);
  EXPECT_EQ(receiver.payloads,
            (std::vector<std::string>{"object:ladle", "cell:ladle\x1fstir\x1fwith"}));
}

// Collects the payloads on roar_changes of what `sql` (one transaction) does.
class Notifications {
 public:
  explicit Notifications(const std::string& info) : listener_(info), receiver_(listener_) {
    listener_.get_notifs();
  }
  // Waits for `n` payloads (or 5 s) and returns those received.
  std::vector<std::string> Take(size_t n) {
    for (int i = 0; i < 100 && receiver_.payloads.size() < n; ++i)
      listener_.await_notification(0, 50000);
    std::vector<std::string> out;
    out.swap(receiver_.payloads);
    return out;
  }

 private:
  struct Receiver : pqxx::notification_receiver {
    explicit Receiver(pqxx::connection& c) : pqxx::notification_receiver(c, "roar_changes") {}
    void operator()(const std::string& payload, int) override { payloads.push_back(payload); }
    std::vector<std::string> payloads;
  };
  pqxx::connection listener_;
  Receiver receiver_;
};

TEST_F(Schema, DeletesUpdatesAndTruncatesNotify) {
  Exec("INSERT INTO roar.objects(name) VALUES ('bowl')");
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'manual'), ('spoon', 'stir', 'with', 1, 'manual')");
  Notifications n(info_);
  Exec("DELETE FROM roar.observations WHERE object = 'knife'");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"facts:knife"}));
  Exec("DELETE FROM roar.objects WHERE name = 'bowl'");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"object:bowl"}));
  Exec("UPDATE roar.objects SET name = 'big bowl' WHERE name = 'knife'");
  auto renamed = n.Take(2);
  std::sort(renamed.begin(), renamed.end());
  EXPECT_EQ(renamed, (std::vector<std::string>{"object:big bowl", "object:knife"}));
  Exec("TRUNCATE roar.observations");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"reload"}));
  Exec("INSERT INTO roar.predicates(action, role, name) VALUES ('cut', 'null', 'cutObj')");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"predicates"}));
  Exec("TRUNCATE roar.predicates");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"reload"}));
  // One statement over more than 10,000 objects asks for a reload instead
  // of naming each.
  Exec("INSERT INTO roar.objects(name) SELECT 'o' || i FROM generate_series(1, 10001) i");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"reload:object:10001"}));
}

TEST_F(Schema, AStatementOfMoreThan10000RowsNamesItsObjectsInstead) {
  Exec("INSERT INTO roar.actions(name) SELECT 'a' || i FROM generate_series(1, 10001) i");
  Notifications n(info_);
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "SELECT 'knife', 'a' || i, 'with', 1, 'execution' FROM generate_series(1, 10001) i");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"facts:knife"}));
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "SELECT 'knife', 'a' || i, 'with', 1, 'execution' FROM generate_series(1, 10000) i");
  EXPECT_EQ(n.Take(10000).size(), 10000u) << "up to 10,000 cells are named each";
}

// roar.current_evidence_of_cells (012) gives the view's rows of the cells it
// is asked for: newest statement per site and source, executions folded.
TEST_F(Schema, CurrentEvidenceOfCellsEqualsTheView) {
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source, observed_at) VALUES "
      "('knife', 'cut', 'with', 0.2, 'manual', now() - interval '2 hours'),"
      "('knife', 'cut', 'with', 0.9, 'manual', now() - interval '1 hour'),"
      "('knife', 'cut', 'with', 0.7, 'domain', now()),"
      "('knife', 'cut', 'with', 1, 'execution', now()),"
      "('knife', 'cut', 'with', 0, 'execution', now()),"
      "('knife', 'stir', 'with', 0.4, 'manual', now()),"
      "('spoon', 'stir', 'with', 1, 'execution', now()),"
      "('spoon', 'cut', 'with', 0.6, 'text', now())");
  Exec(
      "SET LOCAL session_replication_role = replica; "
      "INSERT INTO roar.observations(site, id, object, action, role, score, source) "
      "VALUES ('peer', 1, 'knife', 'cut', 'with', 0.1, 'manual')");
  const std::string cells =
      "ARRAY['knife', 'spoon', 'spoon', 'knife', 'knife'], "
      "ARRAY['cut', 'stir', 'null', 'stir', 'cut'], ARRAY['with', 'with', 'with', 'with', 'with']";
  auto rows = [&](const std::string& sql) {
    pqxx::work w(*conn_);
    std::vector<std::string> out;
    for (const auto& r : w.exec(sql)) {
      std::string line;
      for (const auto& f : r) line += std::string(f.c_str()) + "|";
      out.push_back(line);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  const std::string columns =
      "SELECT object, action, role, source, score, weight, mean_square, observations, "
      "observed_at FROM ";
  auto of_cells = rows(columns + "roar.current_evidence_of_cells(" + cells + ")");
  auto of_view = rows(columns +
                      "roar.current_evidence WHERE (object, action, role) IN "
                      "(SELECT * FROM unnest(" +
                      cells + "))");
  EXPECT_EQ(of_cells.size(), 6u) << "knife cut (named twice, its rows once): two sites' "
                                    "manual, domain, executions; knife stir; spoon stir; no row "
                                    "for spoon null";
  EXPECT_EQ(of_cells, of_view);
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_reader; SELECT * FROM roar.current_evidence_of_cells(" +
                    cells + ")"),
            "")
      << "the read model's role reads through it (it runs with the caller's rights)";
}

TEST_F(Schema, PredictionsOfTheActiveModelNotify) {
  Exec("INSERT INTO roar.models(version, learner) VALUES (1, 'ha'), (2, 'ha')");
  Exec("SELECT roar.activate_model(1)");
  Notifications n(info_);
  // A candidate's predictions are not served: nothing to say.
  Exec("INSERT INTO roar.predictions VALUES (2, 'knife', 'stir', 'with', 0.8, 0.7)");
  Exec("INSERT INTO roar.predictions VALUES (1, 'spoon', 'stir', 'with', 0.8, 0.7)");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"predictions:spoon"}));
  Exec("UPDATE roar.predictions SET score = 0.1 WHERE object = 'spoon'");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"predictions:spoon"}));
  Exec("DELETE FROM roar.predictions WHERE object = 'spoon'");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"predictions:spoon"}));
  Exec("INSERT INTO roar.models(version, learner, active) VALUES (3, 'ha', false)");
  Exec("UPDATE roar.models SET active = false WHERE version = 1");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"models"}));
  Exec("INSERT INTO roar.models(version, learner, active) VALUES (4, 'ha', true)");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"models"}));
  Exec("TRUNCATE roar.predictions");
  EXPECT_EQ(n.Take(1), (std::vector<std::string>{"reload"}));
}

TEST_F(Schema, RolesHaveLeastPrivilege) {
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_reader; "
                    "INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('knife', 'cut', 'with', 1, 'manual')"),
            "42501");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_writer; "
                    "INSERT INTO roar.observations(object, action, role, score, source) "
                    "VALUES ('knife', 'cut', 'with', 1, 'manual')"),
            "");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_writer; INSERT INTO roar.models(learner) VALUES ('ha')"),
            "42501");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_writer; DELETE FROM roar.observations"), "42501");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_admin; INSERT INTO roar.models(learner) VALUES ('ha')"),
            "");
  EXPECT_EQ(StateOf("SET LOCAL ROLE roar_reader; SELECT count(*) FROM roar.affordances"), "");
}

TEST_F(Schema, TheSiteNameIsSetOnceAndThenChecked) {
  ROAR_ASSERT_OK(ConfigureSite(info_, "lab-kitchen"));
  Exec(
      "INSERT INTO roar.observations(object, action, role, score, source) "
      "VALUES ('knife', 'cut', 'with', 1, 'manual')");
  {
    pqxx::work w(*conn_);
    EXPECT_EQ(w.exec1("SELECT site FROM roar.observations")[0].as<std::string>(), "lab-kitchen");
  }
  ROAR_EXPECT_OK(ConfigureSite(info_, "lab-kitchen"));
  absl::Status other = ConfigureSite(info_, "lab-garage");
  EXPECT_EQ(other.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(other.message().find("lab-kitchen"), std::string::npos) << other;
  EXPECT_EQ(ConfigureSite(info_, "has space").code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace roar::server
