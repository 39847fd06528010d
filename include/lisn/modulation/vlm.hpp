// SPDX-License-Identifier: Apache-2.0
#pragma once
/// \file
/// The VLM modulator: the slow loop over any OpenAI-compatible `POST {endpoint}/chat/completions`
/// (OpenAI, vLLM, llama-server, Ollama, LM Studio), on a worker thread; and the replay
/// modulator that serves a recording back, so that a run against a real model can be rerun
/// offline, byte-identically. docs/modulators.md says how to point it at each server.
///
/// Faults never stop an episode: every HTTP error, 429 (with or without Retry-After;
/// insufficient quota is not retried), 5xx, timeout, refused connection, malformed or
/// truncated JSON, an error body with HTTP 200, vLLM's top-level error, no choices, an empty
/// reply — becomes a note on an empty modulation (the fast loop keeps the last valid one).
/// The API key is read from an environment variable and never printed, logged, recorded or
/// put in an error message.

#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/tools.hpp"

#include <memory>
#include <string>

namespace lisn {

struct VlmConfig {
  std::string endpoint;            ///< base URL, http or https, e.g. "http://127.0.0.1:8000/v1"
  std::string model;               ///< e.g. "gpt-4o"
  std::string api_key_env;         ///< the environment variable holding the key; empty: no key
  double timeout_s = 60.0;         ///< per HTTP call
  int retries = 2;                 ///< extra attempts for 429 and 5xx
  double retry_base_s = 0.5;       ///< backoff base (doubled each attempt, jittered) without Retry-After
  int max_tokens = 1000;
  double temperature = 0.0;
  std::string image_detail = "low";  ///< low | high | auto
  int tool_rounds = 3;             ///< rounds with perception results sent back
  bool fire_and_forget = false;    ///< LISN's single round: tool results are never sent back
  int history = 4;                 ///< earlier view/answer pairs kept in the conversation
  enum class Protocol { kAuto, kTools, kJsonText } protocol = Protocol::kAuto;  ///< native tool calls or JSON in the text
  std::string system_prompt_file;  ///< default: tasks/prompts/modulator.md of the LISN tasks
  std::string record_file;         ///< when set, every exchange is appended here (JSON Lines)
  std::uint64_t seed = 0;          ///< retry jitter
  SafetyEnvelope envelope{};
};

/// Throws std::invalid_argument naming the field when the config cannot work (no endpoint, a
/// URL that is not http(s), no model, a missing key variable, bad numbers).
void validateVlmConfig(const VlmConfig& config);

class VlmModulator final : public Modulator {
 public:
  explicit VlmModulator(VlmConfig config);
  ~VlmModulator() override;
  [[nodiscard]] std::string name() const override { return "vlm"; }
  void request(const Observation& obs) override;
  std::optional<ModulationReply> poll() override;
  std::optional<ModulationReply> wait() override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Serves the responses of a recording (VlmConfig::record_file) in order, through the same
/// parsing and tool dispatch; the recorded latency becomes the measured latency.
class ReplayModulator final : public Modulator {
 public:
  /// Throws std::runtime_error naming the file when it cannot be read.
  explicit ReplayModulator(const std::string& record_file, const VlmConfig& config = {});
  ~ReplayModulator() override;
  /// The name of what it replays: a replayed run is the VLM run, byte for byte.
  [[nodiscard]] std::string name() const override { return "vlm"; }
  void request(const Observation& obs) override;
  std::optional<ModulationReply> poll() override;
  std::optional<ModulationReply> wait() override { return poll(); }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lisn
