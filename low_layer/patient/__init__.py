"""The simulated stroke patient: a joint-torque generator for the human arm (numpy and compiled formulas).

One module per effect, composed by :class:`~low_layer.patient.generator.Patient` (:mod:`.generator`):

==================  ==========================================================================
``params``          :class:`~.params.PatientParams` (frozen, validated) and the presets :data:`~.params.PATIENTS`
``intention``       internal controller toward the minimum-jerk reference (PD + believed dynamics)
``paresis``         strength scaling and torque cap
``spasticity``      delayed velocity-dependent stretch reflex, hypertonic spring-damper, MAS table
``fatigue``         three-compartment 3CC-r fatigue per joint (Xia & Frey-Law 2008; Looft 2018)
``slacking``        effort that adapts to the error left by the robot (Emken 2007)
``noise``           signal-dependent coloured motor noise (Harris & Wolpert 1998)
``strategies``      the patient agent's actions :data:`~.strategies.STRATEGIES` (active, passive, ...)
``generator``       :class:`~.generator.Patient`, :class:`~.generator.PatientTorque`
``state``           :class:`~.state.PatientState`: what carries over between blocks
``kernel``          the patient's step composed of the effect formulas, compiled (:func:`~.kernel.patient_step`),
                    and the layouts of its arrays
``recovery``        subpackage: use-dependent recovery across blocks and sessions (``recovery.dynamics``),
                    its parameters and a cohort's spread (``recovery.params``), the practice dose a
                    block gives (``recovery.dose``)
==================  ==========================================================================

Joint order ``(shoulder, elbow)``, angles in rad (shoulder flexion from hanging, elbow flexion from
straight), torques in N m. A new effect goes in its own module (its formula as a compiled function of one joint)
and one line of :func:`~.kernel.patient_step`.
"""

from __future__ import annotations

from .generator import MAX_DT, Patient, PatientTorque
from .intention import ArmBelief, intended_torque
from .params import PATIENTS, PatientParams, PatientParamsError, sample_cohort
from .state import PatientError, PatientState
from .strategies import STRATEGIES, Strategy, StrategyError

__all__ = [
    "MAX_DT",
    "PATIENTS",
    "STRATEGIES",
    "ArmBelief",
    "Patient",
    "PatientError",
    "PatientParams",
    "PatientParamsError",
    "PatientState",
    "PatientTorque",
    "Strategy",
    "StrategyError",
    "intended_torque",
    "sample_cohort",
]
