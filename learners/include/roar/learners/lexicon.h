// A lexical ontology of object names: the noun part of WordNet 3.0, read from
// its database files (Debian's wordnet-base installs them in
// /usr/share/wordnet). It maps an object name — and, when WordNet does not
// know the name, its category — to a noun sense, chooses among several senses
// by the senses of the objects ROAR already holds evidence about, and turns
// the sense into object features for the learners: the hypernym closure
// weighted by depth, the part and substance meronyms, and the lexicographer
// file (noun.food, noun.artifact ...).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/learners/tensor.h"

namespace roar::learners {

// A noun sense (a WordNet synset) by its dense id in the loaded lexicon.
using SenseId = int32_t;

// A named feature value.
struct LexicalFeature {
  std::string name;
  double value = 0.0;
  friend bool operator==(const LexicalFeature&, const LexicalFeature&) = default;
};

// What the lexicon says about one object.
struct LexicalEntry {
  // The name asked for, and the category given with it (may be empty).
  std::string name, category;
  // The chosen sense, or -1 when neither the name nor the category is known.
  SenseId sense = -1;
  // True when the name is unknown and the sense is the category's.
  bool from_category = false;
  // How many noun senses the looked-up word has (0: unknown).
  int senses = 0;
  // The sense's name, "lemma.n.NN" with NN its rank among the word's senses
  // (e.g. "pumpkin.n.02", the food); empty when unknown.
  std::string sense_name;
  // Its lexicographer file ("noun.food").
  std::string lexfile;
  // Its hypernym chain, nearest first, along the shortest path to the root
  // ("squash.n.02", "vegetable.n.01", "produce.n.01", "food.n.02", ...).
  std::vector<std::string> hypernyms;
  // A one-line account: which sense and why, or that the name is unknown.
  std::string note;
};

// The noun lexicon. Immutable after Open, so thread-safe for concurrent use.
class Lexicon {
 public:
  // Where Open looks by default: $ROAR_WORDNET_DIR if set, else
  // /usr/share/wordnet.
  static std::string DefaultDir();
  // Reads index.noun, data.noun and noun.exc from `dir`. NOT_FOUND when the
  // files are missing (with the package that installs them); INVALID_ARGUMENT
  // naming the file and line of a malformed record.
  static absl::StatusOr<std::shared_ptr<const Lexicon>> Open(const std::string& dir);

  // Number of noun senses.
  size_t size() const;

  // The noun senses of a word, most frequent first; empty if unknown. The
  // word is matched without case, with spaces, hyphens and underscores alike
  // ("hot dog", "hot_dog"), and through WordNet's noun exceptions and plural
  // suffix rules ("knives" → "knife", "tomatoes" → "tomato").
  std::vector<SenseId> Senses(std::string_view word) const;

  // The sense of `name` (else of a form of it: without a type tag such as
  // ".o", split at case changes, split into a compound WordNet holds, or its
  // head word; else of `category`). Of several senses, the most frequent one
  // of a kind (lexicographer file) that a sense in `context` — the objects
  // already known — is of; else the most frequent. Never an error: an unknown name and category
  // give an entry with sense -1 and a note saying so.
  LexicalEntry Lookup(std::string_view name, std::string_view category = {},
                      std::span<const SenseId> context = {}) const;

  // The object features of a sense, sorted by name:
  //  - "lex:is:<sense>" for the sense and each hypernym (instance hypernyms
  //    included), valued depth(hypernym) / depth(sense) so that general
  //    ancestors weigh less (the root, at depth 0, is left out);
  //  - "lex:part:<sense>" / "lex:substance:<sense>" for its own and its
  //    hypernyms' part and substance meronyms, valued 0.5;
  //  - "lex:file:<lexicographer file>", valued 1.
  std::vector<LexicalFeature> Features(SenseId sense) const;

  // Wu–Palmer similarity of two senses in [0, 1]: 2·N3 / (N1 + N2 + 2·N3)
  // through the common hypernym that gives the most, with N1 and N2 the
  // hypernym distances of a and b to it and N3 its depth + 1 (1 only for
  // the same sense).
  double Similarity(SenseId a, SenseId b) const;

  // The sense's name ("pumpkin.n.02"), its lexicographer file, its gloss, its
  // depth (shortest hypernym path to the root) and its direct hypernyms.
  std::string SenseName(SenseId sense) const;
  std::string Lexfile(SenseId sense) const;
  std::string Gloss(SenseId sense) const;
  int Depth(SenseId sense) const;
  std::vector<SenseId> Hypernyms(SenseId sense) const;
  // The hypernym chain of a sense, nearest first, along a shortest path to the root.
  std::vector<SenseId> HypernymChain(SenseId sense) const;

  struct Data;
  explicit Lexicon(std::unique_ptr<Data> data);
  ~Lexicon();
  Lexicon(const Lexicon&) = delete;
  Lexicon& operator=(const Lexicon&) = delete;

 private:
  // Other forms of a name WordNet does not know, each with how it was made.
  std::vector<std::pair<std::string, std::string>> Variants(std::string_view name) const;

  std::unique_ptr<Data> data_;
};

// What AddLexicalFeatures did.
struct LexiconReport {
  // One entry per object of the tensor, in object-id order.
  std::vector<LexicalEntry> entries;
  // Objects whose name and category WordNet does not know.
  std::vector<std::string> unknown;
  // Objects that got the sense of their category.
  std::vector<std::string> by_category;
};

// Looks every object of `tensor` up (with its category from `categories`, if
// any) and sets its lexical features, scaled by `scale`, as tensor features.
// Senses are chosen in two passes: first each object's most frequent sense;
// then, for words with several senses, by the kinds of the first senses of
// the objects that have known cells (Lookup's rule).
absl::StatusOr<LexiconReport> AddLexicalFeatures(
    const Lexicon& lexicon, RelationTensor* tensor,
    const std::map<std::string, std::string>& categories = {}, double scale = 1.0);

// Whether a tensor feature name is a lexical one (starts with "lex:").
bool IsLexicalFeature(std::string_view feature);

}  // namespace roar::learners
