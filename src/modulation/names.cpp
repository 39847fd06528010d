// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/names.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <sstream>

#include "lisn/core/error.hpp"
#include "lisn/modulation/data_dir.hpp"

namespace lisn {
namespace {

bool endsWith(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool isDigits(const std::string& w) {
  return !w.empty() && std::all_of(w.begin(), w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

std::string clipped(const std::string& s) { return s.size() <= 80 ? s : s.substr(0, 77) + "..."; }

}  // namespace

std::string singular(std::string w) {
  if (w.size() <= 3 || isDigits(w)) return w;
  if (endsWith(w, "ies") && w.size() >= 5) return w.substr(0, w.size() - 3) + "y";
  if (endsWith(w, "ves")) return w.substr(0, w.size() - 3) + "f";
  for (std::string_view s : {"ches", "shes", "sses", "xes", "zzes"})
    if (endsWith(w, s)) return w.substr(0, w.size() - 2);
  if (endsWith(w, "ss") || endsWith(w, "us") || endsWith(w, "is")) return w;
  if (endsWith(w, "s")) w.pop_back();
  return w;
}

std::string plainPunctuation(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
    if (b(i) == 0xE2 && i + 2 < text.size() && b(i + 1) == 0x80) {
      const unsigned char c = b(i + 2);
      if (c == 0x98 || c == 0x99) out += '\'';             // ‘ ’
      else if (c >= 0x90 && c <= 0x95) out += ' ';         // ‐ ‑ ‒ – — ―
      else if (c == 0x9C || c == 0x9D) out += '"';         // “ ”
      else out.append(text.substr(i, 3));
      i += 2;
    } else if (b(i) == 0xC2 && i + 1 < text.size() && b(i + 1) == 0xA0) {  // no-break space
      out += ' ';
      ++i;
    } else {
      out += text[i];
    }
  }
  return out;
}

std::vector<std::string> splitWords(std::string_view raw) {
  const std::string text = plainPunctuation(raw);
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(singular(std::move(cur)));
    cur.clear();
  };
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c >= 0x80) cur += static_cast<char>(std::tolower(c));
    else if (c == '\'') continue;  // "don't" is one word, "dont"
    else flush();
  }
  flush();
  return out;
}

// nlohmann::json stays out of the header: the library keeps it a private dependency.
Lexicon Lexicon::parse(std::string_view json_text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text, nullptr, true, false);
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": not valid JSON: " + e.what());
  }
  auto fail = [&](const std::string& pointer, const std::string& what) {
    throw Error(where + ": " + pointer + ": " + what);
  };
  if (!j.is_object()) fail("/", "expected an object with \"synonyms\", \"ignore\", \"person\", \"place\" and \"relation\"");
  Lexicon lex;
  auto wordList = [&](const char* key, std::set<std::string>& into) {
    if (!j.contains(key)) fail(std::string("/") + key, "missing (expected an array of words)");
    const nlohmann::json& a = j[key];
    if (!a.is_array()) fail(std::string("/") + key, "is " + clipped(a.dump()) + ", expected an array of words");
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_string()) fail("/" + std::string(key) + "/" + std::to_string(i), "is " + clipped(a[i].dump()) + ", expected a string");
      for (std::string& w : splitWords(a[i].get<std::string>())) into.insert(std::move(w));
    }
  };
  wordList("ignore", lex.ignore_);
  wordList("person", lex.person_);
  wordList("place", lex.place_);
  wordList("relation", lex.relation_);
  if (!j.contains("synonyms") || !j["synonyms"].is_object())
    fail("/synonyms", "expected an object: canonical phrase → array of phrases");
  for (auto it = j["synonyms"].begin(); it != j["synonyms"].end(); ++it) {
    std::string escaped;  // RFC 6901: '~' → "~0", '/' → "~1"
    for (char c : it.key()) escaped += c == '~' ? std::string("~0") : c == '/' ? std::string("~1") : std::string(1, c);
    const std::string pointer = "/synonyms/" + escaped;
    Synonym base;
    base.canonical = lex.plainWords(it.key());
    if (base.canonical.empty()) fail(pointer, "the canonical phrase has no words");
    if (!it.value().is_array()) fail(pointer, "is " + clipped(it.value().dump()) + ", expected an array of phrases");
    for (std::size_t i = 0; i < it.value().size(); ++i) {
      const nlohmann::json& p = it.value()[i];
      if (!p.is_string()) fail(pointer + "/" + std::to_string(i), "is " + clipped(p.dump()) + ", expected a string");
      Synonym s = base;
      s.phrase = lex.plainWords(p.get<std::string>());
      if (s.phrase.empty()) fail(pointer + "/" + std::to_string(i), "has no words");
      lex.synonyms_.push_back(std::move(s));
    }
  }
  // Longest first, so that "pallet truck" wins over a shorter phrase at the same place; ties
  // in the order nlohmann::json keeps an object's keys (sorted), stably: deterministic.
  std::stable_sort(lex.synonyms_.begin(), lex.synonyms_.end(),
                   [](const Synonym& a, const Synonym& b) { return a.phrase.size() > b.phrase.size(); });
  return lex;
}

Lexicon Lexicon::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot be read");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), file.string());
}

const Lexicon& Lexicon::standard() {
  static const Lexicon lexicon = load(tasksDir() / "vocabulary" / "lexicon.json");
  return lexicon;
}

std::vector<std::string> Lexicon::plainWords(std::string_view text) const {
  std::vector<std::string> out;
  for (std::string& w : splitWords(text))
    if (!ignore_.count(w)) out.push_back(std::move(w));
  return out;
}

std::string Lexicon::phrase(std::string_view text) const {
  std::string out;
  for (const std::string& w : words(text)) out += (out.empty() ? "" : " ") + w;
  return out;
}

std::vector<std::string> Lexicon::words(std::string_view text) const {
  const std::vector<std::string> plain = plainWords(text);
  std::vector<std::string> out;
  for (std::size_t i = 0; i < plain.size();) {
    const Synonym* hit = nullptr;
    for (const Synonym& s : synonyms_)
      if (i + s.phrase.size() <= plain.size() && std::equal(s.phrase.begin(), s.phrase.end(), plain.begin() + static_cast<std::ptrdiff_t>(i))) {
        hit = &s;
        break;
      }
    if (hit) {
      for (const std::string& w : hit->canonical)
        if (out.empty() || out.back() != w) out.push_back(w);  // "line markings" → "marking", once
      i += hit->phrase.size();
    } else {
      if (out.empty() || out.back() != plain[i]) out.push_back(plain[i]);
      ++i;
    }
  }
  return out;
}

SceneVocabulary::SceneVocabulary(std::vector<VocabularyEntry> entries, const Lexicon& lexicon)
    : entries_(std::move(entries)), lexicon_(lexicon) {
  for (const VocabularyEntry& e : entries_) {
    std::set<std::string> all;
    std::vector<std::set<std::string>> names;
    for (const std::string& t : e.terms) {
      // A name is complete in a query with all its words but its numbers ("Patient Room 1"
      // in "patient rooms"), generic ones too ("patient" is not all of "patient room").
      std::set<std::string> name;
      bool specific = false;
      for (std::string& w : lexicon_.words(t)) {
        all.insert(w);
        if (isDigits(w)) continue;
        specific = specific || !lexicon_.isGeneric(w);
        name.insert(std::move(w));
      }
      if (specific) names.push_back(std::move(name));
    }
    for (const std::string& l : e.looks)
      for (std::string& w : lexicon_.words(l)) all.insert(std::move(w));
    // Any person is a "person"; any region an "area", a "place", a "room"... (the lexicon's lists).
    if (e.kind == VocabularyEntry::Kind::kPerson) all.insert(lexicon_.personWords().begin(), lexicon_.personWords().end());
    if (e.kind == VocabularyEntry::Kind::kRegion) all.insert(lexicon_.placeWords().begin(), lexicon_.placeWords().end());
    words_.push_back(std::move(all));
    names_.push_back(std::move(names));
  }
}

SceneVocabulary::Rank SceneVocabulary::rank(std::size_t entry, const std::vector<std::string>& words) const {
  const std::set<std::string>& has = words_[entry];
  auto specificHere = [&](std::size_t i) {
    return i < words.size() && has.count(words[i]) && !lexicon_.isGeneric(words[i]) && !isDigits(words[i]);
  };
  // A specific word counts wherever it is. A generic word ("area", "room", "person") counts
  // only beside one of this entry's specific words ("waiting area", not the "area" of another
  // phrase), and a number only after a word of this entry ("room 3", "nurse 2"; not the "2" of
  // "2 nurses" or of "for 2 minutes").
  std::set<std::string> matched;
  Rank r;
  for (std::size_t i = 0; i < words.size(); ++i) {
    const std::string& w = words[i];
    if (!has.count(w)) continue;
    bool counts = true;
    if (isDigits(w)) counts = i > 0 && has.count(words[i - 1]);
    else if (lexicon_.isGeneric(w)) counts = (i > 0 && specificHere(i - 1)) || specificHere(i + 1);
    if (!counts || !matched.insert(w).second) continue;
    ++r.total;
    if (!lexicon_.isGeneric(w)) ++r.specific;
  }
  for (const std::set<std::string>& name : names_[entry])
    if (std::includes(matched.begin(), matched.end(), name.begin(), name.end())) r.complete = true;
  // A person is named by a word of their name or type, or a person word, never by looks
  // alone: "the red door" is not the visitor in the red jacket.
  if (entries_[entry].kind == VocabularyEntry::Kind::kPerson) {
    const bool person_word = std::any_of(words.begin(), words.end(), [&](const std::string& w) { return lexicon_.isPersonWord(w); });
    const bool named = person_word || std::any_of(matched.begin(), matched.end(), [&](const std::string& w) {
                         return std::any_of(names_[entry].begin(), names_[entry].end(),
                                            [&](const std::set<std::string>& n) { return n.count(w) > 0; });
                       });
    if (!named) r.specific = 0;
  }
  return r;
}

std::vector<std::size_t> SceneVocabulary::best(const std::vector<std::string>& words, bool* anyone) const {
  if (anyone) *anyone = false;
  std::vector<std::size_t> out;
  Rank top;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const Rank r = rank(i, words);
    if (r.specific == 0) continue;
    if (out.empty() || top < r) out.clear(), top = r;
    if (r == top) out.push_back(i);
  }
  if (!out.empty()) return out;
  // Only generic words: a person word names every person ("people", "someone").
  if (std::any_of(words.begin(), words.end(), [&](const std::string& w) { return lexicon_.isPersonWord(w); })) {
    for (std::size_t i = 0; i < entries_.size(); ++i)
      if (entries_[i].kind == VocabularyEntry::Kind::kPerson) out.push_back(i);
    if (anyone) *anyone = !out.empty();
  }
  return out;
}

std::vector<std::size_t> SceneVocabulary::match(std::string_view query, bool* anyone) const {
  // "the nurse near the reception desk", "the man in the grey suit": the query is about the
  // thing before its first relation word. What that part names, narrowed to those the rest
  // describes (a person's looks) when it does; the whole query when that part names nothing.
  const std::string text = plainPunctuation(query);
  const std::vector<std::string> raw = splitWords(text);
  std::size_t cut = raw.size();
  for (std::size_t i = 1; i < raw.size() && cut == raw.size(); ++i)
    if (lexicon_.isRelation(raw[i])) cut = i;
  if (cut < raw.size()) {
    std::string head, tail;
    for (std::size_t i = 0; i < raw.size(); ++i) (i < cut ? head : tail) += raw[i] + " ";
    bool head_anyone = false;
    std::vector<std::size_t> found = best(lexicon_.words(head), &head_anyone);
    if (!found.empty()) {
      const std::vector<std::string> described = lexicon_.words(head + tail);
      std::vector<std::size_t> narrowed;
      Rank top;
      for (const std::size_t e : found) {
        const Rank r = rank(e, described);
        if (narrowed.empty() || top < r) narrowed.clear(), top = r;
        if (r == top) narrowed.push_back(e);
      }
      // Narrowed only by words the candidates have: looks, not the place of the relation.
      if (anyone) *anyone = head_anyone && narrowed.size() == found.size();
      return top.specific > 0 || head_anyone ? narrowed : found;
    }
  }
  return best(lexicon_.words(text), anyone);
}

std::vector<SceneVocabulary::Mention> SceneVocabulary::mentions(std::string_view text, std::size_t max) const {
  std::vector<Mention> out;
  std::vector<std::string> words = lexicon_.words(text);
  while (out.size() < max && !words.empty()) {
    Mention m;
    m.entries = best(words);
    if (m.entries.empty()) break;
    m.kind = entries_[m.entries.front()].kind;
    // The words that named them: those any of the entries has (a person word for people).
    std::vector<std::string> rest, taken;
    for (const std::string& w : words) {
      const bool used = std::any_of(m.entries.begin(), m.entries.end(), [&](std::size_t e) { return words_[e].count(w) > 0; });
      if (!used) rest.push_back(w);
      else if (std::find(taken.begin(), taken.end(), w) == taken.end()) taken.push_back(w);
    }
    if (rest.size() == words.size()) break;  // nothing taken: no progress
    for (const std::string& w : taken) m.words += (m.words.empty() ? "" : " ") + w;
    words = std::move(rest);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace lisn
