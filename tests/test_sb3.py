"""The stable-baselines3 VecEnv: SB3's algorithms train on it; its contract with SB3 holds."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO, SAC, TD3  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

import isobridge  # noqa: E402
from isobridge.sb3 import make_vec_env  # noqa: E402

SHORT = [isobridge.synthetic(s, duration_s=1.0, rise_s=0.2, strong_end_s=0.6) for s in range(2)]
KW = dict(suite=SHORT, params={"tail_s": 0.2})


def test_same_step_reset_terminal_observation_and_truncation():
    venv = make_vec_env(2, seed=0, **KW)
    obs = venv.reset()
    assert not np.shares_memory(obs, venv.venv._obs)  # what SB3 holds must not alias our buffers
    seen = False
    for _ in range(260):  # 1.2 s episodes at 5 ms
        venv.step_async(np.zeros((2, 1), np.float32))
        obs, rew, dones, infos = venv.step_wait()
        for out in (obs, rew, dones):
            assert not any(np.shares_memory(out, b) for b in (venv.venv._obs, venv.venv._rewards, venv.venv._flags))
        assert rew.dtype == np.float32 and dones.dtype == bool
        for i in np.flatnonzero(dones):
            seen = True
            assert infos[i]["TimeLimit.truncated"] is True
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            assert not np.array_equal(infos[i]["terminal_observation"], obs[i])
            assert infos[i]["episode_metrics"]["peak_abs_accel_g"] > 0
    assert seen


def test_non_finite_action_is_refused_and_nothing_moves():
    venv = make_vec_env(2, seed=0, **KW)
    venv.reset()
    venv.step_async(np.zeros((2, 1), np.float32))
    before = venv.step_wait()[0]
    for bad in (np.nan, np.inf):
        venv.step_async(np.array([[0.0], [bad]], np.float32))
        with pytest.raises(ValueError, match="environment 1"):
            venv.step_wait()
    venv.step_async(np.zeros((2, 1), np.float32))
    after = venv.step_wait()[0]
    twin = make_vec_env(2, seed=0, **KW)
    twin.reset()
    for _ in range(2):
        twin.step_async(np.zeros((2, 1), np.float32))
        expected = twin.step_wait()[0]
    assert not np.array_equal(before, after)
    np.testing.assert_array_equal(after, expected)


@pytest.mark.parametrize("limit", [None, 70])
def test_the_fused_step_equals_the_gymnasium_vector_step(limit):
    # The SB3 step checks, steps and counts toward max_episode_steps in one Rust call; it must give
    # what the vector env's SAME_STEP step() gives, bit for bit, through episode ends (the record's
    # end, the limit's, or the stroke's: records of two lengths and a short stroke, so rows end on
    # different steps and some terminate), for every form of action SB3 or a user may pass.
    from gymnasium.vector import AutoresetMode

    from isobridge.vector import SlidingBridgeVectorEnv

    n = 6
    suite = [isobridge.synthetic(s, duration_s=d, rise_s=0.2, strong_end_s=0.6) for s, d in enumerate((0.8, 1.3))]
    kw = dict(suite=suite, params={"tail_s": 0.2, "stroke_limit_m": 0.02}, max_episode_steps=limit, stop_at_stroke=True)
    sb = make_vec_env(n, seed=3, **kw)
    gv = SlidingBridgeVectorEnv(num_envs=n, autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    obs = sb.reset()
    gobs, _ = gv.reset(seed=3)
    np.testing.assert_array_equal(obs, gobs)
    rng = np.random.default_rng(0)
    forms = [
        lambda a: a.astype(np.float32).reshape(n, 1),  # what SB3 passes
        lambda a: a,  # float64, flat
        lambda a: [float(x) for x in a],  # a list
        lambda a: np.repeat(a, 2).reshape(n, 2)[:, 0],  # not contiguous
        lambda a: np.asfortranarray(a.reshape(2, 3)),  # Fortran order: read in C order, as reshape(n) reads it
        lambda a: np.asfortranarray(a.astype(np.float32).reshape(3, 2)),
    ]
    ends = {"terminated": 0, "truncated": 0}
    partial = 0  # steps where some rows ended and others did not
    before = None
    for t in range(600):
        a = 0.3 * rng.uniform(-1, 1, n)  # with the 2 cm stroke: about half the episodes terminate
        given = forms[t % len(forms)](a)
        exact = np.asarray(given, dtype=np.float64).reshape(n)  # float32's values, as float64
        sb.step_async(given)
        obs, rew, dones, infos = sb.step_wait()
        gobs, grew, gterm, gtrunc, ginfo = gv.step(exact)
        if before is not None:  # the last step's arrays are SB3's: the step must not write into them
            for x, y in zip(before, kept):
                np.testing.assert_array_equal(x, y)
        before, kept = (obs, rew, dones), (obs.copy(), rew.copy(), dones.copy())
        np.testing.assert_array_equal(obs, gobs)
        assert rew.dtype == np.float32 and dones.dtype == bool
        np.testing.assert_array_equal(rew, grew.astype(np.float32))
        np.testing.assert_array_equal(dones, gterm | gtrunc)
        partial += 0 < dones.sum() < n
        for i in range(n):
            if not dones[i]:
                assert infos[i] == {}
                continue
            ends["terminated" if gterm[i] else "truncated"] += 1
            np.testing.assert_array_equal(infos[i]["terminal_observation"], ginfo["final_obs"][i])
            assert infos[i]["TimeLimit.truncated"] is bool(gtrunc[i] and not gterm[i])
            got, want = infos[i]["episode_metrics"], ginfo["final_info"]["episode_metrics"]
            assert got["steps"] == want["steps"][i] <= (limit or got["steps"])
            assert got["peak_abs_accel_g"] == want["peak_abs_accel_g"][i]
    assert ends["terminated"] >= 2 and ends["truncated"] >= 2 and partial >= 2, (ends, partial)


def test_the_step_names_a_wrong_action_count_and_a_non_finite_action():
    venv = make_vec_env(2, seed=0, **KW)
    venv.reset()
    venv.step_async(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match=r"one value per environment \(2\), got shape \(3,\)"):
        venv.step_wait()
    venv.step_async(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"got shape \(2, 2\)"):
        venv.step_wait()
    venv.step_async(np.array([[1.0], [np.nan]]))
    with pytest.raises(ValueError, match=r"action of environment 1 \(nan\) is not a finite number"):
        venv.step_wait()
    venv.step_async(np.array([-np.inf, 0.0], np.float32))
    with pytest.raises(ValueError, match=r"action of environment 0 \(-inf\) is not a finite number"):
        venv.step_wait()
    # Data not aligned to its type (frombuffer at an odd offset) is read from an aligned copy.
    raw = np.zeros(2 * 8 + 1, np.uint8)
    raw[1:] = np.frombuffer(np.array([0.25, -0.5]).tobytes(), np.uint8)
    odd = np.frombuffer(raw.tobytes(), np.float64, count=2, offset=1)
    assert not odd.flags.aligned
    np.testing.assert_array_equal(venv.venv._batch.check_actions(odd), [0.25, -0.5])
    odd32 = np.frombuffer(b"\0" + np.array([0.25, -0.5], np.float32).tobytes(), np.float32, count=2, offset=1)
    np.testing.assert_array_equal(venv.venv._batch.check_actions(odd32), [0.25, -0.5])
    big_endian = np.array([0.25, -0.5], dtype=">f8")
    np.testing.assert_array_equal(venv.venv._batch.check_actions(big_endian), [0.25, -0.5])
    venv.step_async(["a", "b"])
    with pytest.raises(ValueError, match="could not convert"):
        venv.step_wait()


def test_seed_gives_reproducible_resets():
    a = make_vec_env(3, **KW)
    a.seed(42)
    b = make_vec_env(3, **KW)
    b.seed(42)
    assert np.array_equal(a.reset(), b.reset())
    assert a.reset_infos[0]["pga_g"] == b.reset_infos[0]["pga_g"]


def test_attr_methods():
    venv = make_vec_env(2, **KW)
    assert venv.get_attr("suite_name") == ["custom", "custom"]
    venv.set_attr("pga_range", (0.3, 0.3), indices=[1])
    venv.seed(0)
    venv.reset()
    assert venv.reset_infos[1]["pga_g"] == pytest.approx(0.3)
    assert venv.env_method("episode_info", venv.venv.envs[0].draw_episode(), indices=0)[0]["record"]
    assert venv.env_is_wrapped(object) == [False, False]


@pytest.mark.parametrize("algo", [PPO, SAC, TD3])
def test_sb3_algorithms_train_save_and_load(algo, tmp_path):
    venv = VecMonitor(make_vec_env(2, seed=0, **KW))
    if algo is PPO:
        model = algo("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, device="cpu", seed=0)
        model.learn(256)
    else:
        model = algo("MlpPolicy", VecNormalize(venv), learning_starts=50, device="cpu", seed=0)
        model.learn(120)
    model.save(tmp_path / "m.zip")
    loaded = algo.load(tmp_path / "m.zip", device="cpu")
    obs = venv.reset()
    a, _ = loaded.predict(obs, deterministic=True)
    assert a.shape == (2, 1) and np.isfinite(a).all()


def test_evaluate_an_sb3_model():
    venv = make_vec_env(2, seed=0, **KW)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", seed=0)
    with pytest.warns(UserWarning, match="without VecNormalize"):  # never silently scored on raw observations
        df = isobridge.evaluate(model, suite=SHORT, seeds=[0, 1], env_kwargs={"params": {"tail_s": 0.2}}, progress=False)
    assert len(df) == 4 and (df.controller == "PPO").all()
    # With its VecNormalize attached, the model is scored on normalized observations, as it was trained.
    from stable_baselines3.common.vec_env import VecNormalize

    norm = VecNormalize(make_vec_env(2, seed=0, **KW), norm_reward=False)
    norm.obs_rms.mean[:] = 0.5  # statistics that change the input
    model.set_env(norm)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dn = isobridge.evaluate(model, suite=SHORT, seeds=[0, 1], env_kwargs={"params": {"tail_s": 0.2}}, progress=False)
    assert not np.array_equal(dn.peak_force_n.to_numpy(), df.peak_force_n.to_numpy())
    assert df.peak_abs_accel_g.notna().all() and (df.peak_force_n > 0).any()


def test_the_vec_env_sets_torch_threads_and_the_user_can_override(monkeypatch):
    import torch

    from isobridge.sb3 import make_vec_env

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        make_vec_env(1, suite="artificial")
        assert torch.get_num_threads() == 1  # the engine's workers get the other core
        torch.set_num_threads(2)
        make_vec_env(1, suite="artificial", torch_threads=None)
        assert torch.get_num_threads() == 2
        monkeypatch.setenv("ISOBRIDGE_TORCH_THREADS", "keep")
        make_vec_env(1, suite="artificial")
        assert torch.get_num_threads() == 2
        monkeypatch.setenv("ISOBRIDGE_TORCH_THREADS", "3")
        make_vec_env(1, suite="artificial")
        assert torch.get_num_threads() == 3
        monkeypatch.setenv("ISOBRIDGE_TORCH_THREADS", "lots")
        with pytest.raises(ValueError, match="ISOBRIDGE_TORCH_THREADS"):
            make_vec_env(1, suite="artificial")
    finally:
        torch.set_num_threads(before)
