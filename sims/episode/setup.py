"""Setting an episode up: the shipped spec and policy, the checked spec, the patient, the start state.

Everything :class:`sims.episode.stepper.EpisodeStepper` does before the first block (the seeds are
:mod:`sims.episode.seeds`, the named abstractions :mod:`sims.designs`); the public names are
re-exported from :mod:`sims.episode.loop`.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import low_layer as low
from high_layer.model import CaMDP, Labels
from high_layer.spec import load_camdp
from low_layer.patient.generator import resolve_patient
from sims.designs import DEFAULT_DESIGN, DESIGNS, EpisodeDesign, design_for_shape, design_named, design_of
from sims.episode.actions import REST, is_rest
from sims.episode.config import EpisodeConfig, EpisodeError

__all__ = [
    "Setting",
    "check_labels",
    "checked_state",
    "default_policy_path",
    "default_spec_path",
    "episode_metadata",
    "patient_info",
    "prepare",
    "rates_from_probe",
    "resolve_setting",
    "resolve_spec",
    "start_state",
]

#: The design whose start state and session times a spec of no registered shape gets (a model
#: simulator's small spec): the NIHSS-like start ``(0, score, 0)`` clipped to the spec, as before designs.
_FALLBACK: Final = "nihss"


def default_spec_path() -> Path:
    """The shipped spec of the default design (:data:`sims.designs.DEFAULT_DESIGN <.DEFAULT_DESIGN>`)."""
    return DESIGNS[DEFAULT_DESIGN].spec_path


def default_policy_path() -> Path:
    """The shipped policy of the default design (the best decentralized policy of its spec)."""
    return DESIGNS[DEFAULT_DESIGN].policy_path


def resolve_spec(spec: CaMDP | str | Path | None, abstraction: Any = None) -> CaMDP:
    """The CaMDP itself, the spec file at a path, or for ``None`` the shipped spec of ``abstraction``'s design.

    ``abstraction`` is a :class:`~sims.episode.config.EpisodeConfig`'s: a design name, an instance
    of a design's abstraction, or ``None`` (the default design).
    """
    if spec is None:
        design = _named_design(abstraction)
        return load_camdp((design or DESIGNS[DEFAULT_DESIGN]).spec_path)
    if isinstance(spec, CaMDP):
        return spec
    return load_camdp(spec)


def _named_design(abstraction: Any) -> EpisodeDesign | None:
    if abstraction is None:
        return DESIGNS[DEFAULT_DESIGN]
    if isinstance(abstraction, str):
        try:
            return design_named(abstraction)
        except ValueError as exc:
            raise EpisodeError(f"EpisodeConfig.abstraction: {exc}") from None
    return design_of(abstraction)


@dataclass(frozen=True)
class Setting:
    """What an episode's configuration resolves to against its spec.

    Attributes
    ----------
    abstraction : object
        The abstraction instance that rates the blocks.
    design : EpisodeDesign or None
        Its named design (``None`` for an abstraction of no registered class).
    block_duration, rest_between_blocks : float
        Seconds per block and of the supported rest between blocks (the config's, else the design's).
    """

    abstraction: Any
    design: EpisodeDesign | None
    block_duration: float
    rest_between_blocks: float


def resolve_setting(config: EpisodeConfig, shape: tuple[int, int, int]) -> Setting:
    """The abstraction, design and session times of ``config`` for a spec of state ``shape``.

    ``config.abstraction``: a name (its design), an instance (its class's design), or ``None``: the
    design whose abstraction rates into ``shape``, else ``_FALLBACK``. Unset block duration
    and rest come from the design.
    """
    value = config.abstraction
    design: EpisodeDesign | None
    if value is None or isinstance(value, str):
        design = (design_for_shape(shape) or DESIGNS[_FALLBACK]) if value is None else _named_design(value)
        assert design is not None
        abstraction = design.make()
    else:
        design, abstraction = design_of(value), value
    times = design or DESIGNS[_FALLBACK]
    duration = times.block_duration if config.block_duration is None else float(config.block_duration)
    rest = times.rest_between_blocks if config.rest_between_blocks is None else float(config.rest_between_blocks)
    return Setting(abstraction, design, duration, rest)


def patient_info(patient: Any) -> tuple[str, int | None, dict[str, Any]]:
    """Name, NIHSS motor-arm score and JSON-able parameters of a patient (a preset name or parameters).

    Raises ``ValueError`` naming ``EpisodeConfig.patient`` for an unknown preset or a wrong type.
    """
    params = resolve_patient(patient, argument="EpisodeConfig.patient")
    name = patient if isinstance(patient, str) else str(getattr(params, "name", "custom"))
    nihss = getattr(params, "nihss_motor_arm", None)
    try:
        as_dict = dataclasses.asdict(params)
    except TypeError:
        as_dict = {"repr": repr(params)}
    return name, (None if nihss is None else int(nihss)), as_dict


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("camdp-rehab", "mujoco", "rerun-sdk", "numpy"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


def check_labels(labels: Labels, abstraction: Any) -> None:
    """Check that the ``A0`` labels are low-layer strategies or the rest, the ``A1`` labels controllers.

    Raises ``EpisodeError`` naming the labels that are neither.
    """
    unknown = [a for a in labels.A0 if a not in low.STRATEGIES and not is_rest(a)]
    unknown += [a for a in labels.A1 if a not in low.CONTROLLERS]
    if unknown:
        raise EpisodeError(
            f"spec: action labels {unknown} are not low-layer strategies ({', '.join(low.STRATEGIES)}), "
            f"the supported rest ({REST!r}) or controllers ({', '.join(low.CONTROLLERS)})"
        )


def prepare(config: EpisodeConfig, spec: CaMDP | str | Path | None = None) -> tuple[CaMDP, Setting]:
    """Check that the spec fits the low layer, the abstraction and the schedule.

    Returns
    -------
    model : CaMDP
        The resolved spec (for ``None``: the shipped spec of the config's abstraction).
    setting : Setting
        The resolved abstraction and session times.

    Raises
    ------
    EpisodeError
        If the spec's actions are not low-layer strategies/controllers (or the rest), its state shape
        differs from the abstraction's, or the schedule does not fit it.
    """
    model = resolve_spec(spec, config.abstraction)
    setting = resolve_setting(config, model.state_shape)
    if model.state_shape != setting.abstraction.state_shape:
        raise EpisodeError(
            f"spec: state shape {model.state_shape} differs from the abstraction's {setting.abstraction.state_shape}"
        )
    check_labels(model.labels, setting.abstraction)
    config.schedule.check(model)
    return model, setting


def start_state(abstraction: Any, nihss_motor_arm: int | None, shape: tuple[int, int, int]) -> tuple[int, int, int]:
    """The abstract state before the first block, clipped to a spec's state ``shape``.

    The abstraction's ``initial_state``: for the NIHSS-like one fresh, the patient's motor-arm
    score (2 when unknown), low assistance; for the clinical one full participation expected, fresh,
    no assistance, the impairment its probe rated. Each factor is clipped to ``0 .. shape[k] - 1``
    (a no-op for the abstraction's own shape; a model-simulator spec may be smaller).
    """
    s = abstraction.initial_state(nihss_motor_arm)
    return (min(s[0], shape[0] - 1), min(s[1], shape[1] - 1), min(s[2], shape[2] - 1))


def episode_metadata(
    config: EpisodeConfig,
    labels: Labels,
    patient: tuple[str, int | None, dict[str, Any]],
    setting: Setting,
    probe: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The JSON-able description of an episode written into its recording (``/meta``)."""
    abstraction = setting.abstraction
    return {
        "episode": int(config.episode),
        "seed": int(config.seed),
        "blocks": int(config.blocks),
        "block_duration": setting.block_duration,
        "rest_between_blocks": setting.rest_between_blocks,
        "patient": patient[0],
        "patient_nihss_motor_arm": patient[1],
        "patient_params": patient[2],
        "schedule": config.schedule.describe(),
        "abstraction_name": None if setting.design is None else setting.design.name,
        "abstraction": dataclasses.asdict(abstraction),
        "probe": probe,
        "max_failures": int(config.max_failures),
        "labels": {**abstraction.state_labels(), "A0": labels.A0, "A1": labels.A1},
        "versions": _versions(),
    }


def rates_from_probe(abstraction: Any) -> bool:
    """Whether ``abstraction`` rates the impairment from the session's probe (it has ``with_probe``)."""
    return callable(getattr(abstraction, "with_probe", None))


def checked_state(state: Any) -> tuple[int, int, int]:
    """A driver's abstract start state as ``(s0, ss, s1)`` ints; ``EpisodeError`` if it is not three numbers."""
    s = tuple(int(x) for x in state)
    if len(s) != 3:
        raise EpisodeError(f"reset: state must be (s0, ss, s1), got {state!r}")
    return s[0], s[1], s[2]
