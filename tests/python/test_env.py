# SPDX-License-Identifier: Apache-2.0
# lisn.Env: the same episodes as lisn_bench, raw and navigator control, observations, tools.
import json
import math
import os

import numpy as np
import pytest

import lisn


def run_to_end(env, action=None):
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            return obs, reward, terminated, truncated, info, steps


@pytest.mark.parametrize("method", ["modulator", "vlm_nav", "vlm_social_nav", "sfm"])
def test_trajectory_is_lisn_bench_s_to_the_byte(lisn_bench, tmp_path, method):
    # Seed 7, scenario 2, repeats 0 and 1: the trajectory files lisn_bench writes for them.
    out = lisn_bench(["--task", "reception_desk", "--method", method, "--scenario", "2", "--repeats", "2",
                      "--seed", "7"], tmp_path / "bench")
    env = lisn.Env("reception_desk", scenario=2, method=method)
    for repeat, reset in enumerate([lambda: env.reset(seed=7), lambda: env.reset()]):
        reset()
        assert env.repeat == repeat
        run_to_end(env)
        base = out / "trajectories" / f"reception_desk_{method}_s2_r{repeat}"
        assert env.trajectory_jsonl() == (base.with_suffix(".jsonl")).read_text()
        assert env.slow_loop_jsonl() == base.with_name(base.name + ".slow_loop.jsonl").read_text()


def test_navigator_mode_on_every_task_matches_results_json(lisn_bench, tmp_path):
    out = lisn_bench(["--task", "all", "--task", "extra", "--scenario", "1", "--repeats", "1"], tmp_path / "bench")
    rows = {row["task"]: row for row in json.loads((out / "results.json").read_text())["episodes"]}
    tasks = lisn.tasks() + lisn.extra_tasks()
    assert sorted(rows) == sorted(tasks) and len(tasks) == 9
    for task in tasks:
        env = lisn.Env(task)
        env.reset(seed=0)
        obs, reward, terminated, truncated, info, steps = run_to_end(env)
        assert reward == 0.0  # no reward function given
        row = rows[task]
        assert info["success"] == row["success"], task
        shared = [k for k in info["metrics"] if k in row]
        assert len(shared) >= 15
        assert {k: info["metrics"][k] for k in shared} == {k: row[k] for k in shared}, task
        assert info["end_reason"] == row["end_reason"], task
        assert truncated == (info["end_reason"] == "timeout") and terminated == (not truncated)
        # One step is one control period, 0.1 s; the step that ends the episode only records
        # the final state (lisn_bench's last sample), at the time the one before reached.
        assert math.isclose(obs["time"], 0.1 * (steps - 1), abs_tol=1e-9)


@pytest.mark.parametrize("task", lisn.tasks() + lisn.extra_tasks())
def test_raw_control_drives_the_commanded_speed(task):
    # From rest, 0.5 m/s straight on for 1 s. The robot accelerates at its 4 m/s² limit in
    # 50 Hz physics steps: v = 0.08, 0.16, … 0.48, then 0.5 m/s; it moves v·0.02 s a step, so
    # 0.02 · (0.08 · 21 + 0.5 · 44) = 0.4736 m (0.46875 m if the ramp were continuous).
    env = lisn.Env(task, method="sfm")
    obs, _ = env.reset(seed=0)
    x0, y0, yaw0 = obs["robot"][:3]
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step((0.5, 0.0))
    x, y, yaw, v, omega = obs["robot"]
    assert math.isclose(math.hypot(x - x0, y - y0), 0.4736, abs_tol=0.005), task
    assert math.isclose(math.atan2(y - y0, x - x0), yaw0, abs_tol=0.01)
    assert math.isclose(v, 0.5, abs_tol=1e-6)
    assert abs(omega) < 1e-6
    # The navigator still ticks beside it: its own command is in info.
    assert len(info["command"]) == 2


def test_raw_control_turns_in_place():
    # 1 rad/s for 1 s from rest: the angular ramp at 8 rad/s² takes 0.125 s: yaw moves
    # 0.02 · (0.16 · (1+…+6) + 1.0 · 44) = 0.02 · 47.36 = 0.9472 rad.
    env = lisn.Env("public_area", method="sfm")
    obs, _ = env.reset(seed=0)
    yaw0 = obs["robot"][2]
    for _ in range(10):
        obs, *_ = env.step(np.array([0.0, 1.0]))
    dyaw = math.remainder(obs["robot"][2] - yaw0, 2 * math.pi)
    assert math.isclose(dyaw, 0.9472, abs_tol=0.005)


def test_observations_have_their_shapes_and_values():
    env = lisn.Env("follow_doctor", observe=["scan", "camera", "depth", "people", "topdown"])
    obs, info = env.reset(seed=0)
    assert obs["instruction"] == env.instruction and obs["time"] == 0.0
    assert obs["scan"].dtype == np.float32 and obs["scan"].shape == (720,)
    assert 0.0 < obs["scan"].min() and obs["scan"].max() <= 30.0
    assert obs["camera"].dtype == np.uint8 and obs["camera"].shape == (480, 640, 3)
    assert obs["depth"].dtype == np.float32 and obs["depth"].shape == (480, 640)
    assert obs["topdown"].dtype == np.uint8 and obs["topdown"].ndim == 3 and obs["topdown"].shape[2] == 3
    people = obs["people"]
    assert people.shape[1] == 7 and people.shape[0] == len(env.people())
    np.testing.assert_array_equal(people, env.people())
    # Straight ahead, the camera (at the robot's centre, level, 0.6 m up) and the LiDAR see the
    # same thing: the beams span 270° centred on the heading, so beam 360 looks straight ahead,
    # and the forward depth of the centre column is that range (a wall there at Follow
    # Doctor's first start, which no person stands in front of at t = 0).
    centre_depth = float(obs["depth"][240, 320])
    assert math.isclose(centre_depth, float(obs["scan"][360]), rel_tol=0.02), (centre_depth, obs["scan"][360])
    # The arrays own their memory: a later step does not change an observation already given.
    scan0 = obs["scan"].copy()
    env.step(None)
    np.testing.assert_array_equal(obs["scan"], scan0)


def test_unknown_observation_and_bad_actions_are_errors():
    with pytest.raises(ValueError, match="unknown observation 'lidar'"):
        lisn.Env("follow_doctor", observe=["lidar"])
    env = lisn.Env("follow_doctor")
    with pytest.raises(lisn.Error, match="call reset"):
        env.step(None)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(v, omega\)"):
        env.step((1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="not finite"):
        env.step((float("nan"), 0.0))
    with pytest.raises(ValueError, match="scenarios 1..3"):
        env.reset(options={"scenario": 10})
    with pytest.raises(ValueError, match="unknown key 'seeds'"):
        env.reset(options={"seeds": 1})


def test_step_after_the_end_is_an_error():
    env = lisn.Env("public_area", max_time=0.5)
    env.reset(seed=0)
    *_, info, steps = run_to_end(env)
    assert steps == 6 and info["end_reason"] == "timeout"  # t = 0 … 0.5 s
    with pytest.raises(lisn.Error, match="has ended"):
        env.step(None)


def test_call_tool_goes_through_the_dispatcher_and_is_applied():
    env = lisn.Env("public_area", method="sfm")
    env.reset(seed=0)
    assert env.call_tool("update_sfm_param", param_name="max_lin_vel", value=0.4) == {
        "id": "call-1", "name": "update_sfm_param", "ok": True, "result": "max_lin_vel = 0.4"}
    # The envelope: a weight moves at most 5 per update from its current value (8).
    clamped = env.call_tool("update_sfm_param", param_name="sfm_people_weight", value=60)
    assert clamped["ok"] and clamped["result"].startswith("sfm_people_weight = 13 (clamped from 60")
    bad = env.call_tool("update_sfm_param", param_name="max_lin_vel", value=99)
    assert not bad["ok"] and "out of range" in bad["result"] and "[0, 10]" in bad["result"]
    unknown = env.call_tool("fly", height=3)
    assert not unknown["ok"] and "unknown tool 'fly'" in unknown["result"]
    top = 0.0
    for _ in range(100):
        obs, *_ = env.step(None)
        top = max(top, obs["robot"][3])
    assert 0.3 < top <= 0.4 + 1e-6  # (Box2D's floats) it drives to the given goal, at the speed the call set
    *_, info, steps = run_to_end(env)
    applied = [json.loads(line) for line in env.slow_loop_jsonl().splitlines()]
    assert len(applied) == 4 and applied[0]["requested_at_s"] == 0.0
    assert "max_lin_vel=0.4" in applied[0]["applied"]
    assert [e["calls"][0]["ok"] for e in applied] == [True, True, False, False]  # one event per call


def test_a_bad_task_file_raises_task_error_naming_file_and_pointer(tmp_path):
    task = json.loads(open(lisn_task_path("public_area")).read())
    task["scene"] = os.path.abspath(os.path.join(os.path.dirname(lisn_task_path("public_area")), task["scene"]))
    task["scenarios"][2]["robot_start"] = "here"
    bad = tmp_path / "bad_task.json"
    bad.write_text(json.dumps(task))
    with pytest.raises(lisn.TaskError) as e:
        lisn.Env(str(bad))
    message = str(e.value)
    assert str(bad) in message and "/scenarios/2/robot_start" in message, message
    assert isinstance(e.value, lisn.Error) and isinstance(e.value, ValueError)
    with pytest.raises(lisn.TaskError, match="no_such_task"):
        lisn.Env("no_such_task")


def lisn_task_path(name):
    return os.path.join(os.path.dirname(__file__), "..", "..", "tasks", name + ".json")


def test_the_vlm_backend_from_python_with_the_gil_released(fake_openai):
    # The C++ VLM client's worker thread calls a server that runs in this Python process: the
    # episode waits for the reply (lockstep) with the GIL released, or it would never come.
    from conftest import FakeOpenAI
    env = lisn.Env("public_area", max_time=12,
                   args=["--backend", "vlm", "--endpoint", fake_openai, "--model", "fake-vl"])
    env.reset(seed=0)
    run_to_end(env)
    assert len(FakeOpenAI.requests) == 2  # at 0 and 10 s
    events = [json.loads(line) for line in env.slow_loop_jsonl().splitlines()]
    assert [e["applied"] for e in events] == ["max_lin_vel=1.2"]  # 0 + 7.09 s; the second lands after 12 s
