"""``parachute-ros campaign`` on dask.distributed: identical tables whatever the cluster, a corrupt
bag in its row, resumption, the manifest and its errors."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytest.importorskip("dask.distributed")

from parachute_ros.bag.synthetic import DropBagOptions, make_drop_bag
from parachute_ros.campaign.bag_estimate import EstimateOptions, estimate_bag
from parachute_ros.campaign.cluster import open_client
from parachute_ros.campaign.inputs import input_hash, result_key
from parachute_ros.campaign.manifest import ALL, bags_from_arguments, load_manifest, parse_manifest
from parachute_ros.campaign.montecarlo import truth_system
from parachute_ros.campaign.rows import run_bag
from parachute_ros.campaign.runner import run_campaign
from parachute_ros.campaign.statistics import RHO0, sea_level_rate
from parachute_ros.campaign.table import read_table, write_table
from parachute_ros.cli.main import main
from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

DURATION = 10.0  # s: 5 s of convergence, 5 s of statistics


def _drop(out: Path, system: str, seed: int) -> Path:
    options = DropBagOptions(duration_s=DURATION, imu_rate_hz=100.0, baro_rate_hz=50.0, seed=seed)
    make_drop_bag(truth_system(system), load_sensor_profile("consumer"), out, options)
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("campaign_bags")
    hemi = _drop(root / "hemi", "hemispherical", 1)
    cruc = _drop(root / "cruc", "cruciform_4to1", 2)
    corrupt = root / "corrupt"
    shutil.copytree(hemi, corrupt)
    data = next(corrupt.glob("*.mcap"))
    raw = data.read_bytes()
    data.write_bytes(raw[: len(raw) // 2])
    manifest = root / "campaign.yaml"
    manifest.write_text(yaml.safe_dump({
        "system": "hemispherical",
        "bags": ["hemi", {"path": "cruc", "system": "cruciform_4to1",
                          "phases": [{"name": "early", "end_s": 6.0}, {"name": "late", "start_s": 4.0}]},
                 "corrupt"],
    }))
    return {"hemi": hemi, "cruc": cruc, "corrupt": corrupt, "manifest": manifest}


@pytest.fixture(scope="module")
def scheduler() -> Any:
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0") as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="module")
def tables(bags: dict[str, Path], scheduler: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("campaign_out")
    out: dict[str, Any] = {}
    for name, opts in (("w1", ["--workers", "1"]), ("w2", ["--workers", "2"]), ("sched", ["--scheduler", scheduler])):
        d = root / name
        code = main(["campaign", "--manifest", str(bags["manifest"]), "--out", str(d), "--quiet", *opts])
        out[name] = (code, d, read_table(d / "campaign.parquet"))
    return out


def _same(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    def eq(x: Any, y: Any) -> bool:
        return (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)) or x == y

    return len(a) == len(b) and all(ra.keys() == rb.keys() and all(eq(ra[k], rb[k]) for k in ra)
                                    for ra, rb in zip(a, b, strict=True))


@pytest.mark.slow
def test_one_worker_two_workers_and_a_scheduler_give_identical_tables(tables: dict[str, Any]) -> None:
    rows = tables["w1"][2]
    assert [(r["bag"], r["phase"]) for r in rows] == [("hemi", ALL), ("cruc", "early"), ("cruc", "late"),
                                                      ("corrupt", ALL)]
    assert _same(rows, tables["w2"][2])
    assert _same(rows, tables["sched"][2])
    ok = rows[0]
    assert ok["estimates"] > 700 and ok["resets"] == 0 and 5.0 < ok["descent_rate_median_mps"] < 12.0
    assert ok["system"] == "hemispherical" and rows[1]["system"] == "cruciform_4to1"
    assert rows[1]["start_s"] != rows[1]["start_s"] and rows[1]["end_s"] == 6.0  # NaN: open start
    assert (tables["w1"][1] / "plots" / "descent_rate.png").stat().st_size > 0
    assert (tables["w1"][1] / "plots" / "damping_ratio.png").stat().st_size > 0


@pytest.mark.slow
def test_a_corrupt_bag_gets_its_error_in_its_row_and_the_others_complete(tables: dict[str, Any],
                                                                         bags: dict[str, Path]) -> None:
    code, _, rows = tables["w2"]
    assert code == 1  # some bag failed; the table is written anyway
    bad = [r for r in rows if r["bag"] == "corrupt"]
    assert len(bad) == 1 and bad[0]["error"].startswith("BagError: bag ")
    assert "corrupt or truncated" in bad[0]["error"] and str(bags["corrupt"]) in bad[0]["error"]
    assert bad[0]["estimates"] is None and math.isnan(bad[0]["descent_rate_median_mps"])
    good = [r for r in rows if r["bag"] != "corrupt"]
    assert all(r["error"] == "" and r["estimates"] > 0 and math.isfinite(r["nees_in_band"]) for r in good)


@pytest.mark.slow
def test_a_phase_row_is_the_estimate_over_its_window(tables: dict[str, Any], bags: dict[str, Path]) -> None:
    rows = {r["phase"]: r for r in tables["w1"][2] if r["bag"] == "cruc"}
    run = estimate_bag(bags["cruc"], load_system("cruciform_4to1"), EstimateOptions(start_s=4.0))
    s = run.summary
    late = rows["late"]
    assert late["estimates"] == s["estimates"] and late["samples_baro"] == s["samples"]["baro"]
    assert late["nees_in_band"] == s["nees_in_band_fraction"]
    assert late["descent_rate_median_mps"] == s["descent"]["descent_rate_mps"]["median"]
    assert rows["early"]["estimates"] < rows["late"]["estimates"] + 200  # windows 0-6 s and 4-10 s
    ratio = late["sea_level_descent_rate_median_mps"] / late["descent_rate_median_mps"]
    assert ratio == pytest.approx(math.sqrt(float(atmosphere.density(late["altitude_mean_m"])) / RHO0), rel=2e-3)
    assert 0.94 < ratio < 0.97  # about 950 m MSL


@pytest.mark.slow
def test_an_interrupted_campaign_resumes_with_only_the_missing_bag(tables: dict[str, Any], bags: dict[str, Path],
                                                                   scheduler: str) -> None:
    _, out, rows = tables["sched"]
    specs = load_manifest(bags["manifest"])
    (out / "results" / f"{result_key(specs[1])}.json").unlink()  # as if killed before it finished
    with open_client(scheduler=scheduler) as client:
        again = run_campaign(specs, out, client, progress=False)
    # the corrupt bag is tried again (no stored result for a failure), the good one reused
    assert sorted(again.computed) == ["corrupt", "cruc"] and again.reused == ["hemi"]
    assert _same(again.rows, rows)
    with open_client(scheduler=scheduler) as client:
        third = run_campaign(specs[:2], out, client, progress=False)
    assert third.computed == [] and third.reused == ["hemi", "cruc"]


@pytest.mark.slow
def test_bag_arguments_and_a_changed_input_recomputes_the_bag(tables: dict[str, Any], bags: dict[str, Path],
                                                              scheduler: str, tmp_path: Path) -> None:
    out = tmp_path / "args"
    hemi = str(bags["hemi"])
    assert main(["campaign", hemi, "--system", "hemispherical", "--out", str(out), "--scheduler", scheduler,
                 "--quiet", "--no-plots"]) == 0
    rows = read_table(out / "campaign.parquet")
    ref = tables["w1"][2][0]  # the same bag through the manifest
    assert rows[0]["bag"] == hemi and _same([dict(rows[0], bag="hemi")], [ref])
    specs = bags_from_arguments([hemi], system="hemispherical", overrides={}, config=None, params={},
                                mode="auto", convergence_time_s=5.0)
    changed = bags_from_arguments([hemi], system="hemispherical", overrides={}, config=None,
                                  params={"initial.theta_std_deg": 30.0}, mode="auto", convergence_time_s=5.0)
    with open_client(scheduler=scheduler) as client:
        same = run_campaign(specs, out, client, progress=False)
        other = run_campaign(changed, out, client, progress=False)
    assert same.computed == [] and same.reused == [hemi] and other.computed == [hemi]
    assert other.rows[0]["rms_pitch_deg"] != ref["rms_pitch_deg"]  # a wider initial pitch std


@pytest.mark.slow
def test_csv_table_round_trips(tables: dict[str, Any], tmp_path: Path) -> None:
    rows = tables["w1"][2]
    path = write_table(rows, tmp_path, parquet=False)
    assert path.name == "campaign.csv" and _same(read_table(path), rows)


def test_sea_level_rate_is_v_sqrt_rho_over_rho0() -> None:
    v = sea_level_rate(np.array([8.0, 8.0, 8.0]), np.array([0.0, 3000.0, math.nan]))
    assert v[0] == pytest.approx(8.0)
    assert abs(RHO0 - 1.225) < 1e-3
    assert v[1] == pytest.approx(8.0 * math.sqrt(float(atmosphere.density(3000.0)) / 1.225), rel=1e-3)
    assert v[1] == pytest.approx(8.0 * math.sqrt(0.9093 / 1.225), rel=1e-3)  # ISA density at 3 km
    assert math.isnan(v[2])


def _manifest(tmp_path: Path, doc: dict[str, Any]) -> Path:
    (tmp_path / "b").mkdir(exist_ok=True)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.mark.parametrize(("doc", "message"), [
    ({}, r"bags: required field is missing"),
    ({"bags": []}, r"bags: must be a non-empty list"),
    ({"bags": ["b"], "mode": "fast"}, r"mode: must be one of \['auto', .*\], got 'fast'"),
    ({"bags": [{"path": "b", "sytem": "default"}]}, r"bags\[0\]: unknown key 'sytem'"),
    ({"bags": [{"path": "b", "system": "nosuch"}]}, r"bags\[0\]\.system: 'nosuch' .*no preset of that name"),
    ({"bags": [{"path": "b", "overrides": {"store.mass_kg": -1}}]},
     r"bags\[0\]\.system: .*store\.mass_kg: must be > 0"),
    ({"bags": [{"path": "b", "phases": [{"name": "a", "start_s": 5, "end_s": 2}]}]},
     r"bags\[0\]\.phases\[0\]\.end_s: must be > start_s 5, got 2"),
    ({"bags": [{"path": "b", "phases": [{"name": "a"}, {"name": "a"}]}]},
     r"bags\[0\]\.phases\[1\]\.name: phase 'a' is given twice"),
    ({"bags": ["b", "b"]}, r"bags\[1\]\.path: bag 'b' is listed twice"),
    ({"bags": [{"path": "b", "params": {"baro.noise_stdd": 3}}]}, r"bags\[0\] \(b\): unknown estimator parameter"),
    ({"bags": [{"path": "b", "convergence_time_s": -1}]}, r"bags\[0\]\.convergence_time_s: must be >= 0, got -1"),
])
def test_manifest_errors_name_the_field_and_the_value(tmp_path: Path, doc: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_manifest(_manifest(tmp_path, doc))


def test_manifest_paths_are_relative_to_it_and_bag_settings_override_the_top(tmp_path: Path) -> None:
    p = _manifest(tmp_path, {"system": "cruciform_4to1", "overrides": {"store.mass_kg": 70},
                             "params": {"baro.noise_std": 20}, "bags": [
                                 "b", {"path": "b2", "overrides": {"canopy.diameter_m": 5.0},
                                       "params": {"accel.noise_std": 0.05}, "mode": "baro_only"}]})
    a, b = load_manifest(p)
    assert a.path == tmp_path / "b" and a.label == "b" and a.phases[0].name == ALL
    assert a.phases[0].system.store.mass_kg == 70.0 and a.params == {"baro.noise_std": 20}
    assert b.phases[0].system.store.mass_kg == 70.0 and b.phases[0].system.canopy.diameter_m == 5.0
    assert b.params == {"baro.noise_std": 20, "accel.noise_std": 0.05} and b.mode == "baro_only"


def test_the_real_two_canopy_log_gives_one_row_per_phase(tmp_path: Path) -> None:
    """bags/prometheus_telemetrum (barometer only, drogue then main; msg_docs/estimator.md)."""
    root = Path(__file__).resolve().parents[1]
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump({"bags": [{
        "path": str(root / "bags" / "prometheus_telemetrum"),
        "params": {"baro.noise_std": 30, "initial.drag_scale_std": 0.3, "process_noise.drag_scale": 0.01,
                   "model.max_step_s": 0.05},
        "phases": [{"name": "drogue", "start_s": 32.3, "end_s": 159.8, "system": "prometheus_drogue"},
                   {"name": "main", "start_s": 159.8, "end_s": 222.3, "system": "prometheus_main"}]}]}))
    (spec,) = load_manifest(p)
    drogue, main_ = run_bag(spec)["rows"]
    assert (drogue["phase"], main_["phase"]) == ("drogue", "main") and not drogue["error"] and not main_["error"]
    assert drogue["mode"] == "baro_only" and drogue["samples_accel"] == 0
    assert 20.0 < drogue["descent_rate_median_mps"] < 35.0 and 5.0 < main_["descent_rate_median_mps"] < 9.0
    # the main phase spans 400 m of altitude (Spaceport America, 1.4 km MSL); the drogue 3 km
    ratio = main_["sea_level_descent_rate_median_mps"] / main_["descent_rate_median_mps"]
    assert ratio == pytest.approx(math.sqrt(float(atmosphere.density(main_["altitude_mean_m"])) / RHO0), rel=0.01)
    assert 0.8 < drogue["sea_level_descent_rate_median_mps"] / drogue["descent_rate_median_mps"] < ratio
    for r in (drogue, main_):
        assert 1000.0 < r["altitude_mean_m"] < 3500.0
        assert math.isnan(r["tilt_rms_deg"]) and math.isnan(r["nees_in_band"])
        assert math.isfinite(r["reference_median_abs_diff_mps"]) and r["stable"] == 1.0 and r["damping_ratio"] > 0


def test_the_input_hash_follows_every_input(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    data = tmp_path / "b" / "b.mcap"
    data.write_bytes(b"not parsed by the hash")

    def digest(**bag: Any) -> str:
        (spec,) = parse_manifest({"bags": [{"path": "b", **bag}]}, root=tmp_path)
        return input_hash(spec)

    base = digest()
    assert digest() == base and len(base) == 64
    changed = [digest(system="cruciform_4to1"), digest(overrides={"store.mass_kg": 61}),
               digest(params={"initial.theta_std_deg": 11}), digest(mode="imu_baro"),
               digest(convergence_time_s=4.0), digest(phases=[{"name": "all", "end_s": 100.0}])]
    assert len(set(changed)) == len(changed) and base not in changed
    data.write_bytes(b"not parsed by the hash!")
    assert digest() != base


@pytest.mark.slow
def test_a_task_that_raises_is_yielded_with_its_error_and_the_others_complete(scheduler: str) -> None:
    from parachute_ros.campaign.cluster import map_tasks

    with open_client(scheduler=scheduler) as client:
        out = sorted(map_tasks(client, math.sqrt, [4.0, -1.0, 9.0], keys=["t-sqrt-a", "t-sqrt-b", "t-sqrt-c"],
                               desc="test", progress=False), key=lambda r: r[0])
    assert [(i, r) for i, r, _ in out] == [(0, 2.0), (1, None), (2, 3.0)]
    assert isinstance(out[1][2], ValueError) and out[0][2] is None


def _worker_settings() -> dict[str, Any]:
    import os

    import dask

    return {"tick": dask.config.get("distributed.admin.tick.interval"),
            "memory": dask.config.get("distributed.worker.memory.monitor-interval"),
            "profile": dask.config.get("distributed.worker.profile.enabled"),
            "malloc_trim": os.environ.get("MALLOC_TRIM_THRESHOLD_")}


@pytest.mark.slow
def test_local_workers_run_without_the_profiler_and_with_slow_periodic_checks(monkeypatch: pytest.MonkeyPatch
                                                                             ) -> None:
    # each dask wake-up takes the GIL from the task's thread: measured 5-12 % more CPU per task at
    # dask's defaults (docs/performance.md). A nanny writes its pre-spawn environment into this
    # process's os.environ, so an earlier test's plain cluster would leave MALLOC_TRIM_THRESHOLD_
    # behind: the check starts from a clean environment, as the campaign command does.
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with open_client(workers=1) as client:
        (settings,) = client.run(_worker_settings).values()
    assert settings == {"tick": "1s", "memory": "2s", "profile": False, "malloc_trim": None}
