// SPDX-License-Identifier: Apache-2.0
// The VLM modulator. One exchange = up to tool_rounds HTTP calls: the conversation (system
// prompt, instruction, a bounded history, the current view), the model's tool calls
// dispatched through the one ToolDispatcher, perception results sent back as `tool`
// messages, until the model stops calling tools. httplib is used only in this file.
#include "lisn/modulation/vlm.hpp"
#include "lisn/core/error.hpp"
#include "lisn/modulation/data_dir.hpp"

#include <httplib.h>

#include <atomic>
#include <cstdio>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "lisn/core/encoding.hpp"
#include "lisn/core/random.hpp"
#include "lisn/modulation/rules.hpp"
#include "json_limits.hpp"
#include "vlm_protocol.hpp"

namespace lisn {
namespace {

using Json = nlohmann::json;

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return {};
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// What one HTTP call gave.
std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

struct HttpResult {
  int status = 0;      // 0: no HTTP response at all
  std::string body;
  std::string error;   // transport error, for the note
  double latency_s = 0.0;
  std::optional<double> retry_after_s;
};

}  // namespace

void validateVlmConfig(const VlmConfig& c) {
  if (c.endpoint.rfind("http://", 0) != 0 && c.endpoint.rfind("https://", 0) != 0)
    throw Error("--endpoint must be an http:// or https:// URL, e.g. http://127.0.0.1:8000/v1 (got '" + c.endpoint + "')");
  if (c.model.empty()) throw Error("--model is required with the vlm backend, e.g. --model gpt-4o");
  if (!c.api_key_env.empty() && !std::getenv(c.api_key_env.c_str()))
    throw Error("the environment variable " + c.api_key_env + " (--api-key-env) is not set");
  if (!(c.timeout_s > 0.0) || c.retries < 0 || c.tool_rounds < 1 || c.history < 0 || c.max_tokens < 1 || c.max_reply_bytes < 1 ||
      c.history_images < 1 || !(c.temperature >= 0.0 && c.temperature <= 2.0))
    throw Error("timeout must be > 0, retries ≥ 0, tool rounds ≥ 1, history ≥ 0, history images ≥ 1, max tokens ≥ 1, max reply "
                "bytes ≥ 1, temperature in [0, 2]");
  if (c.max_inflight < 0) throw Error("--max-inflight must be ≥ 0 (0: no cap), got " + std::to_string(c.max_inflight));
  if (c.image_detail != "low" && c.image_detail != "high" && c.image_detail != "auto")
    throw Error("--image-detail expects low, high or auto, got '" + c.image_detail + "'");
}

namespace {
std::string promptFileStem(VlmConfig::Method m) {
  switch (m) {
    case VlmConfig::Method::kVlmNav: return "vlm_nav";
    case VlmConfig::Method::kVlmSocialNav: return "vlm_social_nav";
    case VlmConfig::Method::kModulator: break;
  }
  return "modulator";
}
}  // namespace

std::string vlmSystemPrompt(const VlmConfig& config) {
  const std::string file = config.system_prompt_file.empty()
                               ? (tasksDir() / "prompts" / (promptFileStem(config.method) + ".md")).string()
                               : config.system_prompt_file;
  std::string prompt = readFile(file);
  if (prompt.empty())  // a model told nothing of its tools would answer nonsense
    throw Error("no system prompt in " + file + " (it is missing or empty): set LISN_TASKS_DIR to the tasks folder, or "
                "VlmConfig::system_prompt_file");
  // The parameters' defaults and ranges come from the code, never from the prompt's text.
  constexpr std::string_view kTable = "{{parameters}}";
  if (const auto at = prompt.find(kTable); at != std::string::npos)
    prompt.replace(at, kTable.size(), vlm_protocol::parameterTable(config.envelope));
  return prompt;
}

// The exchange logic, shared by the live client (HTTP transport) and the replay (recorded).
class Exchange {
 public:
  using Transport = std::function<HttpResult(const std::string& body)>;

  Exchange(const VlmConfig& config, Transport transport, const std::atomic<bool>* abandon = nullptr)
      : config_(config), transport_(std::move(transport)), dispatcher_(config.envelope), abandon_(abandon),
        json_mode_(config.protocol == VlmConfig::Protocol::kJsonText), image_turns_(config.history_images),
        send_detail_(config.server != VlmConfig::Server::kOllama) {
    system_prompt_ = vlmSystemPrompt(config);
  }

  // One request's exchange, whatever the reply holds: a reply that does not have the shape
  // its parser expects (a wrong type, a number out of range, a body nested too deep to
  // print) becomes a note on an empty modulation, as every other fault does; the fast loop
  // keeps the last valid modulation and the run goes on.
  ModulationReply run(const Observation& obs, Rng& rng) noexcept {
    try {
      return config_.method == VlmConfig::Method::kModulator ? exchange(obs, rng) : runBaseline(obs, rng);
    } catch (const std::exception& e) {
      ModulationReply reply;
      reply.requested_at_s = obs.time_s;
      reply.modulation.notes.push_back("the reply could not be read: " + clippedForNote(e.what()));  // a huge token is not copied whole
      return reply;
    } catch (...) {
      ModulationReply reply;
      reply.requested_at_s = obs.time_s;
      reply.modulation.notes.push_back("the reply could not be read");
      return reply;
    }
  }

 private:
  // One earlier view and what came of it, as the history keeps it.
  struct Turn {
    std::string caption;
    std::string image_url;  // a data URL; empty when the view had no image
    std::string answer;     // the model's words, and its calls with what each did
  };

  // One HTTP call with retries for 429 and 5xx; the error message, empty on success. An error
  // that says the server takes no tools or fewer images is not retried: the caller adapts.
  std::string call(const Json& body, Rng& rng, ModulationReply& reply, vlm_protocol::Reply& out) {
    std::string error;
    for (int attempt = 0;; ++attempt) {
      if (config_.cancel && config_.cancel->load()) return "interrupted: no call made";
      const HttpResult r = transport_(body.dump());
      reply.measured_latency_s = reply.measured_latency_s.value_or(0.0) + r.latency_s;
      out = {};
      if (r.status == 0) error = r.error.empty() ? "no response" : r.error;
      else error = vlm_protocol::parseReply(r.body, r.status, out);
      reply.prompt_tokens += out.prompt_tokens.value_or(0);
      reply.completion_tokens += out.completion_tokens.value_or(0);
      const bool adapts = vlm_protocol::refusesTools(error) || vlm_protocol::imageLimit(error);
      const bool blind = vlm_protocol::refusesImages(error);
      const bool retryable = !out.quota && !adapts && !blind && (r.status == 429 || r.status >= 500);
      if (error.empty() || !retryable || attempt >= config_.retries) {
        if (out.quota) error += " (insufficient quota: not retried)";
        if (blind)
          error += " (the server takes no images, not retried: serve a vision model; llama-server needs the model's "
                   "projector, --mmproj FILE or -hf; docs/servers.md)";
        return error;
      }
      const double wait = r.retry_after_s ? *r.retry_after_s : config_.retry_base_s * std::pow(2.0, attempt) * rng.uniform(0.5, 1.5);
      // The backoff in short slices: a modulator being destroyed does not wait it out.
      const auto until = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                               std::chrono::duration<double>(std::min(wait, 30.0)));
      while (std::chrono::steady_clock::now() < until) {
        if (abandon_ && abandon_->load()) return "the modulator was shut down during a retry";
        if (config_.cancel && config_.cancel->load()) return "interrupted during a retry";
        std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(until - std::chrono::steady_clock::now(),
                                                                               std::chrono::milliseconds(50)));
      }
    }
  }

  // After an error: whether the server said what to change (no tools, fewer images), the
  // change made and noted in `notes`, so that the round can be asked again. Each adapts once.
  bool adapt(const std::string& error, std::vector<std::string>& notes) {
    if (!json_mode_ && config_.protocol == VlmConfig::Protocol::kAuto && config_.method == VlmConfig::Method::kModulator &&
        vlm_protocol::refusesTools(error)) {
      json_mode_ = true;
      notes.push_back("vlm: the server takes no tools (" + clippedForNote(error, 200) +
                      "): falling back to JSON in the reply text (--protocol json) for the rest of the episode");
      return true;
    }
    if (const auto limit = vlm_protocol::imageLimit(error); limit && *limit >= 1 && *limit < image_turns_) {
      image_turns_ = *limit;
      notes.push_back("vlm: the server takes at most " + std::to_string(*limit) + " image(s) a request: older views go as text " +
                      "from now on (--vlm-history-images " + std::to_string(*limit) + ")");
      return true;
    }
    return false;
  }

  Json imagePart(const std::string& url) const {
    Json image{{"url", url}};
    if (send_detail_) image["detail"] = config_.image_detail;  // Ollama's endpoint has no detail
    return {{"type", "image_url"}, {"image_url", image}};
  }

  std::string caption(const Observation& obs) const {
    std::string c = "Current view at t = " + std::to_string(obs.time_s) + " s.";
    if (config_.method == VlmConfig::Method::kModulator) {
      if (obs.params) c += "\n" + vlm_protocol::currentParameters(*obs.params);
      c += "\n" + obs.navigator.describe(obs.time_s);
    }
    if (config_.method == VlmConfig::Method::kVlmNav) {
      c += " The numbered red rays are the actions you can take:";
      for (const CandidateAction& a : vlmNavCandidates(obs, config_.vlm_nav)) c += " " + std::to_string(a.number);
      c += "; 0 = turn around.";
    }
    return c;
  }

  // The conversation up to the current view: system prompt, instruction, the earlier turns
  // (images only in the latest image_turns_ − 1 of them: servers limit images per request,
  // vLLM to one by default), the current view.
  Json conversation(const Observation& obs, const std::string& current_caption, const std::string& current_image) const {
    Json messages = Json::array();
    std::string system = system_prompt_;
    if (json_mode_) system += vlm_protocol::jsonProtocolInstructions(config_.envelope);
    messages.push_back({{"role", "system"}, {"content", system}});
    messages.push_back({{"role", "user"}, {"content", obs.instruction}});
    const std::size_t with_images = static_cast<std::size_t>(std::max(0, image_turns_ - (current_image.empty() ? 0 : 1)));
    for (std::size_t k = 0; k < history_.size(); ++k) {
      const Turn& t = history_[k];
      const bool image = !t.image_url.empty() && history_.size() - k <= with_images;
      Json parts = Json::array({{{"type", "text"}, {"text", image || t.image_url.empty() ? t.caption : t.caption + " (its image is no longer sent)"}}});
      if (image) parts.push_back(imagePart(t.image_url));
      messages.push_back({{"role", "user"}, {"content", parts}});
      messages.push_back({{"role", "assistant"}, {"content", t.answer}});
    }
    Json parts = Json::array({{{"type", "text"}, {"text", current_caption}}});
    if (!current_image.empty()) parts.push_back(imagePart(current_image));
    messages.push_back({{"role", "user"}, {"content", parts}});
    return messages;
  }

  Json requestBody(const Json& messages) const {
    Json body{{"model", config_.model}, {"messages", messages}, {"max_tokens", config_.max_tokens}, {"temperature", config_.temperature}};
    if (config_.method == VlmConfig::Method::kModulator && !json_mode_) {
      body["tools"] = Json::parse(ToolDispatcher::schemasJson(config_.envelope));
      body["tool_choice"] = "auto";
    }
    return body;
  }

  void remember(Turn turn) {
    history_.push_back(std::move(turn));
    while (history_.size() > static_cast<std::size_t>(config_.history)) history_.pop_front();
  }

  static std::string viewImage(const Observation& obs) {
    return obs.view && !obs.view->jpeg.empty() ? "data:image/jpeg;base64," + base64(obs.view->jpeg) : std::string();
  }

  // A baseline's one round: its words, parsed into what the method does with them.
  ModulationReply runBaseline(const Observation& obs, Rng& rng) {
    ModulationReply reply;
    reply.requested_at_s = obs.time_s;
    const std::string cap = caption(obs), image = viewImage(obs);
    Modulation m;
    vlm_protocol::Reply out;
    std::string error;
    do {
      error = call(requestBody(conversation(obs, cap, image)), rng, reply, out);
    } while (!error.empty() && adapt(error, m.notes));
    const std::string& text = out.text;
    auto excerpt = [&] { return clippedForNote(text, 120); };
    if (!error.empty()) {
      m.notes.push_back("vlm: " + error);
    } else if (config_.method == VlmConfig::Method::kVlmNav) {
      std::vector<std::string> notes = std::move(m.notes);
      if (const auto k = parseVlmNavAction(text)) m = vlmNavActionModulation(*k, obs, config_.vlm_nav);
      else m.notes.push_back("vlm_nav: the reply has no {'action': k}: \"" + excerpt() + "\"");
      m.notes.insert(m.notes.begin(), notes.begin(), notes.end());
    } else {
      const auto words = parseSocialNavReply(text);
      const auto hint = words ? socialNavHint(words->first, words->second) : std::nullopt;
      if (hint) {
        m.velocity_hint = hint;
        m.goal = socialNavGoal(parseInstruction(obs), obs);
      } else {
        m.notes.push_back("vlm_social_nav: the reply has no \"Move DIRECTION with SPEED\": \"" + excerpt() + "\"");
      }
    }
    m.text = text;
    if (error.empty()) remember({cap, image, text});
    reply.modulation = std::move(m);
    return reply;
  }

  // The modulator's rounds: tool calls dispatched as they come, perception results sent back
  // (as tool messages, or in the JSON protocol as a user message), until the model calls no
  // perception tool or the rounds run out. A failed later round keeps what the earlier ones
  // applied.
  ModulationReply exchange(const Observation& obs, Rng& rng) {
    ModulationReply reply;
    reply.requested_at_s = obs.time_s;
    Modulation m;
    dispatcher_.begin(obs.params ? *obs.params : ControllerParams{});
    const std::string cap = caption(obs), image = viewImage(obs);
    Json messages = conversation(obs, cap, image);
    std::string last_text, calls_summary;
    for (int round = 0; round < config_.tool_rounds; ++round) {
      vlm_protocol::Reply out;
      const std::string error = call(requestBody(messages), rng, reply, out);
      if (!error.empty()) {
        if (adapt(error, m.notes)) {  // asked again in the form the server takes; earlier rounds' results are gone
          messages = conversation(obs, cap, image);
          --round;
          continue;
        }
        m.notes.push_back("vlm: " + error + " (round " + std::to_string(round + 1) + ")");
        break;  // the fast loop keeps what earlier rounds applied, and the last valid modulation
      }
      last_text = out.text;
      if (out.calls.empty()) break;
      if (json_mode_) {
        messages.push_back({{"role", "assistant"}, {"content", out.text}});
      } else {
        Json assistant{{"role", "assistant"}, {"content", out.text.empty() ? Json(nullptr) : Json(out.text)}};
        Json tc = Json::array();
        for (const ToolCall& c : out.calls)
          tc.push_back({{"id", c.id}, {"type", "function"}, {"function", {{"name", c.name}, {"arguments", c.arguments}}}});
        assistant["tool_calls"] = tc;
        messages.push_back(assistant);
      }
      bool perception_called = false;
      std::string results;
      for (const ToolCall& c : out.calls) {
        const ToolOutcome o = dispatcher_.dispatch(c, m, obs.perception);
        perception_called = perception_called || c.name != "update_sfm_param";
        calls_summary += "\n- " + clippedForNote(c.name, 80) + "(" + clippedForNote(c.arguments, 200) + "): " + clippedForNote(o.result, 200);
        if (json_mode_) results += "\n- " + clippedForNote(c.name, 80) + ": " + o.result;
        else messages.push_back({{"role", "tool"}, {"tool_call_id", c.id}, {"content", o.result}});
      }
      if (config_.fire_and_forget || !perception_called) break;
      if (json_mode_) messages.push_back({{"role", "user"}, {"content", "Results of your calls:" + results}});
    }
    m.text = last_text;
    std::string answer = last_text.empty() ? std::string("(no words)") : last_text;
    if (!calls_summary.empty()) answer += "\nMy calls and what they did:" + calls_summary;
    remember({cap, image, answer});
    reply.modulation = std::move(m);
    return reply;
  }

  VlmConfig config_;
  Transport transport_;
  ToolDispatcher dispatcher_;
  const std::atomic<bool>* abandon_;  // the owner is going: stop retrying
  bool json_mode_;                    // JSON in the reply text: asked for, or the server refused tools
  int image_turns_;                   // images a request carries at most
  bool send_detail_;
  std::string system_prompt_;
  std::deque<Turn> history_;
};


// ------------------------------------------------------------------------------------------

namespace {

// The cap on calls in flight across every VlmModulator of the process (--max-inflight, for a
// --jobs sweep against a server that takes few at a time).
class InflightGate {
 public:
  // Waits for a slot (limit 0: no cap); false when `stop` says to give up.
  bool acquire(int limit, const std::function<bool()>& stop) {
    std::unique_lock<std::mutex> lock(mu_);
    while (limit > 0 && in_flight_ >= limit) {
      if (stop()) return false;
      cv_.wait_for(lock, std::chrono::milliseconds(50));
    }
    ++in_flight_;
    return true;
  }
  void release() {
    std::lock_guard<std::mutex> lock(mu_);
    --in_flight_;
    cv_.notify_one();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  int in_flight_ = 0;
};

InflightGate& inflightGate() {
  static InflightGate gate;
  return gate;
}

}  // namespace

struct VlmModulator::Impl {
  VlmConfig config;
  std::unique_ptr<Exchange> exchange;
  Rng rng;
  std::mutex mu;
  std::condition_variable cv;
  std::optional<Observation> queued;    // the newest request not yet started
  // Its controller parameters, copied at request(): Observation::params points at the
  // navigator's, which the caller's thread changes when it applies a reply.
  std::optional<ControllerParams> queued_params;
  std::optional<ModulationReply> ready;
  bool busy = false, stop = false;
  std::atomic<bool> abandon{false};  // set by the destructor: a call in flight gives up
  std::size_t replaced = 0;          // requests replaced before they started, for the next reply's notes
  std::string record_failure;        // set on the worker thread; poll() and wait() throw it
  std::thread worker;
  std::string host, path_prefix;

  explicit Impl(VlmConfig c) : config(std::move(c)), rng(config.seed) {
    validateVlmConfig(config);
    const auto scheme_end = config.endpoint.find("://") + 3;
    const auto path_start = config.endpoint.find('/', scheme_end);
    host = config.endpoint.substr(0, path_start);
    path_prefix = path_start == std::string::npos ? "" : config.endpoint.substr(path_start);
    while (!path_prefix.empty() && path_prefix.back() == '/') path_prefix.pop_back();
    exchange = std::make_unique<Exchange>(config, [this](const std::string& body) { return post(body); }, &abandon);
    worker = std::thread([this] { loop(); });
  }
  ~Impl() {
    abandon = true;  // a call in flight gives up at its next byte or read timeout
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
    }
    cv.notify_all();
    worker.join();
  }

  // One call, bounded as a whole: connecting, sending, the headers and the body all within
  // timeout_s of the start (a server that drips its headers or its body a byte at a time, or
  // streams for ever, is cut off), at most max_reply_bytes of the body (after any
  // decompression). A watchdog thread cuts the socket (httplib's stop()) at the deadline, when
  // the modulator is being destroyed, or on config.cancel, within 50 ms: a blocking read does
  // not wait for its own timeout.
  // A request through the cache (--cache: a response kept by the request's content is served
  // again without a call), the cap on calls in flight across the process (--max-inflight),
  // the key scrubbed, the exchange recorded.
  HttpResult post(const std::string& body) {
    const std::filesystem::path cached = cacheFile(body);
    std::optional<HttpResult> hit = cached.empty() ? std::nullopt : readCache(cached);
    HttpResult r;
    if (hit) {
      r = std::move(*hit);
    } else if (!inflightGate().acquire(config.max_inflight, [&] { return abandon.load() || (config.cancel && config.cancel->load()); })) {
      r.error = "interrupted while waiting for a free request slot (--max-inflight)";
    } else {
      r = send(body);
      inflightGate().release();
      scrubKey(r);
      if (!cached.empty() && r.status == 200 && r.error.empty()) writeCache(cached, r);
    }
    if (!config.record_file.empty()) record(body, r);
    return r;
  }

  // The cache file of a request: two 64-bit digests of the endpoint and the body (the body
  // names the model); empty without --cache.
  std::filesystem::path cacheFile(const std::string& body) const {
    if (config.cache_dir.empty()) return {};
    const std::string keyed = config.endpoint + "\n" + body;
    char name[48];
    std::snprintf(name, sizeof name, "%016llx%016llx.json", static_cast<unsigned long long>(hashString(keyed)),
                  static_cast<unsigned long long>(hashString(std::to_string(keyed.size()) + keyed)));
    return std::filesystem::path(config.cache_dir) / name;
  }
  static std::optional<HttpResult> readCache(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return std::nullopt;
    try {
      std::stringstream text;
      text << in.rdbuf();
      const Json j = json_limits::parse(text.str());
      HttpResult r;
      r.status = j.at("status").get<int>();
      r.body = j.at("response").get<std::string>();
      r.latency_s = j.at("latency_s").get<double>();  // the call's: --latency modulator=model reproduces
      return r;
    } catch (const std::exception&) {
      return std::nullopt;  // a damaged entry is a miss; the call rewrites it
    }
  }
  void writeCache(const std::filesystem::path& file, const HttpResult& r) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
    const std::filesystem::path tmp = file.string() + ".partial" + std::to_string(reinterpret_cast<std::uintptr_t>(this));
    {
      std::ofstream out(tmp, std::ios::binary);
      out << Json{{"status", r.status}, {"latency_s", r.latency_s}, {"response", r.body}}.dump(-1, ' ', false, Json::error_handler_t::replace);
      if (!out) return;  // a cache that cannot be written is only a slower run
    }
    std::filesystem::rename(tmp, file, ec);  // whole or not at all, whichever job writes it
  }

  HttpResult send(const std::string& body) {
    HttpResult r;
    httplib::Client cli(host);
    const auto secs = static_cast<time_t>(config.timeout_s);
    const auto usecs = static_cast<time_t>((config.timeout_s - static_cast<double>(secs)) * 1e6);
    cli.set_connection_timeout(secs, usecs);
    cli.set_read_timeout(secs, usecs);
    cli.set_write_timeout(secs, usecs);
    httplib::Request req;
    req.method = "POST";
    req.path = path_prefix + "/chat/completions";
    if (!config.api_key_env.empty())
      if (const char* key = std::getenv(config.api_key_env.c_str())) req.set_header("Authorization", std::string("Bearer ") + key);
    req.set_header("Content-Type", "application/json");
    req.body = body;
    const auto t0 = std::chrono::steady_clock::now();
    const auto deadline = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(config.timeout_s));
    std::string received;
    std::mutex cut_mu;  // `cut` is written by this thread and by the watchdog
    std::string cut;
    // Why the call must end now, or nothing.
    auto reason = [&]() -> std::string {
      if (abandon.load()) return "the modulator was shut down during the call";
      if (config.cancel && config.cancel->load()) return "interrupted during the call";
      if (std::chrono::steady_clock::now() > deadline) return "no complete reply within the " + seconds(config.timeout_s) + " s timeout (the whole call)";
      return {};
    };
    auto keepGoing = [&] {
      std::lock_guard<std::mutex> lock(cut_mu);
      if (cut.empty()) cut = reason();
      return cut.empty();
    };
    std::mutex done_mu;
    std::condition_variable done_cv;
    bool call_done = false;
    std::thread watchdog([&] {
      std::unique_lock<std::mutex> lock(done_mu);
      while (!call_done) {
        if (!keepGoing()) cli.stop();  // again every 50 ms: a stop() during connect finds no socket yet
        done_cv.wait_for(lock, std::chrono::milliseconds(50));
      }
    });
    req.content_receiver = [&](const char* data, std::size_t n, std::uint64_t, std::uint64_t) {
      if (!keepGoing()) return false;
      if (received.size() + n > config.max_reply_bytes) {
        cut = "the reply is larger than " + std::to_string(config.max_reply_bytes) + " bytes (max_reply_bytes)";
        return false;
      }
      received.append(data, n);
      return true;
    };
    req.progress = [&](std::uint64_t, std::uint64_t) { return keepGoing(); };
    httplib::Response res;
    httplib::Error err = httplib::Error::Success;
    const bool sent = cli.send(req, res, err);
    {
      std::lock_guard<std::mutex> lock(done_mu);
      call_done = true;
    }
    done_cv.notify_all();
    watchdog.join();
    r.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!sent || !cut.empty()) {
      r.error = !cut.empty() ? cut + "; dropped"
                             : "cannot reach " + host + path_prefix + "/chat/completions: " + httplib::to_string(err);
    } else {
      r.status = res.status;
      r.body = std::move(received);
      if (res.has_header("Retry-After")) {
        try {
          const double seconds = std::stod(res.get_header_value("Retry-After"));
          if (std::isfinite(seconds) && seconds >= 0.0) r.retry_after_s = seconds;  // "nan" must not reach sleep_for
        } catch (const std::exception&) {
          // an HTTP date or garbage: fall back to the jittered backoff
        }
      }
    }
    return r;
  }

  // A server that echoes the request (some proxies and debug servers do) must not put the key
  // into the notes, slow_loop.jsonl or the recording.
  void scrubKey(HttpResult& r) const {
    if (config.api_key_env.empty()) return;
    const char* key = std::getenv(config.api_key_env.c_str());
    if (!key || !*key) return;
    const std::string k = key;
    for (std::string* text : {&r.body, &r.error})
      for (std::size_t at = text->find(k); at != std::string::npos; at = text->find(k, at + 9)) text->replace(at, k.size(), "[api key]");
  }

  void record(const std::string& request_body, const HttpResult& r) {
    // The request is recorded as a digest: the body carries no secret (the key travels in a
    // header only), but images are large. Replay checks it.
    Json line{{"request_digest", std::to_string(hashString(request_body))}, {"model", config.model}, {"status", r.status},
              {"latency_s", r.latency_s}, {"response", r.body}, {"error", r.error}};
    if (r.retry_after_s) line["retry_after_s"] = *r.retry_after_s;
    std::ofstream out(config.record_file, std::ios::app);
    out << line.dump(-1, ' ', false, Json::error_handler_t::replace) << "\n";  // a body of raw bytes stays recordable
    out.flush();
    if (!out) {
      std::lock_guard<std::mutex> lock(mu);
      if (record_failure.empty()) record_failure = "cannot append to the recording " + config.record_file + " (--record)";
    }
  }

  void throwIfRecordFailed() {  // with mu held
    if (!record_failure.empty()) throw Error(record_failure);
  }

  void loop() {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      cv.wait(lock, [&] { return stop || queued.has_value(); });
      if (stop) return;
      Observation obs = std::move(*queued);
      queued.reset();
      const std::optional<ControllerParams> params = std::exchange(queued_params, std::nullopt);
      if (params) obs.params = &*params;
      const std::size_t replaced_before = std::exchange(replaced, 0);
      busy = true;
      lock.unlock();
      ModulationReply reply = exchange->run(obs, rng);
      if (replaced_before > 0)
        reply.modulation.notes.push_back("vlm: " + std::to_string(replaced_before) + " earlier request" +
                                         (replaced_before == 1 ? " was" : "s were") +
                                         " replaced by newer ones before a call could start (the model is slower than the ask period)");
      lock.lock();
      busy = false;
      ready = std::move(reply);  // never dropped: the episode applies it when it polls
      cv.notify_all();
    }
  }
};

VlmModulator::VlmModulator(VlmConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {}
VlmModulator::~VlmModulator() = default;

void VlmModulator::request(const Observation& obs) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  if (impl_->queued) ++impl_->replaced;  // not started yet: the newer view replaces it
  impl_->queued = obs;
  impl_->queued_params = obs.params ? std::optional<ControllerParams>(*obs.params) : std::nullopt;
  impl_->cv.notify_all();
}

std::optional<ModulationReply> VlmModulator::poll() {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->throwIfRecordFailed();
  return std::exchange(impl_->ready, std::nullopt);
}

std::optional<ModulationReply> VlmModulator::wait() {
  std::unique_lock<std::mutex> lock(impl_->mu);
  impl_->cv.wait(lock, [&] { return impl_->ready.has_value() || (!impl_->busy && !impl_->queued); });
  impl_->throwIfRecordFailed();
  return std::exchange(impl_->ready, std::nullopt);
}

// ------------------------------------------------------------------------------------------

struct VlmRecording::Impl {
  std::vector<Json> lines;
  std::size_t next = 0;
  std::string file;
};

VlmRecording::VlmRecording(const std::string& record_file) : impl_(std::make_unique<Impl>()) {
  std::ifstream in(record_file);
  if (!in) throw std::runtime_error("cannot read the recording '" + record_file + "'");
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    try {
      impl_->lines.push_back(json_limits::parse(line));
    } catch (const std::exception& e) {  // a syntax error, a number beyond a double, too deep
      throw std::runtime_error(record_file + ":" + std::to_string(n) + ": not a JSON line (" + clippedForNote(e.what(), 200) + ")");
    }
    if (!impl_->lines.back().is_object())
      throw std::runtime_error(record_file + ":" + std::to_string(n) + ": expected an object (one exchange), got " +
                               clippedForNote(impl_->lines.back().dump(), 80));
  }
  if (impl_->lines.empty()) throw std::runtime_error("the recording '" + record_file + "' holds no exchange");
  impl_->file = record_file;
}
VlmRecording::~VlmRecording() = default;
std::size_t VlmRecording::size() const { return impl_->lines.size(); }
std::size_t VlmRecording::served() const { return impl_->next; }

struct ReplayModulator::Impl {
  std::shared_ptr<VlmRecording> recording;
  std::unique_ptr<Exchange> exchange;
  Rng rng{0};
  std::optional<ModulationReply> ready;
  std::string mismatch;  // why the run is not the one recorded; request() throws it
};

ReplayModulator::ReplayModulator(const std::string& record_file, const VlmConfig& config)
    : ReplayModulator(std::make_shared<VlmRecording>(record_file), config) {}

ReplayModulator::ReplayModulator(std::shared_ptr<VlmRecording> recording, const VlmConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->recording = std::move(recording);
  VlmConfig c = config;
  c.retry_base_s = 0.0;  // a replay never waits
  const VlmRecording::Impl& first = *impl_->recording->impl_;
  if (c.model.empty() && first.lines.front().contains("model") && first.lines.front()["model"].is_string())
    c.model = first.lines.front()["model"].get<std::string>();  // the request carries it, and so its digest
  impl_->exchange = std::make_unique<Exchange>(c, [this](const std::string& body) {
    HttpResult r;
    VlmRecording::Impl& rec = *impl_->recording->impl_;
    if (rec.next >= rec.lines.size()) {
      impl_->mismatch = rec.file + ": the recording has no exchange left after " + std::to_string(rec.lines.size()) +
                        ": this run asks more than the recorded one did";
      r.error = impl_->mismatch;
      return r;
    }
    const Json& l = rec.lines[rec.next++];
    if (l.contains("request_digest")) {
      const std::string asked = std::to_string(hashString(body));
      if (!l["request_digest"].is_string() || l["request_digest"].get<std::string>() != asked) {
        impl_->mismatch = rec.file + ":" + std::to_string(rec.next) + ": this run's request differs from the recorded one (digest " +
                          asked + ", recorded " + clippedForNote(l["request_digest"].dump(), 40) +
                          "): a recording of another task, method, scenario or configuration";
        r.error = impl_->mismatch;
        return r;
      }
    }
    r.status = l.value("status", 0);
    r.body = l.value("response", "");
    r.error = l.value("error", "");
    r.latency_s = l.value("latency_s", 0.0);
    if (l.contains("retry_after_s")) r.retry_after_s = 0.0;
    return r;
  });
}
ReplayModulator::~ReplayModulator() = default;

void ReplayModulator::request(const Observation& obs) {
  impl_->ready = impl_->exchange->run(obs, impl_->rng);
  if (!impl_->mismatch.empty()) throw Error(impl_->mismatch);
}
std::optional<ModulationReply> ReplayModulator::poll() { return std::exchange(impl_->ready, std::nullopt); }

}  // namespace lisn
