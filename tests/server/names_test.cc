// Names: one rule for the server and the schema, counted in characters;
// control and invisible characters refused with the field named; a name
// stored under an earlier rule still readable. Real server, real PostgreSQL.
#include <pqxx/pqxx>
#include <string>
#include <vector>

#include "roar/client/client.h"
#include "roar_testing.h"
#include "read/validation.h"

namespace roar::server {
namespace {
using roar::testing::FreshDatabase;
using roar::testing::OneObservation;
using roar::testing::WaitFor;

std::string Repeat(const std::string& s, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += s;
  return out;
}

class Names : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = roar::testing::StartServer(db_);
    ASSERT_NE(server_, nullptr);
    client_ = std::make_unique<Client>(ClientOptions{.address = server_->address()});
  }
  std::string db_ = FreshDatabase();
  std::unique_ptr<Server> server_;
  std::unique_ptr<Client> client_;
};

TEST_F(Names, AreCountedInCharactersNotBytes) {
  const std::string four_byte = "\xF0\x9F\x8D\x85";  // U+1F345, a tomato
  ROAR_ASSERT_OK(client_->Observe(OneObservation(Repeat(four_byte, 200))));
  ROAR_ASSERT_OK(client_->Observe(OneObservation(Repeat("\xC3\xA9", 150))));  // 150 × é
  auto refused = client_->Observe(OneObservation(Repeat(four_byte, 201)));
  ASSERT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("observations[0].object"), std::string::npos)
      << refused.status();
  EXPECT_NE(refused.status().message().find("201 characters"), std::string::npos)
      << refused.status();
  // Both stored names are usable in reads (once the read model has them).
  v1::ScoreRelationsRequest score;
  auto* cell = score.add_cells();
  cell->set_object(Repeat("\xC3\xA9", 150));
  cell->set_action("cut");
  cell->set_role("with");
  EXPECT_TRUE(WaitFor([&] {
    auto scored = client_->ScoreRelations(score);
    return scored.ok() && scored->scores(0).provenance() == v1::PROVENANCE_KNOWN;
  }));
  EXPECT_TRUE(client_->GetAffordances(Repeat(four_byte, 200)).ok());
}

TEST_F(Names, ControlAndInvisibleCharactersAreRefusedWithTheFieldNamed) {
  struct Case {
    std::string name, code;
  };
  const std::vector<Case> cases = {
      {"knife\xE2\x80\xAE", "U+202E"},    // right-to-left override
      {"\xEF\xBB\xBFknife", "U+FEFF"},    // a leading byte-order mark
      {"kn\xC2\x85ife", "U+0085"},        // C1 control (next line)
      {"kn\xE2\x80\x8B" "ife", "U+200B"},  // zero-width space
      {"kn\tife", "U+0009"},
  };
  for (const Case& c : cases) {
    v1::ObserveRequest req = OneObservation("bowl");
    req.mutable_observations(0)->set_role(c.name);
    auto r = client_->Observe(req);
    ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << c.code;
    EXPECT_NE(r.status().message().find("observations[0].role"), std::string::npos)
        << r.status();
    EXPECT_NE(r.status().message().find(c.code), std::string::npos) << r.status();
  }
  // Nothing was written.
  EXPECT_EQ(client_->GetAffordances("bowl").status().code(), absl::StatusCode::kNotFound);
}

TEST_F(Names, TheServerAndTheSchemaGiveTheSameAnswer) {
  const std::vector<std::string> names = {
      "knife", "cutting board", "Messer", "\xC3\xA9", Repeat("a", 200), Repeat("a", 201),
      Repeat("\xC3\xA9", 200), Repeat("\xC3\xA9", 201), " knife", "knife ", "\xC2\xA0knife",
      "kn\x7f" "ife", "kn\xC2\x9F" "ife", "kn\xC2\xA0" "ife", "kn\xC2\xAD" "ife",
      "kn\xE2\x80\x8C" "ife", "kn\xE2\x80\xA8" "ife", "kn\xE2\x81\xA0" "ife", "kn\xE2\x81\xA6" "ife",
      "kn\xEF\xBF\xB9" "ife", "kn\xF3\xA0\x80\x81" "ife", "kn\xF0\x9D\x85\xB3" "ife",
      "\xE4\xB8\xAD\xE6\x96\x87", "kn\x01" "ife", "a\nb", "x"};
  pqxx::connection c(db_);
  for (const std::string& name : names) {
    const bool server_ok = CheckName("name", name).ok();
    bool schema_ok = true;
    try {
      pqxx::work w(c);
      w.exec_params("SELECT $1::roar.name", name);
    } catch (const pqxx::sql_error&) {
      schema_ok = false;
    }
    EXPECT_EQ(server_ok, schema_ok) << "'" << name << "' (" << name.size() << " bytes): server "
                                    << CheckName("name", name);
  }
  // Not UTF-8: PostgreSQL's encoding refuses it, the server as well.
  EXPECT_EQ(CheckName("name", "kn\xFFife").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CheckName("name", "\xC0\xAF").code(), absl::StatusCode::kInvalidArgument);  // overlong
  EXPECT_EQ(CheckName("name", "\xED\xA0\x80").code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(Names, ANameStoredUnderAnEarlierRuleIsStillReadable) {
  // A name the current rule refuses, stored as a database of an earlier
  // version could hold it (the domain's check is NOT VALID for old rows).
  const std::string odd = "zero\xE2\x80\x8Bwidth";
  auto sql = roar::testing::Psql(db_, R"sql(
DO $$
DECLARE def text;
BEGIN
  SELECT pg_get_constraintdef(oid) INTO def FROM pg_constraint
   WHERE conname = 'name_valid' AND contypid = 'roar.name'::regtype;
  ALTER DOMAIN roar.name DROP CONSTRAINT name_valid;
  INSERT INTO roar.objects(name) VALUES (E'zero\u200Bwidth');
  INSERT INTO roar.actions(name) VALUES ('cut') ON CONFLICT DO NOTHING;
  INSERT INTO roar.roles(name) VALUES ('with') ON CONFLICT DO NOTHING;
  INSERT INTO roar.observations(object, action, role, score, source)
    VALUES (E'zero\u200Bwidth', 'cut', 'with', 1, 'manual');
  EXECUTE 'ALTER DOMAIN roar.name ADD CONSTRAINT name_valid ' || def;
END $$;)sql");
  ASSERT_EQ(sql.exit_code, 0) << sql.err;
  ASSERT_TRUE(WaitFor([&] { return client_->GetAffordances(odd).ok(); }));
  v1::ScoreRelationsRequest score;
  auto* cell = score.add_cells();
  cell->set_object(odd);
  cell->set_action("cut");
  cell->set_role("with");
  auto scored = client_->ScoreRelations(score);
  ROAR_ASSERT_OK(scored);
  EXPECT_EQ(scored->scores(0).provenance(), v1::PROVENANCE_KNOWN);
  // New names follow the current rule.
  EXPECT_EQ(client_->Observe(OneObservation("new\xE2\x80\x8Bname")).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace roar::server
