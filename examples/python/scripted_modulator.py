#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""A slow loop written in Python, benchmarked with lisn_bench's own runner.

It looks at the people in the camera view through the same perception tool a VLM gets, puts
them on the social costmap, and slows the robot down when one is within 3 m. It sets no goal of
its own, so run it where the task hands the goal to every method (Public Area) or beside
another slow loop's goal-setting. Every call goes through the dispatcher and envelope a VLM's
calls go through.

    PYTHONPATH=build/release/python python3 examples/python/scripted_modulator.py --jobs 2
"""
import argparse
import math

import lisn


class Cautious(lisn.Modulator):
    name = "cautious"

    def decide(self, observation):
        x, y = observation.robot[:2]
        people = observation.segment("person")
        nearest = min((math.hypot(p["position"][0] - x, p["position"][1] - y) for p in people), default=math.inf)
        speed = 0.5 if nearest < 3.0 else 1.5
        return {
            "calls": [
                ("update_sfm_param", {"param_name": "max_lin_vel", "value": speed}),
                ("segment_social_entities", {"object_names": "person"}),
            ],
            "text": "nearest person %s" % ("%.1f m" % nearest if people else "not in view"),
        }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="public_area")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--out", default=None, help="keep the run's files here (default: a temporary folder)")
    a = parser.parse_args()
    results = lisn.run_bench(a.task, modulator=Cautious, jobs=a.jobs, repeats=a.repeats, out=a.out)
    for row in results["summary"]:
        print("%s %s: success %.0f %% over %d episodes, collisions %.0f %%" % (
            row["task"], row["method"], 100 * row["success_rate"], row["n"], 100 * row["collision_rate"]))


if __name__ == "__main__":
    main()
