"""The filter: the unscented filter's step as compiled kernels (:mod:`.kernel`, :mod:`.steps`).

A sample is one call (:func:`.steps.one_sample`): prediction to its stamp and the gated updates.
Same operations and results (to rounding) as the test oracle (the filterpy :mod:`.reference`).
Without numba (or with ``PARACHUTE_ROS_NUMBA=0``) the same kernels run as plain Python.

Sigma points: Van der Merwe's scaled set (filterpy ``MerweScaledSigmaPoints``) with alpha 1,
kappa 0 (every weight positive) and beta 2 (optimal for Gaussian priors).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple, Protocol

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints

from parachute_ros.core.errors import ConvergenceError
from parachute_ros.core.estimation import kernel, steps
from parachute_ros.core.estimation.kernel import Array, IntArray
from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.model.fastpath import failure_message
from parachute_ros.core.model.kernel import MAXIT, OK, TOL, ZC

ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0


def sigma_points(n: int) -> MerweScaledSigmaPoints:
    return MerweScaledSigmaPoints(n, alpha=ALPHA, beta=BETA, kappa=KAPPA)


class StepResult(NamedTuple):
    nis: Array  # per measurement, NaN if not computed or not finite
    outcome: IntArray  # per measurement: steps.NOT_REACHED | ACCEPTED | GATED | NON_FINITE_INNOVATION
    status: int  # kernel.OK or a failure code (steps.NOT_PD, NON_FINITE, OUT_OF_RANGE, LOCKOUT, model)
    stage: int  # -1: prediction, else the measurement at which status happened
    repairs: int  # covariance repairs (eigenvalue clipping) during the step


class Backend(Protocol):
    """The filter (:class:`CompiledUKF`) or the test oracle (:class:`.reference.ReferenceUKF`)."""

    x: Array
    P: Array

    def step(self, dt: float, meas: Sequence[Measurement], gate: steps.Gate) -> StepResult: ...


class CompiledUKF:
    def __init__(self, data: kernel.FilterData, *, qdiag: Array, max_step_s: float) -> None:
        """``data``: the model (:func:`.kernel.pack_filter`); ``qdiag``: diagonal of Q per second
        of prediction; ``max_step_s``: largest RK4 substep, s."""
        n = int(data.idx[kernel.I_N])
        points = sigma_points(n)
        self.data = data
        self.scratch = kernel.scratch_for(data)
        self.filter = steps.Filter(
            *data.args(), np.ascontiguousarray(points.Wm, dtype=float),
            np.ascontiguousarray(points.Wc, dtype=float),
            ALPHA**2 * (n + KAPPA) - n,  # filterpy MerweScaledSigmaPoints lambda
            np.ascontiguousarray(qdiag, dtype=float), float(max_step_s))
        self.x = np.zeros(n)
        self.P = np.eye(n)

    def _raise(self, status: int, state: Array) -> None:
        prm = self.data.model.prm
        raise ConvergenceError(failure_message(
            status, float(state[1]), float(state[2]), float(state[3]), float(state[4]),
            float(state[0]), float(prm[ZC]), int(prm[MAXIT]), float(prm[TOL])))

    def propagate(self, xs: Array, dt: float) -> Array:
        """Rows of ``xs`` (or one state) after ``dt`` s of the model (RK4 or Heun)."""
        rows = np.ascontiguousarray(np.atleast_2d(xs), dtype=float)
        substeps = max(1, math.ceil(dt / self.filter.max_step_s - 1e-9))
        out, status, r = kernel.propagate_many(*self.data.args()[:3], rows, dt, substeps,
                                               self.scratch)
        if status != OK:
            self._raise(status, rows[r])
        return out.reshape(np.shape(xs))

    def measure(self, xs: Array, sensor: str, theta_measured: float = 0.0) -> Array:
        """Predicted measurement of ``sensor`` for the rows of ``xs`` (k, m), or of one state (m,);
        ``theta_measured``: the orientation's measured pitch, rad."""
        rows = np.ascontiguousarray(np.atleast_2d(xs), dtype=float)
        zs, status = kernel.measure_many(*self.data.args(), kernel.SENSOR_CODES[sensor], rows,
                                         float(theta_measured), self.scratch)
        if status != OK:
            self._raise(status, rows[0])
        return zs if np.ndim(xs) == 2 else zs[0]

    def step(self, dt: float, meas: Sequence[Measurement], gate: steps.Gate) -> StepResult:
        """Prediction over dt and the gated updates of one sample in one compiled call
        (:func:`.steps.one_sample`); x and P become the result as far as the step got."""
        k = len(meas)
        z, R = np.zeros((k, 2)), np.zeros((k, 2, 2))
        for i, m in enumerate(meas):
            d = m.z.size
            z[i, :d] = m.z
            R[i, :d, :d] = m.R
        sensors = np.array([kernel.SENSOR_CODES[m.sensor] for m in meas], dtype=np.int64)
        thetas = np.array([m.theta_measured for m in meas])
        xn, Pn, nis, outcome, status, stage, repairs = steps.one_sample(
            self.filter, gate, self.x, self.P, dt, steps.Measurements(sensors, k, z, R, thetas),
            self.scratch)
        self.x, self.P = xn, Pn
        return StepResult(nis, outcome, int(status), int(stage), int(repairs))
