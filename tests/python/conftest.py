# SPDX-License-Identifier: Apache-2.0
# The Python tests (ctest runs them: tests/CMakeLists.txt gives PYTHONPATH and LISN_BENCH).
import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def lisn_bench():
    """The lisn_bench of this build, as a function: lisn_bench(args, out_dir) -> out_dir."""
    path = os.environ.get("LISN_BENCH")
    if not path:
        pytest.skip("LISN_BENCH is not set (ctest sets it)")

    def run(args, out):
        subprocess.run([path, *args, "--out", str(out)], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return out

    return run


@pytest.fixture(scope="session")
def examples_dir():
    return os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python")
