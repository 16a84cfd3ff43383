"""Bring your own arm: a one-joint elbow exo registered by its joint map runs the patient and every controller."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from low_layer import run_block
from low_layer.anthropometry import ModelParameterError
from low_layer.exercise import JointExercise
from low_layer.model import ARMS, ArmSpec
from low_layer.physics import block_physics, register_arm, unregister_arm
from low_layer.results import BlockError

XML = Path(__file__).resolve().parents[2] / "examples" / "data" / "elbow_exo.xml"  # the example's model


def _spec(**changes):
    base = {
        "name": "elbow_exo",
        "asset_dir": XML.parent,
        "model_xml": XML,
        "scene_xml": XML,
        "human_joints": ("elbow",),
        "exo_joints": ("exo_elbow",),
        "human_actuators": ("human_elbow",),
        "exo_actuators": ("exo_elbow",),
        "cuff_tendons": ("cuff_axial", "cuff_normal"),
        "body_names": ("forearm", "exo_forearm"),
        "joint_kinds": ("elbow_flexion",),
        "design_pose": (1.571,),
    }
    return ArmSpec(**(base | changes))


@pytest.fixture(scope="module")
def elbow():
    spec = register_arm(_spec())
    yield spec
    unregister_arm(spec.name)


EXERCISE = JointExercise(targets=((1.2,), (0.4,)), ranges=((0.0, 2.0),), reach_time=1.5, hold_time=0.5, name="elbow")


@pytest.mark.parametrize("controller", ["transparent", "assist_as_needed", "passive_tracking", "resistive"])
def test_every_controller_drives_the_registered_arm(elbow, controller):
    r = run_block(controller, "active", "moderate", duration=4.0, seed=1, exercise=EXERCISE, arm=elbow.name)
    assert r.status == "ok" and r.arm == "elbow_exo"
    assert r.trace.q.shape == (800, 1) and np.isfinite(r.trace.tau_exo).all()
    assert r.final_state.patient.n_joints == 1


def test_the_registered_arm_takes_the_patient_s_elbow_parameters(elbow):
    phys = block_physics(1.75, 75.0, arm=elbow.name)
    assert phys.patient_arm.kinds == ("elbow_flexion",) and phys.plant.n_joints == 1
    moved = run_block("passive_tracking", "passive", "severe", duration=4.0, exercise=EXERCISE, arm=elbow.name)
    free = run_block("transparent", "passive", "severe", duration=4.0, exercise=EXERCISE, arm=elbow.name)
    assert moved.metrics.tracking_rmse < 0.05 < free.metrics.tracking_rmse
    with pytest.raises(BlockError, match="arm 'elbow_exo' has no default exercise"):
        run_block("transparent", duration=1.0, arm=elbow.name)
    assert "elbow_exo" in ARMS


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"name": "arm4"}, "arm 'arm4': a built-in arm's name"),
        ({"human_joints": ("wrist",)}, "the model has no joint 'wrist'"),
        ({"joint_kinds": ("wrist_flexion",)}, "unknown joint kind 'wrist_flexion'"),
        ({"design_pose": (1.0, 2.0)}, "design_pose has 2 entries, 1 joints"),
        ({"design_pose": (3.0,)}, "outside the exo's ranges"),
        ({"closed_form": True}, "closed_form is the planar arm's"),
        ({"scene_xml": XML.parent / "missing.xml"}, "arm 'elbow_bad'"),
        ({"name": ""}, "spec.name: expected a non-empty name, got ''"),
        ({"exo_joints": ("elbow",)}, "arm 'elbow_bad': human_joints / exo_joints name 'elbow' more than once"),
        ({"cuff_tendons": ("cuff_axial", "cuff_axial")}, "cuff_tendons name 'cuff_axial' more than once"),
        ({"design_pose": (float("nan"),)}, r"design_pose \[nan\] is not finite"),
    ],
)
def test_a_bad_joint_map_is_refused_naming_what_is_wrong(changes, message):
    with pytest.raises(ModelParameterError, match=message) as err:
        register_arm(_spec(**({"name": "elbow_bad"} | changes)))
    text = str(err.value)
    assert "\n" not in text and text.count("arm 'elbow_bad'") <= 1, text  # one line, the arm named once
    assert "elbow_bad" not in ARMS


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            'joint="exo_elbow" ctrlrange',
            'joint="exo_elbow" gear="50" ctrlrange',
            "actuator 'exo_elbow': expected a motor with gear 1",
        ),
        (
            'joint="elbow" ctrlrange',
            'joint="elbow" gear="-1" ctrlrange',
            "actuator 'human_elbow': expected a motor with gear 1",
        ),
        (
            '<motor name="exo_elbow" joint="exo_elbow" ctrlrange="-30 30"/>',
            '<motor name="exo_elbow" joint="exo_elbow"/>',
            "actuator 'exo_elbow': expected a ctrlrange around 0",
        ),
        (
            'name="human_elbow" joint="elbow"',
            'name="human_elbow" joint="exo_elbow"',
            "actuator 'human_elbow': drives 'exo_elbow', the map pairs it with joint 'elbow'",
        ),
        ('range="0 2.0944" damping="0.2"', 'damping="0.2"', "joint 'exo_elbow': has no range"),
        (
            'name="cuff_axial" stiffness="2100"',
            'name="cuff_axial" stiffness="0"',
            "cuff tendon 'cuff_axial': expected a stiffness > 0",
        ),
    ],
)
def test_a_model_whose_motors_joints_or_cuffs_cannot_run_a_block_is_refused(tmp_path, old, new, message):
    # each would have run (or crashed) with wrong torques, no exo torque or an uncoupled exo
    text = XML.read_text()
    assert text.count(old) == 1
    bad = tmp_path / "elbow_exo.xml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ModelParameterError, match=message) as err:
        register_arm(_spec(name="elbow_bad", model_xml=bad, scene_xml=bad))
    assert "\n" not in str(err.value) and "elbow_bad" not in ARMS


@pytest.mark.parametrize(
    ("changes", "message"),
    [({"body_names": ()}, "body_names: expected at least one body"), ({"cuff_tendons": ()}, "cuff_tendons: expected")],
)
def test_a_map_without_bodies_or_cuffs_is_refused(changes, message):
    with pytest.raises(ModelParameterError, match=message):
        register_arm(_spec(**({"name": "elbow_bad"} | changes)))
    assert "elbow_bad" not in ARMS


def test_a_model_that_does_not_parse_is_one_line_naming_the_arm(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body")
    with pytest.raises(ModelParameterError, match="arm 'elbow_bad': XML parse error") as err:
        register_arm(_spec(name="elbow_bad", model_xml=bad, scene_xml=bad))
    assert "\n" not in str(err.value)


def test_built_in_arms_stay(elbow):
    with pytest.raises(ModelParameterError, match="already registered"):
        register_arm(_spec())
    with pytest.raises(ModelParameterError, match="cannot be unregistered"):
        unregister_arm("arm_exo")


def test_the_env_needs_an_exercise_and_the_studies_refuse_a_registered_arm_saying_why(elbow):
    import gymnasium as gym

    from sims.episode.config import EpisodeConfig, EpisodeError
    from sims.exploration.design import ExplorationDesign, ExplorationError
    from sims.trial.config import TrialConfig, TrialError

    with pytest.raises(BlockError, match="arm 'elbow_exo' has no default exercise; give a JointExercise"):
        gym.make("camdp/ArmExo-v0", arm=elbow.name)
    env = gym.make("camdp/ArmExo-v0", arm=elbow.name, exercise=EXERCISE)
    obs, _ = env.reset(seed=0)
    assert np.isfinite(env.step(env.action_space.sample())[0]).all()
    env.close()
    studies = ((EpisodeConfig, EpisodeError), (TrialConfig, TrialError), (ExplorationDesign, ExplorationError))
    for make, error in studies:
        with pytest.raises(error, match="arm 'elbow_exo' is registered, not built in: episodes and studies need"):
            make(arm=elbow.name)
        with pytest.raises(error, match=r"unknown arm 'nosuch'; known: \['arm_exo', 'arm4'\]"):
            make(arm="nosuch")
