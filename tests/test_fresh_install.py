"""The fresh-install path: a copy of the package without any numba cache, ``parachute-ros warmup``,
then later processes that must use the cache the warm-up built (issue 20)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.core import jit

REPO = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not jit.AVAILABLE, reason="numba (the 'fast' extra) not installed")]


def _env(root: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(root)
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # as on the machine that found the bug: no __pycache__ from .pyc files
    for key in ("NUMBA_CACHE_DIR", "PARACHUTE_ROS_CONFIG", "PARACHUTE_ROS_NUMBA"):
        env.pop(key, None)
    return env


def _cache_files(root: Path) -> dict[str, tuple[int, int]]:
    """Every numba cache file of the copy: relative path -> (size, mtime ns)."""
    return {str(f.relative_to(root)): (f.stat().st_size, f.stat().st_mtime_ns)
            for f in (root / "parachute_ros").rglob("__pycache__/*") if f.suffix in (".nbi", ".nbc")}


def _warmup(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "parachute_ros.cli.main", "warmup"], cwd=root, env=_env(root),
                          capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh copy of the package (sources, config, sample bags; no cache), warmed up once."""
    root = tmp_path_factory.mktemp("fresh")
    shutil.copytree(REPO / "parachute_ros", root / "parachute_ros", ignore=shutil.ignore_patterns("__pycache__"))
    for d in ("config", "bags"):
        shutil.copytree(REPO / d, root / d)
    assert not _cache_files(root)
    done = _warmup(root)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "live estimator ready" in done.stdout
    return root


def test_a_later_process_uses_the_cache_the_warm_up_built(fresh: Path) -> None:
    built = _cache_files(fresh)
    assert any("steps.one_sample" in f for f in built) and any("dop853.integrate" in f for f in built)
    for d, name in (("core/model", "parachute_ros_jit.sha256"), ("core/simulation", "parachute_ros_jit.sha256"),
                    ("core/estimation", "estimator_kernel.sha256")):
        marker = fresh / "parachute_ros" / d / "__pycache__" / name
        assert len(marker.read_text()) == 64, f"no fingerprint marker {marker}"
    again = _warmup(fresh)
    assert again.returncode == 0, again.stdout + again.stderr
    # a cache miss would have deleted (stale fingerprint) or rewritten (new entry) index files
    assert _cache_files(fresh) == built


@pytest.mark.ros
def test_the_live_pipeline_after_a_fresh_install_estimates_every_sample(fresh: Path, tmp_path: Path) -> None:
    from ros_helpers import ros_env

    from parachute_ros.ros.coverage import coverage, node_counts, played_stamps, recorded_estimate_stamps

    bag, rec = fresh / "bags" / "hemispherical_drop", tmp_path / "rec"
    env = ros_env(**{k: v for k, v in _env(fresh).items() if k in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE")})
    for key in ("NUMBA_CACHE_DIR", "PARACHUTE_ROS_CONFIG"):
        env.pop(key, None)
    # rate 0.25 (100 IMU + 12.5 barometer samples/s): headroom on a shared 2-core machine, where 400 Hz at
    # rate 1 makes a starved node shed samples; what is tested is the start (cache, readiness), not throughput
    done = subprocess.run([sys.executable, "-m", "parachute_ros.cli.main", "up", "--bag", str(bag), "--duration", "8",
                           "--rate", "0.25", "--record", str(rec), "--status"], cwd=fresh, env=env,
                          capture_output=True, text=True, timeout=600)
    out = done.stdout + done.stderr
    assert "compiling it now" not in out  # the node found the warm-up's cache
    played = played_stamps(bag, ["/imu/data", "/baro"], duration_s=8.0)
    est = recorded_estimate_stamps(rec)
    cov = coverage(played, est, node=node_counts(rec))
    imu = next(i for i in cov.inputs if i.topic == "/imu/data")
    lost_at = (played["/imu/data"][~np.isin(played["/imu/data"], est)] - played["/imu/data"][0]) * 1e-9
    assert 3190 <= imu.played <= 3210 and imu.fraction >= 0.99, (cov.lines(), np.round(lost_at, 2).tolist()[:50])
    assert done.returncode == 0, out[-4000:]
    assert "/imu/data " in done.stdout and ": ok" in done.stdout  # up printed its coverage
    assert "\x1b[K[up] inputs " in done.stderr  # the live status line (--status; text mode reads its \r as \n)
