"""Slacking: the patient's effort adapts to the assistance received.

Emken et al. (2007) showed that trial-to-trial motor adaptation is a greedy minimisation of error
plus effort, which gives the single-state learning law ``u(i+1) = f_H u(i) - g_H e(i)`` with a
forgetting factor ``f_H < 1``; Reinkensmeyer et al. (2009) drew the consequence for robot therapy:
a robot that removes the kinematic error lets the patient's effort decay ("slacking").

Here the adapted quantity is an *effort level* ``w`` in ``[floor, 1]`` that multiplies the
intention command, and the error drive is the size of the tracking error ``|e| = ||q_ref - q||``
(rad) relative to an error ``e_sat`` that calls for full effort::

    per repetition i:  w(i+1) = clip(f_H w(i) + (1 - f_H) min(|e(i)| / e_sat, 1), floor, 1)

i.e. ``g_H = (1 - f_H) / e_sat`` and the effort settles at ``|e| / e_sat``: zero error lets it decay
geometrically by ``f_H`` per repetition (to ``floor``), and returning errors bring it back.

Two equivalent update modes (chosen by ``PatientParams.slacking_mode``):

* ``"continuous"`` (default): inside every ``Patient.torque`` call the same law runs as a first-order
  filter on the instantaneous error, ``w += alpha (min(|e| / e_sat, 1) - w)`` with
  ``alpha = 1 - f_H ** (dt / T_rep)``; over one repetition of duration ``T_rep`` under constant
  error it gives exactly the per-repetition update. No call from the block runner is needed.
* ``"per_repetition"``: ``torque`` leaves ``w`` alone and the runner calls
  ``Patient.observe_assistance(rms_error)`` at the end of each repetition.

``f_H = 0.9`` per repetition (defaults) sits in the range of single-state retention factors fitted to
trial-by-trial adaptation (Emken et al. 2007; Smith et al. 2006's fast process A = 0.92). ``e_sat``
and ``floor`` are modelling choices (see the package README).
"""

from __future__ import annotations

import math

from ..jit import compiled

__all__ = ["continuous_alpha", "continuous_update", "per_repetition_update", "settled_effort"]


@compiled
def per_repetition_update(
    effort: float, error: float, forgetting: float, error_saturation: float, floor: float
) -> float:
    """One Emken-style update of the effort level after a repetition with tracking error ``error`` (rad)."""
    drive = min(abs(error) / error_saturation, 1.0)
    return min(max(forgetting * effort + (1.0 - forgetting) * drive, floor), 1.0)


def continuous_alpha(forgetting: float, dt: float, repetition_time: float) -> float:
    """Per-step filter gain ``1 - f_H ** (dt / T_rep)`` of the continuous form."""
    return 1.0 - math.pow(forgetting, dt / repetition_time)


@compiled
def continuous_update(effort: float, error: float, alpha: float, error_saturation: float, floor: float) -> float:
    """One step of the continuous form: ``w + alpha (min(|e| / e_sat, 1) - w)``, at least ``floor``.

    Parameters
    ----------
    effort : float
        Effort level ``w`` before the step.
    error : float
        Size of the tracking error now, ``||q_ref - q||`` (rad, >= 0).
    alpha : float
        :func:`continuous_alpha`.
    error_saturation, floor : float
        ``e_sat`` (rad) and the lowest effort.
    """
    drive = error * (1.0 / error_saturation)
    w = effort + alpha * ((drive if drive < 1.0 else 1.0) - effort)
    return floor if w < floor else w


def settled_effort(error: float, error_saturation: float, floor: float) -> float:
    """Fixed point of the law under a constant error: ``clip(|e| / e_sat, floor, 1)``."""
    return min(max(abs(error) / error_saturation, floor), 1.0)
