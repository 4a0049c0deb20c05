// The state registry: every state the search stores, packed into
// ceil(facts / 8) bytes, with a hash index, a parent link and (for A*) a g value.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <utility>
#include <vector>

namespace roar::planner {

// A growable array in fixed-size chunks (about 16 KiB), so that growing never
// copies and never holds more than one partly used chunk.
template <typename T>
class ChunkedArray {
 public:
  explicit ChunkedArray(size_t element_size = 1)
      : element_size_(element_size),
        chunk_(std::max<size_t>(16, 16384 / (element_size * sizeof(T)))) {}
  // Appends one element of element_size values (zeroed); returns its index.
  size_t Append() {
    if (size_ % chunk_ == 0) {
      chunks_.push_back(std::make_unique<T[]>(chunk_ * element_size_));
    }
    return size_++;
  }
  T* operator[](size_t i) { return chunks_[i / chunk_].get() + (i % chunk_) * element_size_; }
  const T* operator[](size_t i) const {
    return chunks_[i / chunk_].get() + (i % chunk_) * element_size_;
  }
  size_t size() const { return size_; }
  size_t allocated_bytes() const { return chunks_.size() * chunk_ * element_size_ * sizeof(T); }

 private:
  size_t element_size_;
  size_t chunk_;
  size_t size_ = 0;
  std::vector<std::unique_ptr<T[]>> chunks_;
};

// Packed states with a hash index. States come in and go out unpacked, as
// 64-bit words (see heuristic.h); only ceil(facts / 8) bytes are stored.
class StateRegistry {
 public:
  static constexpr uint32_t kNone = UINT32_MAX;

  StateRegistry(int num_facts, bool store_g)
      : num_words_((num_facts + 63) / 64),
        packed_bytes_((num_facts + 7) / 8),
        states_(packed_bytes_ == 0 ? 1 : packed_bytes_),
        g_element_(store_g ? 1 : 0),
        slots_(16, kNone) {}

  size_t num_words() const { return num_words_; }
  size_t packed_bytes() const { return packed_bytes_; }
  size_t size() const { return states_.size(); }

  // Returns the id of the state and whether it was new. `words` has
  // num_words() words; bits past the last fact are zero.
  std::pair<uint32_t, bool> Insert(const uint64_t* words) {
    const auto* bytes = reinterpret_cast<const uint8_t*>(words);
    uint64_t h = Hash(bytes);
    size_t n = slots_.size();
    size_t i = Slot(h, n);
    for (;; i = i + 1 == n ? 0 : i + 1) {
      uint32_t id = slots_[i];
      if (id == kNone) break;
      if (std::memcmp(states_[id], bytes, packed_bytes_) == 0) return {id, false};
    }
    uint32_t id = static_cast<uint32_t>(states_.size());
    std::memcpy(states_[states_.Append()], bytes, packed_bytes_);
    *parents_[parents_.Append()] = kNone;
    if (HasG()) *g_[g_.Append()] = INT32_MAX;
    slots_[i] = id;
    // Grow by half at 80% load: the table stays between 53% and 80% full.
    if (states_.size() * 5 > slots_.size() * 4) Rehash(slots_.size() + slots_.size() / 2);
    return {id, true};
  }

  // The id of the state, or kNone when it is not stored.
  uint32_t Find(const uint64_t* words) const {
    const auto* bytes = reinterpret_cast<const uint8_t*>(words);
    size_t n = slots_.size();
    for (size_t i = Slot(Hash(bytes), n);; i = i + 1 == n ? 0 : i + 1) {
      uint32_t id = slots_[i];
      if (id == kNone) return kNone;
      if (std::memcmp(states_[id], bytes, packed_bytes_) == 0) return id;
    }
  }

  // Writes the state `id` into `words` (num_words() words).
  void Unpack(uint32_t id, uint64_t* words) const {
    if (num_words_ > 0) words[num_words_ - 1] = 0;
    std::memcpy(words, states_[id], packed_bytes_);
  }

  uint32_t parent(uint32_t id) const { return *parents_[id]; }
  void set_parent(uint32_t id, uint32_t parent) { *parents_[id] = parent; }
  bool HasG() const { return g_element_ != 0; }
  int32_t g(uint32_t id) const { return *g_[id]; }
  void set_g(uint32_t id, int32_t g) { *g_[id] = g; }

  // Bytes allocated for states, parent links, g values and the hash index.
  size_t allocated_bytes() const {
    return states_.allocated_bytes() + parents_.allocated_bytes() + g_.allocated_bytes() +
           slots_.capacity() * sizeof(uint32_t);
  }
  // The same, counting only what stored states use (no chunk slack).
  size_t used_bytes() const {
    return size() * (packed_bytes_ + sizeof(uint32_t) + (HasG() ? sizeof(int32_t) : 0)) +
           slots_.size() * sizeof(uint32_t);
  }

 private:
  uint64_t Hash(const uint8_t* bytes) const {
    uint64_t h = 0x9e3779b97f4a7c15ULL ^ packed_bytes_;
    size_t i = 0;
    for (; i + 8 <= packed_bytes_; i += 8) {
      uint64_t w;
      std::memcpy(&w, bytes + i, 8);
      h = (h ^ w) * 0xff51afd7ed558ccdULL;
      h ^= h >> 31;
    }
    if (i < packed_bytes_) {
      uint64_t w = 0;
      std::memcpy(&w, bytes + i, packed_bytes_ - i);
      h = (h ^ w) * 0xff51afd7ed558ccdULL;
      h ^= h >> 31;
    }
    h *= 0xc4ceb9fe1a85ec53ULL;
    return h ^ (h >> 29);
  }
  static size_t Slot(uint64_t h, size_t n) {
    // Maps the high 32 bits onto [0, n) without a division (n < 2^32).
    return static_cast<size_t>(((h >> 32) * n) >> 32);
  }
  void Rehash(size_t n) {
    std::vector<uint32_t> next(n, kNone);
    for (uint32_t id = 0; id < states_.size(); ++id) {
      size_t i = Slot(Hash(states_[id]), n);
      while (next[i] != kNone) i = i + 1 == n ? 0 : i + 1;
      next[i] = id;
    }
    slots_.swap(next);
  }

  size_t num_words_;
  size_t packed_bytes_;
  ChunkedArray<uint8_t> states_;
  size_t g_element_;
  ChunkedArray<uint32_t> parents_{1};
  ChunkedArray<int32_t> g_{1};
  std::vector<uint32_t> slots_;
};

}  // namespace roar::planner
