// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the fuzz targets share: a scratch directory of their own, the input split into files,
// a perception that always sees what it is asked about, and the safety properties a
// modulation must have whatever the model answered.
#include "lisn/core/controller_params.hpp"
#include "lisn/core/costmap/social_entity_limits.hpp"
#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/tools.hpp"
#include "lisn/sim/episode.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace lisn::fuzz {

// A directory for this process's files, made once and removed at exit (a crash leaves it in
// the temp dir, beside the crash file). Each process of -fork or -jobs has its own.
inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    std::string tmpl = (std::filesystem::temp_directory_path() / "lisn_fuzz_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) {
      std::perror("mkdtemp");
      std::abort();
    }
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(scratchDir(), ignored);
    });
    return std::filesystem::path(tmpl);
  }();
  return dir;
}

inline void writeFile(const std::filesystem::path& file, std::string_view text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", file.c_str());
    std::abort();  // the harness's fault, not the library's: stop at once
  }
}

// The input's files: JSON never holds a raw form feed outside a string (RFC 8259 allows
// space, tab, LF and CR between tokens), so '\f' separates them. At most `max` parts; the
// last one keeps any further separators.
inline std::vector<std::string_view> splitFiles(std::string_view data, std::size_t max) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max) {
    const auto at = data.find('\f');
    if (at == std::string_view::npos) break;
    parts.push_back(data.substr(0, at));
    data.remove_prefix(at + 1);
  }
  parts.push_back(data);
  return parts;
}

// An input refused as the library promises. With LISN_FUZZ_VERBOSE set, says why: to check
// that a seed loads, or what a regression case is refused for.
inline void refused(const std::exception& e) {
  static const bool verbose = std::getenv("LISN_FUZZ_VERBOSE") != nullptr;
  if (verbose) std::fprintf(stderr, "fuzz: refused: %s\n", e.what());
}

// A property the library promises was broken: say which, then abort (libFuzzer saves the input).
[[noreturn]] inline void broken(const std::string& what) {
  std::fprintf(stderr, "fuzz: property broken: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

// A perception that sees, for every name asked, a person and a region of that name (so every
// tool's success path is reachable), and points at any non-empty target.
class SeeingPerception final : public PerceptionTools {
 public:
  std::vector<PerceivedInstance> segment(std::span<const std::string> names) override {
    std::vector<PerceivedInstance> out;
    int id = 1;
    for (std::size_t k = 0; k < names.size() && k < 4; ++k) {
      const double x = 1.0 + static_cast<double>(k);
      PerceivedInstance person;
      person.id = id++;
      person.cls = names[k];
      person.name = names[k] + "_1";
      person.is_person = true;
      person.confidence = 0.9;
      person.pixels = 100 * (k + 1);
      person.position = Vec2(x, 0.5);
      out.push_back(person);
      PerceivedInstance region = person;
      region.id = id++;
      region.name = names[k] + " zone";
      region.is_person = false;
      region.is_region = true;
      region.footprint = {Vec2(x, -1), Vec2(x + 1, -1), Vec2(x + 1, 1), Vec2(x, 1)};
      out.push_back(region);
    }
    return out;
  }
  PerceivedPoints point(std::string_view text) override {
    PerceivedPoints p;
    if (text.empty()) {
      p.reason = "nothing named";
      return p;
    }
    p.target = std::string(text);
    p.name = "the " + std::string(text);
    p.instance_id = 7;
    p.image_points = {Vec2(0.5, 0.5)};
    p.world_points = {Vec2(-13.7, 0.2), Vec2(-13.5, 0.0)};
    return p;
  }
};

// What the dispatcher's safety envelope promises of any modulation (docs/modulators.md):
// every parameter in range, velocities within the robot's limits, entities and the band within
// the costmap's limits, finite goals. (The weight step is not checked here: it chains within
// an update, by design, so calls repeated in one update may move a weight by several steps.)
inline void checkModulation(const Modulation& m, const SafetyEnvelope& env) {
  for (const auto& [name, value] : m.params) {
    if (std::string problem = paramProblem(name, value); !problem.empty()) broken("parameter " + name + ": " + problem);
    if (name == "max_lin_vel" && value > env.hw_max_linear) broken("max_lin_vel beyond the robot's limit");
    if (name == "max_rot_vel" && value > env.hw_max_angular) broken("max_rot_vel beyond the robot's limit");
  }
  using L = SocialEntityLimits;
  for (const EntityMark& e : m.entities)
    if (!(e.cost_value >= 0 && e.cost_value <= L::kMaxCost && e.inflation_radius >= 0 &&
          e.inflation_radius <= L::kMaxInflationRadius && e.decay_rate >= 0 && e.decay_rate <= L::kMaxDecayRate))
      broken("an entity's cost attributes are out of range");
  if (m.follow) {
    const FollowBand& b = m.follow->band;
    if (!(b.d_min >= env.d_min_lo && b.d_min <= b.d_max && b.d_max <= L::kMaxBandDistance)) broken("the follow band is out of range");
  }
  for (const RegionRequest& r : m.regions)
    if (r.cost < 1) broken("a region's cost is 0");
  if (m.goal && !std::isfinite(m.goal->x() + m.goal->y())) broken("the goal is not finite");
  if (m.goal_yaw && !std::isfinite(*m.goal_yaw)) broken("the goal yaw is not finite");
  if (m.velocity_hint && !std::isfinite(m.velocity_hint->first + m.velocity_hint->second)) broken("the velocity hint is not finite");
  if (m.explore && m.explore->size() > 200) broken("an explore target longer than 200 characters");
}

// The modulation as the episode records it (results' slow_loop.jsonl, episodeJson): what a
// model or a tool said must not stop the run's files from being written. episodeJson throws
// if a note, the text or a call is not printable JSON (invalid UTF-8): no catch here.
// LISN_FUZZ_SKIP_RECORDABLE=1 skips it: to fuzz past a known failure of it until it is fixed.
inline void checkRecordable(const Modulation& m) {
  static const bool skip = std::getenv("LISN_FUZZ_SKIP_RECORDABLE") != nullptr;
  if (skip) return;
  sim::EpisodeResult r;
  r.modulations.push_back({10.0, 11.5, "", m.notes, m.text, m.calls, m.not_understood});
  (void)sim::episodeJson(r);
}

}  // namespace lisn::fuzz
