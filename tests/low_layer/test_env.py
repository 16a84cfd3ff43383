from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import low_layer
from low_layer.env import ENV_ID, ArmExoEnv
from low_layer.results import BlockError


def test_registered_and_passes_check_env() -> None:
    assert low_layer.ENV_ID == ENV_ID
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def _rollout(seed: int, n: int = 120) -> np.ndarray:
    env = ArmExoEnv(patient="moderate", strategy="active", episode_duration=1.0)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    out = [obs]
    for _ in range(n):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        assert np.isfinite(reward) and env.observation_space.contains(obs)
        out.append(obs)
        if terminated or truncated:
            break
    return np.array(out)


def test_same_seed_and_actions_same_observations_bit_for_bit() -> None:
    a, b, c = _rollout(7), _rollout(7), _rollout(8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)  # the patient's motor noise follows the seed


def test_episode_truncates_and_observations_do_not_share_memory() -> None:
    env = ArmExoEnv(episode_duration=0.05)
    obs, info = env.reset(seed=0)
    d = env.arm.data
    for arr in (d.qpos, d.qvel, d.qfrc_spring, d.qfrc_damper):
        assert not np.shares_memory(obs, arr)
    assert not np.shares_memory(info["q_human"], d.qpos)
    truncated = False
    for _ in range(10):
        obs, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        if truncated:
            break
    assert truncated and not terminated


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.zeros((1, 2), dtype=np.float32), r"expected shape \(2,\), got shape \(1, 2\)"),
        (np.zeros((2, 1)), r"expected shape \(2,\), got shape \(2, 1\)"),
        (np.zeros(4), r"got shape \(4,\)"),
        (0.5, r"got shape \(\)"),
        (np.array(["0.1", "0.2"]), "numeric"),
        (np.array([True, False]), "numeric"),
        ([0.1, None], "numeric"),
        (np.array([np.nan, 0.0]), "finite"),
        (np.array([1.5, 0.0], dtype=np.float32), r"inside the action space \[-1, 1\]"),
        (np.array([0.0, -1.0001]), "inside the action space"),
    ],
)
def test_step_refuses_an_action_outside_the_action_space(action: object, match: str) -> None:
    env = ArmExoEnv(episode_duration=0.05)
    env.reset(seed=0)
    with pytest.raises(BlockError, match="^action: .*" + match):
        env.step(action)  # type: ignore[arg-type]
    obs, *_ = env.step([1, -1])  # integers and sequences of the right shape are fine
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("seed", [1.9, 1.0, True, "1", -1])
def test_reset_refuses_a_seed_that_is_not_an_int_or_none(seed: object) -> None:
    env = ArmExoEnv(episode_duration=0.05)
    with pytest.raises(BlockError, match=r"^seed: must be an int >= 0 or None, got "):
        env.reset(seed=seed)  # type: ignore[arg-type]
    env.reset(seed=np.int64(3))
    env.reset(seed=None)


def test_step_after_the_end_needs_a_reset() -> None:
    env = ArmExoEnv(episode_duration=0.01)  # two control periods
    env.reset(seed=0)
    ends = [env.step(np.zeros(2, dtype=np.float32))[3] for _ in range(2)]
    assert ends == [False, True]
    for _ in range(2):
        with pytest.raises(gym.error.ResetNeeded, match="episode has ended"):
            env.step(np.zeros(2, dtype=np.float32))
    env.reset(seed=0)
    assert env.step(np.zeros(2, dtype=np.float32))[3] is False
    wild = ArmExoEnv()
    wild.reset(seed=0)
    wild.arm.data.qvel[:] = 500.0  # diverges: terminated
    assert wild.step(np.zeros(2, dtype=np.float32))[2] is True
    with pytest.raises(gym.error.ResetNeeded):
        wild.step(np.zeros(2, dtype=np.float32))


def test_episode_duration_refuses_a_bool() -> None:
    with pytest.raises(BlockError, match="^episode_duration: .* got True$"):
        ArmExoEnv(episode_duration=True)


def test_an_exercise_that_is_not_one_is_refused_at_construction() -> None:
    # an object with the right n_joints used to pass, then fail in reset() with an AttributeError
    class LooksLikeOne:
        n_joints = 4

    with pytest.raises(BlockError, match="^exercise: expected Exercise, JointExercise or None, got LooksLikeOne$"):
        ArmExoEnv(arm="arm4", exercise=LooksLikeOne())
