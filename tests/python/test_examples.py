# SPDX-License-Identifier: Apache-2.0
# examples/python/ run as a user runs them; the VLM one against a fake OpenAI-compatible server.
import base64
import json
import os
import subprocess
import sys

import pytest

from conftest import FakeOpenAI


def run_example(examples_dir, name, *args):
    env = dict(os.environ)
    return subprocess.run([sys.executable, os.path.join(examples_dir, name), *args], capture_output=True, text=True,
                          env=env, timeout=600)


def test_scripted_modulator(examples_dir, tmp_path):
    r = run_example(examples_dir, "scripted_modulator.py", "--jobs", "2", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "public_area modulator: success" in r.stdout and "over 9 episodes" in r.stdout
    events = [json.loads(line) for line in
              (tmp_path / "trajectories" / "public_area_modulator_s1_r0.slow_loop.jsonl").read_text().splitlines()]
    assert events and all(e["calls"][0]["name"] == "update_sfm_param" for e in events)
    assert all(e["text"].startswith("nearest person") for e in events)


def test_random_policy(examples_dir):
    r = run_example(examples_dir, "random_policy.py", "--episodes", "2")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and all(line.startswith("episode ") and " steps, return " in line for line in lines)


def test_vlm_modulator_against_a_fake_server(examples_dir, tmp_path, fake_openai):
    env = dict(os.environ, FAKE_KEY="sk-test")
    r = subprocess.run([sys.executable, os.path.join(examples_dir, "vlm_modulator.py"), "--endpoint", fake_openai,
                        "--model", "fake-vl", "--api-key-env", "FAKE_KEY", "--task", "public_area", "--scenario", "1",
                        "--repeats", "2", "--jobs", "2", "--max-time", "25", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "public_area modulator: success" in r.stdout and "over 2 episodes" in r.stdout
    # Two episodes, a request at 0, 10 and 20 s each.
    assert len(FakeOpenAI.requests) == 6
    for path, auth, body in FakeOpenAI.requests:
        assert path == "/v1/chat/completions" and auth == "Bearer sk-test" and body["model"] == "fake-vl"
        assert body["messages"][0]["role"] == "system" and "update_sfm_param" in body["messages"][0]["content"]
        assert body["messages"][1]["content"] == "Stay in public areas and keep away from wards and patients"
        image = body["messages"][-1]["content"][1]["image_url"]["url"]
        assert image.startswith("data:image/jpeg;base64,")
        assert base64.b64decode(image.split(",", 1)[1])[:2] == b"\xff\xd8"
        assert [t["function"]["name"] for t in body["tools"]][0] == "update_sfm_param"
    events = [json.loads(line) for line in
              (tmp_path / "trajectories" / "public_area_modulator_s1_r0.slow_loop.jsonl").read_text().splitlines()]
    assert [e["applied"] for e in events] == ["max_lin_vel=1.2"] * 2  # 0 + 7.09 and 10 + 7.09 s (the third lands after 25 s)
    assert events[0]["text"] == "slowing down"
