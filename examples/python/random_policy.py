#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Raw control: a random policy drives the robot, (v, omega) every 0.1 s, scored by the example
reward built from the LISN metrics (lisn.rewards.SocialNavReward; the paper defines no reward).
The loop any learning code would run.

    PYTHONPATH=build/release/python python3 examples/python/random_policy.py --episodes 3
"""
import argparse

import numpy as np

import lisn
from lisn.rewards import SocialNavReward


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="public_area")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    a = parser.parse_args()
    env = lisn.Env(a.task, method="sfm", observe=["scan", "people"], reward=SocialNavReward())
    v_max, omega_max = env.max_speed
    rng = np.random.default_rng(a.seed)
    obs, info = env.reset(seed=a.seed)
    for episode in range(a.episodes):
        total, steps = 0.0, 0
        while True:
            action = (rng.uniform(0.0, v_max / 2), rng.uniform(-omega_max / 4, omega_max / 4))
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            steps += 1
            if terminated or truncated:
                break
        print("episode %d: %d steps, return %.2f, %s, success %s, %d collisions, nearest scan return %.2f m" % (
            episode, steps, total, info["end_reason"], info["success"], info["collisions"], float(obs["scan"].min())))
        obs, info = env.reset()  # the next repeat of the same seed


if __name__ == "__main__":
    main()
