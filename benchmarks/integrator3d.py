"""Local error of the 3-D filter's prediction substep: Heun and RK4 against a fine RK4 (issue 17).

On the posterior states of a synthetic spinning, coning drop (``default`` system, consumer IMU,
coning 15 deg, the filter's defaults) and their sigma points, one substep of h (s) of the
dynamic part with Heun and with classical RK4 is compared with the same interval integrated by
RK4 in 64 substeps. Prints, per h and block (tilt and heading parts of the attitude, rad, rates rad/s, air velocity m/s,
altitude m), the largest and the median local error of each integrator over the states, and the
process noise's standard deviation over the same interval (sqrt(psd^2 h), Config3D's
defaults): the filter adds that much uncertainty every substep, so a local error far below it
is invisible to the filter. The ``auto`` rule of Config3D.integrator (Heun for substeps up to
``HEUN_MAX_STEP_S``) rests on these figures (docs/estimator3d.md, "Integrator").

    PYTHONPATH=$PWD python benchmarks/integrator3d.py               # spin 0 and 360, h 1.25..10 ms
    PYTHONPATH=$PWD python benchmarks/integrator3d.py --smoke       # spin 360, h 2.5 ms, a few states
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from numpy.typing import NDArray

from parachute_ros.core.estimation3d import ukf
from parachute_ros.core.estimation3d.config import Config3D, filter_model
from parachute_ros.core.estimation3d.estimator import Estimator3D
from parachute_ros.core.estimation3d.model import N_WORK, freeze_apparent_mass, propagate
from parachute_ros.core.estimation3d.run import run_compiled
from parachute_ros.core.estimation3d.state import IH, IV, IW, N_E, N_X, qmul, rotation
from parachute_ros.core.estimation3d.synthetic import DropSpec, drop3d
from parachute_ros.core.model.system import load_system
from parachute_ros.core.sensors.models import load_sensor_profile

Array = NDArray[np.float64]
FINE = 64  # substeps of the reference integration


def _states(spin: float, rate: float, duration: float, every: int) -> list[Array]:
    """Posterior states of a drop (every ``every``-th after the first second) and their sigma points."""
    system = load_system("default")
    d = drop3d(system, load_sensor_profile("consumer"), DropSpec(spin_dps=spin, coning_deg=15.0,
                                                                  duration_s=duration), rate_hz=rate, seed=1)
    est = Estimator3D(system, Config3D())
    r = run_compiled(est, d.imu.stamps_s, d.imu.accel, d.imu.gyro, d.imu.accel_variance, d.imu.gyro_variance,
                     d.baro.stamps_s, d.baro.pressure_pa, d.baro.variance_pa2)
    out: list[Array] = []
    X, E = np.empty((2 * N_E + 1, N_X)), np.empty((2 * N_E + 1, N_E))
    for k in range(int(rate), r.t.size, every):
        ukf.sigma_states(r.x[k], r.P[k], est.ut.lam, X, E)
        out.extend(X[i].copy() for i in range(X.shape[0]))
    return out


def _attitude_error(a: Array, b: Array) -> tuple[float, float]:
    """(tilt, heading) parts (rad) of the rotation from the quaternion a[0:4] to b[0:4]: the body-frame
    rotation vector's components normal to and along the vertical."""
    d = np.empty(4)
    qmul(np.array([a[0], -a[1], -a[2], -a[3]]), np.ascontiguousarray(b[0:4]), d)
    if d[0] < 0.0:
        d = -d
    s = math.sqrt(d[1] ** 2 + d[2] ** 2 + d[3] ** 2)
    rv = np.zeros(3) if s == 0.0 else 2.0 * math.atan2(s, d[0]) / s * d[1:4]
    c = np.empty((3, 3))
    rotation(np.ascontiguousarray(a[0:4]), c)
    along = float(rv @ c[2, :])  # the vertical in body axes
    return float(np.linalg.norm(rv - along * c[2, :])), abs(along)


def local_errors(states: list[Array], h: float) -> dict[str, dict[str, tuple[float, float]]]:
    """Per integrator, per block: (max, median) local error of one substep h (s)."""
    system = load_system("default")
    models = {name: filter_model(system, Config3D(integrator=name, max_step_s=h * (1.0 + 1e-6)))
              for name in ("heun", "rk4")}
    fine = filter_model(system, Config3D(integrator="rk4", max_step_s=h / FINE * (1.0 + 1e-6)))
    work, c = np.empty(N_WORK), np.empty((3, 3))
    blocks = ("tilt_rad", "heading_rad", "rates_rps", "velocity_mps", "altitude_m")
    errs: dict[str, dict[str, list[float]]] = {n: {b: [] for b in blocks} for n in models}
    for x0 in states:
        ref = x0.copy()
        for m in (fine, *models.values()):
            freeze_apparent_mass(m, x0)  # each model its own copy of k11, k33 at x0
        propagate(fine, ref, h, work, c)
        for name, m in models.items():
            y = x0.copy()
            propagate(m, y, h, work, c)
            e = errs[name]
            tilt, heading = _attitude_error(y, ref)
            e["tilt_rad"].append(tilt)
            e["heading_rad"].append(heading)
            e["rates_rps"].append(float(np.max(np.abs(y[IW:IW + 3] - ref[IW:IW + 3]))))
            e["velocity_mps"].append(float(np.max(np.abs(y[IV:IV + 3] - ref[IV:IV + 3]))))
            e["altitude_m"].append(abs(float(y[IH] - ref[IH])))
    return {n: {k: (float(np.max(v)), float(np.median(v))) for k, v in e.items()} for n, e in errs.items()}


def noise_std(h: float) -> dict[str, float]:
    """Process noise std over h (s) per block, Config3D's defaults."""
    cfg = Config3D()
    att = cfg.attitude_psd * math.sqrt(h)
    return {"tilt_rad": att * math.sqrt(2.0), "heading_rad": att, "rates_rps": cfg.rate_psd * math.sqrt(h),
            "velocity_mps": cfg.velocity_psd * math.sqrt(h), "altitude_m": cfg.altitude_psd * math.sqrt(h)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true")
    ap.add_argument("--spins", default="0,360")
    ap.add_argument("--steps-ms", default="1.25,2.5,5,10")
    ap.add_argument("--every", type=int, default=200, help="IMU samples between the states taken (default 200)")
    a = ap.parse_args()
    spins, steps, every, duration = [float(s) for s in a.spins.split(",")], a.steps_ms, a.every, 6.0
    if a.smoke:
        spins, steps, every, duration = [360.0], "2.5", 400, 2.0
    print("| spin °/s | h ms | block | Heun max (median) | RK4 max (median) | process noise std over h |")
    print("|---|---|---|---|---|---|")
    for spin in spins:
        states = _states(spin, 400.0, duration, every)
        for h_ms in (float(s) for s in steps.split(",")):
            h = h_ms / 1e3
            e, q = local_errors(states, h), noise_std(h)
            for block in q:
                print(f"| {spin:g} | {h_ms:g} | {block} | {e['heun'][block][0]:.2e} ({e['heun'][block][1]:.1e}) | "
                      f"{e['rk4'][block][0]:.2e} ({e['rk4'][block][1]:.1e}) | {q[block]:.2e} |", flush=True)
    print(f"({len(states)} states per spin: posterior means and their sigma points)")


if __name__ == "__main__":
    main()
