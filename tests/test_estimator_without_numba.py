"""Without numba the filter runs the same step functions as plain Python, with the same numbers."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from estimator_data import make_drop

from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.compiled import CompiledUKF
from parachute_ros.core.sensors.samples import ImuSample

REPO = Path(__file__).resolve().parents[1]
SAMPLES = 40  # plain-Python steps are slow: a short stretch after initialisation

CODE = """
import json, pickle, sys
sys.modules['numba'] = None
from parachute_ros.core import jit
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.compiled import CompiledUKF
from parachute_ros.core.sensors.samples import ImuSample
system, samples = pickle.loads(open(sys.argv[1], "rb").read())
est = DescentEstimator(system, EstimatorConfig.defaults())
for s in samples:
    est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
print(json.dumps({"jit": jit.AVAILABLE, "compiled": isinstance(est.backend, CompiledUKF),
                  "x": est.x.tolist(), "P": est.P.tolist()}))
"""


@pytest.mark.slow
def test_without_numba_the_compiled_step_runs_as_python_with_the_same_numbers(
        tmp_path: Path) -> None:
    drop = make_drop("hemispherical", duration_s=1.0, seed=4)
    inputs = tmp_path / "inputs.pickle"
    inputs.write_bytes(pickle.dumps((drop.filter_system, drop.samples[:SAMPLES])))
    proc = subprocess.run([sys.executable, "-c", CODE, str(inputs)], capture_output=True,
                          text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["jit"] is False and got["compiled"] is True
    est = DescentEstimator(drop.filter_system, EstimatorConfig.defaults())
    assert isinstance(est.backend, CompiledUKF)
    for s in drop.samples[:SAMPLES]:
        est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)
    assert est.initialized and est.health()["sensors"]["accel"]["accepted"] > 10
    np.testing.assert_allclose(np.array(got["x"]), est.x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(np.array(got["P"]), est.P, rtol=1e-7, atol=1e-15)
