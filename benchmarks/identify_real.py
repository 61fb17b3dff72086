"""The drag area identified on the real logs of ``bags/``: per steady phase, the steady descent rate
of the identified system against the barometer's (issue 19's real-data acceptance).

    .venv/bin/python benchmarks/identify_real.py            # every FIRM log and the Prometheus log
    .venv/bin/python benchmarks/identify_real.py --smoke    # one phase of one log (CI smoke path)

Runs ``parachute-ros identify BAG --system S --phase P --params ct0 --mode baro_only`` (in
process, no plots) per drogue and main phase: the sensors calibrated from the log as
``estimate`` does, CT0 fitted to the barometer alone (the bodies spin under their parachutes,
and the pitch-plane model does not follow a spinning body's IMU: ``identify`` warns when the
IMU's innovations are that far off). Prints per phase: CT0 +- 1 sigma (or why it is not
identifiable), the steady descent rate of the identified and of the nominal system at the
phase's mean altitude, the median of the 3 s barometric-derivative descent rate, and the
identified rate's error against it.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
from pathlib import Path
from typing import Any

from real_logs import LOGS  # the shipped real logs and their systems (benchmarks/real_logs.py)

from parachute_ros.cli.main import main

PHASES = ("drogue", "main")


def identify(bag: Path, system: str, phase: str, out: Path) -> dict[str, Any]:
    cmd = ["identify", str(bag), "--system", system, "--phase", phase, "--params", "ct0", "--mode", "baro_only",
           "--out", str(out), "--no-plots", "--margin-samples", "20"]
    log = io.StringIO()
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):  # its progress bar and lines
        code = main(cmd)
    if code != 0:
        raise SystemExit(f"identify {bag} --phase {phase} failed with {code}:\n{log.getvalue()}")
    return dict(json.loads((out / "identification.json").read_text()))


def main_() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--smoke", action="store_true", help="the main phase of jackpot_launch_3 only")
    args = ap.parse_args()
    cases = [(n, b, s, p) for n, b, s in LOGS for p in PHASES]
    if args.smoke:
        cases = [c for c in cases if c[0] == "jackpot_launch_3" and c[3] == "main"]
    print("| log | phase | CT0 (1 sigma) | identified m/s | nominal m/s | measured m/s (3 s median) | error | "
          "mean rate m/s | error |")
    print("|---|---|---|---|---|---|---|---|---|")
    errors, errors_mean = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k, (name, bag, system, phase) in enumerate(cases):
            doc = identify(bag, system, phase, Path(tmp) / str(k))
            p, d = doc["parameters"]["ct0"], doc["descent_rate"]
            ct0 = f"{p['value']:.3f} +- {p['std']:.3f}" if p["identifiable"] else f"not identifiable ({p['reason']})"
            if p["identifiable"]:
                errors.append(abs(d["identified_error"]))
                errors_mean.append(abs(d["identified_error_mean_rate"]))
            print(f"| {name} | {phase} | {ct0} | {d['identified_mps']:.2f} | {d['nominal_mps']:.2f} | "
                  f"{d['measured_mps']:.2f} | {100 * d['identified_error']:+.1f} % | {d['mean_rate_mps']:.2f} | "
                  f"{100 * d['identified_error_mean_rate']:+.1f} % |", flush=True)
    within = sum(e <= 0.05 for e in errors)
    within_mean = sum(e <= 0.05 for e in errors_mean)
    print(f"identified phases within 5 % of the measured descent rate: {within} of {len(errors)} (3 s median), "
          f"{within_mean} of {len(errors_mean)} (mean rate); {len(cases) - len(errors)} not identifiable")
    return 0


if __name__ == "__main__":
    raise SystemExit(main_())
