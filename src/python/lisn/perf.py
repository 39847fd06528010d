# SPDX-License-Identifier: Apache-2.0
"""The Python figures of lisn_perf (docs/performance.md): what lisn.Env.step costs beyond the
C++ step, and the real-time factor of an environment stepped from Python. A benchmark, never a
test. lisn_perf runs it (`python3 -m lisn.perf --json FILE`); it also runs alone.

Per task, one episode (scenario 1, seed 0, the navigator driving, camera off) is stepped to its
end by env.step(None) from Python. Its overhead is the wall time of the loop less the time
spent inside the C++ Episode::step, which the env measures around each call: the call, the
action's parsing, the observation's arrays and dicts, the loop itself. The same episode is also
stepped in C++ alone (Env._step_native) for the step's own cost. Medians over the repetitions.
"""
import argparse
import json
import statistics
import sys
import time

import lisn


def measure(task, observe, repetitions):
    env = lisn.Env(task, observe=observe)
    native, python, overhead, rtf = [], [], [], []
    for _ in range(repetitions):
        env.reset(seed=0)
        t0 = time.perf_counter()
        steps = env._step_native(10 ** 9) + 1  # + the step that ends it
        native.append((time.perf_counter() - t0) / steps)
        env.reset(seed=0)
        n = 0
        inside0 = env._native_step_seconds
        t0 = time.perf_counter()
        while True:
            _, _, terminated, truncated, _ = env.step(None)
            n += 1
            if terminated or truncated:
                break
        wall = time.perf_counter() - t0
        python.append(wall / n)
        # Beyond the C++ step: the step's wall time less the time inside Episode::step, as the
        # env measured it around each call (the same steps: no noise between two runs).
        overhead.append((wall - (env._native_step_seconds - inside0)) / n)
        rtf.append(env.time / wall)
    return {"native_step_us": 1e6 * statistics.median(native), "python_step_us": 1e6 * statistics.median(python),
            "overhead_us": 1e6 * statistics.median(overhead), "rtf": statistics.median(rtf), "steps": n}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--json", default=None, help="also write the figures as JSON to FILE")
    a = parser.parse_args(argv)
    repetitions = 3 if a.quick else 7
    out = {}
    for observe, label in [((), "robot only"), (("scan", "people"), "scan + people")]:
        for task in lisn.tasks():
            f = measure(task, list(observe), repetitions)
            out.setdefault(label, {})[task] = f
            print("%-56s %8.1f us  (step %.0f us, %.0f x real time)" % (
                "env.step beyond C++, %s: %s" % (label, task), f["overhead_us"], f["python_step_us"], f["rtf"]))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
