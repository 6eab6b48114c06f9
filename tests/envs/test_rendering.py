"""Rendering and video: rgb_array frames, gymnasium's RecordVideo (scalar and vector) and SB3's
VecVideoRecorder write mp4 files; the vector env and the SB3 adapter draw what the scalar env draws."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

import flutter_gym  # noqa: F401  (registers the env)
from flutter_gym.envs import PanelFlutterPullUpVectorEnv, make_sb3_vec_env
from tests.helpers import SHORT, needs


def test_render_rgb_array(tmp_path):
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.5], np.float32))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 5  # something was drawn
    env.close()


@needs("moviepy")
def test_record_video(tmp_path):
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array", **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
        env.reset(seed=0)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(np.array([0.0], np.float32))
            done = term or trunc
        env.close()
    assert list(tmp_path.glob("*.mp4"))


ACTIONS = np.random.default_rng(3).uniform(-1.0, 1.0, size=(40, 1)).astype(np.float32)


def _read(path) -> tuple[int, tuple[int, int], float]:
    """(frames, (width, height), mean absolute change between first and last frame)."""
    from moviepy import VideoFileClip

    with VideoFileClip(str(path)) as clip:
        frames = list(clip.iter_frames())
        size = tuple(clip.size)
    change = float(np.mean(np.abs(frames[0].astype(float) - frames[-1].astype(float))))
    return len(frames), size, change


def test_record_video_scalar(tmp_path):
    env = gym.wrappers.RecordVideo(
        gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array", **SHORT),
        str(tmp_path / "videos"),
        episode_trigger=lambda ep: ep == 0,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    steps = 0
    while not done:
        _, _, term, trunc, _ = env.step(ACTIONS[steps])
        steps += 1
        done = term or trunc
    env.close()
    (mp4,) = (tmp_path / "videos").glob("*.mp4")
    n, size, change = _read(mp4)
    assert steps == 30 and abs(n - 31) <= 1 and size == (960, 360)
    assert change > 1.0  # the panel and its history moved


def test_vec_video_recorder_sb3(tmp_path):
    from stable_baselines3.common.vec_env import VecVideoRecorder

    venv = VecVideoRecorder(
        make_sb3_vec_env(2, seed=1, render_mode="rgb_array", **SHORT),
        str(tmp_path / "videos"),
        record_video_trigger=lambda step: step == 0,
        video_length=20,
    )
    venv.reset()
    for a in ACTIONS[:25]:
        venv.step(np.repeat(a[None], 2, axis=0))
    venv.close()
    (mp4,) = (tmp_path / "videos").glob("*.mp4")
    n, size, change = _read(mp4)
    assert abs(n - 21) <= 1 and size == (960, 360) and change > 1.0


def test_record_video_native_vector(tmp_path):
    from gymnasium.wrappers.vector import RecordVideo

    venv = RecordVideo(
        PanelFlutterPullUpVectorEnv(3, render_mode="rgb_array", **SHORT),
        str(tmp_path / "videos"),
        step_trigger=lambda step: step == 0,
        video_length=15,
        record_first_only=True,
    )
    venv.reset(seed=2)
    for a in ACTIONS[:20]:
        venv.step(np.repeat(a[None], 3, axis=0))
    venv.close()
    (mp4,) = (tmp_path / "videos").glob("*.mp4")
    n, size, change = _read(mp4)
    assert abs(n - 15) <= 1 and size == (960, 360) and change > 1.0


def test_lane_zero_frames_equal_scalar_frames():
    env = gym.make("PanelFlutterPullUp-v0", render_mode="rgb_array", **SHORT)
    venv = PanelFlutterPullUpVectorEnv(2, render_mode="rgb_array", **SHORT)
    sb = make_sb3_vec_env(2, seed=5, render_mode="rgb_array", **SHORT)
    env.reset(seed=5)
    venv.reset(seed=5)
    sb.reset()
    assert np.array_equal(env.render(), venv.render()[0])
    for a in ACTIONS[:8]:
        env.step(a)
        venv.step(np.repeat(a[None], 2, axis=0))
        sb.step(np.repeat(a[None], 2, axis=0))
    frame = env.render()
    frames = venv.render()
    assert len(frames) == 2 and frame.shape == (360, 960, 3) and frame.dtype == np.uint8
    assert np.array_equal(frame, frames[0]) and np.array_equal(frame, sb.render())
    assert not np.array_equal(frames[0], frames[1])  # lane 1 is another episode


def test_render_mode_checked():
    with pytest.raises(ValueError, match="render_mode"):
        PanelFlutterPullUpVectorEnv(2, render_mode="human", **SHORT)
    with pytest.raises(ValueError, match="render_mode"):
        make_sb3_vec_env(2, render_mode="human", **SHORT)
    assert PanelFlutterPullUpVectorEnv(2, **SHORT).render() is None
    venv = gym.make_vec(
        "PanelFlutterPullUp-v0", num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array", **SHORT
    )
    venv.reset(seed=0)
    assert venv.render_mode == "rgb_array" and [f.shape for f in venv.render()] == [(360, 960, 3)] * 2
