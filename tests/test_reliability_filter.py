"""Filter faults: non-positive-definite covariance, divergence (NIS beyond its band), integration
failure, unexpected exceptions. Each is detected, repaired or reset, and reported; nothing escapes.

The estimator is driven in-process with faults injected into its state, or into the model and the
update of the test oracle's step (``backend="reference"``: the estimator's handling of a failed
step is the same for both backends); the
node (``DescentEstimatorNode``, created in this process on the test domain, no DDS traffic needed)
is driven through its own callbacks with the estimator made to fail.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np
import pytest
from estimator_data import make_drop
from nodes_harness import estimator_node_in_process
from reliability_harness import baro_msg, imu_msg

from parachute_ros.core.errors import SolverError
from parachute_ros.core.estimation import DescentEstimator, EstimatorConfig
from parachute_ros.core.estimation.reference import condition
from parachute_ros.core.sensors.samples import BaroSample, ImuSample
from parachute_ros.ros import conversions as cv

Sample = ImuSample | BaroSample


@lru_cache(maxsize=1)
def _drop() -> Any:
    return make_drop("default", duration_s=8.0, imu_rate_hz=50.0, seed=5)


def _feed(est: DescentEstimator, s: Sample) -> Any:
    return est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)


@lru_cache(maxsize=2)
def _warm(backend: str = "compiled") -> DescentEstimator:
    """An estimator after 2 s of good samples."""
    est = DescentEstimator(_drop().filter_system, EstimatorConfig.defaults(), backend=backend)
    for s in _drop().samples:
        if s.t >= 2.0:
            break
        _feed(est, s)
    assert est.initialized
    return est


def _rest(est: DescentEstimator, t_from: float = 2.0, t_to: float = 4.0) -> list[Any]:
    return [_feed(est, s) for s in _drop().samples if t_from <= s.t < t_to]


def _finite(outs: list[Any]) -> bool:
    return all(o is None or cv.estimate_is_finite(o) for o in outs)


def test_condition_repairs_a_non_positive_definite_covariance() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(6, 6))
    p = a @ a.T + np.eye(6)
    w, v = np.linalg.eigh(p)
    w[0] = -0.5  # one negative eigenvalue
    bad = (v * w) @ v.T
    fixed, repaired = condition(bad + 1e-9 * rng.normal(size=(6, 6)))  # and slightly asymmetric
    assert repaired and np.allclose(fixed, fixed.T)
    np.linalg.cholesky(fixed)
    assert np.min(np.linalg.eigvalsh(fixed)) > 0.0
    assert np.allclose(np.linalg.eigvalsh(fixed)[1:], w[1:], rtol=1e-6)  # only the bad direction changed
    same, repaired = condition(p)
    assert not repaired and np.array_equal(same, p)


def test_covariance_made_indefinite_by_an_update_is_repaired_and_counted() -> None:
    est = copy.deepcopy(_warm("reference"))
    commit = est.backend.commit  # type: ignore[attr-defined]

    def bad_commit(pending: Any) -> None:
        commit(pending)
        w, v = np.linalg.eigh(est.backend.P)
        est.backend.P = est.backend.P - 2.0 * w[-1] * np.outer(v[:, -1], v[:, -1])  # largest eigenvalue -> < 0

    est.backend.commit = bad_commit  # type: ignore[attr-defined]
    outs = _rest(est, 2.0, 2.2)
    h = est.health()
    assert h["repairs"] >= len([o for o in outs if o is not None]) > 5
    assert h["resets"] == 0 and _finite(outs)
    np.linalg.cholesky(est.P)
    est.backend.commit = commit  # type: ignore[attr-defined]
    outs = _rest(est, 2.2, 3.0)
    assert _finite(outs) and sum(o is not None for o in outs) == len(outs)


def test_indefinite_or_non_finite_covariance_before_a_prediction_resets_and_recovers() -> None:
    for damage, reason in ((lambda P: P - 2.0 * np.max(np.linalg.eigvalsh(P)) * np.eye(len(P)), "numerical_failure"),
                           (lambda P: P * np.nan, "numerical_failure")):  # sigma points: no Cholesky
        est = copy.deepcopy(_warm())
        est.backend.P = damage(est.backend.P)
        outs = _rest(est)
        h = est.health()
        assert h["reset_reasons"] == {reason: 1}, h["reset_reasons"]
        assert h["initializations"] == 2 and est.initialized
        assert _finite(outs) and sum(o is not None for o in outs) > 0.9 * len(outs)


@pytest.mark.parametrize(("failure", "reason"), [
    ("raise", "numerical_failure"), ("nan", "non_finite_state"), ("bug", "exception_ZeroDivisionError")])
def test_model_integration_failure_resets_and_recovers(failure: str, reason: str) -> None:
    est = copy.deepcopy(_warm("reference"))
    fx = est.backend.fx  # type: ignore[attr-defined]
    calls = {"n": 0}

    def failing(x: Any, dt: float) -> Any:
        calls["n"] += 1
        if calls["n"] == 3:
            if failure == "raise":
                raise SolverError("model integration failed (test)")
            if failure == "bug":
                raise ZeroDivisionError("float division by zero")
            return x * np.nan
        return fx(x, dt)

    est.backend.fx = failing  # type: ignore[attr-defined]
    outs = _rest(est)
    h = est.health()
    assert h["reset_reasons"] == {reason: 1}
    assert est.initialized and _finite(outs)
    assert sum(o is None for o in outs) <= 3  # the failed sample and the IMU ones before the next barometer


def test_a_persistent_barometer_fault_is_gated_then_the_filter_resets() -> None:
    """A +1500 Pa step (PX4 would flag a baro fault): every sample gated, a reset after
    gating.max_consecutive_rejections of them, reported with its reason; never non-finite."""
    cfg = EstimatorConfig.defaults().with_updates({"gating.max_consecutive_rejections": 40})
    est = DescentEstimator(_drop().filter_system, cfg)
    outs = []
    for s in _drop().samples:
        if isinstance(s, BaroSample) and s.t >= 2.0:
            s = replace(s, pressure_pa=s.pressure_pa + 1500.0)
        outs.append(_feed(est, s))
    h = est.health()
    assert h["sensors"]["baro"]["rejected"]["gated"] >= 40
    assert h["reset_reasons"]["gating_lockout_baro"] >= 1
    assert _finite(outs) and est.initialized
    assert h["sensors"]["baro"]["nis_mean"] > 100.0  # the NIS statistic shows it too


# ---- the node ------------------------------------------------------------------------------
def _fresh_node() -> Iterator[Any]:
    yield from estimator_node_in_process()


node = pytest.fixture(scope="module")(_fresh_node)
# a node of its own: the NIS window is not cleared by a reset (counts and health carry over)
own_node = pytest.fixture(scope="function", name="own_node")(_fresh_node)


def _messages(t_from: float, t_to: float, *, baro_variance_scale: float = 1.0) -> list[tuple[str, Any]]:
    out = []
    for s in _drop().samples:
        if t_from <= s.t < t_to:
            if isinstance(s, ImuSample):
                out.append(("imu", imu_msg(s)))
            else:
                out.append(("baro", baro_msg(replace(s, variance_pa2=(s.variance_pa2 or 9.0) * baro_variance_scale))))
    return out


def _drive(node: Any, messages: list[tuple[str, Any]]) -> None:
    for kind, msg in messages:
        node._on_message(kind, msg, {})
        node._flush()
    node._process(node.merger.drain())


def _filter_status(node: Any) -> Any:
    return node._filter_status()  # what the diagnostics timer calls


def test_no_exception_escapes_the_node_callbacks(node: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    _drive(node, _messages(0.0, 1.0))
    published = node.published
    assert published > 0

    def boom(_sample: Any) -> Any:
        raise RuntimeError("estimator bug (test)")

    monkeypatch.setattr(node.estimator, "process_imu", boom)
    monkeypatch.setattr(node.estimator, "process_baro", boom)
    _drive(node, _messages(1.0, 1.5))
    assert node.node_rejections["imu"]["exception_RuntimeError"] > 0
    assert node.node_rejections["baro"]["exception_RuntimeError"] > 0
    monkeypatch.undo()
    _drive(node, _messages(1.5, 2.5))
    assert node.published > published  # estimating again
    # publishing, the clock-jump callback, the services and a diagnostic task failing
    monkeypatch.setattr(node.pub_odom, "publish", boom)
    _drive(node, _messages(2.5, 2.7))
    monkeypatch.undo()
    node._on_jump(object())  # not a TimeJump: logged, nothing raised
    from parachute_ros_interfaces.srv import Reset
    from std_srvs.srv import SetBool

    monkeypatch.setattr(node, "_restart_filter", lambda *a: (_ for _ in ()).throw(RuntimeError("reset failed")))
    res = node._on_reset(Reset.Request(reason="test"), Reset.Response())
    assert not res.success and "RuntimeError: reset failed" in res.message
    monkeypatch.undo()
    assert node._on_enable(SetBool.Request(data=True), SetBool.Response()).success
    monkeypatch.setattr(node.estimator, "health", lambda: 1 / 0)
    statuses = node.diagnostics.collect()
    filt = next(s for s in statuses if s.name.endswith("Filter diagnostic updater"))
    assert filt.level == 2 and "diagnostic task failed: ZeroDivisionError" in filt.message
    monkeypatch.undo()
    st = _filter_status(node)
    assert "exception_RuntimeError" in " ".join(k for k, _ in st.values)


def test_overconfident_barometer_is_reported_as_nis_too_large(own_node: Any) -> None:
    # claimed variance 100x too small (std 10x): mean NIS 52 over 1-7 s (0.77 with the true
    # variance). (Fed from 2.5 s the same claim gave only 2.9-3.0: the altitude std the filter
    # starts with there stays ~18 m over the 4.5 s and dominates the innovation variance.)
    _drive(own_node, _messages(1.0, 7.0, baro_variance_scale=1.0 / 100.0))
    st = _filter_status(own_node)
    values = dict(st.values)
    assert float(values["baro.nis_mean"]) > 3.0
    assert st.level == 1 and "baro innovations too large: mean NIS" in st.message
    assert all(math.isfinite(float(v)) for k, v in st.values if k.startswith("state."))
