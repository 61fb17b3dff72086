"""A campaign: every bag of a manifest estimated on the cluster, rows gathered, results kept.

:func:`run_campaign` hashes each bag's inputs (:mod:`.inputs`), takes the stored rows of the bags
whose result in ``<out>/results/`` has the same hash, and runs one task per remaining bag
(:func:`.rows.run_bag`). A bag that cannot be hashed (missing) or whose task fails gets rows with
its error; its result is not stored, so the next run tries it again. Tasks are submitted
largest bag first (bytes times phases: longest-processing-time order, so that no long task
starts last and holds up the end), and a free worker takes the next one. The rows come back in
manifest order (bag, then phase), whatever the order the tasks finished in, so the table does
not depend on the number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from parachute_ros.campaign.cluster import map_tasks
from parachute_ros.campaign.inputs import bag_files, input_hash, read_result, result_key, write_result
from parachute_ros.campaign.manifest import BagSpec
from parachute_ros.campaign.rows import empty_row, error_text, run_bag


@dataclass
class CampaignRun:
    rows: list[dict[str, Any]]  # manifest order, one per (bag, phase)
    computed: list[str] = field(default_factory=list)  # labels of the bags run as tasks
    reused: list[str] = field(default_factory=list)  # labels of the bags whose stored result was taken
    failed: list[str] = field(default_factory=list)  # labels of the bags with an error row
    task_seconds: dict[str, float] = field(default_factory=dict)  # label -> wall time of its task
    task_cpu_seconds: dict[str, float] = field(default_factory=dict)  # label -> CPU time of its task


def _size(spec: BagSpec) -> int:
    """Bytes of the bag's files times its phases: the expected cost of its task."""
    return sum(p.stat().st_size for p in bag_files(spec.path)) * len(spec.phases)


def _error_rows(spec: BagSpec, text: str) -> list[dict[str, Any]]:
    return [empty_row(spec, phase, text) for phase in spec.phases]


def run_campaign(bags: list[BagSpec], out: str | Path, client: Any, *, progress: bool = True) -> CampaignRun:
    """Run (or reuse) every bag; see the module docstring."""
    results = Path(out) / "results"
    per_bag: list[list[dict[str, Any]] | None] = [None] * len(bags)
    run = CampaignRun(rows=[])
    todo: list[tuple[int, str, Path]] = []
    for i, spec in enumerate(bags):
        path = results / f"{result_key(spec)}.json"
        try:
            digest = input_hash(spec)
        except Exception as err:  # a missing or unreadable bag: its row says so
            per_bag[i] = _error_rows(spec, error_text(err))
            continue
        stored = read_result(path, digest)
        if stored is not None:
            per_bag[i] = stored
            run.reused.append(spec.label)
        else:
            todo.append((i, digest, path))
    todo.sort(key=lambda item: -_size(bags[item[0]]))  # largest first: the longest tasks do not come last
    tasks = [bags[i] for i, _, _ in todo]
    keys = [f"campaign-{result_key(s)}-{d[:12]}" for s, (_, d, _) in zip(tasks, todo, strict=True)]
    for j, result, failure in map_tasks(client, run_bag, tasks, keys=keys, desc="campaign", progress=progress):
        i, digest, path = todo[j]
        spec = bags[i]
        run.computed.append(spec.label)
        if failure is not None:
            per_bag[i] = _error_rows(spec, error_text(failure))
            continue
        rows = result["rows"]
        per_bag[i] = rows
        run.task_seconds[spec.label] = float(result["seconds"])
        run.task_cpu_seconds[spec.label] = float(result["cpu_seconds"])
        if not any(r["error"] for r in rows):
            write_result(path, digest, rows)
    for spec, rows in zip(bags, per_bag, strict=True):
        assert rows is not None
        if any(r["error"] for r in rows):
            run.failed.append(spec.label)
        run.rows.extend(rows)
    return run
