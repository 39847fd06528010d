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
/// put in an error message; a server that echoes it back has it replaced by "[api key]" in the
/// reply before anything reads or records it. Only a recording that cannot be written stops
/// an episode (poll() and wait() throw lisn::Error): a run must not lose what it records.
///
/// A request starts its call when the one in flight has answered; a newer request replaces
/// one not started yet (the replaced one is counted in the next reply's notes). A reply in
/// flight is never dropped, so a model slower than the ask period still has replies applied.

#include "lisn/modulation/baselines.hpp"
#include "lisn/modulation/modulator.hpp"
#include "lisn/modulation/tools.hpp"

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>

namespace lisn {

struct VlmConfig {
  /// What the model is asked: LISN's tool calls (the modulator), or one of the baselines'
  /// answers — VLM-Nav's `{'action': k}` over the numbered view, VLM-Social-Nav's
  /// "Move DIRECTION with SPEED". The baselines send no tools and take one round.
  enum class Method : std::uint8_t { kModulator, kVlmNav, kVlmSocialNav } method = Method::kModulator;
  VlmNavCandidates vlm_nav{};      ///< the rays VLM-Nav's numbers mean when the view has none
  std::string endpoint;            ///< base URL, http or https, e.g. "http://127.0.0.1:8000/v1"
  std::string model;               ///< e.g. "gpt-4o"
  std::string api_key_env;         ///< the environment variable holding the key; empty: no key
  double timeout_s = 60.0;         ///< per HTTP call: its reply complete within it (connect, send and headers each within it too)
  std::size_t max_reply_bytes = std::size_t{16} << 20;  ///< a longer reply (decompressed) is dropped
  int retries = 2;                 ///< extra attempts for 429 and 5xx
  double retry_base_s = 0.5;       ///< backoff base (doubled each attempt, jittered) without Retry-After
  int max_tokens = 1000;
  double temperature = 0.0;
  std::string image_detail = "low";  ///< low | high | auto
  int tool_rounds = 3;             ///< rounds with perception results sent back
  bool fire_and_forget = false;    ///< LISN's single round: tool results are never sent back
  int history = 4;                 ///< earlier view/answer turns kept in the conversation (their calls and results summarised)
  /// Images a request carries at most: the current view's and those of the latest earlier
  /// turns; older turns go as text. vLLM takes one by default (--limit-mm-per-prompt); a
  /// server's "at most N image(s)" error lowers it for the rest of the episode.
  int history_images = 1;
  /// Native tool calls (kTools), JSON in the reply text (kJsonText: the prompt gives the exact
  /// shape, results come back as user messages, no tool-role message is sent), or kAuto: tools
  /// until the server says it takes none, then JSON for the rest of the episode (noted).
  enum class Protocol { kAuto, kTools, kJsonText } protocol = Protocol::kAuto;
  /// The server family, for what the wire format cannot say (docs/servers.md): Ollama's
  /// endpoint gets no image `detail`. Everything else is read from the server's answers.
  enum class Server { kGeneric, kOpenAI, kVllm, kOllama, kLlamaCpp } server = Server::kGeneric;
  std::string system_prompt_file;  ///< default: tasks/prompts/<modulator|vlm_nav|vlm_social_nav>.md
  std::string record_file;         ///< when set, every exchange is appended here (JSON Lines)
  /// When set, a folder of responses by request content: a request made before (same
  /// endpoint, same body) is answered from it without a call, with the latency it had; only
  /// HTTP 200 replies are kept. A rerun of a sweep costs nothing and gives the same results.
  std::string cache_dir;
  int max_inflight = 0;            ///< calls in flight at once across the process; 0: no cap
  /// When set and true, calls in flight and retry waits give up at once (within 50 ms), and
  /// no new call starts: a program's Ctrl-C (lisn_bench points it at its signal flag).
  const std::atomic<bool>* cancel = nullptr;
  std::uint64_t seed = 0;          ///< retry jitter
  SafetyEnvelope envelope{};
};

/// Throws lisn::Error naming the field when the config cannot work (no endpoint, a
/// URL that is not http(s), no model, a missing key variable, bad numbers).
void validateVlmConfig(const VlmConfig& config);

/// The system prompt a VlmModulator of `config` sends: config.system_prompt_file, else the
/// method's tasks/prompts/<method>.md, with "{{parameters}}" replaced by the controller's
/// parameters, their defaults and ranges from the code. Throws lisn::Error when it is missing
/// or empty.
std::string vlmSystemPrompt(const VlmConfig& config);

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

/// A recording (VlmConfig::record_file) loaded for replay: its exchanges and a cursor that
/// every ReplayModulator sharing it advances, so that the episodes of a run, each with its own
/// modulator, are served the exchanges in the order they were recorded.
class VlmRecording {
 public:
  /// Throws std::runtime_error naming the file (and the line) when it cannot be read, or
  /// when it holds no exchange.
  explicit VlmRecording(const std::string& record_file);
  ~VlmRecording();
  [[nodiscard]] std::size_t size() const;
  [[nodiscard]] std::size_t served() const;

 private:
  friend class ReplayModulator;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Serves the responses of a recording in order, through the same parsing and tool dispatch
/// as the live client (with `config.method`); the recorded latency becomes the measured one.
/// Each request must be the one recorded: request() throws lisn::Error when its digest differs
/// from the recorded `request_digest` (a recording of another task, method or configuration),
/// or when the recording has no exchange left. A line without a digest (one written by hand)
/// is served unchecked. An empty `config.model` takes the recorded one.
class ReplayModulator final : public Modulator {
 public:
  ReplayModulator(std::shared_ptr<VlmRecording> recording, const VlmConfig& config = {});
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
