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
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>

#include "lisn/core/encoding.hpp"
#include "lisn/core/random.hpp"
#include "lisn/modulation/rules.hpp"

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

// Parses the model's reply: tool calls (native or JSON in the text) and its text. Returns an
// error message when the reply is not a usable completion.
std::string parseReply(const std::string& body, int status, std::vector<ToolCall>& calls, std::string& text, Json& assistant,
                       bool& is_quota) {
  Json j;
  try {
    j = Json::parse(body);
  } catch (const Json::parse_error& e) {
    if (status >= 400) return "HTTP " + std::to_string(status) + " with a body that is not JSON";
    return std::string("the reply is not valid JSON (") + e.what() + ")";
  }
  if (j.is_object() && j.contains("error")) {  // OpenAI-style, also with HTTP 200 (LM Studio)
    const Json& e = j["error"];
    const std::string msg = e.is_object() ? e.value("message", e.dump()) : e.dump();
    const std::string code = e.is_object() && e.contains("code") ? (e["code"].is_string() ? e["code"].get<std::string>() : e["code"].dump()) : "";
    const std::string type = e.is_object() ? e.value("type", "") : "";
    is_quota = code == "insufficient_quota" || type == "insufficient_quota";
    return "the server answered with an error (HTTP " + std::to_string(status) + "): " + clippedForNote(msg) +
           (code.empty() ? "" : " [" + clippedForNote(code, 80) + "]");
  }
  if (j.is_object() && j.value("object", "") == "error")
    return "the server answered with an error: " + clippedForNote(j.value("message", j.dump()));
  if (status >= 400) return "HTTP " + std::to_string(status);
  if (!j.is_object() || !j.contains("choices") || !j["choices"].is_array() || j["choices"].empty())
    return "the reply has no choices";
  const Json& msg = j["choices"][0].value("message", Json::object());
  if (msg.contains("content") && msg["content"].is_string()) text = msg["content"].get<std::string>();
  int synthesised = 0;
  if (msg.contains("tool_calls") && msg["tool_calls"].is_array()) {  // whatever finish_reason says
    for (const Json& c : msg["tool_calls"]) {
      const Json fn = c.value("function", Json::object());
      ToolCall call;
      call.id = c.contains("id") && c["id"].is_string() ? c["id"].get<std::string>() : "call_" + std::to_string(++synthesised);
      call.name = fn.value("name", "");
      const Json& args = fn.contains("arguments") ? fn["arguments"] : Json::object();
      call.arguments = args.is_string() ? args.get<std::string>() : args.dump();  // objects: llama-server, Ollama
      calls.push_back(call);
    }
  }
  if (calls.empty() && !text.empty()) {
    // JSON in the reply text (servers without tools; LISN's variant):
    // {"description", "objects", "tool_calls": [{"tool": ..., "args": {...}}]}
    const auto a = text.find('{'), b = text.rfind('}');
    if (a != std::string::npos && b != std::string::npos && b > a) {
      try {
        const Json inner = Json::parse(text.substr(a, b - a + 1));
        if (inner.contains("tool_calls") && inner["tool_calls"].is_array())
          for (const Json& c : inner["tool_calls"])
            calls.push_back({"call_" + std::to_string(++synthesised), c.value("tool", c.value("name", "")),
                             c.contains("args") ? (c["args"].is_string() ? c["args"].get<std::string>() : c["args"].dump()) : "{}"});
      } catch (const Json::parse_error&) {
        // prose that happens to contain braces: no calls
      }
    }
  }
  if (calls.empty() && text.empty()) return "the reply is empty (no content, no tool calls)";
  assistant = {{"role", "assistant"}, {"content", text.empty() ? Json(nullptr) : Json(text)}};
  if (!calls.empty()) {
    Json tc = Json::array();
    for (const ToolCall& c : calls)
      tc.push_back({{"id", c.id}, {"type", "function"}, {"function", {{"name", c.name}, {"arguments", c.arguments}}}});
    assistant["tool_calls"] = tc;
  }
  return {};
}

}  // namespace

void validateVlmConfig(const VlmConfig& c) {
  if (c.endpoint.rfind("http://", 0) != 0 && c.endpoint.rfind("https://", 0) != 0)
    throw Error("--endpoint must be an http:// or https:// URL, e.g. http://127.0.0.1:8000/v1 (got '" + c.endpoint + "')");
  if (c.model.empty()) throw Error("--model is required with the vlm backend, e.g. --model gpt-4o");
  if (!c.api_key_env.empty() && !std::getenv(c.api_key_env.c_str()))
    throw Error("the environment variable " + c.api_key_env + " (--api-key-env) is not set");
  if (!(c.timeout_s > 0.0) || c.retries < 0 || c.tool_rounds < 1 || c.history < 0 || c.max_tokens < 1 || c.max_reply_bytes < 1)
    throw Error("timeout must be > 0, retries ≥ 0, tool rounds ≥ 1, history ≥ 0, max tokens ≥ 1, max reply bytes ≥ 1");
}

// The exchange logic, shared by the live client (HTTP transport) and the replay (recorded).
class Exchange {
 public:
  using Transport = std::function<HttpResult(const std::string& body)>;

  Exchange(const VlmConfig& config, Transport transport, const std::atomic<bool>* abandon = nullptr)
      : config_(config), transport_(std::move(transport)), dispatcher_(config.envelope), abandon_(abandon) {
    const std::string file = config.system_prompt_file.empty()
                                 ? (tasksDir() / "prompts" / (promptName(config.method) + ".md")).string()
                                 : config.system_prompt_file;
    system_prompt_ = readFile(file);
    if (system_prompt_.empty())  // a model told nothing of its tools would answer nonsense
      throw Error("no system prompt in " + file + " (it is missing or empty): set LISN_TASKS_DIR to the tasks folder, or "
                  "VlmConfig::system_prompt_file");
  }

  static std::string promptName(VlmConfig::Method m) {
    switch (m) {
      case VlmConfig::Method::kVlmNav: return "vlm_nav";
      case VlmConfig::Method::kVlmSocialNav: return "vlm_social_nav";
      case VlmConfig::Method::kModulator: break;
    }
    return "modulator";
  }

  // One HTTP call with retries for 429 and 5xx; the error message, empty on success.
  std::string call(const Json& body, Rng& rng, double& latency, std::vector<ToolCall>& calls, std::string& text, Json& assistant) {
    std::string error;
    for (int attempt = 0;; ++attempt) {
      if (config_.cancel && config_.cancel->load()) return "interrupted: no call made";
      const HttpResult r = transport_(body.dump());
      latency += r.latency_s;
      calls.clear();
      text.clear();
      bool quota = false;
      if (r.status == 0) error = r.error.empty() ? "no response" : r.error;
      else error = parseReply(r.body, r.status, calls, text, assistant, quota);
      const bool retryable = !quota && (r.status == 429 || r.status >= 500);
      if (error.empty() || !retryable || attempt >= config_.retries) {
        if (quota) error += " (insufficient quota: not retried)";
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

  // The conversation up to the current view: system prompt, instruction, history, view.
  Json conversation(const Observation& obs, Json& view) const {
    Json messages = Json::array();
    messages.push_back({{"role", "system"}, {"content", system_prompt_}});
    messages.push_back({{"role", "user"}, {"content", obs.instruction}});
    for (const Json& h : history_) messages.push_back(h);
    std::string caption = "Current view at t = " + std::to_string(obs.time_s) + " s.";
    if (config_.method == VlmConfig::Method::kModulator) caption += "\n" + obs.navigator.describe(obs.time_s);
    if (config_.method == VlmConfig::Method::kVlmNav) {
      caption += " The numbered red rays are the actions you can take:";
      for (const CandidateAction& a : vlmNavCandidates(obs, config_.vlm_nav)) caption += " " + std::to_string(a.number);
      caption += "; 0 = turn around.";
    }
    view = {{"role", "user"}};
    Json parts = Json::array({{{"type", "text"}, {"text", caption}}});
    if (obs.view && !obs.view->jpeg.empty())
      parts.push_back({{"type", "image_url"},
                       {"image_url", {{"url", "data:image/jpeg;base64," + base64(obs.view->jpeg)}, {"detail", config_.image_detail}}}});
    view["content"] = parts;
    messages.push_back(view);
    return messages;
  }

  void remember(const Json& view, const std::string& text) {
    history_.push_back(view);
    history_.push_back({{"role", "assistant"}, {"content", text.empty() ? std::string("(tool calls)") : text}});
    while (history_.size() > static_cast<std::size_t>(2 * config_.history)) history_.pop_front();
  }

  // A baseline's one round: its words, parsed into what the method does with them.
  ModulationReply runBaseline(const Observation& obs, Rng& rng) {
    ModulationReply reply;
    reply.requested_at_s = obs.time_s;
    Json view;
    const Json body{{"model", config_.model}, {"messages", conversation(obs, view)}, {"max_tokens", config_.max_tokens},
                    {"temperature", config_.temperature}};
    double latency = 0.0;
    std::vector<ToolCall> calls;
    std::string text;
    Json assistant;
    const std::string error = call(body, rng, latency, calls, text, assistant);
    reply.measured_latency_s = latency;
    Modulation m;
    auto excerpt = [&] { return text.size() > 120 ? text.substr(0, 120) + "…" : text; };
    if (!error.empty()) {
      m.notes.push_back("vlm: " + error);
    } else if (config_.method == VlmConfig::Method::kVlmNav) {
      if (const auto k = parseVlmNavAction(text)) m = vlmNavActionModulation(*k, obs, config_.vlm_nav);
      else m.notes.push_back("vlm_nav: the reply has no {'action': k}: \"" + excerpt() + "\"");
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
    if (error.empty()) remember(view, text);
    reply.modulation = std::move(m);
    return reply;
  }

  // One request's exchange, whatever the reply holds: a reply that does not have the shape
  // its parser expects (a wrong type, a number out of range, a body nested too deep to
  // print) becomes a note on an empty modulation, as every other fault does; the fast loop
  // keeps the last valid modulation and the run goes on.
  ModulationReply run(const Observation& obs, Rng& rng) noexcept {
    try {
      return exchange(obs, rng);
    } catch (const std::exception& e) {
      ModulationReply reply;
      reply.requested_at_s = obs.time_s;
      std::string what = e.what();
      if (what.size() > 300) what = what.substr(0, 300) + "…";  // a huge token is not copied whole
      reply.modulation.notes.push_back("the reply could not be read: " + what);
      return reply;
    } catch (...) {
      ModulationReply reply;
      reply.requested_at_s = obs.time_s;
      reply.modulation.notes.push_back("the reply could not be read");
      return reply;
    }
  }

 private:
  ModulationReply exchange(const Observation& obs, Rng& rng) {
    if (config_.method != VlmConfig::Method::kModulator) return runBaseline(obs, rng);
    ModulationReply reply;
    reply.requested_at_s = obs.time_s;
    Modulation m;
    dispatcher_.begin(obs.params ? *obs.params : ControllerParams{});
    Json view;
    Json messages = conversation(obs, view);
    double latency = 0.0;
    std::string last_text;
    const bool use_tools = config_.protocol != VlmConfig::Protocol::kJsonText;
    for (int round = 0; round < config_.tool_rounds; ++round) {
      Json body{{"model", config_.model}, {"messages", messages}, {"max_tokens", config_.max_tokens},
                {"temperature", config_.temperature}};
      if (use_tools) {
        body["tools"] = Json::parse(ToolDispatcher::schemasJson(config_.envelope));
        body["tool_choice"] = "auto";
      }
      std::vector<ToolCall> calls;
      std::string text;
      Json assistant;
      const std::string error = call(body, rng, latency, calls, text, assistant);
      if (!error.empty()) {  // the fast loop keeps the last valid modulation
        Modulation failed;
        failed.notes.push_back("vlm: " + error + " (round " + std::to_string(round + 1) + ")");
        reply.modulation = std::move(failed);
        reply.measured_latency_s = latency;
        return reply;
      }
      last_text = text;
      if (calls.empty()) break;
      messages.push_back(assistant);
      bool perception_called = false;
      for (const ToolCall& c : calls) {
        const ToolOutcome o = dispatcher_.dispatch(c, m, obs.perception);
        perception_called = perception_called || c.name != "update_sfm_param";
        messages.push_back({{"role", "tool"}, {"tool_call_id", c.id}, {"content", o.result}});
      }
      if (config_.fire_and_forget || !perception_called) break;
    }
    m.text = last_text;
    remember(view, last_text);
    reply.modulation = std::move(m);
    reply.measured_latency_s = latency;
    return reply;
  }

 private:
  VlmConfig config_;
  Transport transport_;
  ToolDispatcher dispatcher_;
  const std::atomic<bool>* abandon_;  // the owner is going: stop retrying
  std::string system_prompt_;
  std::deque<Json> history_;
};

// ------------------------------------------------------------------------------------------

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
  HttpResult post(const std::string& body) {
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
    scrubKey(r);
    if (!config.record_file.empty()) record(body, r);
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
    out << line.dump() << "\n";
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
      impl_->lines.push_back(Json::parse(line));
    } catch (const Json::parse_error& e) {
      throw std::runtime_error(record_file + ":" + std::to_string(n) + ": not a JSON line (" + e.what() + ")");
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
