// Object symmetries of a task, for searching the states up to symmetry
// (orbit search; Pochter, Zohar and Rosenschein 2011, Domshlak, Katz and
// Shleyfman 2012). Two objects are interchangeable when swapping their names
// everywhere leaves the initial state (facts and function values, e.g.
// costs), the goal and the domain unchanged (no domain constant is either
// of them): the balls of gripper, the sandwiches, trays and the gluten-free
// portions of child-snack. Such swaps map plans to plans of the same cost,
// so a search may store one state of each set of states the swaps connect,
// and a state whose objects are a permutation of a stored one's is a
// duplicate.
//
// The states stored are representatives found greedily, class by class:
// the members of a class are sorted by the facts they hold (when no fact
// names two members of one class), or else the swaps of neighbouring
// members are applied while each makes the state lexicographically larger;
// a few rounds over the classes, until nothing moves. Symmetric states may
// get different representatives (then both are stored, as without
// symmetry), but a representative is always symmetric to its state, which
// keeps the search sound and complete; plans are mapped back to the real
// objects when they are extracted.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "roar/planner/task.h"

namespace roar::planner {

// Not safe for concurrent use (Canonicalize keeps scratch space): one per search.
class StateSymmetries {
 public:
  // No symmetries: Canonicalize changes nothing.
  StateSymmetries() = default;

  // Finds the interchangeable objects of `task` and the swaps of its facts
  // they induce. A task with artificial operators (a disjunctive goal) gets
  // none. `max_checks` bounds the pairs of objects compared (a task with
  // many objects that are alike but not interchangeable gets fewer classes).
  static StateSymmetries Find(const Task& task, int64_t max_checks = 2'000'000);

  bool empty() const { return classes_.empty(); }
  // The swaps of neighbouring members of a class that move some fact
  // (members - 1 per class): the group the representatives are taken in.
  int num_generators() const { return static_cast<int>(generators_.size()); }
  // Objects that belong to a class of two or more.
  int symmetric_objects() const { return symmetric_objects_; }

  // Rewrites `words` (one bit per fact) into its representative. When
  // `moved` is given (num_facts entries), it receives where each fact went:
  // fact f of the input is fact (*moved)[f] of the representative.
  void Canonicalize(uint64_t* words, std::vector<int>* moved = nullptr) const;

  // Prepares IsRedundant for the state `words`: which members of each class
  // the state does not tell apart (they hold the same facts).
  void Prepare(const uint64_t* words) const;
  // Whether, in the prepared state, `op` leads to a state symmetric to the
  // successor by another operator that is not redundant: the one with each
  // object replaced by the first member of its class the state does not
  // tell apart from it (the k-th distinct such object of the operator by the
  // k-th member). Swapping such members leaves the state as it is, so the
  // two successors are symmetric; searches need generate only one.
  bool IsRedundant(const GroundOperator& op) const;

 private:
  // A class of interchangeable objects. `slots` holds, for member j and
  // template t, the fact slots[j * templates + t] (-1: none); sortable
  // classes have every fact of a member in exactly one slot.
  struct Class {
    int members = 0;
    int templates = 0;
    std::vector<int> slots;
    bool sortable = false;
    std::vector<int> generators;  // indices into generators_
    std::vector<int> objects;     // the members, by position
  };
  // Apply generator g, bubble or sort one class. When `from` is given
  // (the input fact now at each place), it follows the facts moved.
  void Apply(int g, uint64_t* words, std::vector<int>* from) const;
  bool Bubble(const Class& c, uint64_t* words, std::vector<int>* from) const;
  bool Sort(const Class& c, uint64_t* words, std::vector<int>* from) const;
  // Fills signatures_ with each member's facts as a bit string over the
  // templates (template 0 the most significant bit of word 0); returns the
  // words per member.
  size_t Signatures(const Class& c, const uint64_t* words) const;

  std::vector<std::vector<std::pair<int, int>>> generators_;
  std::vector<Class> classes_;
  int symmetric_objects_ = 0;
  // Object -> (sortable class, position in it), or -1.
  std::vector<int> class_of_, position_of_;
  // Scratch space of Sort; Prepare's groups: per class (at offset_[c]),
  // the positions sorted by what they hold, and each position's place in
  // that order of the first member holding the same.
  mutable std::vector<uint64_t> signatures_;
  mutable std::vector<int> order_, from_, moved_from_;
  std::vector<int> offset_;
  mutable std::vector<int> group_order_, group_start_;
  mutable std::vector<std::pair<int, int>> seen_;
};

}  // namespace roar::planner
