# SPDX-License-Identifier: Apache-2.0
# The Python tests (ctest runs them: tests/CMakeLists.txt gives PYTHONPATH and LISN_BENCH).
import http.server
import json
import os
import subprocess
import threading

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


class FakeOpenAI(http.server.BaseHTTPRequestHandler):
    requests = []

    def do_POST(self):
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        FakeOpenAI.requests.append((self.path, self.headers.get("Authorization"), body))
        reply = {"id": "x", "object": "chat.completion", "model": body["model"], "choices": [{
            "index": 0, "finish_reason": "tool_calls", "message": {"role": "assistant", "content": "slowing down",
                "tool_calls": [{"id": "c1", "type": "function", "function": {
                    "name": "update_sfm_param", "arguments": json.dumps({"param_name": "max_lin_vel", "value": 1.2})}}]}}]}
        data = json.dumps(reply).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, *args):
        pass


@pytest.fixture()
def fake_openai():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), FakeOpenAI)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    FakeOpenAI.requests = []
    yield "http://127.0.0.1:%d/v1" % server.server_address[1]
    server.shutdown()
