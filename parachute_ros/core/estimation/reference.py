"""The test oracle: the filter's step with filterpy's ``UnscentedKalmanFilter``.

The textbook use of filterpy (``predict(dt)`` with its ``fx``, ``update(z, R, hx=...)``, one sigma point
per fx/hx call, fx and hx the compiled model of :class:`.compiled.CompiledUKF`), kept so that the
compiled step can be checked against it (``backend="reference"`` of ``DescentEstimator``; the
tests require both to agree to 1e-6). Around filterpy the step does what
:func:`.steps.one_sample` does: :func:`condition` after the prediction and after every accepted
update (non-finite and out-of-range states as status codes), the NIS gate, the gating lockout,
and a consider state that keeps its value and variance. The only other additions:

* the sigma points of the update are drawn afresh from the current (x, P) (filterpy would reuse
  those drawn at the end of ``predict``, which are stale after a first update of the same step;
  after a predict they are identical up to the symmetrisation done between the steps);
* the innovation and its NIS are computed first with filterpy's ``unscented_transform`` so that
  the step can gate it before ``update`` is called.

``fx`` (filterpy's process function) and ``commit`` are replaceable attributes: the tests inject
faults through them.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence

import numpy as np
from filterpy.kalman import UnscentedKalmanFilter, unscented_transform

from parachute_ros.core.estimation import kernel, steps
from parachute_ros.core.estimation.compiled import CompiledUKF, StepResult, sigma_points
from parachute_ros.core.estimation.kernel import Array
from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.model.kernel import OK


def condition(P: Array, *, floor: float = 1e-12) -> tuple[Array, bool]:
    """Symmetrised P; if its Cholesky factorisation fails, eigenvalues clipped at a floor.

    Returns (P, repaired). The floor is ``floor`` times the largest eigenvalue (at least
    ``floor`` itself), enough for the factorisation of the sigma-point spread to succeed.
    """
    Ps = 0.5 * (P + P.T)
    try:
        np.linalg.cholesky(Ps)
        return Ps, False
    except np.linalg.LinAlgError:
        pass
    w, v = np.linalg.eigh(Ps)
    lo = max(floor, floor * float(np.max(np.abs(w))))
    Pr = (v * np.maximum(w, lo)) @ v.T
    return 0.5 * (Pr + Pr.T), True


def _unused(x: Array) -> Array:
    raise RuntimeError("hx is passed per call")


class ReferenceUKF(UnscentedKalmanFilter):  # type: ignore[misc]
    x: Array  # filterpy's state and covariance
    P: Array

    def __init__(self, model: CompiledUKF) -> None:
        """``model``: the compiled filter whose model (fx, hx), Q and consider state it uses."""
        n = model.x.size
        self.points = sigma_points(n)
        super().__init__(dim_x=n, dim_z=1, dt=0.01, hx=_unused, fx=model.propagate,
                         points=self.points)
        self._model = model
        self._consider = int(model.filter.idx[kernel.I_GSCALE])  # -1: none

    def _hx(self, x: Array, meas: Measurement) -> Array:
        return np.atleast_1d(self._model.measure(x, meas.sensor, meas.theta_measured))

    def _condition(self, limits: Array) -> tuple[int, int]:
        x, P = self.x, self.P
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(P))):
            return steps.NON_FINITE, 0
        self.P, repaired = condition(P, floor=float(limits[steps.L_FLOOR]))
        if (math.hypot(float(x[2]), float(x[3])) > limits[steps.L_VMAX]
                or not limits[steps.L_HMIN] <= float(x[0]) <= limits[steps.L_HMAX]):
            return steps.OUT_OF_RANGE, int(repaired)
        return OK, int(repaired)

    def innovate(self, meas: Measurement) -> float:
        """NIS of ``meas`` from fresh sigma points of (x, P)."""
        sig = self.points.sigma_points(self.x, self.P)
        self.sigmas_f = sig
        zs = np.atleast_2d([self._hx(s, meas) for s in sig])
        zp, S = unscented_transform(zs, self.points.Wm, self.points.Wc, meas.R)
        y = meas.z - zp
        return float(y @ np.linalg.inv(S) @ y)

    def commit(self, meas: Measurement) -> None:
        """filterpy's update with ``meas``."""
        self.update(meas.z, R=meas.R, hx=lambda x: self._hx(x, meas))

    def step(self, dt: float, meas: Sequence[Measurement], gate: steps.Gate) -> StepResult:
        """As :meth:`.compiled.CompiledUKF.step`; model failures raise (as exceptions)."""
        count = len(meas)
        nis, outcome = np.full(count, math.nan), np.zeros(count, dtype=np.int64)
        repairs = 0
        if dt > 0.0:
            self.Q = np.diag(self._model.filter.qdiag * dt)
            # If only the redraw of the sigma points at the end of filterpy's predict fails (P not
            # positive definite, or not finite), x and P already are the predicted ones; the
            # conditioning checks and repairs them next.
            with contextlib.suppress(np.linalg.LinAlgError, ValueError):
                self.predict(dt=dt)
            status, rep = self._condition(gate.limits)
            repairs += rep
            if status != OK:
                return StepResult(nis, outcome, status, -1, repairs)
        for k, m in enumerate(meas):
            code = kernel.SENSOR_CODES[m.sensor]
            v = self.innovate(m)
            ok = False
            if math.isfinite(v):
                nis[k] = v
                ok = 0.0 <= v <= gate.gates[code]
                outcome[k] = steps.ACCEPTED if ok else steps.GATED
            else:
                outcome[k] = steps.NON_FINITE_INNOVATION
            if ok:
                i = self._consider  # a consider (Schmidt) state keeps its value and variance
                xc, pcc = (float(self.x[i]), float(self.P[i, i])) if i >= 0 else (0.0, 0.0)
                self.commit(m)
                if i >= 0:
                    x, P = self.x, self.P
                    x[i], P[i, i] = xc, pcc
                    self.x, self.P = x, P
                status, rep = self._condition(gate.limits)
                repairs += rep
                if status != OK:
                    return StepResult(nis, outcome, status, k, repairs)
            elif outcome[k] == steps.GATED and gate.consecutive[code] + 1 >= gate.max_consecutive:
                return StepResult(nis, outcome, steps.LOCKOUT, k, repairs)
        return StepResult(nis, outcome, OK, -1, repairs)
