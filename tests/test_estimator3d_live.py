"""The 3-D filter sample by sample (core/estimation3d/live.py) and in the node (``node.model: spatial``).

The live path is the offline filter step by step: on a spinning, coning drop the per-sample
estimates equal the offline compiled run's; refused samples carry the planar filter's reasons;
the standard deviations (sigma points) cover the truth; and a bag replayed over DDS through the
node with ``node.model:=spatial`` gives typed ``MODEL_SPATIAL`` estimates that track the truth.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from parachute_ros.bag.reader import read_series, read_truth
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.estimation3d.live import LiveEstimator3D
from parachute_ros.core.estimation3d.offline import FALLBACK_STD, Inputs3D, estimate, truth_from_bag, variance_from_cov
from parachute_ros.core.estimation3d.spatial_estimate import SCALARS
from parachute_ros.core.estimation3d.state import ERROR_NAMES, IAW, IBG
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile
from parachute_ros.core.sensors.samples import BaroSample, ImuSample

SPIN_DPS, CONING_DEG = 360.0, 15.0


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("spin") / "spin"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=10.0, imu_rate_hz=100.0, baro_rate_hz=50.0, seed=3,
                                 spin_rate_dps=SPIN_DPS, coning_deg=CONING_DEG))
    return path


def _samples(bag: Path) -> list[ImuSample | BaroSample]:
    """The bag's samples, the pressure first on equal stamps (the offline run's order)."""
    s = read_series(bag)
    order = sorted([(t, 0, i) for i, t in enumerate(s.baro.t)] + [(t, 1, i) for i, t in enumerate(s.imu.t)])
    return [s.baro.sample(i) if k == 0 else s.imu.sample(i) for _, k, i in order]


def _feed(est: LiveEstimator3D, s: ImuSample | BaroSample) -> Any:
    return est.process_imu(s) if isinstance(s, ImuSample) else est.process_baro(s)


@pytest.fixture(scope="module")
def live(bag: Path) -> tuple[LiveEstimator3D, list[Any]]:
    est = LiveEstimator3D(load_system("default"), EstimatorConfig.defaults())
    return est, [_feed(est, s) for s in _samples(bag)]


def test_the_live_filter_is_the_offline_filter_step_by_step(bag: Path, live: tuple[LiveEstimator3D, list[Any]]) -> None:
    s = read_series(bag)
    inputs = Inputs3D(t_imu=s.imu.t, accel=np.ascontiguousarray(s.imu.accel), gyro=np.ascontiguousarray(s.imu.gyro),
                      accel_var=variance_from_cov(s.imu.accel_cov, FALLBACK_STD["accel"]),
                      gyro_var=variance_from_cov(s.imu.gyro_cov, FALLBACK_STD["gyro"]),
                      t_baro=s.baro.t, pressure=s.baro.pressure_pa, baro_var=s.baro.variance_pa2)
    cols, _, _ = estimate(load_system("default"), inputs)
    est, outs = live
    imu_est = [e for e in outs if e is not None and e.source != "baro"]
    assert len(imu_est) == cols["t"].size == s.imu.t.size  # one estimate per IMU sample
    for name, col, scale in (("tilt", "tilt_deg", math.pi / 180.0), ("descent_rate", "descent_rate_mps", 1.0),
                             ("alpha_t", "total_alpha_deg", math.pi / 180.0), ("spin_rate", "spin_rate_dps",
                                                                              math.pi / 180.0)):
        live_v = np.array([e.values[name] for e in imu_est])
        np.testing.assert_allclose(live_v, cols[col] * scale, atol=1e-7, err_msg=name)
    h = est.health()
    assert h["resets"] == 0 and h["sensors"]["imu"]["accepted"] == s.imu.t.size - 1  # the first initialises
    assert h["sample_rejections"]["baro"] == {"before_init": 1}  # the first pressure starts the filter
    # every fused sample's NIS reaches the estimate and the health window, none piles up in the filter
    nis = [e.nis["imu"] for e in imu_est if "imu" in e.nis]
    assert len(nis) == s.imu.t.size - 1 and all(math.isfinite(v) and v >= 0.0 for v in nis)
    assert est.filter.nis == {"imu": [], "baro": []}


def test_estimates_and_their_sigmas_track_the_truth(bag: Path, live: tuple[LiveEstimator3D, list[Any]]) -> None:
    raw = read_truth(bag)
    assert raw is not None
    truth = truth_from_bag(raw)
    assert truth is not None
    _, outs = live
    est = [e for e in outs if e is not None and e.source == "imu" and e.t >= truth["t"][0] + 5.0]
    t = np.array([e.t for e in est])
    for name, tol in (("tilt", math.radians(1.5)), ("descent_rate", 0.3), ("spin_rate", math.radians(5.0))):
        v = np.array([e.values[name] for e in est])
        sd = np.array([e.stds[name] for e in est])
        ref = np.interp(t, truth["t"], truth[name])
        err = v - ref
        assert float(np.sqrt(np.mean(err**2))) < tol, name
        assert np.all(sd > 0.0) and np.all(np.isfinite(sd)), name
        assert float(np.mean(np.abs(err) <= 2.0 * sd)) >= 0.8, name  # the 2-sigma band holds the truth
    assert all(math.isfinite(sum(e.row().values()) + sum(e.covariance)) for e in est)
    assert np.degrees(np.median([e.values["spin_rate"] for e in est])) == pytest.approx(SPIN_DPS, rel=0.1)


def test_refused_samples_carry_the_reasons_of_the_planar_filter(bag: Path) -> None:
    samples = _samples(bag)
    est = LiveEstimator3D(load_system("default"), EstimatorConfig.defaults())
    first_imu = next(s for s in samples if isinstance(s, ImuSample))
    assert est.process_imu(first_imu) is None  # no pressure yet: the altitude is unknown
    for s in samples[:200]:
        _feed(est, s)
    last = samples[199]
    imu = next(s for s in reversed(samples[:200]) if isinstance(s, ImuSample))
    assert est.process_imu(replace(imu, accel=(math.nan, 0.0, 9.8))) is None
    assert est.process_imu(replace(imu, gyro=(50.0, 0.0, 0.0))) is None  # 2900 deg/s: absurd
    assert est.process_imu(imu) is None  # the same stamp again
    assert est.process_imu(replace(imu, t=imu.t - 0.5)) is None  # behind the filter
    baro = next(s for s in reversed(samples[:200]) if isinstance(s, BaroSample))
    assert est.process_baro(replace(baro, t=last.t + 0.001, pressure_pa=baro.pressure_pa + 3000.0)) is None  # spike
    h = est.health()
    imu_r = h["sample_rejections"]["imu"]
    assert imu_r == {"before_init": 1, "non_finite": 1, "absurd_value": 1, "duplicate_stamp": 1, "out_of_order": 1}
    assert h["sample_rejections"]["baro"] == {"before_init": 1, "pressure_spike": 1}
    # a gap above limits.max_gap_s (2 s): a lone stamp that far ahead is refused, the second one
    # confirms the gap, resets and starts the filter again
    assert est.process_imu(replace(imu, t=last.t + 3.0)) is None
    assert est.health()["sample_rejections"]["imu"]["stamp_jump_unconfirmed"] == 1
    e = est.process_imu(replace(imu, t=last.t + 3.01))
    assert e is not None and e.source == "init"
    assert est.health()["reset_reasons"] == {"time_gap": 1}
    # a state the step cannot propagate (a broken model) resets: the next sample re-initialises
    est.filter.x[IAW] = math.inf
    assert est.process_imu(replace(imu, t=last.t + 3.02)) is None
    assert est.health()["reset_reasons"] == {"time_gap": 1, "numerical_failure": 1}
    e = est.process_imu(replace(imu, t=last.t + 3.03))
    assert e is not None and e.source == "init" and math.isfinite(sum(e.row().values()))
    # a non-finite covariance in a barometer step: reset as well
    est.filter.P[0, 0] = math.nan
    assert est.process_baro(replace(baro, t=last.t + 3.035)) is None
    assert est.health()["reset_reasons"] == {"time_gap": 1, "numerical_failure": 2}
    e = est.process_imu(replace(imu, t=last.t + 3.04))
    assert e is not None and e.source == "init" and math.isfinite(sum(e.row().values()))


def test_a_still_store_is_held_still_and_the_release_starts_the_filter(tmp_path: Path) -> None:
    """10 s hanging still (make-bag --still 10), then the spinning, coning descent."""
    path = tmp_path / "still"
    make_drop_bag(load_system("default"), load_sensor_profile("consumer"), path,
                  DropBagOptions(duration_s=10.0, still_s=10.0, imu_rate_hz=100.0, baro_rate_hz=50.0, seed=2,
                                 spin_rate_dps=SPIN_DPS, coning_deg=CONING_DEG))
    raw = read_truth(path)
    assert raw is not None
    release = float(raw["t"][np.searchsorted(raw["t_sim"], 0.0)])  # s, stamp of the release
    s = read_series(path)
    assert float(np.max(np.abs(s.imu.gyro[s.imu.t < release - 0.1]))) < 0.05  # the bag's still part is still
    est = LiveEstimator3D(load_system("default"), EstimatorConfig.defaults())
    outs = [e for e in (_feed(est, s.sample(k)) for k in range(len(s))) if e is not None]
    h = est.health()
    assert h["resets"] == 0 and h["still_entries"] == 1 and h["mode"] == "descent"
    still = [e for e in outs if e.source == "still"]
    assert still and all(e.t < release for e in still) and still[-1].t > release - 0.1  # still up to the release
    assert all(e.descent_rate == 0.0 and e.speed == 0.0 and e.spin_rate == 0.0 for e in still)
    assert max(math.degrees(e.tilt) for e in still[len(still) // 2:]) < 3.0  # upright (board accel bias ~1 deg)
    assert h["sensors"]["imu"]["rejected"]["still"] > 700 and h["sensors"]["baro"]["rejected"]["still"] > 350
    # the descent filter starts at the release with the still stretch's mean rate as the gyro bias
    bias = np.array([raw[f"imu_gyro_bias_{a}"][0] for a in "xyz"])
    np.testing.assert_allclose(est.filter.x[IBG:IBG + 3], bias, atol=2e-3)
    truth = truth_from_bag(raw)
    assert truth is not None
    late = [e for e in outs if e.source == "imu" and e.t >= release + 5.0]
    t = np.array([e.t for e in late])
    tilt_err = np.array([e.tilt for e in late]) - np.interp(t, truth["t"], truth["tilt"])
    rate_err = np.array([e.descent_rate for e in late]) - np.interp(t, truth["t"], truth["descent_rate"])
    assert float(np.sqrt(np.mean(tilt_err**2))) < math.radians(1.5)
    assert float(np.sqrt(np.mean(rate_err**2))) < 0.3


def test_the_spatial_filter_needs_both_sensors() -> None:
    cfg = EstimatorConfig.defaults().with_updates({"mode": "imu_only"})
    with pytest.raises(ConfigError, match=r"mode: the 3-D filter fuses the IMU and the barometer.*'imu_only'"):
        LiveEstimator3D(load_system("default"), cfg)


def test_every_scalar_has_a_standard_deviation(live: tuple[LiveEstimator3D, list[Any]]) -> None:
    e = next(e for e in reversed(live[1]) if e is not None)
    row = e.row()
    assert set(row) == {"t", *SCALARS, *(f"{k}_std" for k in SCALARS)}
    assert e.tilt == e.theta == e.values["tilt"] and e.tilt_std == e.stds["tilt"]
    q = np.array(e.orientation)
    assert float(np.linalg.norm(q)) == pytest.approx(1.0, abs=1e-12)
    pose = np.array(e.pose_covariance).reshape(6, 6)
    np.testing.assert_allclose(pose, pose.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(pose[3:, 3:]) > 0.0)
    # the tilt's variance is the attitude covariance about the horizontal axis it rotates about
    x, y, z, w = q
    body_z_enu = np.array([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)])  # child z in ENU
    axis = np.cross(body_z_enu, [0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    assert math.sqrt(axis @ pose[3:, 3:] @ axis) == pytest.approx(e.tilt_std, rel=0.05)


# ---- the node --------------------------------------------------------------------------------
@pytest.mark.ros
@pytest.mark.slow
def test_a_spinning_drop_replayed_through_the_node_in_spatial_mode(bag: Path, tmp_path: Path) -> None:
    from nav_msgs.msg import Odometry
    from nodes_harness import Listener, estimator, play, wait_until_drained
    from parachute_ros_interfaces.msg import DescentEstimate

    lis = Listener()
    lis.subscribe("/estimate", DescentEstimate)
    lis.subscribe("/estimate/odometry", Odometry)
    node = estimator(tmp_path / "estimator.log", "-p", "node.model:=spatial", "-p", "node.max_backlog_s:=0.0",
                     "-p", "node.input_queue_depth:=5000")
    try:
        lis.wait_for_publishers(["/estimate/odometry"])
        play(bag, "--rate", "1.0")
        wait_until_drained(lis)
        msgs, odo = lis.get("/estimate"), lis.get("/estimate/odometry")
    finally:
        code = node.stop()
        lis.close()
    assert code == 0, node.text()
    assert "spatial filter" in node.text()
    n_imu = read_series(bag).imu.t.size
    assert len(odo) >= 0.9 * n_imu  # an odometry per estimate (IMU and barometer samples)
    assert msgs and all(m.model == DescentEstimate.MODEL_SPATIAL and m.resets == 0 for m in msgs)
    raw = read_truth(bag)
    assert raw is not None
    truth = truth_from_bag(raw)
    assert truth is not None
    late = [m for m in msgs if m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec >= truth["t"][0] + 5.0]
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in late])
    tilt = np.array([m.tilt for m in late])
    assert np.array_equal(tilt, [m.pitch for m in late])  # the pitch topic carries the tilt
    assert float(np.sqrt(np.mean((tilt - np.interp(t, truth["t"], truth["tilt"])) ** 2))) < math.radians(1.5)
    rate = np.array([m.descent_rate for m in late])
    assert float(np.sqrt(np.mean((rate - np.interp(t, truth["t"], truth["descent_rate"])) ** 2))) < 0.3
    assert np.degrees(np.median([m.spin_rate for m in late])) == pytest.approx(SPIN_DPS, rel=0.1)
    assert all(m.tilt_sigma > 0.0 and m.wind_sigma.x == DescentEstimate.SIGMA_NOT_ESTIMATED for m in late)
    assert {tuple(m.state_names) for m in msgs} == {ERROR_NAMES}
    q = np.array([[o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
                   o.pose.pose.orientation.w] for o in odo])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    # the odometry's child z axis makes the estimated tilt with the vertical
    by_stamp = {(o.header.stamp.sec, o.header.stamp.nanosec): o for o in odo}
    for m in late[::20]:
        o = by_stamp[(m.header.stamp.sec, m.header.stamp.nanosec)].pose.pose.orientation
        up_z = 1.0 - 2.0 * (o.x * o.x + o.y * o.y)
        assert math.acos(up_z) == pytest.approx(m.tilt, abs=1e-9)
