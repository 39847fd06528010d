// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The words the slow loop and the perception stand-ins share: synonyms of the things a
/// LISN instruction can name, mapped to canonical classes ("physician" → "doctor", "pallet
/// jack" → "forklift", "front desk" → "reception desk", "ward" → "patient room", "yellow
/// line markings" → "forbidden zone", "people" → "person", "public areas" → "public area").
/// One table, so that the rule-based modulator and the perception tools never disagree.

#include <string>
#include <string_view>

namespace lisn {

/// Lower case, '_' and '-' as spaces, trimmed, a leading article dropped.
std::string normaliseName(std::string_view name);
/// The canonical class of a known name, or empty.
std::string canonicalName(std::string_view name);
/// The canonical class of the longest known name in free text, or empty; `found`, when
/// given, receives the words that matched.
std::string findNameInText(std::string_view text, std::string* found = nullptr);
/// Whether a canonical class is a kind of person ("person" included).
bool isPersonClass(std::string_view cls);

}  // namespace lisn
