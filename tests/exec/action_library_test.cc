// Tests of the action library: the built-in actions, loading a directory (adding an action is
// adding a file), errors naming the file and field, action calls, recognition of library SECs.
#include "roar/exec/action_library.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "roar_testing_core.h"

namespace roar::exec {
namespace {

constexpr const char* kPush = R"({
  "action": "push",
  "parameters": ["obj", "on"],
  "roles": {"manipulator": "category:manipulator", "primary": "obj", "support": "on"},
  "sec": {
    "manipulator-primary": "NTN", "manipulator-secondary": "AAA", "manipulator-support": "NNN",
    "primary-secondary": "AAA", "primary-support": "TTT", "secondary-support": "AAA"
  },
  "demos": {"line": [[0, 0, 0, 0], [0.5, 0.05, 0, 0], [1, 0.1, 0, 0]]},
  "transitions": [
    {"primitives": [
      {"name": "approach", "type": "move", "expect": "until", "demo": "line", "duration": 1,
       "goal": {"role": "primary", "at": "center"}}]},
    {"primitives": [
      {"name": "back", "type": "move", "expect": "through", "demo": "line", "duration": 1,
       "goal": {"role": "manipulator", "offset": [-0.1, 0, 0]}}]}
  ]
})";

TEST(ActionLibrary, BuiltInLibraryHasTheNineActionsOfTableOne) {
  auto lib = ActionLibrary::Load();
  ROAR_ASSERT_OK(lib);
  std::vector<std::string> names;
  for (const auto* a : lib->actions()) names.push_back(a->name);
  EXPECT_EQ(names, (std::vector<std::string>{"cut", "drop", "pick_place", "poke", "pour", "push",
                                             "put_in", "stir", "take_down"}));

  const ActionDefinition* cut = lib->Find("cut");
  ASSERT_NE(cut, nullptr);
  EXPECT_EQ(cut->parameters, (std::vector<std::string>{"obj", "with", "on"}));
  // cut(obj, with, on): primary = with, secondary = obj, support = on; the hand manipulates.
  EXPECT_EQ(cut->roles[static_cast<int>(Role::kPrimary)].parameter, 1);
  EXPECT_EQ(cut->roles[static_cast<int>(Role::kSecondary)].parameter, 0);
  EXPECT_EQ(cut->roles[static_cast<int>(Role::kSupport)].parameter, 2);
  EXPECT_EQ(cut->roles[static_cast<int>(Role::kManipulator)].category, "manipulator");
  // Three slices: on the cucumber, through to the board, off the board, out, each time.
  EXPECT_EQ(cut->sec.columns(), 15);
  EXPECT_EQ(static_cast<int>(cut->transitions.size()), cut->sec.columns() - 1);

  const ActionDefinition* pick = lib->Find("pick_place");
  ASSERT_NE(pick, nullptr);
  EXPECT_EQ(pick->sec.RowString(0), "NTTTN");
  EXPECT_EQ(pick->roles[static_cast<int>(Role::kManipulator)].parameter, 1);
  EXPECT_EQ(pick->transitions[0].back().type, PrimitiveType::kGrasp);
  EXPECT_EQ(pick->transitions[2].back().expect, Expect::kUntil);
  EXPECT_EQ(lib->Find("juggle"), nullptr);
  // What each parameter's object is relied on for, as ROAR and the planning domain name it.
  ASSERT_EQ(pick->affordances.size(), 4u);
  EXPECT_EQ(pick->affordances[0]->action, "pick place");
  EXPECT_EQ(pick->affordances[0]->role, "null");
  EXPECT_EQ(pick->affordances[0]->predicate, "PPObj");
  EXPECT_FALSE(pick->affordances[1].has_value());  // the hand
  EXPECT_EQ(pick->affordances[3]->predicate, "PPto");
  EXPECT_EQ(cut->affordances[1]->predicate, "cutWith");
  EXPECT_EQ(cut->affordances[2]->predicate, "cutOn");
  // Pouring turns the bottle about its spout; stirring turns the stirrer's tool end down.
  const ActionDefinition* pour = lib->Find("pour");
  ASSERT_NE(pour, nullptr);
  ASSERT_TRUE(pour->transitions[1].back().tilt.has_value());
  EXPECT_NEAR(pour->transitions[1].back().tilt->angle, -105 * M_PI / 180, 1e-9);
  EXPECT_TRUE(lib->Find("stir")->transitions[2][0].tilt->tool_down);
  EXPECT_EQ(lib->Find("push")->transitions[0][0].type, PrimitiveType::kClose);
  // Each slice must part the cucumber: the cut's slices require the secondary to come apart.
  int parting = 0;
  for (const auto& t : cut->transitions) {
    for (const auto& p : t) {
      if (p.parts) {
        EXPECT_EQ(*p.parts, Role::kSecondary);
        EXPECT_EQ(p.name, "slice");
        ++parting;
      }
    }
  }
  EXPECT_EQ(parting, 3);
}

TEST(ActionLibrary, TheSourceFilesMatchTheBuiltInCopies) {
  auto built_in = ActionLibrary::Load();
  auto from_dir = ActionLibrary::Load(ROAR_ACTIONS_SOURCE_DIR);
  ROAR_ASSERT_OK(built_in);
  ROAR_ASSERT_OK(from_dir);
  ASSERT_EQ(built_in->actions().size(), from_dir->actions().size());
  for (const auto* a : built_in->actions()) {
    ASSERT_NE(from_dir->Find(a->name), nullptr) << a->name;
    EXPECT_EQ(from_dir->Find(a->name)->sec, a->sec);
  }
}

TEST(ActionLibrary, AddingAnActionIsAddingAFile) {
  roar::testing::TempDir dir;
  std::ofstream(dir.path() / "push.action.json") << kPush;
  std::ofstream(dir.path() / "notes.txt") << "not an action";
  auto lib = ActionLibrary::Load(dir.path().string());
  ROAR_ASSERT_OK(lib);
  ASSERT_EQ(lib->actions().size(), 1u);
  const ActionDefinition* push = lib->Find("push");
  ASSERT_NE(push, nullptr);
  EXPECT_FALSE(push->roles[static_cast<int>(Role::kSecondary)].bound());
  EXPECT_EQ(push->sec.RowString(3), "AAA");
  EXPECT_EQ(push->transitions[1][0].goal.offset[0], -0.1);
  // The same action twice is refused.
  std::ofstream(dir.path() / "push2.action.json") << kPush;
  EXPECT_EQ(ActionLibrary::Load(dir.path().string()).status().code(),
            absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(ActionLibrary::Load((dir.path() / "none").string()).status().code(),
            absl::StatusCode::kNotFound);
}

void ExpectError(std::string text, const std::string& from, const std::string& to,
                 const std::string& where, const std::string& what) {
  size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  auto a = ParseAction(text, "push.action.json");
  ASSERT_FALSE(a.ok()) << to;
  EXPECT_EQ(a.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(a.status().message().find("push.action.json"), std::string::npos) << a.status();
  EXPECT_NE(a.status().message().find(where), std::string::npos) << a.status();
  EXPECT_NE(a.status().message().find(what), std::string::npos) << a.status();
}

TEST(ActionLibrary, ErrorsNameTheFileTheFieldAndWhatWasExpected) {
  ROAR_EXPECT_OK(ParseAction(kPush, "push.action.json"));
  ExpectError(kPush, "\"primary\": \"obj\"", "\"primary\": \"thing\"", "roles.primary",
              "'thing' is not a parameter");
  ExpectError(kPush, "\"primary-support\": \"TTT\"", "\"primary-support\": \"TTX\"", "sec",
              "primary-support, column 3");
  ExpectError(kPush, "\"type\": \"move\", \"expect\": \"until\"",
              "\"type\": \"fly\", \"expect\": \"until\"", "transitions[0].primitives[0].type",
              "unknown primitive type 'fly'");
  ExpectError(kPush, "\"expect\": \"until\"", "\"expect\": \"stay\"", "transitions[0]",
              "exactly one primitive");
  ExpectError(kPush,
              "\"demo\": \"line\", \"duration\": 1,\n       \"goal\": {\"role\": \"primary\"",
              "\"demo\": \"wave\", \"duration\": 1,\n       \"goal\": {\"role\": \"primary\"",
              "transitions[0].primitives[0].demo", "no demonstration 'wave'");
  ExpectError(kPush, "\"at\": \"center\"", "\"at\": \"middle\"", "goal.at",
              "unknown anchor 'middle'");
  ExpectError(kPush, "\"expect\": \"until\"", "\"expect\": \"until\", \"parts\": \"hand\"",
              "transitions[0].primitives[0].parts", "expected the role an until or through");
  ExpectError(kPush, "\"manipulator-primary\": \"NTN\", ", "", "sec",
              "missing row manipulator-primary");
  ExpectError(kPush, "\"action\": \"push\",", "\"action\": \"push\" ",
              "push.action.json:3:", "invalid JSON: syntax error");
}

TEST(ActionLibrary, ParsesActionCalls) {
  auto call = ParseActionCall(" cut( cucumber, knife ,board ) ");
  ROAR_ASSERT_OK(call);
  EXPECT_EQ(call->name, "cut");
  EXPECT_EQ(call->arguments, (std::vector<std::string>{"cucumber", "knife", "board"}));
  EXPECT_EQ(call->ToString(), "cut(cucumber,knife,board)");
  EXPECT_TRUE(ParseActionCall("wait()").ok());
  for (const char* bad : {"cut", "cut(a,,b)", "(a)", "cut(a b)", "cut(a"}) {
    EXPECT_EQ(ParseActionCall(bad).status().code(), absl::StatusCode::kInvalidArgument) << bad;
  }
}

TEST(ActionLibrary, RecognisesEachLibrarySecAsItsOwnAction) {
  auto lib = ActionLibrary::Load();
  ROAR_ASSERT_OK(lib);
  for (const auto* a : lib->actions()) {
    auto rec = Recognize(a->sec, *lib);
    ROAR_ASSERT_OK(rec);
    EXPECT_EQ(rec->action, a->name);
    EXPECT_DOUBLE_EQ(rec->similarity.total, 1.0);
    EXPECT_EQ(rec->scores.size(), 9u);
  }
  EXPECT_EQ(Recognize(lib->Find("cut")->sec, ActionLibrary()).status().code(),
            absl::StatusCode::kNotFound);
}

TEST(ActionLibrary, ChainsEqualUpToRenamingRolesGoToTheActionWhoseRolesMatch) {
  auto lib = ActionLibrary::Load();
  ROAR_ASSERT_OK(lib);
  // Taking down is putting on with the source and the destination exchanged.
  const Sec& take_down = lib->Find("take_down")->sec;
  SecSimilarity to_pick = CompareSecs(take_down, lib->Find("pick_place")->sec);
  EXPECT_DOUBLE_EQ(to_pick.total, 1.0);
  EXPECT_LT(to_pick.aligned, 1.0);
  EXPECT_DOUBLE_EQ(CompareSecs(take_down, take_down).aligned, 1.0);
  EXPECT_EQ(Recognize(take_down, *lib)->action, "take_down");
  EXPECT_EQ(Recognize(lib->Find("pick_place")->sec, *lib)->action, "pick_place");
}

}  // namespace
}  // namespace roar::exec
