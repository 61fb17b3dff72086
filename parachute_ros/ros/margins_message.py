"""``parachute_ros_interfaces/msg/StabilityMargins`` from ``StabilityResult.to_json_dict()``.

Everything comes from the JSON object that ``parachute-ros stability --json`` prints, so the
message and the CLI agree by construction; nothing is recomputed here. A quantity the JSON gives
as ``None`` (no oscillatory pair, no stabilising slope up to the search limit, a non-finite
value) has its ``has_*`` flag false and the value 0; a Routh-Hurwitz margin given as ``None``
is written 0 (the condition does not hold). With the estimator's learned constants the JSON
carries ``learned_constants`` (``LearnedMargins.to_json_dict()`` of
:mod:`parachute_ros.core.identification.learned`): its ``identified`` values and sigmas fill
``identified_*`` and its ``std`` the ``*_sigma`` fields (a sigma that is None, or of a quantity
the result does not have, is ``SIGMA_NOT_ESTIMATED``); without it (the system file's
parameters) the ``identified_*`` arrays are empty and every ``*_sigma`` is
``SIGMA_NOT_ESTIMATED``. Field reference: msg_docs/topics.md.
"""

from __future__ import annotations

import math
from typing import Any

from parachute_ros_interfaces.msg import StabilityMargins

NOT_ESTIMATED = StabilityMargins.SIGMA_NOT_ESTIMATED


def _num(value: Any) -> float | None:
    return float(value) if value is not None and math.isfinite(float(value)) else None


def _sigma(value: Any, exists: bool = True) -> float:
    v = _num(value)
    return v if exists and v is not None and v >= 0.0 else NOT_ESTIMATED


def stability_margins(j: dict[str, Any], stamp: Any, frame_id: str, *, ground_level: bool,
                      spin_rate: float = 0.0, msg: StabilityMargins | None = None) -> StabilityMargins:
    """The message of one analysis result ``j`` (``to_json_dict()``, with ``learned_constants``
    when the estimator's learned constants were applied); stamp and frame of the altitude
    estimate it was computed for, ``spin_rate`` (rad/s, about the symmetry axis) its spin rate."""
    m = StabilityMargins() if msg is None else msg
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.system_name = str(j["system"])
    m.ground_level = ground_level
    eq, d = j["equilibrium"], j["derived"]
    m.altitude = float(j["altitude_m"])
    m.air_density = _num(d["rho"]) or 0.0
    m.trim_speed = _num(eq["V0"]) or 0.0
    m.spin_rate = _num(spin_rate) or 0.0
    roots = [(_num(re), _num(im)) for re, im in j["eigenvalues"]]
    roots = [(re, im) for re, im in roots if re is not None and im is not None]
    m.roots_real = [re for re, _ in roots]
    m.roots_imag = [im for _, im in roots]
    m.largest_real_part = max(m.roots_real) if roots else 0.0
    m.largest_real_part_sigma = NOT_ESTIMATED
    m.unstable_roots = sum(1 for re in m.roots_real if re > 0.0)
    m.stable = bool(j["stable"]) if j["stable"] is not None else False
    zeta, rate, freq, period = (_num(j[k]) for k in ("damping_ratio", "damping_rate", "frequency_rad_s", "period_s"))
    m.has_oscillatory_mode = None not in (zeta, rate, freq, period)
    m.damping_ratio, m.damping_rate, m.frequency, m.period = (
        (zeta, rate, freq, period) if m.has_oscillatory_mode else (0.0, 0.0, 0.0, 0.0))
    m.damping_ratio_sigma = NOT_ESTIMATED
    cn, crit = _num(d["CN_alpha"]), _num(j["critical_CN_alpha"])
    m.cn_alpha = cn if cn is not None else 0.0
    m.cn_alpha_sigma = NOT_ESTIMATED
    m.has_critical_cn_alpha = cn is not None and crit is not None
    m.critical_cn_alpha = crit if m.has_critical_cn_alpha else 0.0
    m.cn_alpha_margin = m.cn_alpha - m.critical_cn_alpha if m.has_critical_cn_alpha else 0.0
    m.cn_alpha_margin_sigma = NOT_ESTIMATED
    rh = j["routh_hurwitz"]
    m.routh_hurwitz_stable = bool(rh["stable"])
    m.routh_hurwitz_names = [str(k) for k in rh["margins"]]
    m.routh_hurwitz_margins = [_num(v) or 0.0 for v in rh["margins"].values()]
    learned = j.get("learned_constants") or {}
    std = learned.get("std", {})
    m.largest_real_part_sigma = _sigma(std.get("largest_real_part"), bool(roots))
    m.damping_ratio_sigma = _sigma(std.get("damping_ratio"), m.has_oscillatory_mode)
    m.cn_alpha_sigma = _sigma(std.get("cn_alpha"), cn is not None)
    m.cn_alpha_margin_sigma = _sigma(std.get("cn_alpha_margin"), m.has_critical_cn_alpha)
    ident = [(str(k), _num(v["value"]), v["std"]) for k, v in learned.get("identified", {}).items()]
    ident = [(k, v, sd) for k, v, sd in ident if v is not None]
    m.identified_parameters = [k for k, _, _ in ident]
    m.identified_values = [v for _, v, _ in ident]
    m.identified_sigmas = [_sigma(sd) for _, _, sd in ident]
    return m
