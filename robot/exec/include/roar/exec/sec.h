// Semantic Event Chains (SECs): touching relations between the roles of a manipulation over the
// moments they change, their extraction from contact graphs and their similarity.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace roar::exec {

// The roles of the objects of a manipulation (paper, Sec. II-C): the manipulator (the hand),
// the primary object it moves, the secondary object the primary acts on, and the support.
enum class Role : uint8_t { kManipulator, kPrimary, kSecondary, kSupport };

// Number of roles, and of role pairs (SEC rows).
inline constexpr int kRoleCount = 4;
inline constexpr int kPairCount = 6;

// The two roles of each SEC row, in row order: M-P, M-S, M-U, P-S, P-U, S-U.
inline constexpr std::array<std::array<Role, 2>, kPairCount> kRowRoles = {{
    {Role::kManipulator, Role::kPrimary},
    {Role::kManipulator, Role::kSecondary},
    {Role::kManipulator, Role::kSupport},
    {Role::kPrimary, Role::kSecondary},
    {Role::kPrimary, Role::kSupport},
    {Role::kSecondary, Role::kSupport},
}};

// Lower-case role name ("manipulator", "primary", "secondary", "support").
std::string_view RoleName(Role role);
// The role with this name; INVALID_ARGUMENT otherwise.
absl::StatusOr<Role> ParseRole(std::string_view name);
// Row name, e.g. "primary-support".
std::string RowName(int row);
// The row of a row name; INVALID_ARGUMENT otherwise.
absl::StatusOr<int> ParseRowName(std::string_view name);

// One SEC entry: N (not touching), T (touching), A (absent: an object of the pair is not there)
// or a don't-care (written '*') that matches anything.
enum class Relation : uint8_t { kNotTouching, kTouching, kAbsent, kAny };

// 'N', 'T', 'A' or '*'.
char RelationChar(Relation r);
// The relation written as c; INVALID_ARGUMENT otherwise.
absl::StatusOr<Relation> ParseRelation(char c);

// The relations of the six role pairs at one moment: a contact graph over the roles, or one
// SEC column.
using Relations = std::array<Relation, kPairCount>;

// The six entries as a string in row order, e.g. "NNNNTT".
std::string RelationsString(const Relations& relations);
// True if every row of `observed` equals `expected`'s, don't-cares matching anything.
bool RelationsMatch(const Relations& expected, const Relations& observed);
// The rows where `observed` does not match `expected`.
std::vector<int> MismatchedRows(const Relations& expected, const Relations& observed);

// A contact graph at a time (seconds): the observation SECs are extracted from.
struct ContactGraph {
  // Seconds, and the relations of the role pairs then.
  double time = 0;
  Relations relations{};
};

// A Semantic Event Chain: six rows (role pairs) by columns (the moments a relation changes).
class Sec {
 public:
  Sec() = default;
  // A SEC from its columns (at least one).
  explicit Sec(std::vector<Relations> columns);
  // A SEC from its six rows written as strings of equal length ("NTTTN", ...), row order as
  // kRowRoles. INVALID_ARGUMENT names the row and character when malformed.
  static absl::StatusOr<Sec> FromRows(const std::array<std::string, kPairCount>& rows);

  // Number of columns.
  int columns() const { return static_cast<int>(columns_.size()); }
  // Column c (0-based).
  const Relations& column(int c) const { return columns_[c]; }
  // Entry of row r in column c.
  Relation at(int row, int c) const { return columns_[c][row]; }
  // Row r as a string ("NTTTN").
  std::string RowString(int row) const;
  // A multi-line table: one line per row, "primary-support    T T N N N".
  std::string ToString() const;
  bool operator==(const Sec& other) const = default;

 private:
  std::vector<Relations> columns_;
};

// Extracts a SEC from time-stamped contact graphs: the first graph and every graph where a
// relation changed become columns. A change that does not last `min_duration` seconds (contact
// chatter) is ignored. Empty input gives an empty SEC.
Sec ExtractSec(std::span<const ContactGraph> graphs, double min_duration = 0.0);

// Similarity of two SECs in [0, 1], after Aksoy et al. (2011), "Learning the semantics of
// object-action relations by observation": `spatial` compares rows (best shift of each row
// against its counterpart), `temporal` compares the column sequences (longest common
// subsequence); rows are put into correspondence over every permutation of the roles, since an
// observer does not know which object played which role. `total` is their mean. `aligned` is
// the total with the roles as they are labelled (no permutation): it tells apart chains that
// are the same up to renaming roles, as putting on and taking down are (the source of one is
// the destination of the other).
struct SecSimilarity {
  double spatial = 0;
  double temporal = 0;
  double total = 0;
  double aligned = 0;
};
SecSimilarity CompareSecs(const Sec& a, const Sec& b);

}  // namespace roar::exec
