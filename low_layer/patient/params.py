"""Patient parameters (one frozen dataclass) and the ``mild`` / ``moderate`` / ``severe`` presets.

Every field is in SI units, joint pairs in the order ``(shoulder, elbow)``. Where each default
comes from is written next to it and derived in ``low_layer/patient/README.md``.

Presets are tied to the NIHSS item-5 motor-arm score (0 no drift for 10 s; 1 drift; 2 some effort
against gravity; 3 no effort against gravity, limb falls; 4 no movement). The strength factors are
chosen so that the patient's own controller, holding the NIHSS test posture (shoulder flexed 90 deg,
elbow straight), settles where the score says: ``mild`` (s = 0.6) holds it with a drift of ~13 deg,
``moderate`` (s = 0.3) cannot keep 90 deg and settles near 55 deg (some effort against gravity),
``severe`` (s = 0.1) falls to ~25 deg from vertical (no effort against gravity). The test
``test_presets_match_nihss_posture`` recomputes these equilibria.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final, Literal

import numpy as np

from low_layer.errors import LowLayerError, is_number

from .spasticity import ASHWORTH_LEVELS, ASHWORTH_TABLE, SHOULDER_FACTOR
from .synergy import SynergyParams

__all__ = ["PATIENTS", "PatientParams", "PatientParamsError", "SlackingMode", "sample_cohort"]

SlackingMode = Literal["continuous", "per_repetition"]

Pair = tuple[float, float]


class PatientParamsError(LowLayerError):
    """A patient parameter is out of range; the message names it."""


def _pair(name: str, value: Any) -> Pair:
    if np.ndim(value) == 0:
        value = (value, value)
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    if len(items) != 2 or not all(is_number(x) for x in items):
        raise PatientParamsError(f"{name}: expected a number or a pair (shoulder, elbow), got {value!r}")
    a, b = float(items[0]), float(items[1])
    if math.isnan(a) or math.isnan(b):
        raise PatientParamsError(f"{name}: NaN in {value!r}")
    return a, b


@dataclass(frozen=True)
class PatientParams:
    """Everything that defines a simulated patient (all pairs are ``(shoulder, elbow)``).

    Attributes
    ----------
    name : str
        Label (preset name or ``"custom"``).
    nihss_motor_arm : int
        NIHSS item 5 score, 0..4, that the parameters represent.
    strength : float or (float, float)
        Paresis strength factors in [0, 1] (1 healthy).
    tau_max : (float, float)
        Healthy maximum voluntary flexion torque, N m, > 0 (shoulder 55, elbow 65: Harbo et al. 2012).
    kp, kd : (float, float)
        Intention PD gains, N m/rad and N m s/rad, >= 0 (Gomi & Kawato 1997; Tsuji et al. 1995).
    gravity_belief, inertia_belief : float
        Scale of the internal model's gravity and inertia, >= 0 (1 = accurate).
    body_mass, body_height : float
        Body mass (kg) and height (m) of the internal model (Winter 2009 proportions), > 0.
    modified_ashworth : float
        Modified Ashworth level, one of 0, 1, 1.5 (for "1+"), 2, 3, 4.
    spasticity_scale : float
        Multiplier of the reflex gain and hypertonic K, B taken from the Ashworth table, >= 0.
    reflex_delay : float
        Stretch-reflex latency, s, >= 0 (30-50 ms; default 40 ms).
    reflex_angle_threshold : (float, float)
        Angle gate ``q_th`` of the reflex, rad (default: never gates).
    fatigue_F, fatigue_R : (float, float)
        3CC fatigue and recovery rates, 1/s, >= 0 (Frey-Law et al. 2012: shoulder 0.0182/0.00168,
        elbow 0.00912/0.00094; see the package README on the shoulder value).
    rest_multiplier : float
        3CC-r rest multiplier of R, >= 1 (Looft et al. 2018: 15).
    rest_load : float
        Target load at or below which a muscle counts as resting, in [0, 1).
    slacking_forgetting : float
        Emken's forgetting factor ``f_H`` per repetition, in (0, 1] (1: no slacking).
    slacking_error_saturation : float
        Tracking error (rad) that calls for full effort, > 0.
    slacking_floor : float
        Lowest effort level, in [0, 1].
    repetition_time : float
        Duration of a repetition for the continuous slacking law, s, > 0.
    slacking_mode : {"continuous", "per_repetition"}
        Where the slacking law runs (see :mod:`.slacking`).
    noise_cv : float
        Signal-dependent noise: SD / abs(voluntary torque), >= 0 (Harris & Wolpert 1998).
    noise_floor : float
        Constant noise SD while voluntarily active, N m, >= 0.
    noise_time_constant : float
        Colour of the noise, s, >= 0.
    synergy_coupling : float
        Flexion synergy (:mod:`.synergy`; arms with shoulder abduction, e.g. ``arm4``): the share of the
        elbow's paretic maximum a full shoulder-abduction effort drags into elbow flexion, >= 0 (0 none).
    synergy_threshold : float
        Abduction load below which nothing couples, in [0, 1).
    drive_compensation : float or None
        How far the patient raises its drive to make up for weakness, in [0, 1] (:mod:`.paresis`):
        0 the healthy command scaled by strength, 1 the whole command up to the paretic maximum;
        None (default) the arm's own (:class:`drive_compensation <low_layer.patient.joints.PatientArm>`).
    """

    name: str = "custom"
    nihss_motor_arm: int = 0
    strength: Pair = (1.0, 1.0)
    tau_max: Pair = (55.0, 65.0)
    kp: Pair = (30.0, 20.0)
    kd: Pair = (3.0, 1.5)
    gravity_belief: float = 1.0
    inertia_belief: float = 1.0
    body_mass: float = 75.0
    body_height: float = 1.75
    modified_ashworth: float = 0.0
    spasticity_scale: float = 1.0
    reflex_delay: float = 0.04
    reflex_angle_threshold: Pair = (-math.inf, math.inf)
    fatigue_F: Pair = (0.0182, 0.00912)
    fatigue_R: Pair = (0.00168, 0.00094)
    rest_multiplier: float = 15.0
    rest_load: float = 0.0
    slacking_forgetting: float = 0.9
    slacking_error_saturation: float = 0.1
    slacking_floor: float = 0.2
    repetition_time: float = 2.0
    slacking_mode: SlackingMode = "continuous"
    noise_cv: float = 0.03
    noise_floor: float = 0.0
    noise_time_constant: float = 0.04
    synergy_coupling: float = 0.0
    synergy_threshold: float = 0.0
    drive_compensation: float | None = None

    def __post_init__(self) -> None:
        for name in ("strength", "tau_max", "kp", "kd", "reflex_angle_threshold", "fatigue_F", "fatigue_R"):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        for name in (
            "gravity_belief",
            "inertia_belief",
            "body_mass",
            "body_height",
            "modified_ashworth",
            "spasticity_scale",
            "reflex_delay",
            "rest_multiplier",
            "rest_load",
            "slacking_forgetting",
            "slacking_error_saturation",
            "slacking_floor",
            "repetition_time",
            "noise_cv",
            "noise_floor",
            "noise_time_constant",
            "synergy_coupling",
            "synergy_threshold",
        ):
            value = getattr(self, name)
            if not is_number(value) or not math.isfinite(value):
                raise PatientParamsError(f"{name}: expected a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        k = self.drive_compensation
        if k is not None:
            if not is_number(k) or not math.isfinite(k):
                raise PatientParamsError(f"drive_compensation: expected a finite number or None, got {k!r}")
            object.__setattr__(self, "drive_compensation", float(k))
        self._check()

    def _check(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise PatientParamsError(msg)

        need(
            isinstance(self.nihss_motor_arm, int | np.integer) and 0 <= self.nihss_motor_arm <= 4,
            f"nihss_motor_arm: NIHSS item 5 score must be an integer 0..4, got {self.nihss_motor_arm!r}",
        )
        need(all(0.0 <= s <= 1.0 for s in self.strength), f"strength: must be in [0, 1], got {self.strength}")
        need(all(t > 0 and math.isfinite(t) for t in self.tau_max), f"tau_max: must be > 0 N m, got {self.tau_max}")
        need(all(k >= 0 and math.isfinite(k) for k in self.kp), f"kp: must be >= 0 N m/rad, got {self.kp}")
        need(all(k >= 0 and math.isfinite(k) for k in self.kd), f"kd: must be >= 0 N m s/rad, got {self.kd}")
        need(self.gravity_belief >= 0, f"gravity_belief: must be >= 0, got {self.gravity_belief}")
        need(self.inertia_belief >= 0, f"inertia_belief: must be >= 0, got {self.inertia_belief}")
        need(self.body_mass > 0, f"body_mass: must be > 0 kg, got {self.body_mass}")
        need(self.body_height > 0, f"body_height: must be > 0 m, got {self.body_height}")
        need(
            self.modified_ashworth in ASHWORTH_LEVELS,
            f"modified_ashworth: must be one of {ASHWORTH_LEVELS} (1.5 = '1+'), got {self.modified_ashworth}",
        )
        need(self.spasticity_scale >= 0, f"spasticity_scale: must be >= 0, got {self.spasticity_scale}")
        need(self.reflex_delay >= 0, f"reflex_delay: must be >= 0 s, got {self.reflex_delay}")
        need(
            all(x >= 0 and math.isfinite(x) for x in self.fatigue_F),
            f"fatigue_F: must be >= 0 per s, got {self.fatigue_F}",
        )
        need(
            all(x >= 0 and math.isfinite(x) for x in self.fatigue_R),
            f"fatigue_R: must be >= 0 per s, got {self.fatigue_R}",
        )
        need(self.rest_multiplier >= 1, f"rest_multiplier: must be >= 1, got {self.rest_multiplier}")
        need(0 <= self.rest_load < 1, f"rest_load: must be in [0, 1), got {self.rest_load}")
        need(
            0 < self.slacking_forgetting <= 1,
            f"slacking_forgetting: must be in (0, 1], got {self.slacking_forgetting}",
        )
        need(
            self.slacking_error_saturation > 0,
            f"slacking_error_saturation: must be > 0 rad, got {self.slacking_error_saturation}",
        )
        need(0 <= self.slacking_floor <= 1, f"slacking_floor: must be in [0, 1], got {self.slacking_floor}")
        need(self.repetition_time > 0, f"repetition_time: must be > 0 s, got {self.repetition_time}")
        need(
            self.slacking_mode in ("continuous", "per_repetition"),
            f"slacking_mode: must be 'continuous' or 'per_repetition', got {self.slacking_mode!r}",
        )
        need(self.noise_cv >= 0, f"noise_cv: must be >= 0, got {self.noise_cv}")
        need(self.noise_floor >= 0, f"noise_floor: must be >= 0 N m, got {self.noise_floor}")
        need(self.noise_time_constant >= 0, f"noise_time_constant: must be >= 0 s, got {self.noise_time_constant}")
        need(self.synergy_coupling >= 0, f"synergy_coupling: must be >= 0, got {self.synergy_coupling}")
        need(0 <= self.synergy_threshold < 1, f"synergy_threshold: must be in [0, 1), got {self.synergy_threshold}")
        k = self.drive_compensation
        need(k is None or 0 <= k <= 1, f"drive_compensation: must be in [0, 1] or None, got {k}")

    # -- derived spasticity parameters -------------------------------------------------------

    @property
    def reflex_gain(self) -> Pair:
        """Stretch-reflex gain ``G`` per joint, N m s/rad (Ashworth table x spasticity_scale)."""
        g = ASHWORTH_TABLE[self.modified_ashworth].gain * self.spasticity_scale
        return (SHOULDER_FACTOR * g, g)

    @property
    def reflex_threshold(self) -> Pair:
        """Stretch-reflex velocity threshold ``v_th`` per joint, rad/s."""
        v = ASHWORTH_TABLE[self.modified_ashworth].threshold
        return (v, v)

    @property
    def tone_stiffness(self) -> Pair:
        """Hypertonic stiffness ``K`` per joint, N m/rad."""
        k = ASHWORTH_TABLE[self.modified_ashworth].stiffness * self.spasticity_scale
        return (SHOULDER_FACTOR * k, k)

    @property
    def tone_damping(self) -> Pair:
        """Hypertonic damping ``B`` per joint, N m s/rad."""
        b = ASHWORTH_TABLE[self.modified_ashworth].damping * self.spasticity_scale
        return (SHOULDER_FACTOR * b, b)

    @property
    def max_voluntary_torque(self) -> Pair:
        """Fresh paretic maximum ``strength * tau_max`` per joint, N m."""
        return (self.strength[0] * self.tau_max[0], self.strength[1] * self.tau_max[1])

    # -- variants ------------------------------------------------------------------------------

    def replace(self, **changes: Any) -> PatientParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def scaled(
        self,
        *,
        strength: float = 1.0,
        spasticity: float = 1.0,
        fatigue: float = 1.0,
        noise: float = 1.0,
        slacking: float = 1.0,
        name: str | None = None,
    ) -> PatientParams:
        """A variant around this patient, for a cohort.

        Parameters
        ----------
        strength : float
            Multiplier of both strength factors (the result is clipped to [0, 1]).
        spasticity : float
            Multiplier of ``spasticity_scale``.
        fatigue : float
            Multiplier of the fatigue rates ``F`` (fatigability).
        noise : float
            Multiplier of ``noise_cv``.
        slacking : float
            Multiplier of the forgetting *rate* ``1 - f_H`` (the result is clipped to (0, 1]).
        name : str, optional
            Name of the variant (default: this name with a ``~`` suffix).

        Returns
        -------
        PatientParams
        """
        for label, value in (
            ("strength", strength),
            ("spasticity", spasticity),
            ("fatigue", fatigue),
            ("noise", noise),
            ("slacking", slacking),
        ):
            if not (math.isfinite(value) and value >= 0):
                raise PatientParamsError(f"{label}: scale must be a finite number >= 0, got {value}")
        rate = min(max((1.0 - self.slacking_forgetting) * slacking, 0.0), 1.0 - 1e-9)
        return self.replace(
            name=f"{self.name}~" if name is None else name,
            strength=tuple(min(max(s * strength, 0.0), 1.0) for s in self.strength),
            spasticity_scale=self.spasticity_scale * spasticity,
            fatigue_F=tuple(f * fatigue for f in self.fatigue_F),
            noise_cv=self.noise_cv * noise,
            slacking_forgetting=1.0 - rate,
        )


def sample_cohort(
    base: PatientParams, n: int, rng: np.random.Generator, spread: float = 0.15
) -> tuple[PatientParams, ...]:
    """``n`` patients around ``base``: independent log-normal scales (SD ``spread``) of strength,
    spasticity, fatigability, noise and slacking rate, named ``"<base>#<k>"``.

    Parameters
    ----------
    base : PatientParams
        The preset the cohort scatters around.
    n : int
        Cohort size, >= 0.
    rng : numpy.random.Generator
        Source of randomness.
    spread : float
        SD of the log of each scale, >= 0.

    Returns
    -------
    tuple of PatientParams
    """  # noqa: D205
    if n < 0:
        raise PatientParamsError(f"n: cohort size must be >= 0, got {n}")
    if not spread >= 0:
        raise PatientParamsError(f"spread: must be >= 0, got {spread}")
    scales = np.exp(spread * rng.standard_normal((n, 5)))
    return tuple(
        base.scaled(strength=s[0], spasticity=s[1], fatigue=s[2], noise=s[3], slacking=s[4], name=f"{base.name}#{k}")
        for k, s in enumerate(scales.tolist())
    )


#: Presets, tied to NIHSS item 5 (motor arm) and a Modified Ashworth level:
#:
#: * ``mild``: NIHSS 1 (drift), MAS 1 (catch at the end of a fast stretch).
#: * ``moderate``: NIHSS 2 (some effort against gravity), MAS 1+ (catch, then minimal resistance).
#: * ``severe``: NIHSS 3 (no effort against gravity), MAS 2 (marked increase through most of the range).
#:
#: Spasticity grows with motor impairment in the same patients (e.g. correlation of MAS with
#: Fugl-Meyer), but MAS 3-4 arms are rarely put in a reaching robot, hence MAS 2 for ``severe``.
#:
#: The flexion synergy's coupling (felt only on an arm with shoulder abduction) is
#: :meth:`~.synergy.SynergyParams.from_fugl_meyer` of each preset's Fugl-Meyer proxy on the planar
#: arm's probe without measurement error (58.2, 41.8, 20.1: ``low_layer/patient/README.md``, section
#: "Flexion synergy"): none for ``mild``, 0.23 for ``moderate``, 0.85 for ``severe``.
PATIENTS: Final[Mapping[str, PatientParams]] = MappingProxyType(
    {
        "mild": PatientParams(
            name="mild",
            nihss_motor_arm=1,
            strength=(0.6, 0.6),
            modified_ashworth=1.0,
            noise_cv=0.04,
            synergy_coupling=SynergyParams.from_fugl_meyer(58.2).coupling,
        ),
        "moderate": PatientParams(
            name="moderate",
            nihss_motor_arm=2,
            strength=(0.3, 0.3),
            modified_ashworth=1.5,
            noise_cv=0.06,
            synergy_coupling=SynergyParams.from_fugl_meyer(41.8).coupling,
        ),
        "severe": PatientParams(
            name="severe",
            nihss_motor_arm=3,
            strength=(0.1, 0.1),
            modified_ashworth=2.0,
            noise_cv=0.08,
            synergy_coupling=SynergyParams.from_fugl_meyer(20.1).coupling,
        ),
    }
)
