# SPDX-License-Identifier: Apache-2.0
# Modulators written in Python: lisn.run_bench runs them with lisn_bench's runner.
import json

import pytest

import lisn


class RulesInPython(lisn.Modulator):
    """Makes exactly the rule modulator's calls, from Python."""

    name = "rules"

    def __init__(self):
        self.rules = lisn.RuleModulator()

    def decide(self, observation):
        return self.rules.decide(observation)


def test_the_rules_calls_from_python_reproduce_results_json_with_two_jobs(lisn_bench, tmp_path):
    args = ["--task", "follow_doctor", "--task", "public_area", "--task", "forklift_careful", "--repeats", "2"]
    native = lisn_bench(args + ["--jobs", "2"], tmp_path / "native")
    results = lisn.run_bench(["follow_doctor", "public_area", "forklift_careful"], modulator=RulesInPython,
                             out=tmp_path / "python", jobs=2, repeats=2)
    # The only difference: the backend is called "python".
    text = (tmp_path / "python" / "results.json").read_text()
    assert text.count('"backend": "python"') == 1 + len(results["episodes"])
    assert text.replace('"backend": "python"', '"backend": "rules"') == (native / "results.json").read_text()
    for f in sorted((native / "trajectories").iterdir()):
        assert (tmp_path / "python" / "trajectories" / f.name).read_text() == f.read_text(), f.name
    assert len(results["episodes"]) == 2 * (3 + 9 + 3)  # 2 repeats of 3, 9 and 3 scenarios


class Recorder(lisn.Modulator):
    """Sets the speed once, and keeps what it was shown."""

    def __init__(self):
        self.seen = []

    def decide(self, observation):
        self.seen.append(observation)
        if len(self.seen) == 1:
            return {"calls": [("update_sfm_param", {"param_name": "max_lin_vel", "value": 0.7}),
                              {"name": "update_sfm_param", "arguments": {"param_name": "max_lin_vel", "value": -3}}],
                    "text": "slow down"}
        return None


def test_decide_is_called_at_the_slow_loop_times_and_applied_after_the_latency():
    recorder = Recorder()
    env = lisn.Env("public_area", modulator=recorder, max_time=25)
    env.reset(seed=0)
    while not env.step(None)[2:4] in [(True, False), (False, True)]:
        pass
    assert [o.time for o in recorder.seen] == [0.0, 10.0, 20.0]  # the modulator method: every 10 s
    first, second = recorder.seen[0], recorder.seen[1]
    assert first.instruction == env.instruction
    assert first.params["max_lin_vel"] == 2.0 and second.params["max_lin_vel"] == pytest.approx(0.7)
    assert first.view_jpeg[:2] == b"\xff\xd8" and first.view_size == (640, 480)
    assert first.given_goal == pytest.approx((-10.0, -6.5))  # Public Area gives the goal
    # The second call was rejected; the next observation says why.
    ok, rejected = second.previous_results
    assert ok["ok"] and not rejected["ok"] and "out of range" in rejected["result"]
    events = [json.loads(line) for line in env.slow_loop_jsonl().splitlines()]
    assert events[0]["text"] == "slow down"
    assert events[0]["applied_at_s"] == pytest.approx(7.1)  # the first tick at or after 0 + 7.09 s
    # After decide() the data stay; the perception tools, which read the episode's, do not.
    with pytest.raises(lisn.Error, match="only inside decide"):
        first.segment("person")
    with pytest.raises(lisn.Error, match="only inside decide"):
        lisn.RuleModulator().decide(first)


class ToolRounds(lisn.Modulator):
    def decide(self, observation):
        self.people = observation.segment(["person"])
        self.outcome = observation.call_tool("segment_social_entities", object_names="person")
        return [("update_sfm_param", {"param_name": "sfm_people_weight", "value": 12.0})]


def test_call_tool_inside_decide_chains_with_the_calls_returned():
    mod = ToolRounds()
    env = lisn.Env("public_area", modulator=mod, max_time=8)
    env.reset(seed=0)
    while not env.ended:
        env.step(None)
    assert mod.outcome["name"] == "segment_social_entities" and mod.outcome["id"] == "py-call-1"
    assert mod.outcome["ok"] and ("not in view: person" in mod.outcome["result"]) == (not mod.people)
    (event,) = [json.loads(line) for line in env.slow_loop_jsonl().splitlines()]  # the reply at 7.1 s
    assert [c["name"] for c in event["calls"]] == ["segment_social_entities", "update_sfm_param"]
    # The envelope's weight step chains over both: 8 → at most 13 in one update.
    assert "sfm_people_weight=12" in event["applied"]


class Boom(lisn.Modulator):
    def decide(self, observation):
        raise ZeroDivisionError("boom at %.1f" % observation.time)


def test_an_exception_in_decide_is_raised_as_itself(tmp_path):
    with pytest.raises(ZeroDivisionError, match="boom at 0.0"):
        lisn.run_bench("public_area", modulator=Boom, out=tmp_path, jobs=2, repeats=1)
    env = lisn.Env("public_area", modulator=Boom())
    env.reset(seed=0)
    with pytest.raises(ZeroDivisionError, match="boom at 0.0"):
        env.step(None)


class WrongShape(lisn.Modulator):
    def decide(self, observation):
        return 42


class WrongKey(lisn.Modulator):
    def decide(self, observation):
        return {"call": []}


class NoName(lisn.Modulator):
    def decide(self, observation):
        return [{"arguments": {}}]


@pytest.mark.parametrize("cls,error,message", [
    (WrongShape, TypeError, "WrongShape.decide\\(\\) returned <class 'int'>"),
    (WrongKey, ValueError, "the key 'call'"),
    (NoName, ValueError, "tool call 0 has no 'name'"),
])
def test_a_decision_of_the_wrong_shape_says_what_was_expected(cls, error, message):
    env = lisn.Env("public_area", modulator=cls)
    env.reset(seed=0)
    with pytest.raises(error, match=message):
        env.step(None)


def test_run_bench_errors():
    with pytest.raises(lisn.UsageError, match="unknown method 'teleport'"):
        lisn.run_bench("public_area", methods=["teleport"])
    with pytest.raises(lisn.TaskError, match="no_such_task"):
        lisn.run_bench("no_such_task")
    with pytest.raises(TypeError, match="lisn.Modulator subclass or a factory"):
        lisn.run_bench("public_area", modulator=Recorder())  # an instance: each episode needs its own


def test_env_modulator_instances_and_classes():
    with pytest.raises(ValueError, match="method 'sfm' has no slow loop"):
        lisn.Env("public_area", method="sfm", modulator=Recorder)
    with pytest.raises(TypeError, match="expected a lisn.Modulator"):
        lisn.Env("public_area", modulator=42)
    by_class = lisn.Env("public_area", modulator=Recorder, max_time=1)
    by_class.reset(seed=0)
    first = by_class.modulator
    by_class.reset()
    assert isinstance(first, Recorder) and by_class.modulator is not first  # one per episode
    instance = Recorder()
    kept = lisn.Env("public_area", modulator=instance, max_time=1)
    kept.reset(seed=0)
    kept.reset()
    assert kept.modulator is instance


class KeepsEvery(lisn.Modulator):
    """Keeps some of its observations, and calls a tool through the env inside decide()."""

    def __init__(self, env=None):
        self.kept, self.env, self.reentry, self.calls = [], env, [], 0

    def decide(self, observation):
        self.calls += 1
        if observation.time == 10.0:
            self.kept.append(observation)  # one kept, the others not: the next views must still render
        if self.env is not None:
            for call in (lambda: self.env.step(None), lambda: self.env.reset(), lambda: self.env.time):
                try:
                    call()
                except lisn.Error as e:
                    self.reentry.append(str(e))
        return [("segment_social_entities", {"object_names": "person"})]


def test_kept_observations_and_reentry_are_safe():
    mod = KeepsEvery()
    env = lisn.Env("public_area", modulator=mod, max_time=35)
    mod.env = env
    env.reset(seed=0)
    while not env.ended:
        env.step(None)
    assert [o.time for o in mod.kept] == [10.0]
    assert mod.calls >= 2 and len(mod.reentry) == 3 * mod.calls  # step, reset and time refused at every request
    assert all("the env is stepping" in m for m in mod.reentry)
    assert mod.kept[0].instruction == env.instruction  # its data stay readable


def test_a_failed_reset_changes_nothing():
    env = lisn.Env("public_area", max_time=1)
    env.reset(seed=5, options={"scenario": 2, "repeat": 1})
    for options, error, message in [({"scenario": 99}, ValueError, "scenarios 1..9"), ({"repeat": -5}, ValueError, "0 or more"), ({"repeat": 2 ** 40}, ValueError, "at most"),
                                    ({"repeat": "x"}, TypeError, "must be an int"), ({"scenario": True}, TypeError, "must be an int")]:
        with pytest.raises(error, match=message):
            env.reset(options=options)
        assert (env.seed, env.scenario, env.repeat, env.time) == (5, 2, 1, 0.0)
    env.reset()
    assert (env.seed, env.scenario, env.repeat) == (5, 2, 2)


def test_factory_errors_are_raised_as_themselves(tmp_path):
    def broken_factory():
        raise KeyError("no model configured")

    with pytest.raises(KeyError, match="no model configured"):
        lisn.run_bench("public_area", modulator=broken_factory, out=tmp_path / "a", repeats=1, scenario=1)
    with pytest.raises(TypeError, match="decide"):
        lisn.run_bench("public_area", modulator=lambda: object(), out=tmp_path / "b", repeats=1, scenario=1)
    with pytest.raises(ValueError, match="none of the methods has a slow loop"):
        lisn.run_bench("public_area", methods="sfm", modulator=Recorder)


class BadNotes(lisn.Modulator):
    def decide(self, observation):
        return {"notes": "hello"}


def test_notes_must_be_a_list():
    env = lisn.Env("public_area", modulator=BadNotes)
    env.reset(seed=0)
    with pytest.raises(TypeError, match="'notes' as <class 'str'>"):
        env.step(None)
