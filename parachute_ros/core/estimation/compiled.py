"""The filter's backend: the unscented filter's operations (:mod:`.ukf`) as numba kernels.

Same operations and results (to rounding) as the test oracle (the filterpy :mod:`.reference`);
the work is done in :mod:`.kernel` and :mod:`.steps`.
Without numba (or with ``PARACHUTE_ROS_NUMBA=0``) the same kernels run as plain Python.

``fx`` stays a replaceable attribute (states (k, n), dt -> states); while
it is the compiled propagation, a prediction is one compiled call, and :meth:`CompiledUKF.step`
runs a whole sample (prediction and gated updates) in one call (:func:`.steps.one_sample`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from parachute_ros.core.errors import ConvergenceError
from parachute_ros.core.estimation import kernel, steps
from parachute_ros.core.estimation.kernel import IntArray
from parachute_ros.core.estimation.measurement import MeasurementModel
from parachute_ros.core.estimation.process import ProcessModel
from parachute_ros.core.estimation.sensors import Measurement
from parachute_ros.core.estimation.ukf import ALPHA, BETA, KAPPA, Array, Backend, Fx, Hx, Pending, sigma_points
from parachute_ros.core.model.fastpath import failure_message
from parachute_ros.core.model.kernel import MAXIT, OK, TOL, ZC


class CompiledUKF:
    def __init__(self, n: int, process: ProcessModel, model: MeasurementModel, *,
                 qdiag: Array | None = None, alpha: float = ALPHA, beta: float = BETA,
                 kappa: float = KAPPA) -> None:
        """``qdiag``: diagonal of Q per second of prediction (default none)."""
        self.points = sigma_points(n, alpha, beta, kappa)
        self.process = process
        self.data = kernel.pack_filter(process, model.imu_point)
        self.scratch = kernel.scratch_for(self.data)
        self.t_idx_cst = self.data.args()[:3]
        self.filter = steps.Filter(
            *self.data.args(), np.ascontiguousarray(self.points.Wm, dtype=float),
            np.ascontiguousarray(self.points.Wc, dtype=float),
            alpha**2 * (n + kappa) - n,  # filterpy MerweScaledSigmaPoints lambda
            np.zeros(n) if qdiag is None else np.ascontiguousarray(qdiag, dtype=float),
            float(process.max_step_s))
        self.x = np.zeros(n)
        self.P = np.eye(n)
        self.fx: Fx = self.propagate

    def _raise(self, status: int, state: Array) -> None:
        if status == steps.NOT_PD:
            raise np.linalg.LinAlgError("Matrix is not positive definite")
        prm = self.data.model.prm
        raise ConvergenceError(failure_message(
            status, float(state[1]), float(state[2]), float(state[3]), float(state[4]),
            float(state[0]), float(prm[ZC]), int(prm[MAXIT]), float(prm[TOL])))

    def propagate(self, xs: Array, dt: float) -> Array:
        """Rows of ``xs`` (or one state) after ``dt`` s: ProcessModel.propagate, compiled."""
        rows = np.ascontiguousarray(np.atleast_2d(xs), dtype=float)
        out, status, r = kernel.propagate_many(*self.t_idx_cst, rows, dt, self.process.substeps(dt),
                                                    self.scratch)
        if status != OK:
            self._raise(status, rows[r])
        return out.reshape(np.shape(xs))

    def predict(self, dt: float, Q: Array) -> None:
        x = np.ascontiguousarray(self.x, dtype=float)
        P = np.ascontiguousarray(self.P, dtype=float)
        Qc = np.ascontiguousarray(Q, dtype=float)
        if self.fx == self.propagate:
            xn, Pn, status, bad = steps.predict(self.filter, x, P, Qc, dt, self.scratch)
            if status != OK:
                self._raise(status, bad)
            self.x, self.P = xn, Pn
            return
        f = self.filter
        sig, status = steps.sigma_points(x, P, f.lam)  # fx replaced (tests inject faults)
        if status != OK:
            self._raise(status, x)
        self.x, self.P = steps.unscented_transform(
            np.ascontiguousarray(self.fx(sig, dt), dtype=float), f.wm, f.wc, Qc)

    def innovate(self, meas: Measurement) -> Pending:
        x = np.ascontiguousarray(self.x, dtype=float)
        y, S, SI, Pxz, nis, status = steps.innovate(
            self.filter, x, np.ascontiguousarray(self.P, dtype=float),
            kernel.SENSOR_CODES[meas.sensor], np.ascontiguousarray(meas.z, dtype=float),
            np.ascontiguousarray(meas.R, dtype=float), float(meas.theta_measured), self.scratch)
        if status != OK:
            self._raise(status, x)
        return Pending(meas, y, S, SI, Pxz, nis if math.isfinite(nis) else math.nan)

    def commit(self, pending: Pending) -> None:
        assert pending.Pxz is not None
        self.x, self.P = steps.commit(self.x, self.P, pending.y, pending.S, pending.SI,
                                       pending.Pxz)


    @property
    def fused(self) -> bool:
        """Whether :meth:`step` may be used: the compiled propagation is in place and no step
        function was replaced on the instance (tests inject faults so)."""
        return self.fx == self.propagate and not {"predict", "innovate", "commit"} & set(
            vars(self))

    def step(self, dt: float, sensors: IntArray, z: Array, R: Array, thetas: Array,
             gate: steps.Gate) -> StepResult:
        """Prediction over dt and the gated updates of one sample in one compiled call
        (:func:`.steps.one_sample`); x and P become the result as far as the step got."""
        xn, Pn, nis, outcome, status, stage, repairs = steps.one_sample(
            self.filter, gate, self.x, self.P, dt, sensors, sensors.size, z, R, thetas,
            self.scratch)
        self.x, self.P = xn, Pn
        return StepResult(nis, outcome, int(status), int(stage), int(repairs))


class StepResult(NamedTuple):
    nis: Array  # per measurement, NaN if not computed or not finite
    outcome: IntArray  # per measurement: steps.NOT_REACHED | ACCEPTED | GATED | NON_FINITE_INNOVATION
    status: int  # kernel.OK or a failure code (steps.NOT_PD, NON_FINITE, OUT_OF_RANGE, LOCKOUT, model)
    stage: int  # -1: prediction, else the measurement at which status happened
    repairs: int  # covariance repairs (eigenvalue clipping) during the step


def make_backend(name: str, n: int, process: ProcessModel, model: MeasurementModel, fx: Fx,
                 hx: Hx, qdiag: Array) -> Backend:
    """The backend called ``name``: compiled (the filter; without numba its kernels run as plain
    Python) or reference (the filterpy test oracle)."""
    if name == "compiled":
        return CompiledUKF(n, process, model, qdiag=qdiag)
    if name == "reference":
        from parachute_ros.core.estimation.reference import ReferenceUKF
        return ReferenceUKF(n, fx, hx)
    raise ValueError(f"backend: got {name!r}; allowed: compiled, reference")
