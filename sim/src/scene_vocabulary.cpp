// SPDX-License-Identifier: Apache-2.0
#include "lisn/sim/scene_vocabulary.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <limits>
#include <set>

#include "lisn/core/polygon.hpp"
#include "lisn/sim/image.hpp"

namespace lisn::sim {
namespace {

// "Patient Room 1" → "Patient Room"; "Doctor_1" → "Doctor": the name as a kind.
std::string withoutNumbers(const std::string& name) {
  std::string out;
  for (const std::string& w : splitWords(name))
    if (!std::all_of(w.begin(), w.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      out += (out.empty() ? "" : " ") + w;
  return out;
}

double segmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// How far a point is from a region: 0 inside, else to its boundary.
double regionDistance(const NamedRegion& r, const Vec2& p) {
  if (containsPoint(r.polygon, p)) return 0.0;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < r.polygon.size(); ++i)
    d = std::min(d, segmentDistance(p, r.polygon[i], r.polygon[(i + 1) % r.polygon.size()]));
  return d;
}

}  // namespace

std::string colourName(std::string_view hex) {
  Rgb c;
  try {
    c = parseColor(hex);
  } catch (const std::exception&) {
    return {};
  }
  struct Named {
    const char* name;
    int r, g, b;
  };
  static constexpr std::array<Named, 12> kColours{{{"black", 0, 0, 0},
                                                    {"white", 255, 255, 255},
                                                    {"grey", 128, 128, 128},
                                                    {"red", 220, 30, 30},
                                                    {"orange", 245, 140, 30},
                                                    {"yellow", 245, 210, 0},
                                                    {"green", 40, 160, 60},
                                                    {"blue", 30, 80, 210},
                                                    {"purple", 130, 50, 170},
                                                    {"pink", 245, 150, 190},
                                                    {"brown", 130, 80, 40},
                                                    {"beige", 225, 210, 180}}};
  const Named* best = nullptr;
  int best_d = std::numeric_limits<int>::max();
  for (const Named& n : kColours) {
    const int dr = c.r - n.r, dg = c.g - n.g, db = c.b - n.b;
    const int d = dr * dr + dg * dg + db * db;
    if (d < best_d) best_d = d, best = &n;
  }
  return best->name;
}

VocabularyEntry personEntry(const PedestrianSpec& p) {
  VocabularyEntry e{.kind = VocabularyEntry::Kind::kPerson, .name = p.name, .terms = {p.name, p.type}, .looks = {}};
  if (!p.appearance.empty()) e.looks.push_back(p.appearance);
  return e;
}

std::vector<VocabularyEntry> sceneVocabularyEntries(const Scene& scene, const Lexicon& lexicon) {
  using Kind = VocabularyEntry::Kind;
  std::vector<VocabularyEntry> out;
  std::set<std::string> people;
  for (const auto& [set, peds] : scene.pedestrian_sets)
    for (const PedestrianSpec& p : peds) {
      if (people.insert(p.name).second) out.push_back(personEntry(p));  // once, though in several sets
    }
  for (const SceneObject& o : scene.objects)
    out.push_back({.kind = Kind::kObject, .name = o.name, .terms = {o.name, withoutNumbers(o.name), o.type}, .looks = {}});
  for (const DynamicObjectSpec& o : scene.dynamic_objects)
    out.push_back({.kind = Kind::kObject, .name = o.name, .terms = {o.name, o.type}, .looks = {}});
  const std::size_t first_region = out.size();
  for (const NamedRegion& r : scene.regions) {
    VocabularyEntry e{.kind = Kind::kRegion, .name = r.label, .terms = {r.label, withoutNumbers(r.label)}, .looks = {}};
    if (!r.category.empty()) e.terms.push_back(r.category + " area");
    const auto& marked = scene.style.marked_categories;
    if (std::find(marked.begin(), marked.end(), r.category) != marked.end()) {
      const std::string colour = colourName(scene.style.marking_color);
      e.looks.push_back(colour + " floor marking");
    }
    out.push_back(std::move(e));
  }
  // A sign adds its words to the nearest region within 3 m that it shares a name word with
  // ("RESTROOMS" beside Restroom 1 and 2). A sign that shares none is not guessed at: a sign
  // on a wall is as near the hallway it faces as the room it names.
  constexpr double kSignReach = 3.0;  // m
  for (const Sign& s : scene.signs) {
    const Vec2 mid = 0.5 * (s.from + s.to);
    const std::vector<std::string> sign_words = lexicon.words(s.text);
    std::size_t best = scene.regions.size();
    double best_d = kSignReach;
    for (std::size_t i = 0; i < scene.regions.size(); ++i) {
      const double d = regionDistance(scene.regions[i], mid);
      if (d > best_d) continue;
      bool shares = false;
      for (const std::string& t : out[first_region + i].terms)
        for (const std::string& w : lexicon.words(t))
          shares = shares || (!lexicon.isGeneric(w) && std::find(sign_words.begin(), sign_words.end(), w) != sign_words.end());
      if (shares) best_d = d, best = i;
    }
    if (best < scene.regions.size()) out[first_region + best].terms.push_back(s.text);
  }
  return out;
}

SceneVocabulary sceneVocabulary(const Scene& scene, const Lexicon& lexicon) {
  return SceneVocabulary(sceneVocabularyEntries(scene, lexicon), lexicon);
}

}  // namespace lisn::sim
