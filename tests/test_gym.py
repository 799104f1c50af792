"""The Gymnasium environment (twin.gym): its checks, its seeding, and that it steps the run's own loop."""

from __future__ import annotations

import dataclasses
import importlib
import math
import runpy
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from control import DEFAULT_PARAMS_FILE  # noqa: E402
from twin.errors import ParameterError  # noqa: E402
from twin.sim.params import load_params  # noqa: E402
from twin.sim.simulation import RunConfig, prepare, run  # noqa: E402

twin_gym = importlib.import_module("twin.gym")
SHORT = RunConfig(duration_s=0.05)


def _episode(env, policy, seed=0, options=None):
    """Observations, rewards and the last step's info of one episode of ``policy(observation)``."""
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), info, terminated


def _zero(obs):
    return np.zeros(2)


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")   # the action is in N (docs/gym.md)
def test_the_environment_passes_gymnasiums_checker():
    env = gym.make("FeedDrive-v0", config=SHORT)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (8,) and env.action_space.shape == (2,)
    np.testing.assert_array_equal(env.observation_space.high[::4], [0.01, 0.01])        # the loop's 10 mm
    assert env.action_space.high.tolist() == list(prepare(SHORT).drive.force_limits_N)


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    """With the realistic encoder and drive noise: random actions of a seeded space, seeded resets."""
    config = RunConfig(scenario="paper-experiment", duration_s=0.03)

    def episode(seed):
        env = twin_gym.FeedDriveEnv(config=config)
        env.action_space.seed(seed)
        return _episode(env, lambda obs: env.action_space.sample() * 0.01, seed)[:2]

    (obs_a, rew_a), (obs_b, rew_b), (obs_c, _) = episode(3), episode(3), episode(4)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(rew_a, rew_b)
    assert obs_a.shape == (31, 8) and not np.array_equal(obs_a, obs_c)


@pytest.mark.parametrize(("base", "duration_s"), [("asmcu", 1.1), ("cascade", 0.2),
                                               ("examples/pd_feedforward.py:PDFeedforward", 0.2)])
def test_a_zero_action_is_the_runs_own_loop_to_the_last_bit(base, duration_s):
    """The episode at zero action against twin.run's run of the episode's config: every metric equal
    (1.1 s: the metrics' blocks of 5000 periods and a last partial one), noise included; a plug-in base too."""
    base = str(REPO / base) if ":" in base else base
    env = twin_gym.FeedDriveEnv(base=base, config=RunConfig(scenario="paper-experiment", duration_s=duration_s))
    _, info = env.reset(seed=7)
    config = info["config"]
    observations, rewards, end, terminated = _episode(env, _zero, seed=7)
    report = end["report"]
    alone = run(prepare(config))
    assert not terminated and report.status == alone.status == "ok"
    assert len(rewards) == round(duration_s / 1e-3)
    assert report.axes == alone.axes
    assert report.energy_J("electrical") == alone.energy_J("electrical")
    last_errors = observations[-1, ::4]
    assert np.all(np.abs(last_errors) <= [m.max_abs_error_m for m in alone.axes.values()])


def _pd_policy(params):
    """A PD law with feed-forward of the nominal plant, on the observation: the whole force."""
    nominal = list(load_params(params).plant.values())

    def policy(obs):
        e, de, v_r, a_r = obs.reshape(2, 4).T
        force = []
        for k, n in enumerate(nominal):
            w = 2 * np.pi * 30.0
            force.append(n.Je * w * w * e[k] + 2 * 0.8 * n.Je * w * de[k] + n.Je * a_r[k] + n.Be * v_r[k]
                         + n.L * np.sign(v_r[k]))
        return np.array(force)
    return policy


def test_without_a_base_a_full_force_pd_policy_tracks():
    env = twin_gym.FeedDriveEnv(base=None, config=RunConfig(duration_s=0.5))
    observations, _, info, terminated = _episode(env, _pd_policy(DEFAULT_PARAMS_FILE))
    assert not terminated and info["status"] == "ok"
    worst = max(m.max_abs_error_m for m in info["report"].axes.values())
    assert worst < 3e-5                                        # the 30 N disturbance over a 30 Hz PD: 10 um
    assert np.abs(observations[:, 2::4]).max() > 0.01        # it did move: the reference velocity


def test_a_lost_episode_terminates_and_pays_for_the_rest():
    """A full force on axis 1 against nothing: the error passes 10 mm, the loop stops, the env terminates."""
    env = twin_gym.FeedDriveEnv(base=None, config=RunConfig(duration_s=0.5))
    _, rewards, info, terminated = _episode(env, lambda obs: env.action_space.high * [1.0, 0.0])
    assert terminated and info["status"] == "diverged" and "tracking error of axis 1" in info["message"]
    assert len(rewards) < 200 and rewards[-1] < -1e8
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_a_csv_trajectory_and_a_list_to_draw_from(tmp_path):
    t = np.linspace(0.0, 0.1, 101)
    x = 0.002 * (1 - np.cos(np.pi * t / 0.1))
    path = tmp_path / "move.csv"
    path.write_text("t,x1,x2\n" + "".join(f"{a:.17g},{b:.17g},{-b:.17g}\n" for a, b in zip(t, x)))
    env = twin_gym.FeedDriveEnv(trajectory=[str(path), "nominal"], config=dataclasses.replace(SHORT, duration_s=None))
    observations, rewards, info, terminated = _episode(env, _zero, options={"trajectory": str(path)})
    assert not terminated and len(rewards) == 100 and info["report"].description["trajectory"] == str(path)
    assert observations[:, 2].max() > 0.05 and observations[:, 6].min() < -0.05       # opposite moves
    drawn = {env.reset(seed=s)[1]["config"].trajectory for s in range(8)}
    assert drawn == {str(path), "nominal"}


def test_bad_arguments_are_refused_by_name():
    with pytest.raises(ParameterError, match="unknown base controller 'pid'"):
        twin_gym.FeedDriveEnv(base="pid")
    with pytest.raises(ParameterError, match="frame_skip"):
        twin_gym.FeedDriveEnv(frame_skip=0)


@pytest.mark.parametrize("action", [[math.nan, 0.0], [[0.0, 0.0]], [0.0]])
def test_an_action_that_is_not_two_forces_is_refused(action):
    """A NaN cannot be clipped to the drive's limits (it would be a divergence); a wrong shape is a bug."""
    env = twin_gym.FeedDriveEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="an action is 2 forces in N"):
        env.step(np.array(action))
    env.step(np.array([np.inf, -np.inf]))       # infinities are clipped, as any force beyond the box


def test_without_gymnasium_the_import_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "twin.gym")
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'feed-drive-twin\[gym\]'"):
        importlib.import_module("twin.gym")


def test_the_random_policy_example_runs(capsys):
    example = runpy.run_path(str(Path(__file__).resolve().parent.parent / "examples" / "gym_random_policy.py"))
    example["main"](["--duration", "0.05"])
    out = capsys.readouterr().out
    assert out.count(" ok ") == 2 and "random return" in out


def test_ctrl_c_during_an_episode_reaches_the_caller(tmp_path):
    """A Ctrl-C while a step runs ends the episode's run cleanly (the loop defers it) and then raises
    KeyboardInterrupt from step: a training loop stops, it never sees an episode end instead."""
    law = tmp_path / "interrupting.py"
    law.write_text(textwrap.dedent(f'''
        import os, signal, sys
        sys.path.insert(0, {str(REPO / "examples")!r})
        from pd_feedforward import PDFeedforward

        class InterruptsOnce(PDFeedforward):
            sent = False
            def update(self, t_s, x_r, v_r, a_r, x, v):
                if t_s >= 0.01 and not InterruptsOnce.sent:
                    InterruptsOnce.sent = True
                    os.kill(os.getpid(), signal.SIGINT)
                return super().update(t_s, x_r, v_r, a_r, x, v)
    '''))
    env = twin_gym.FeedDriveEnv(base=f"{law}:InterruptsOnce", config=RunConfig(duration_s=0.1))
    env.reset(seed=0)
    with pytest.raises(KeyboardInterrupt):
        for _ in range(100):
            env.step(np.zeros(2))
    with pytest.raises(RuntimeError, match="call reset"):      # the episode's run was closed, not left open
        env.step(np.zeros(2))
