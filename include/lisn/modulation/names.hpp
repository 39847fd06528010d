// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// One name matcher for everything that grounds words in a scene: the perception tools (and
/// so the VLM's tool calls) and the rule-based modulator's reading of an instruction.
///
/// The scene names its things (a SceneVocabulary, built from the scene by the simulator:
/// lisn/sim/scene_vocabulary.hpp): people by name, type and appearance, objects by name and
/// type, regions by label, category, floor marking and the signs in them. A Lexicon, data in
/// tasks/vocabulary/lexicon.json, adds what any speaker may say instead ("front desk" for
/// "reception desk", "toilet" for "restroom") and the words that never count ("the", "of").
///
///   const SceneVocabulary& v = ...;
///   v.match("the man in the grey suit");   // → the entries of Visitor_7 (appearance "grey suit")
///   v.match("patient rooms");              // → Patient Room 1 … 5
///   v.mentions("Do not enter the yellow zones");  // → the forbidden zones, "yellow zone"
///
/// Words are compared after normalisation: lower case, split at every character that is not a
/// letter or a digit, each word singular ("benches" → "bench"), the ignored words dropped, each
/// synonym phrase replaced by its canonical one. Word order does not matter, nor do articles,
/// plurals or case; a partial name matches ("the east AGV crossing" → "AGV Cross East").
/// What ranks a candidate, in order: how many of the query's specific words (not a generic
/// "person" or "area") it has, how many of its words in all (a generic word counts only beside
/// one of its specific words, a number only after one of its words), and whether one of its names is
/// wholly in the query ("patients" is the patient's type, only part of "Patient Room 1").
/// A person is named by a word of their name or type, or a person word, never by looks alone.
/// Every entry with the best rank is returned: several candidates, when several match.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace lisn {

class Lexicon {
 public:
  /// Reads a lexicon file; throws lisn::Error naming the file, the JSON pointer, the value and
  /// what was expected.
  static Lexicon load(const std::filesystem::path& file);
  /// Parses a lexicon's JSON text; `where` names the source in errors (a file name).
  static Lexicon parse(std::string_view json_text, const std::string& where);
  /// The shipped lexicon, tasksDir()/vocabulary/lexicon.json, read once (thread-safe); throws
  /// lisn::Error when it cannot be read.
  static const Lexicon& standard();

  /// A text's words as the matcher compares them (the file comment above).
  [[nodiscard]] std::vector<std::string> words(std::string_view text) const;
  /// words(), joined by spaces: "The Nurses" → "nurse".
  [[nodiscard]] std::string phrase(std::string_view text) const;
  /// Whether a word (as words() gives it) names any person, or any region.
  [[nodiscard]] bool isPersonWord(const std::string& w) const { return person_.count(w) > 0; }
  [[nodiscard]] bool isPlaceWord(const std::string& w) const { return place_.count(w) > 0; }
  [[nodiscard]] bool isGeneric(const std::string& w) const { return isPersonWord(w) || isPlaceWord(w); }
  [[nodiscard]] const std::set<std::string>& personWords() const { return person_; }
  [[nodiscard]] const std::set<std::string>& placeWords() const { return place_; }
  /// Words that relate the thing a query is about to another ("near", "in", "with").
  [[nodiscard]] bool isRelation(const std::string& w) const { return relation_.count(w) > 0; }

 private:
  [[nodiscard]] std::vector<std::string> plainWords(std::string_view text) const;  // no synonyms
  struct Synonym {
    std::vector<std::string> phrase, canonical;
  };
  std::vector<Synonym> synonyms_;  ///< longest phrase first
  std::set<std::string> ignore_, person_, place_, relation_;
};

/// Typographic punctuation as ASCII: curly quotes and apostrophes, dashes, the no-break space.
std::string plainPunctuation(std::string_view text);
/// Splits at every character that is not an ASCII letter or digit (after plainPunctuation;
/// bytes of other UTF-8 sequences count as letters; an apostrophe joins: "don't" is "dont"),
/// lower case, each word made singular by English suffix rules.
std::vector<std::string> splitWords(std::string_view text);
/// "benches" → "bench", "lobbies" → "lobby", "shelves" → "shelf", "zones" → "zone"; "dress",
/// "bus" and "vis" stay.
std::string singular(std::string word);

struct VocabularyEntry {
  enum class Kind : std::uint8_t { kPerson, kObject, kRegion };
  Kind kind = Kind::kObject;
  std::string name;                ///< the scene's own: "Doctor_1", "reception_desk", "Patient Room 1"
  std::vector<std::string> terms;  ///< what it is called: its name, type, label, category phrase, signs
  std::vector<std::string> looks;  ///< what it looks like: appearance, floor marking ("yellow marking")
};

class SceneVocabulary {
 public:
  SceneVocabulary() : SceneVocabulary(std::vector<VocabularyEntry>{}) {}
  explicit SceneVocabulary(std::vector<VocabularyEntry> entries, const Lexicon& lexicon = Lexicon::standard());

  [[nodiscard]] const std::vector<VocabularyEntry>& entries() const { return entries_; }
  [[nodiscard]] const Lexicon& lexicon() const { return lexicon_; }

  /// The entries a name or description denotes, by index, in entry order: every entry of the
  /// best rank (file comment). None when no entry has one of its specific words, unless the
  /// query's words are all generic person words ("people": every person).
  /// A query with a relation word is about what comes before it ("the nurse near the desk"
  /// is a nurse; "the man in the grey suit" a person, narrowed by the looks that follow).
  /// `anyone`, when given, says whether the query named no one in particular ("people").
  [[nodiscard]] std::vector<std::size_t> match(std::string_view query, bool* anyone = nullptr) const;

  struct Mention {
    std::vector<std::size_t> entries;  ///< as match() gives them
    std::string words;                 ///< the text's words that named them, in order: a query for match()
    VocabularyEntry::Kind kind = VocabularyEntry::Kind::kObject;  ///< of the first entry
  };
  /// What a text names, best first, up to `max`: the best-ranked entries for its words, then,
  /// with the words that named them taken out, the best for the rest, and so on.
  [[nodiscard]] std::vector<Mention> mentions(std::string_view text, std::size_t max = 3) const;

 private:
  struct Rank {
    int specific = 0, total = 0;
    bool complete = false;
    auto operator<=>(const Rank&) const = default;
  };
  [[nodiscard]] Rank rank(std::size_t entry, const std::vector<std::string>& words) const;
  [[nodiscard]] std::vector<std::size_t> best(const std::vector<std::string>& words, bool* anyone = nullptr) const;

  std::vector<VocabularyEntry> entries_;
  Lexicon lexicon_;
  std::vector<std::set<std::string>> words_;                 ///< per entry: every word it has
  std::vector<std::vector<std::set<std::string>>> names_;    ///< per entry: each term's words but numbers
};

}  // namespace lisn
