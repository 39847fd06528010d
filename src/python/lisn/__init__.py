# SPDX-License-Identifier: Apache-2.0
"""LISN: language-instructed social navigation, from Python.

The simulator as a Gymnasium-style environment (`Env`), slow loops written in Python
(`Modulator`), and lisn_bench's own runner for them (`run_bench`). docs/python.md is the guide.

    import lisn
    env = lisn.Env("follow_doctor", observe=["scan", "people"])
    obs, info = env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(None)   # the navigator drives
        if terminated or truncated:
            break
    print(info["success"], info["metrics"]["path_length_m"])
"""

import json
import os
import shutil
import tempfile


def _installed_tasks_dir():
    """<prefix>/share/lisn/tasks beside an installed package (<prefix>/lib/pythonX.Y/…/lisn)."""
    here = os.path.dirname(os.path.abspath(__file__))
    tasks_dir = os.path.normpath(os.path.join(here, "..", "..", "..", "..", "share", "lisn", "tasks"))
    return tasks_dir if os.path.isdir(tasks_dir) else None


# The extension looks beside the running program (python3 here), then the source tree: an
# installed package, moved or not, points it at its own prefix's tasks instead.
if not os.environ.get("LISN_TASKS_DIR") and _installed_tasks_dir():
    os.environ["LISN_TASKS_DIR"] = _installed_tasks_dir()

from ._lisn import (  # noqa: F401  (the public names)
    EpisodeCancelled,
    Error,
    Observation,
    ParamError,
    RuleModulator,
    TaskError,
    UsageError,
    _Env,
    _run_bench,
    extra_tasks,
    system_prompt,
    tasks,
    tasks_dir,
    tool_schemas,
)

__all__ = [
    "Env", "Modulator", "Observation", "RuleModulator", "run_bench", "system_prompt", "tasks", "extra_tasks", "tasks_dir", "tool_schemas",
    "Error", "TaskError", "UsageError", "ParamError", "EpisodeCancelled",
]

OBSERVATIONS = ("scan", "camera", "depth", "people", "topdown")


class Modulator:
    """A slow loop written in Python: subclass it and implement decide().

    decide(observation) is called at the method's slow-loop times (every 10 s for the
    modulator method, on arrival for vlm_nav, ...), and what it returns is applied at the
    request time plus the method's latency, as for a VLM. `observation` is a lisn.Observation:
    .instruction, .time, .robot, .params, .navigator (the fast loop's report), .view_jpeg,
    .previous_results, and the tools .segment(names), .point(text) and
    .call_tool(name, **arguments), which answer only while decide() runs.

    decide() returns the tool calls to make (lisn.tool_schemas() lists them), as
      - None, or a list of calls, each {"name": ..., "arguments": {...}} or (name, {...}),
      - or a dict {"calls": [...], "text": "my words", "notes": [...], "not_understood": "why"}.
    Every call goes through the same dispatcher and safety envelope as a VLM's: a bad call
    is rejected (its outcome, in the next observation's previous_results, says why) and
    changes nothing.

    `name` names it in the results (default: the class name).
    """

    name = None

    def decide(self, observation):  # pragma: no cover - the subclass's
        raise NotImplementedError("a lisn.Modulator subclass implements decide(observation)")


class Env(_Env):
    """One task's scenario as an environment with Gymnasium's API (no gymnasium needed).

    Env(task, scenario=1, method="modulator", observe=("scan", "people"), modulator=None,
        reward=None, max_time=None, args=())

    task      a task's name ("follow_doctor", see lisn.tasks()) or a task file's path
    scenario  1-based, as in lisn_bench --scenario
    method    the method whose fast loop (and slow loop) runs: modulator, vlm_nav,
              vlm_social_nav, sfm, or one registered in C++
    observe   any of "scan" (LiDAR ranges, float32), "camera" (H×W×3 uint8), "depth"
              (H×W float32, m), "people" (N×7 float64: id, x, y, vx, vy, radius, visible),
              "topdown" (the map from above, H×W×3 uint8). Always: "robot" (x, y, yaw, v,
              omega), "time" and "instruction".
    modulator a lisn.Modulator as the slow loop: an instance (kept across resets) or a class
              (a fresh instance each episode, env.modulator); None: the rules
    reward     reward(env, obs, info) -> float; None: the reward is 0 (the paper defines no
              reward; lisn.rewards.SocialNavReward is an example built from the metrics)
    args      more lisn_bench flags (["--backend", "vlm", "--endpoint", URL, "--model", M])

    reset(seed=None, options=None) -> (obs, info). A seed starts repeat 0 of that seed; a
    reset without one is the next repeat. options: {"repeat": r, "scenario": k}. Seed s,
    repeat r is lisn_bench --seed s's episode _r<r>, to the byte of its trajectory file.

    step(action) -> (obs, reward, terminated, truncated, info). action: (v, omega) drives the
    robot (raw control: the navigator still ticks, its command is in info["command"]); None
    lets the navigator's fast loop drive on the current modulation. terminated: the goal was
    reached or the collisions ended it; truncated: the time limit. At the end, info has
    "success", "end_reason" and "metrics" (results.json's).

    call_tool(name, **arguments) applies one tool call as the VLM's would be (dispatcher,
    envelope, perception on a view rendered now) and returns {id, name, ok, result}.
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, task, scenario=1, method="modulator", observe=("scan", "people"), modulator=None,
                 reward=None, max_time=None, args=()):
        if isinstance(observe, str):
            observe = [observe]
        super().__init__(str(task), int(scenario), method, list(observe), modulator, [str(a) for a in args],
                         reward, max_time)

    def close(self):
        """Nothing to release (Gymnasium's API)."""


def run_bench(tasks, methods=("modulator",), modulator=None, out=None, jobs=1, repeats=None, scenario=None,
              seed=0, args=(), quiet=True):
    """Runs tasks × methods × scenarios × repeats with lisn_bench's runner and returns results.json.

    modulator: a lisn.Modulator subclass (or any zero-argument factory of modulators), one
    instance per episode, as the slow loop of every method that has one; None: the backend
    of `args` (the rules by default). out: the directory of the run's files (results.json,
    trajectories/, plots/, ...); None: a temporary one, removed. jobs: episodes at once (the
    GIL is released while C++ runs; each decide() takes it). args: more lisn_bench flags.
    Raises what a modulator raised, lisn.TaskError for a bad task file, lisn.UsageError for
    bad flags, KeyboardInterrupt when SIGINT stopped the run (what finished is in `out`).
    """
    argv = []
    for t in [tasks] if isinstance(tasks, (str, os.PathLike)) else tasks:
        argv += ["--task", str(t)]
    methods = [methods] if isinstance(methods, str) else list(methods)
    argv += ["--jobs", str(int(jobs)), "--seed", str(int(seed))]
    if repeats is not None:
        argv += ["--repeats", str(int(repeats))]
    if scenario is not None:
        argv += ["--scenario", str(int(scenario))]
    temporary = out is None
    directory = tempfile.mkdtemp(prefix="lisn_run_") if temporary else os.fspath(out)
    argv += ["--out", directory] + [str(a) for a in args]
    try:
        interrupted = _run_bench(argv, methods, modulator, quiet)
        with open(os.path.join(directory, "results.json"), encoding="utf-8") as f:
            results = json.load(f)
    finally:
        if temporary:
            shutil.rmtree(directory, ignore_errors=True)
    if interrupted:
        raise KeyboardInterrupt("lisn.run_bench was interrupted" + (
            "" if temporary else ": the episodes that finished are in %s (args=['--resume'] goes on)" % directory))
    return results


from . import rewards  # noqa: E402,F401
from . import gym  # noqa: E402,F401  (registers lisn/LISN-v0 where gymnasium is importable)
