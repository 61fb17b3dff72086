"""Every benchmark script runs in its ``--smoke`` mode and prints its figures (CI guard).

The scripts are discovered as ``run_all.py`` discovers them (``benchmarks/bench_*.py``), plus the
studies and tables (``STUDIES``); a script without an entry in ``FIGURE`` is still run and must
exit with 0.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from ros_helpers import ros_env

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "benchmarks"
# a line every smoke run prints once it measured something
FIGURE = {
    "bench_estimate.py": "x real time",
    "bench_fresh_install.py": "warmup 2:",
    "bench_live.py": "node CPU:",
    "bench_nodes_replay.py": "analysis max ms",
    "bench_simulate.py": "RHS evaluations",
    "bench_soak.py": "RSS",
    "bench_stability.py": "largest relative difference on 20 samples",
    "bench_ukf.py": "compiled median",
    "nees_diagnosis.py": "cases >= 0.8",
    "identify_real.py": "identified phases within 5 % of the measured descent rate: 1 of 1",
    "acceptance3d.py": "| 100 | 90 | 0 (0) |",
    "coning_table.py": "largest error:",
    "identify_study.py": "identify wall time per 60 s bag",
    "real_logs.py": "| prometheus_telemetrum | main | baro_only |",
    "integrator3d.py": "| 360 | 2.5 | tilt_rad |",
}
# the benchmark scripts outside the bench_* naming (studies and tables, which make bench leaves out)
STUDIES = ["acceptance3d.py", "coning_table.py", "identify_real.py", "identify_study.py", "integrator3d.py",
           "nees_diagnosis.py", "real_logs.py"]
ROS = {"bench_live.py", "bench_nodes_replay.py", "bench_soak.py"}
SCRIPTS = [*sorted(p.name for p in BENCH.glob("bench_*.py")), *STUDIES]


def _run(*args: str, timeout: float) -> subprocess.CompletedProcess[str]:
    env = ros_env(PYTHONPATH=str(REPO), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=REPO,
                          env=env, timeout=timeout)


def test_every_benchmark_script_is_covered() -> None:
    assert set(FIGURE) <= set(SCRIPTS)
    assert set(SCRIPTS) | {"run_all.py"} == {p.name for p in BENCH.glob("*.py")}  # none left out
    assert {"bench_ukf.py", "bench_estimate.py", "bench_stability.py"} <= set(SCRIPTS)


@pytest.mark.slow
@pytest.mark.parametrize("script", [pytest.param(s, marks=[pytest.mark.ros] if s in ROS else [])
                                    for s in SCRIPTS])
def test_benchmark_smoke(script: str) -> None:
    proc = _run(str(BENCH / script), "--smoke", timeout=600.0)
    assert proc.returncode == 0, f"{script} --smoke failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    if script in FIGURE:
        assert FIGURE[script] in proc.stdout, proc.stdout[-3000:]


@pytest.mark.slow
def test_run_all_smoke_selects_and_passes_the_flag() -> None:
    proc = _run(str(BENCH / "run_all.py"), "--smoke", "bench_stability", timeout=300.0)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "=== bench_stability.py --smoke ===" in proc.stdout
    assert "bench_ukf.py" not in proc.stdout
    assert FIGURE["bench_stability.py"] in proc.stdout
