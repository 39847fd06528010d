// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// What a scene calls its things, for the name matcher (lisn/modulation/names.hpp):
///   - people (every pedestrian set, once per name): name, type; looks: appearance;
///   - objects: name, type; dynamic objects the same;
///   - regions: label, label without its number, "<category> area"; the text of each sign
///     within 3 m of the region (the nearest region only: "RESTROOMS" names the restrooms);
///     looks: for a marked category, the marking's colour with "floor marking" ("yellow
///     floor marking": the forbidden zones of the warehouse). Floor colours are not named:
///     the renderer's pale tints would make "white" or "beige" a word of every room.
/// Colours are named by the nearest of twelve basic colours (colourName).

#include "lisn/modulation/names.hpp"
#include "lisn/sim/scene.hpp"

#include <string>
#include <string_view>

namespace lisn::sim {

/// A person's entry: name and type; looks: appearance.
[[nodiscard]] VocabularyEntry personEntry(const PedestrianSpec& person);
[[nodiscard]] std::vector<VocabularyEntry> sceneVocabularyEntries(const Scene& scene, const Lexicon& lexicon = Lexicon::standard());
[[nodiscard]] SceneVocabulary sceneVocabulary(const Scene& scene, const Lexicon& lexicon = Lexicon::standard());

/// The nearest of black, white, grey, red, orange, yellow, green, blue, purple, pink, brown
/// and beige to a "#rrggbb" colour (by RGB distance); empty for a colour that does not parse.
[[nodiscard]] std::string colourName(std::string_view hex);

}  // namespace lisn::sim
