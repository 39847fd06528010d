// SPDX-License-Identifier: Apache-2.0
// The recording loader on any bytes: VlmRecording loads a JSON Lines file or throws
// std::runtime_error naming the line. A recording that loads is then replayed, one request
// after another until it is used up: each request answers, or throws lisn::Error (the run
// differs from the one recorded: a digest that does not match, no exchange left). Anything
// else is a bug.
#include "fuzz_support.hpp"
#include "lisn/modulation/vlm.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto file = lisn::fuzz::scratchDir() / "exchanges.jsonl";
  lisn::fuzz::writeFile(file, {reinterpret_cast<const char*>(data), size});
  std::shared_ptr<lisn::VlmRecording> recording;
  try {
    recording = std::make_shared<lisn::VlmRecording>(file.string());
  } catch (const std::runtime_error& e) {
    lisn::fuzz::refused(e);  // naming the line
    return 0;
  }
  const lisn::ControllerParams params;
  lisn::fuzz::SeeingPerception eyes;
  lisn::Observation obs;
  obs.instruction = "Navigate to the reception desk.";
  obs.params = &params;
  obs.perception = &eyes;
  lisn::ReplayModulator replay(recording, lisn::VlmConfig{});
  for (std::size_t request = 0; request < 8 && recording->served() < recording->size(); ++request) {
    try {
      replay.request(obs);
    } catch (const lisn::Error& e) {
      lisn::fuzz::refused(e);  // not the run recorded
      break;
    }
    const auto reply = replay.poll();
    if (!reply) lisn::fuzz::broken("a request without a reply");
    lisn::fuzz::checkModulation(reply->modulation, lisn::SafetyEnvelope{});
    lisn::fuzz::checkRecordable(reply->modulation);
  }
  return 0;
}
