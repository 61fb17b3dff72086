"""``parachute-ros montecarlo``: the per-seed task against the by-hand NEES diagnosis, the ensemble
test of Bar-Shalom et al. on chi-square data, and the command's report."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from parachute_ros.campaign.ensemble import ensemble_nees, spread
from parachute_ros.campaign.montecarlo import SeedTask, run_seed, truth_system
from parachute_ros.core.estimation import EstimatorConfig
from parachute_ros.core.estimation.config import CALM_AIR
from parachute_ros.core.estimation.consistency import chi2_band
from parachute_ros.core.evaluation.consistency import nees
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def test_the_band_of_twelve_runs_is_the_documented_one() -> None:
    runs = [np.full(10, 3.0) for _ in range(12)]
    e = ensemble_nees(runs)
    assert (round(e.band[0], 2), round(e.band[1], 2)) == (2.56, 5.75)  # msg_docs/estimator.md
    assert e.band == pytest.approx(np.array(chi2_band(48)) / 12)
    assert e.mean == 3.0 and e.in_band_fraction == 1.0 and e.samples == 10


def test_the_average_nees_of_consistent_runs_is_in_band_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(7)
    runs = [rng.chisquare(4, size=20000) for _ in range(12)]
    e = ensemble_nees(runs)
    assert e.mean == pytest.approx(4.0, abs=0.02)
    assert e.in_band_fraction == pytest.approx(0.95, abs=0.005)
    cautious = ensemble_nees([0.55 * r for r in runs])  # the filter's P 1.8x too large
    assert cautious.mean == pytest.approx(2.2, abs=0.02) and cautious.below_band_fraction > 0.7
    short = ensemble_nees([runs[0][:5], runs[1]])  # truncated to the shortest run
    assert short.samples == 5 and short.mean == pytest.approx(float(np.mean((runs[0][:5] + runs[1][:5]) / 2)))


def test_spread_over_runs() -> None:
    s = spread([{"a": 1.0, "b": float("nan")}, {"a": 3.0, "b": 2.0}])
    assert s["a"] == {"mean": 2.0, "std": 1.0, "min": 1.0, "max": 3.0} and s["b"]["mean"] == 2.0


@pytest.mark.slow
def test_a_seed_gives_the_nees_of_the_by_hand_diagnosis() -> None:
    """The per-seed NEES of the make-bag -> estimate task equals that of
    ``benchmarks/nees_diagnosis.py`` (in-memory drops, per-sample filter) for the documented
    settings (hemispherical, consumer, 100 Hz, 25 s, after 5 s); the bag's nanosecond stamps at
    1.7e9 s and its float seconds leave a difference of a few 1e-4."""
    from nees_diagnosis import DRAWS, kin_errors, make_drop, states

    task = SeedTask(seed=1, truth=truth_system("hemispherical"), system=load_system("hemispherical"),
                    profile=load_sensor_profile("consumer"))
    r = run_seed(task)
    assert r["error"] == ""
    drop = make_drop("hemispherical", duration_s=25.0, seed=1, imu_rate_hz=100.0)
    t, x, P, names = states(drop, EstimatorConfig.defaults().with_updates(CALM_AIR))
    plain = nees(*kin_errors(t, x, P, names, drop))
    given = nees(*kin_errors(t, x, P, names, drop, DRAWS))
    assert abs(r["nees"].size - plain.size) <= 1
    assert float(np.mean(r["nees"])) == pytest.approx(float(np.mean(plain)), rel=1e-3)
    assert float(np.mean(r["nees_given_draws"])) == pytest.approx(float(np.mean(given)), rel=2e-3)
    assert float(np.mean(r["nees"])) == pytest.approx(0.7353, abs=1e-4)  # seed 1 of the 12-seed study


@pytest.mark.slow
def test_montecarlo_command_writes_the_ensemble_report(tmp_path: Path) -> None:
    from parachute_ros.cli.main import main

    out = tmp_path / "mc"
    code = main(["montecarlo", "--system", "cruciform_4to1", "--seeds", "2", "--first-seed", "3",
                 "--duration", "10", "--out", str(out), "--workers", "2", "--quiet"])
    assert code == 0
    doc = json.loads((out / "montecarlo.json").read_text())
    assert [s["seed"] for s in doc["seeds"]] == [3, 4] and doc["failed"] == 0
    assert doc["settings"]["imu_rate_hz"] == 100.0 and doc["settings"]["sensors"] == "consumer"
    e = doc["ensemble"]["nees"]
    assert e["runs"] == 2 and e["band"] == pytest.approx(np.array(chi2_band(8)) / 2)
    assert e["mean"] == pytest.approx(np.mean([s["nees_mean"] for s in doc["seeds"]]), rel=2e-3)
    assert "nees_given_draws" in doc["ensemble"] and doc["rms"]["pitch_deg"]["max"] < 0.5
    assert (out / "plots" / "ensemble_nees.png").stat().st_size > 0
    assert main(["montecarlo", "--seeds", "1", "--out", str(out), "--workers", "1"]) == 1  # report exists
