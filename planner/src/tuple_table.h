// An interning hash table of fixed-arity integer tuples (atoms, bindings).
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

namespace roar::planner {

// Tuples get dense ids 0, 1, ... in insertion order; open addressing over
// the ids keeps the table compact.
class TupleTable {
 public:
  explicit TupleTable(int arity) : arity_(arity), slots_(16, -1) {}

  int arity() const { return arity_; }
  int size() const { return size_; }
  // The tuple with id `id` (arity() ints).
  const int* Get(int id) const { return data_.data() + static_cast<size_t>(id) * arity_; }

  // The id of `t`, or -1.
  int Find(const int* t) const {
    size_t mask = slots_.size() - 1;
    for (size_t i = Hash(t) & mask;; i = (i + 1) & mask) {
      int id = slots_[i];
      if (id < 0) return -1;
      if (Equal(id, t)) return id;
    }
  }

  // Adds `t` if new; returns its id and sets *inserted.
  int Insert(const int* t, bool* inserted) {
    size_t mask = slots_.size() - 1;
    size_t i = Hash(t) & mask;
    for (;; i = (i + 1) & mask) {
      int id = slots_[i];
      if (id < 0) break;
      if (Equal(id, t)) {
        *inserted = false;
        return id;
      }
    }
    *inserted = true;
    int id = size_++;
    data_.insert(data_.end(), t, t + arity_);
    slots_[i] = id;
    if (static_cast<size_t>(size_) * 2 > slots_.size()) Grow();
    return id;
  }

 private:
  size_t Hash(const int* t) const {
    uint64_t h = 0x9e3779b97f4a7c15ULL;
    for (int k = 0; k < arity_; ++k) {
      h ^= static_cast<uint32_t>(t[k]);
      h *= 0xff51afd7ed558ccdULL;
      h ^= h >> 32;
    }
    return static_cast<size_t>(h);
  }
  bool Equal(int id, const int* t) const {
    return arity_ == 0 || std::memcmp(Get(id), t, sizeof(int) * arity_) == 0;
  }
  void Grow() {
    std::vector<int> next(slots_.size() * 2, -1);
    size_t mask = next.size() - 1;
    for (int id = 0; id < size_; ++id) {
      size_t i = Hash(Get(id)) & mask;
      while (next[i] >= 0) i = (i + 1) & mask;
      next[i] = id;
    }
    slots_.swap(next);
  }

  int arity_;
  int size_ = 0;
  std::vector<int> data_;
  std::vector<int> slots_;
};

}  // namespace roar::planner
