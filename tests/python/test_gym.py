# SPDX-License-Identifier: Apache-2.0
# The Gymnasium adapter (lisn/gym.py). Gymnasium is not a Debian package, so this runs it
# against a stand-in that has the few names the adapter uses (Env, register, registry, and
# spaces.Box, Dict, Sequence, Text) and records what it is given: it checks the adapter's own
# code, not its agreement with a real gymnasium release.
import importlib
import sys
import types

import numpy as np
import pytest

import lisn


@pytest.fixture()
def stand_in_gymnasium(monkeypatch):
    gym = types.ModuleType("gymnasium")
    spaces = types.ModuleType("gymnasium.spaces")

    class Space:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    for name in ("Box", "Dict", "Sequence", "Text"):
        setattr(spaces, name, type(name, (Space,), {}))

    class Env:
        def reset(self, *, seed=None, options=None):
            self.seeded = seed

    gym.Env, gym.spaces, gym.registry = Env, spaces, {}
    gym.register = lambda id, entry_point: gym.registry.__setitem__(id, entry_point)
    monkeypatch.setitem(sys.modules, "gymnasium", gym)
    monkeypatch.setitem(sys.modules, "gymnasium.spaces", spaces)
    yield gym
    importlib.reload(lisn.gym)  # back to the real environment's (no gymnasium)


def test_the_adapter_registers_and_wraps_lisn_env(stand_in_gymnasium):
    adapter = importlib.reload(lisn.gym)
    assert stand_in_gymnasium.registry == {"lisn/LISN-v0": adapter.GymEnv}
    env = adapter.GymEnv(task="public_area", observe=["scan"])
    low, high = env.action_space.args
    np.testing.assert_array_equal(low, [-2.0, -4.0])
    np.testing.assert_array_equal(high, [2.0, 4.0])
    spaces = env.observation_space.args[0]
    assert sorted(spaces) == ["instruction", "robot", "scan", "time"]
    assert spaces["scan"].kwargs["shape"] == (720,) and spaces["scan"].kwargs["dtype"] == np.float32
    obs, info = env.reset(seed=3)
    assert env.seeded == 3 and env.env.seed == 3 and obs["scan"].shape == (720,)
    obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0]))
    assert obs["robot"][3] == pytest.approx(0.4, abs=1e-6)  # 4 m/s² × 0.1 s from rest

