"""A SIGINT stop of ``descent_estimator`` exits 0 at any moment (issue 20).

One stop in 72 exited 1 with ``RuntimeError: Unable to convert call argument '0' to Python
object`` from rclpy's ``take_message``: the signal handler had shut the context down while a
callback was taking messages. Both loops run while a player publishes the sample bag in a loop,
so that callbacks are busy when the signal comes.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from nodes_harness import CONFIG, NodeProcess
from ros_helpers import REPO, cli_popen, ros_env

pytestmark = [pytest.mark.ros, pytest.mark.slow]
BAG = REPO / "bags" / "hemispherical_drop"
NODE_ARGS = ["--params-file", str(CONFIG / "estimator.yaml"), "--params-file", str(CONFIG / "estimator_node.yaml"),
             "-p", "use_sim_time:=false"]


def _player() -> subprocess.Popen[str]:
    return cli_popen("play", str(BAG), "--loop", "--topics", "/imu/data", "/baro", "--wait-for-subscribers", "0",
                     "--ready-timeout", "0", "--no-clock", "--quiet")


def _stop(proc: subprocess.Popen[str]) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def test_a_hundred_sigint_stops_at_any_moment_return_0(tmp_path: Path) -> None:
    out = tmp_path / "stops.json"
    player = _player()
    try:
        res = subprocess.run([sys.executable, str(REPO / "tests" / "stop_loop.py"), "--cycles", "100",
                              "--out", str(out), "--ros-args", *NODE_ARGS],
                             env=ros_env(), cwd=REPO, capture_output=True, text=True, timeout=900)
    finally:
        _stop(player)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    data = json.loads(out.read_text())
    assert data["errors"] == []
    assert data["codes"] == [0] * 100


def test_node_processes_stopped_at_different_moments_exit_0(tmp_path: Path) -> None:
    player = _player()
    codes = []
    try:
        for i, delay in enumerate((0.0, 0.05, 0.2, 0.5, 1.0, 2.0)):
            node = NodeProcess("parachute_ros.ros.descent_estimator", NODE_ARGS, tmp_path / f"node{i}.log")
            node.wait_for_line("outputs under", timeout=60.0)
            time.sleep(delay)
            codes.append((delay, node.stop(timeout=30.0), node.text()[-2000:]))
    finally:
        _stop(player)
    assert [c for _, c, _ in codes] == [0] * len(codes), [(d, c, t) for d, c, t in codes if c != 0]
