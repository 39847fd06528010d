// SPDX-License-Identifier: Apache-2.0
// The VLM client's reply parsing and tool dispatch, through the public replay path: the input
// is a flags byte, then up to four HTTP bodies separated by '\f', served in order as a
// recording (JSON Lines, no request digest, so nothing is checked against the request). The
// flags choose the method (LISN's tool calls, VLM-Nav, VLM-Social-Nav), native tools or JSON
// in the text, fire and forget, and whether the first body comes with HTTP 500 (a retry).
// Each request answers with a reply whose modulation keeps the safety envelope and can be
// written to the episode's record (its notes, text and calls are JSON-printable); running out
// of recorded exchanges is a lisn::Error. Anything else is a bug.
#include "fuzz_support.hpp"
#include "lisn/modulation/vlm.hpp"
#include "lisn/sim/episode.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>

namespace {

lisn::Observation observation(lisn::PerceptionTools* eyes, const lisn::ControllerParams* params, bool drawn) {
  lisn::Observation o;
  o.time_s = 10.0;
  o.instruction = "Follow the doctor to the reception desk.";
  o.params = params;
  o.perception = eyes;
  // For the baselines' own reading of the instruction.
  o.vocabulary = std::make_shared<const lisn::SceneVocabulary>(std::vector<lisn::VocabularyEntry>{
      {lisn::VocabularyEntry::Kind::kPerson, "Doctor_1", {"Doctor_1", "doctor"}, {}},
      {lisn::VocabularyEntry::Kind::kObject, "reception_desk", {"reception_desk", "reception desk"}, {}}});
  if (drawn) o.candidates = {{2, 1.2, 0.5}, {5, 1.7, 0.0}, {9, 0.6, -0.4}};  // VLM-Nav's numbers as drawn
  o.navigator.goal = lisn::Vec2(-13.7, 0.0);
  return o;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t flags = data[0];
  const auto bodies = lisn::fuzz::splitFiles({reinterpret_cast<const char*>(data + 1), size - 1}, 4);

  lisn::VlmConfig config;
  switch (flags & 3) {
    case 1: config.method = lisn::VlmConfig::Method::kVlmNav; break;
    case 2: config.method = lisn::VlmConfig::Method::kVlmSocialNav; break;
    default: config.method = lisn::VlmConfig::Method::kModulator; break;
  }
  if (flags & 4) config.protocol = lisn::VlmConfig::Protocol::kJsonText;
  config.fire_and_forget = (flags & 8) != 0;
  config.retries = 1;

  std::string lines;
  for (std::size_t k = 0; k < bodies.size(); ++k) {
    const int status = k == 0 && (flags & 16) ? 500 : 200;
    lines += nlohmann::json{{"status", status}, {"latency_s", 1.5}, {"response", std::string(bodies[k])}, {"error", ""}}.dump(
                 -1, ' ', false, nlohmann::json::error_handler_t::replace) +
             "\n";
  }
  const auto file = lisn::fuzz::scratchDir() / "exchanges.jsonl";
  lisn::fuzz::writeFile(file, lines);

  const lisn::ControllerParams params;
  lisn::fuzz::SeeingPerception eyes;
  const lisn::Observation obs = observation(&eyes, &params, (flags & 32) != 0);
  auto recording = std::make_shared<lisn::VlmRecording>(file.string());  // well-formed lines: must load
  lisn::ReplayModulator replay(recording, config);
  // Two requests, the second with the first in its history, while exchanges last.
  for (int request = 0; request < 2 && recording->served() < recording->size(); ++request) {
    try {
      replay.request(obs);
    } catch (const lisn::Error& e) {
      lisn::fuzz::refused(e);  // the recording ran out: the run asks more than was recorded
      break;
    }
    const auto reply = replay.poll();
    if (!reply) lisn::fuzz::broken("a request without a reply");
    lisn::fuzz::checkModulation(reply->modulation, config.envelope);
    lisn::fuzz::checkRecordable(reply->modulation);
  }
  return 0;
}
