#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""A VLM slow loop in plain Python: the standard library calls an OpenAI-compatible endpoint
(OpenAI, vLLM, Ollama, llama.cpp's server) with the camera view and LISN's tools, and the tool
calls the model makes are applied through LISN's dispatcher and safety envelope.

It is an example of writing your own; lisn_bench --backend vlm is LISN's full client (history,
retries, server quirks, JSON fallback, cache: docs/servers.md).

    PYTHONPATH=build/release/python python3 examples/python/vlm_modulator.py \\
        --endpoint http://127.0.0.1:8000/v1 --model Qwen/Qwen2.5-VL-7B-Instruct --task follow_doctor
"""
import argparse
import base64
import json
import os
import urllib.error
import urllib.request

import lisn


class OpenAIModulator(lisn.Modulator):
    name = "python-vlm"

    def __init__(self, endpoint, model, api_key=None, timeout_s=120.0, method="modulator"):
        self.url = endpoint.rstrip("/") + "/chat/completions"
        self.model, self.api_key, self.timeout_s = model, api_key, timeout_s
        self.system = lisn.system_prompt(method)
        self.tools = lisn.tool_schemas()
        self.history = []  # earlier turns, as text: what the model said and what its calls did

    def decide(self, observation):
        state = "t = %.1f s. %s\nController parameters: %s" % (
            observation.time, observation.navigator,
            ", ".join("%s=%g" % kv for kv in observation.params.items()))
        for r in observation.previous_results:
            state += "\nYour call %s: %s" % (r["name"], r["result"])
        content = [{"type": "text", "text": state}]
        if observation.view_jpeg:
            url = "data:image/jpeg;base64," + base64.b64encode(observation.view_jpeg).decode("ascii")
            content.append({"type": "image_url", "image_url": {"url": url}})
        messages = ([{"role": "system", "content": self.system}, {"role": "user", "content": observation.instruction}]
                    + self.history[-6:] + [{"role": "user", "content": content}])
        body = {"model": self.model, "messages": messages, "tools": self.tools, "tool_choice": "auto",
                "max_tokens": 512, "temperature": 0.0}
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = "Bearer " + self.api_key
        request = urllib.request.Request(self.url, data=json.dumps(body).encode(), headers=headers, method="POST")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout_s) as response:
                reply = json.load(response)
            message = reply["choices"][0]["message"]
        except (urllib.error.URLError, OSError, ValueError, KeyError, IndexError) as e:
            # No reply is no modulation: the fast loop goes on with the last one.
            return {"notes": ["python-vlm: no usable reply from %s: %s" % (self.url, e)]}
        calls = [{"id": c.get("id"), "name": c["function"]["name"], "arguments": c["function"].get("arguments", "{}")}
                 for c in message.get("tool_calls") or [] if c.get("function")]
        text = message.get("content") or ""
        self.history += [{"role": "user", "content": state},
                         {"role": "assistant", "content": text or "calls: " + ", ".join(c["name"] for c in calls)}]
        return {"calls": calls, "text": text}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--endpoint", required=True, help="base URL, e.g. http://127.0.0.1:8000/v1")
    parser.add_argument("--model", required=True)
    parser.add_argument("--api-key-env", default=None, help="the environment variable holding the key")
    parser.add_argument("--task", default="follow_doctor")
    parser.add_argument("--scenario", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--max-time", type=float, default=None)
    parser.add_argument("--out", default=None)
    a = parser.parse_args()
    key = os.environ.get(a.api_key_env) if a.api_key_env else None
    if a.api_key_env and key is None:
        parser.error("the environment variable %s is not set" % a.api_key_env)
    extra = ["--max-time", str(a.max_time)] if a.max_time else []
    results = lisn.run_bench(a.task, modulator=lambda: OpenAIModulator(a.endpoint, a.model, key), jobs=a.jobs,
                             repeats=a.repeats, scenario=a.scenario, out=a.out, args=extra)
    for row in results["summary"]:
        print("%s %s: success %.0f %% over %d episodes" % (row["task"], row["method"], 100 * row["success_rate"], row["n"]))


if __name__ == "__main__":
    main()
