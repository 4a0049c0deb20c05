// Semantic Event Chains: text forms, extraction from contact graphs, similarity.
#include "roar/exec/sec.h"

#include <algorithm>
#include <numeric>

#include "absl/strings/str_cat.h"

namespace roar::exec {
namespace {

constexpr std::array<std::string_view, kRoleCount> kRoleNames = {"manipulator", "primary",
                                                                 "secondary", "support"};

bool EntryMatches(Relation a, Relation b) {
  return a == b || a == Relation::kAny || b == Relation::kAny;
}

// The row of the unordered role pair {a, b}.
int RowOf(Role a, Role b) {
  for (int r = 0; r < kPairCount; ++r) {
    if ((kRowRoles[r][0] == a && kRowRoles[r][1] == b) ||
        (kRowRoles[r][0] == b && kRowRoles[r][1] == a)) {
      return r;
    }
  }
  return -1;
}

// Row similarity after Aksoy et al.: the shorter row slides along the longer one; the best
// count of equal entries over the longer length.
double RowSimilarity(const Sec& a, int row_a, const Sec& b, int row_b) {
  const Sec& longer = a.columns() >= b.columns() ? a : b;
  const Sec& shorter = a.columns() >= b.columns() ? b : a;
  int row_long = a.columns() >= b.columns() ? row_a : row_b;
  int row_short = a.columns() >= b.columns() ? row_b : row_a;
  int n = longer.columns(), m = shorter.columns();
  if (n == 0) return 1.0;
  int best = 0;
  for (int shift = 0; shift + m <= n; ++shift) {
    int equal = 0;
    for (int c = 0; c < m; ++c) {
      equal += EntryMatches(longer.at(row_long, shift + c), shorter.at(row_short, c)) ? 1 : 0;
    }
    best = std::max(best, equal);
  }
  return static_cast<double>(best) / n;
}

// Longest common subsequence of the column sequences of `a` and `b` (with b's rows mapped by
// `row_map`), over the longer length.
double ColumnSimilarity(const Sec& a, const Sec& b, const std::array<int, kPairCount>& row_map) {
  int n = a.columns(), m = b.columns();
  if (std::max(n, m) == 0) return 1.0;
  std::vector<std::vector<int>> lcs(n + 1, std::vector<int>(m + 1, 0));
  for (int i = 1; i <= n; ++i) {
    for (int j = 1; j <= m; ++j) {
      bool same = true;
      for (int r = 0; r < kPairCount && same; ++r) {
        same = EntryMatches(a.at(r, i - 1), b.at(row_map[r], j - 1));
      }
      lcs[i][j] = same ? lcs[i - 1][j - 1] + 1 : std::max(lcs[i - 1][j], lcs[i][j - 1]);
    }
  }
  return static_cast<double>(lcs[n][m]) / std::max(n, m);
}

}  // namespace

std::string_view RoleName(Role role) { return kRoleNames[static_cast<int>(role)]; }

absl::StatusOr<Role> ParseRole(std::string_view name) {
  for (int i = 0; i < kRoleCount; ++i) {
    if (kRoleNames[i] == name) return static_cast<Role>(i);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown role '", std::string(name),
                   "' (expected manipulator, primary, secondary or support)"));
}

std::string RowName(int row) {
  return absl::StrCat(std::string(RoleName(kRowRoles[row][0])), "-",
                      std::string(RoleName(kRowRoles[row][1])));
}

absl::StatusOr<int> ParseRowName(std::string_view name) {
  for (int r = 0; r < kPairCount; ++r) {
    if (RowName(r) == name) return r;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown SEC row '", std::string(name),
                   "' (expected manipulator-primary, manipulator-secondary, manipulator-support, "
                   "primary-secondary, primary-support or secondary-support)"));
}

char RelationChar(Relation r) {
  switch (r) {
    case Relation::kNotTouching:
      return 'N';
    case Relation::kTouching:
      return 'T';
    case Relation::kAbsent:
      return 'A';
    case Relation::kAny:
      return '*';
  }
  return '?';
}

absl::StatusOr<Relation> ParseRelation(char c) {
  switch (c) {
    case 'N':
      return Relation::kNotTouching;
    case 'T':
      return Relation::kTouching;
    case 'A':
      return Relation::kAbsent;
    case '*':
      return Relation::kAny;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("'", std::string(1, c), "' is not a relation (expected N, T, A or *)"));
}

std::string RelationsString(const Relations& relations) {
  std::string out;
  for (Relation r : relations) out += RelationChar(r);
  return out;
}

bool RelationsMatch(const Relations& expected, const Relations& observed) {
  return MismatchedRows(expected, observed).empty();
}

std::vector<int> MismatchedRows(const Relations& expected, const Relations& observed) {
  std::vector<int> rows;
  for (int r = 0; r < kPairCount; ++r) {
    if (!EntryMatches(expected[r], observed[r])) rows.push_back(r);
  }
  return rows;
}

Sec::Sec(std::vector<Relations> columns) : columns_(std::move(columns)) {}

absl::StatusOr<Sec> Sec::FromRows(const std::array<std::string, kPairCount>& rows) {
  size_t n = rows[0].size();
  if (n == 0) return absl::InvalidArgumentError("a SEC has at least one column");
  std::vector<Relations> columns(n);
  for (int r = 0; r < kPairCount; ++r) {
    if (rows[r].size() != n) {
      return absl::InvalidArgumentError(
          absl::StrCat("row ", RowName(r), " has ", rows[r].size(), " columns, expected ", n));
    }
    for (size_t c = 0; c < n; ++c) {
      auto rel = ParseRelation(rows[r][c]);
      if (!rel.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("row ", RowName(r), ", column ", c + 1, ": ", rel.status().message()));
      }
      columns[c][r] = *rel;
    }
  }
  return Sec(std::move(columns));
}

std::string Sec::RowString(int row) const {
  std::string out;
  for (const auto& col : columns_) out += RelationChar(col[row]);
  return out;
}

std::string Sec::ToString() const {
  std::string out;
  for (int r = 0; r < kPairCount; ++r) {
    std::string name = RowName(r);
    name.resize(24, ' ');
    out += name;
    for (const auto& col : columns_)
      absl::StrAppend(&out, " ", std::string(1, RelationChar(col[r])));
    out += "\n";
  }
  return out;
}

Sec ExtractSec(std::span<const ContactGraph> graphs, double min_duration) {
  std::vector<Relations> columns;
  size_t i = 0;
  while (i < graphs.size()) {
    // The run of identical graphs starting at i.
    size_t j = i + 1;
    while (j < graphs.size() && graphs[j].relations == graphs[i].relations) ++j;
    double end = j < graphs.size() ? graphs[j].time : graphs.back().time;
    bool lasting = columns.empty() || j == graphs.size() || end - graphs[i].time >= min_duration;
    if (lasting && (columns.empty() || columns.back() != graphs[i].relations)) {
      columns.push_back(graphs[i].relations);
    }
    i = j;
  }
  return Sec(std::move(columns));
}

SecSimilarity CompareSecs(const Sec& a, const Sec& b) {
  SecSimilarity best;
  best.total = -1;
  double aligned = 0;
  // The manipulator is known to the observer; the other three roles may be permuted.
  std::array<Role, 3> others = {Role::kPrimary, Role::kSecondary, Role::kSupport};
  std::array<int, 3> perm = {0, 1, 2};
  do {
    std::array<Role, kRoleCount> map{};
    map[0] = Role::kManipulator;
    for (int k = 0; k < 3; ++k) map[k + 1] = others[perm[k]];
    std::array<int, kPairCount> row_map{};
    for (int r = 0; r < kPairCount; ++r) {
      row_map[r] =
          RowOf(map[static_cast<int>(kRowRoles[r][0])], map[static_cast<int>(kRowRoles[r][1])]);
    }
    SecSimilarity s;
    for (int r = 0; r < kPairCount; ++r) s.spatial += RowSimilarity(a, r, b, row_map[r]);
    s.spatial /= kPairCount;
    s.temporal = ColumnSimilarity(a, b, row_map);
    s.total = 0.5 * (s.spatial + s.temporal);
    // The first permutation is the identity.
    if (perm == std::array<int, 3>{0, 1, 2}) aligned = s.total;
    if (s.total > best.total) best = s;
  } while (std::next_permutation(perm.begin(), perm.end()));
  best.aligned = aligned;
  return best;
}

}  // namespace roar::exec
