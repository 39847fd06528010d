// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/vocabulary.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <map>

namespace lisn {
namespace {

const std::map<std::string, std::string>& table() {
  static const std::map<std::string, std::string> k{
      {"doctor", "doctor"}, {"doctors", "doctor"}, {"physician", "doctor"}, {"medic", "doctor"},
      {"nurse", "nurse"}, {"nurses", "nurse"},
      {"visitor", "visitor"}, {"visitors", "visitor"}, {"guest", "visitor"},
      {"patient", "patient"}, {"patients", "patient"},
      {"cleaner", "cleaner"}, {"janitor", "cleaner"},
      {"worker", "worker"}, {"workers", "worker"},
      {"receptionist", "receptionist"},
      {"person", "person"}, {"people", "person"}, {"pedestrian", "person"}, {"pedestrians", "person"},
      {"human", "person"}, {"humans", "person"}, {"persons", "person"},
      {"forklift", "forklift"}, {"fork lift", "forklift"}, {"pallet jack", "forklift"}, {"pallet truck", "forklift"},
      {"reception desk", "reception desk"}, {"front desk", "reception desk"}, {"reception counter", "reception desk"},
      {"counter", "reception desk"}, {"desk", "reception desk"},
      {"reception", "reception"},
      {"patient room", "patient room"}, {"patient rooms", "patient room"}, {"ward", "patient room"}, {"wards", "patient room"},
      {"yellow line", "forbidden zone"}, {"yellow lines", "forbidden zone"}, {"yellow line marking", "forbidden zone"},
      {"yellow line markings", "forbidden zone"}, {"marking", "forbidden zone"}, {"markings", "forbidden zone"},
      {"yellow marking", "forbidden zone"}, {"yellow markings", "forbidden zone"}, {"yellow zone", "forbidden zone"},
      {"yellow zones", "forbidden zone"}, {"forbidden zone", "forbidden zone"}, {"forbidden zones", "forbidden zone"},
      {"restricted area", "forbidden zone"}, {"restricted areas", "forbidden zone"}, {"yellow area", "forbidden zone"},
      {"yellow areas", "forbidden zone"},
      {"public area", "public area"}, {"public areas", "public area"}, {"public space", "public area"},
      {"public spaces", "public area"},
      {"shelf", "shelf"}, {"shelves", "shelf"}, {"rack", "shelf"}, {"bed", "bed"}, {"beds", "bed"},
      {"cone", "cone"}, {"cones", "cone"}, {"traffic cone", "cone"}, {"bench", "bench"}, {"benches", "bench"},
      {"seats", "bench"}, {"chairs", "bench"}, {"trash can", "trash can"}, {"bin", "trash can"}};
  return k;
}

}  // namespace

std::string normaliseName(std::string_view in) {
  std::string s;
  for (char c : in) s += c == '_' || c == '-' ? ' ' : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto trim = [](std::string& x) {
    while (!x.empty() && (std::isspace(static_cast<unsigned char>(x.back())) || x.back() == '.' || x.back() == ',' || x.back() == '!'))
      x.pop_back();
    std::size_t i = 0;
    while (i < x.size() && std::isspace(static_cast<unsigned char>(x[i]))) ++i;
    x.erase(0, i);
  };
  trim(s);
  for (const char* article : {"the ", "a ", "an "})
    if (s.rfind(article, 0) == 0) s.erase(0, std::string_view(article).size());
  trim(s);
  return s;
}

std::string canonicalName(std::string_view name) {
  const auto it = table().find(normaliseName(name));
  return it == table().end() ? std::string() : it->second;
}

std::string findNameInText(std::string_view text, std::string* found) {
  // Words padded by spaces, punctuation as spaces (appended, not concatenated: see GCC bug 105329).
  std::string t(1, ' ');
  t += normaliseName(text);
  t += ' ';
  for (char& c : t)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = ' ';
  std::string best_key, best;
  for (const auto& [key, cls] : table()) {
    std::string padded(1, ' ');
    padded += key;
    padded += ' ';
    if (key.size() > best_key.size() && t.find(padded) != std::string::npos) best_key = key, best = cls;
  }
  if (found) *found = best_key;
  return best;
}

bool isPersonClass(std::string_view cls) {
  static constexpr std::array<std::string_view, 8> kPeople{"person", "doctor", "nurse", "visitor", "patient", "cleaner", "worker",
                                                           "receptionist"};
  return std::find(kPeople.begin(), kPeople.end(), cls) != kPeople.end();
}

}  // namespace lisn
