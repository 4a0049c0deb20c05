// Affordances of objects ROAR has never observed, inferred from the known
// objects nearest to them in a lexical ontology (WordNet's nouns): the
// similarity-weighted mean of what the read model serves for the nearest
// known objects, with a confidence that never reaches one observation's
// (README "Objects ROAR has never observed").
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "read/read_model.h"

namespace roar::learners {
class Lexicon;
}

namespace roar::server {

// How the nearest known objects are chosen and how far the inference trusts them.
struct LexicalInferenceOptions {
  // WordNet's directory (index.noun, data.noun, noun.exc); empty:
  // learners::Lexicon::DefaultDir().
  std::string dir;
  // At most this many nearest known objects lend their cells.
  size_t neighbours = 5;
  // Only known objects whose words are at least this similar count: the
  // Wu–Palmer similarity (in [0, 1]) of their most similar pair of senses.
  double min_similarity = 0.8;
};

// The ceiling of a lexical inference's evidence bound: its confidence is
// |2p − 1| × min(this, mean neighbour confidence × nearest similarity), so it
// stays below 0.5, the confidence of one observation of weight 1.
inline constexpr double kLexicalBoundCap = 0.45;

// One inferred cell of an unknown object.
struct LexicalCell {
  ColumnId column = 0;
  double score = 0;       // similarity-weighted mean of the neighbours' scores
  double confidence = 0;  // |2p − 1| × bound
  double bound = 0;       // min(kLexicalBoundCap, mean confidence × max similarity)
  // The neighbours that hold the cell (fact or prediction), nearest first.
  std::vector<std::string> from;
};

// What the lexicon infers about one unknown object.
struct LexicalAnswer {
  // The chosen sense ("pumpkin.n.02") and how it was chosen.
  std::string sense;
  std::string note;
  // Every neighbour used, nearest first, with its similarity.
  std::vector<std::pair<std::string, double>> neighbours;
  // The inferred cells, sorted by column.
  std::vector<LexicalCell> cells;

  // The cell of a column, or nullptr.
  const LexicalCell* Find(ColumnId column) const;
};

// The lexicon and, per snapshot, the senses of the objects it knows. Thread-safe.
class LexicalInference {
 public:
  // Loads the lexicon from options.dir (a lexicon already loaded from the same
  // directory in this process is shared). NOT_FOUND when the files are missing.
  static absl::StatusOr<std::unique_ptr<LexicalInference>> Open(LexicalInferenceOptions options);
  ~LexicalInference();

  // The answer for `name` (with its `category`, which may be empty) from the
  // objects of `snapshot`, their predictions counted when
  // `include_predictions` (and a model is active). NOT_FOUND, saying why,
  // when the lexicon knows neither the name nor the category, or when no
  // known object is similar enough. The caller checks first that the object
  // is not in the snapshot.
  absl::StatusOr<std::shared_ptr<const LexicalAnswer>> Infer(const Snapshot& snapshot,
                                                             std::string_view name,
                                                             std::string_view category,
                                                             bool include_predictions) const;

  // The directory the lexicon was read from, and its number of noun senses.
  const std::string& dir() const { return options_.dir; }
  size_t senses() const;

 private:
  struct Known;
  struct Neighbourhood;
  LexicalInference(LexicalInferenceOptions options,
                   std::shared_ptr<const learners::Lexicon> lexicon);
  // The senses of the snapshot's objects (rebuilt when the revision changes,
  // reusing the senses of the names already looked up).
  std::shared_ptr<Known> KnownFor(const Snapshot& snapshot) const;
  // The nearest known objects of an unknown name (with its category), or why none.
  std::shared_ptr<const Neighbourhood> Near(const Known& known, const Snapshot& snapshot,
                                            std::string_view name, std::string_view category) const;

  LexicalInferenceOptions options_;
  std::shared_ptr<const learners::Lexicon> lexicon_;
  mutable std::mutex mu_;
  mutable std::shared_ptr<Known> known_;
};

}  // namespace roar::server
