"""Identification on several threads (core/identification/pool.py): the same result as serial."""

from __future__ import annotations

import copy
import threading
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.bag.reader import read_series
from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.estimation import load_estimator_config
from parachute_ros.core.evaluation.offline import run_offline
from parachute_ros.core.identification.likelihood import decimate, identification_config, quiet_config
from parachute_ros.core.identification.parameters import system_with
from parachute_ros.core.identification.pool import SERIAL, Workers, check_workers, default_workers
from parachute_ros.core.identification.run import identify
from parachute_ros.core.identification.scoring import minimize
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile


@pytest.fixture(scope="module")
def smoke_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The drop of ``benchmarks/bench_identify.py --smoke`` (10 s, tau 0.2 s, k33 2.3)."""
    truth = system_with(load_system("cruciform_4to1"), {"k33": 2.3, "tau": 0.2})
    path = tmp_path_factory.mktemp("workers") / "drop.mcap"
    return make_drop_bag(truth, load_sensor_profile("consumer"), path, DropBagOptions(duration_s=10.0, seed=1)).path


def test_scoring_on_two_workers_is_the_serial_scoring_bit_for_bit() -> None:
    lo, hi = np.full(2, -5.0), np.full(2, 5.0)
    seen: dict[str, list[tuple[float, ...]]] = {"serial": [], "two": []}
    lock = threading.Lock()

    def residuals(key: str):
        def fun(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            with lock:
                seen[key].append(tuple(x))
            return np.array([10.0 * (x[1] - x[0] ** 2), 1.0 - x[0], 0.3 * x[1]]), np.ones(3)
        return fun

    a = minimize(residuals("serial"), np.array([-1.2, 1.0]), lo, hi, max_iterations=30, workers=SERIAL)
    with Workers(2) as two:
        b = minimize(residuals("two"), np.array([-1.2, 1.0]), lo, hi, max_iterations=30, workers=two)
    assert a.status == b.status and a.iterations == b.iterations and a.history == b.history
    assert np.array_equal(a.x, b.x) and np.array_equal(a.fun, b.fun) and np.array_equal(a.jac, b.jac)
    # the same points, and the extrapolations tried along with each step besides
    assert set(seen["serial"]) <= set(seen["two"])
    assert b.evaluations == len(seen["two"]) > a.evaluations == len(seen["serial"])


def test_system_with_leaves_the_given_system_as_it_is() -> None:
    """Runs in threads build their systems from one nominal system at once: the overrides of one
    must not land in the sections the nominal shares with the others (load_system's copy)."""
    nominal = load_system("cruciform_4to1")
    before = copy.deepcopy(nominal.raw)
    changed = system_with(nominal, {"tau": 0.3, "z_c": 0.1, "k33": 2.5, "cn_alpha": 1.1, "ct0": 0.6})
    assert nominal.raw == before and nominal.raw["time_lag"] == {"tau_s": 0.0}
    assert changed.raw["time_lag"] == {"tau_s": 0.3} and changed.raw["canopy"]["cp_offset_m"] == 0.1


def test_identify_on_two_workers_gives_the_serial_estimates_bit_for_bit(smoke_bag: Path) -> None:
    s = read_series(smoke_bag, missing="skip")
    nominal, cfg = load_system("cruciform_4to1"), load_estimator_config(None)
    kw = {"names": ("k33", "tau"), "slice_points": 3}
    serial = identify([s], nominal, cfg, workers=1, **kw)
    two = identify([s], nominal, cfg, workers=2, **kw)
    assert serial.fit.values == two.fit.values
    assert serial.fit.fisher.std == two.fit.fisher.std
    assert serial.fit.tau_profile == two.fit.tau_profile and serial.slices == two.slices
    assert serial.fit.consider == two.fit.consider
    assert np.array_equal(serial.pitch["identified"], two.pitch["identified"], equal_nan=True)
    assert abs(two.fit.values["tau"] - 0.2) < 0.02  # and it is an identification of the lag


def test_a_run_without_spike_and_still_scans_is_the_same_run(smoke_bag: Path) -> None:
    s = decimate(read_series(smoke_bag, missing="skip"), 16)
    cfg = identification_config(load_estimator_config(None), decimation=16, baro=2)
    system = load_system("cruciform_4to1")
    full = run_offline(s, system, cfg)
    quiet = quiet_config(cfg, full.health)
    assert cfg.still.enabled and cfg.baro.spike_pa > 0.0
    assert not quiet.still.enabled and quiet.baro.spike_pa == 0.0
    fast = run_offline(s, system, quiet)
    assert full.columns.keys() == fast.columns.keys()
    for k, v in full.columns.items():
        assert np.array_equal(v, fast.columns[k], equal_nan=True), k


def test_a_spike_or_a_still_stretch_keeps_the_scans() -> None:
    cfg = load_estimator_config(None)
    health = {"sensors": {"baro": {"rejected": {"pressure_spike": 1}}}, "still_entries": 0}
    assert quiet_config(cfg, health) is cfg
    health = {"sensors": {"baro": {"rejected": {}}}, "still_entries": 2}
    assert quiet_config(cfg, health) is cfg


def test_workers_must_be_a_positive_integer(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from parachute_ros.cli.main import main

    assert 1 <= default_workers() <= 4 and check_workers(None) == default_workers()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match=f"workers: must be an integer >= 1, got {bad!r}"):
            Workers(bad)  # type: ignore[arg-type]
    assert main(["identify", str(tmp_path / "none.mcap"), "--system", "cruciform_4to1", "--out",
                 str(tmp_path / "out"), "--workers", "0"]) == 1
    assert "--workers: must be >= 1, got 0" in capsys.readouterr().err
