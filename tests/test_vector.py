"""The vector env: bit-identical rows, independence from N and threads, autoreset modes, errors."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import isobridge
from isobridge.vector import SlidingBridgeVectorEnv

# Short motions so episodes end (and autoreset) within a test: 1.5 s records + 0.3 s tail = 180 steps.
SHORT = [isobridge.synthetic(s, duration_s=1.5, rise_s=0.3, strong_end_s=1.0) for s in range(3)]
KW = dict(suite=SHORT, params={"tail_s": 0.3})


def actions_for(n_steps, n_envs, seed=0):
    return np.random.default_rng(seed).uniform(-1, 1, (n_steps, n_envs, 1)).astype(np.float32)


def test_make_vec_uses_the_rust_vector_env():
    v = gym.make_vec(isobridge.ENV_ID, num_envs=3, **KW)
    assert isinstance(v.unwrapped, SlidingBridgeVectorEnv)
    assert v.observation_space.shape == (3, v.single_observation_space.shape[0])
    assert v.action_space.shape == (3, 1)
    assert v.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP


def test_rows_equal_single_envs_through_autoreset():
    n, steps = 5, 900  # rows 0-3 form one vector-lane group, row 4 runs alone; two episode ends per row
    v = gym.make_vec(isobridge.ENV_ID, num_envs=n, **KW)
    singles = [gym.make(isobridge.ENV_ID, **KW) for _ in range(n)]
    obs, _ = v.reset(seed=100)
    sobs = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    assert all(np.array_equal(obs[i], sobs[i]) for i in range(n))
    pending = [False] * n
    ends = 0
    for a in actions_for(steps, n):
        obs, rew, term, trunc, info = v.step(a)
        for i, e in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step was the reset
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                pending[i] = False
            else:
                o, r, te, tr, _ = e.step(a[i])
                pending[i] = te or tr
                ends += te or tr
            assert np.array_equal(obs[i], o) and rew[i] == r and term[i] == te and trunc[i] == tr
    assert ends >= 2 * n


def trajectory_hash(n: int, rows: int) -> str:
    v = SlidingBridgeVectorEnv(num_envs=n, **KW)
    obs, _ = v.reset(seed=5)
    h = hashlib.sha256()
    # One action draw for up to 32 rows, sliced, so rows get the same actions whatever n is.
    for a in actions_for(400, 32, seed=1)[:, :n]:
        obs, rew, *_ = v.step(a)
        h.update(obs[:rows].tobytes())
        h.update(rew[:rows].tobytes())
    return h.hexdigest()


def test_rows_do_not_depend_on_n():
    # 2 and 7 rows run on the calling thread (7: one lane group and three single rows); 20 runs on the
    # thread pool.
    assert trajectory_hash(2, 2) == trajectory_hash(7, 2) == trajectory_hash(20, 2)


def test_rows_do_not_depend_on_thread_count():
    # 24 rows: above the batch's sequential threshold, so the thread pool does the work.
    code = "import sys; sys.path.insert(0, %r); import test_vector as t; print(t.trajectory_hash(24, 24))" % os.path.dirname(__file__)
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        out.append(r.stdout.strip())
    assert out[0] == out[1]


def test_same_step_autoreset():
    n = 2
    v = SlidingBridgeVectorEnv(num_envs=n, autoreset_mode="SameStep", **KW)
    single = gym.make(isobridge.ENV_ID, **KW)
    obs, _ = v.reset(seed=3)
    single.reset(seed=3)
    for k, a in enumerate(actions_for(400, n)):
        obs, rew, term, trunc, info = v.step(a)
        o, r, te, tr, _ = single.step(a[0])
        if te or tr:
            assert info["_final_obs"][0] and np.array_equal(info["final_obs"][0], o)
            assert info["_episode_metrics"][0] and info["episode_metrics"]["peak_abs_accel_g"][0] > 0
            o, _ = single.reset()
        assert np.array_equal(obs[0], o) and rew[0] == r


def test_info_is_dict_of_arrays_in_si():
    v = SlidingBridgeVectorEnv(num_envs=4, **KW)
    _, info = v.reset(seed=0)
    for k in ("abs_accel_m_s2", "rel_disp_m", "control_force_n", "pga_g", "fmax", "delay_s", "record"):
        assert info[k].shape == (4,)
    _, _, _, _, info = v.step(np.zeros((4, 1), np.float32))
    assert info["diverged"].dtype == bool and info["time_s"][0] == pytest.approx(0.005)  # one control period


def test_bad_actions_and_calls():
    v = SlidingBridgeVectorEnv(num_envs=3, **KW)
    with pytest.raises(RuntimeError, match="reset"):
        v.step(np.zeros((3, 1)))
    v.reset(seed=0)
    with pytest.raises(ValueError, match="environment 1"):
        v.step(np.array([[0.0], [np.nan], [0.0]]))
    for bad in (np.inf, -np.inf):  # the check compares the finite mask's bytes (no reduction)
        with pytest.raises(ValueError, match="environment 2"):
            v.step(np.array([[0.0], [0.0], [bad]]))
    with pytest.raises(ValueError, match="one value per environment"):
        v.step(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="num_envs"):
        SlidingBridgeVectorEnv(num_envs=0, **KW)
    with pytest.raises(ValueError, match="reset_mask"):
        v.reset(options={"reset_mask": np.ones(2, bool)})
    # The batch keeps max_episode_steps (the vector env's attribute reads and sets it) and refuses
    # what is not a whole number >= 1, by name.
    assert v.max_episode_steps is None and v._batch.max_steps is None
    for bad in (0, -3, True, 2.5, "4"):
        with pytest.raises(ValueError, match=f"max_steps must be a whole number >= 1 or None, got {bad}"):
            v._batch.max_steps = bad
        with pytest.raises(ValueError, match="max_episode_steps must be a whole number >= 1 or None"):
            v.max_episode_steps = bad
    v.max_episode_steps = 5
    assert v._batch.max_steps == 5
    v.max_episode_steps = None
    assert v._batch.max_steps is None


def test_disabled_autoreset_with_reset_mask():
    v = SlidingBridgeVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.DISABLED, **KW)
    v.reset(seed=0)
    while True:
        _, _, term, trunc, _ = v.step(np.zeros((2, 1)))
        if (term | trunc).any():
            break
    with pytest.raises(RuntimeError, match="DISABLED"):
        v.step(np.zeros((2, 1)))
    v.reset(options={"reset_mask": term | trunc})
    v.step(np.zeros((2, 1)))


def test_max_episode_steps_counts_from_each_rows_own_reset():
    # DISABLED, limit 3: row 0 reset alone after 2 steps truncates 3 steps later than row 1, which
    # truncates at its step 3; a limit set between steps applies from the next step on.
    v = SlidingBridgeVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.DISABLED, max_episode_steps=3, **KW)
    v.reset(seed=0)
    a = np.zeros((2, 1))
    truncs = [v.step(a)[3].tolist() for _ in range(2)]
    v.reset(options={"reset_mask": np.array([True, False])})
    truncs += [v.step(a)[3].tolist()]
    assert truncs == [[False, False], [False, False], [False, True]]
    v.reset(options={"reset_mask": np.array([False, True])})
    truncs = [v.step(a)[3].tolist() for _ in range(2)]
    assert truncs == [[False, False], [True, False]]
    v.reset(seed=0)
    v.max_episode_steps = 1
    assert v.step(a)[3].tolist() == [True, True]


def test_rows_share_their_records_instead_of_copying_them(pacoima):
    # 2000 rows on 30 s windows of a 42 s record at 0.01 s (24 KiB of samples), each scaled: a copy
    # per row would add about 50 MB; shared, each row holds its state only (about 6 KiB).
    code = (
        "import numpy as np, gymnasium as gym, isobridge\n"
        "from isobridge.env import NO_RANDOMIZATION\n"
        "def rss():\n"
        "    with open('/proc/self/statm') as f: return int(f.read().split()[1]) * 4096 / 2**20\n"
        f"m = isobridge.read_at2({str(pacoima)!r})\n"
        "kw = dict(NO_RANDOMIZATION, suite=[m], pga_g=(0.2, 0.8), window_s=30.0)\n"
        "v = gym.make_vec(isobridge.ENV_ID, num_envs=16, **kw); v.reset(seed=0); v.step(np.zeros((16, 1), np.float32))\n"
        "before = rss()\n"
        "w = gym.make_vec(isobridge.ENV_ID, num_envs=2000, **kw); w.reset(seed=0); w.step(np.zeros((2000, 1), np.float32))\n"
        "print(rss() - before)\n"
    )
    grown = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert grown < 30.0, f"2000 rows added {grown:.1f} MB"
