"""The gymnasium environment: API conformance, determinism, options, errors, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import isobridge
from isobridge import PaperLaw
from isobridge.registry import IDEAL_ACTUATOR
from isobridge.env import NO_RANDOMIZATION, SlidingBridgeEnv

#: A pure transport delay, nothing drawn but the transport delay (over the slow loop's 10 ms computer).
PURE = {"servo_freq_hz": 0.0, "spring_through_actuator": 0.0, "accel_filter_hz": 0.0, "load_cell_filter_hz": 0.0, "control_dt_s": 0.01}


def make(**kw):
    kw.setdefault("suite", "artificial")
    return gym.make(isobridge.ENV_ID, **kw)


def test_registered_and_check_env_passes():
    assert isobridge.ENV_ID in gym.registry
    check_env(make().unwrapped)
    check_env(make(render_mode="rgb_array").unwrapped)


def test_default_suite_is_the_training_split():
    env = gym.make(isobridge.ENV_ID)
    assert env.unwrapped.suite_name == "train"
    assert len(env.unwrapped.motions) == 60 + 24  # FEMA P695 records of nine earthquakes and the synthetic motions
    obs, info = env.reset(seed=0)
    assert info["record"].startswith(("fema:", "synthetic:train:"))
    assert 0.2 <= info["pga_g"] <= 0.6
    assert gym.make(isobridge.ENV_ID, suite="farfield").unwrapped.suite_name == "farfield"  # every other suite by name


def rollout(env, seed, actions=None, n=300):
    obs, info = env.reset(seed=seed)
    traj = [obs]
    rewards = []
    rng = np.random.default_rng(123)
    for k in range(n):
        a = actions[k] if actions is not None else rng.uniform(-1, 1, size=1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        traj.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(traj), np.array(rewards), info


def test_same_seed_same_episode_bit_for_bit():
    p = {"accel_noise_m_s2": 0.05, "disp_noise_m": 1e-4}
    a = rollout(make(params=p), 7)
    b = rollout(make(params=p), 7)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = rollout(make(params=p), 8)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("actuator", ["table", "slow-loop"])
def test_reset_draws_randomization_in_ranges(actuator):
    env = make(actuator=actuator)
    seen = []
    for s in range(300):
        _, info = env.reset(seed=s)
        assert 0.17 <= info["fmax"] <= 0.22
        # The friction at rest, fmax - df, is drawn from the Teflon band: never zero.
        assert 0.01 <= info["fmax"] - info["df"] <= 0.06
        if actuator == "slow-loop":
            assert 0.040 <= info["equivalent_delay_s"] <= 0.056
            assert 0.0 <= info["delay_s"] <= info["equivalent_delay_s"]
            assert 6.5 <= info["servo_freq_hz"] <= 9.5 and 0.75 <= info["servo_damping_ratio"] <= 1.05
        else:  # the table's transport delay and loop; the load cells (most of its 48 ms) are not drawn
            assert 0.0005 <= info["delay_s"] <= 0.002 and 0.045 <= info["equivalent_delay_s"] <= 0.050
            assert 85 <= info["servo_freq_hz"] <= 125 and 0.6 <= info["servo_damping_ratio"] <= 0.8
        assert 0.2 <= info["pga_g"] <= 0.6 + 1e-12
        seen.append((info["record"], info["fmax"], info["delay_s"]))
    assert len(set(seen)) == 300
    fmin = [i["fmax"] - i["df"] for i in (env.reset(seed=s)[1] for s in range(300))]
    assert min(fmin) < 0.015 and max(fmin) > 0.055  # the whole band is used


def test_friction_and_delay_draw_options_are_checked():
    make = lambda **kw: globals()["make"](actuator="slow-loop", **kw)  # noqa: E731  (the identified delay's draws)
    with pytest.raises(ValueError, match="df_range"):
        make(df_range=(0.16, 0.19))  # df could exceed fmax (the old capped draw)
    env = make(df_range=(0.10, 0.12), fmin_range=None)
    _, info = env.reset(seed=0)
    assert 0.10 <= info["df"] <= 0.12
    with pytest.raises(ValueError, match="either `delay_range_s`"):
        make(delay_range_s=(0.04, 0.05))
    env = make(delay_range_s=(0.04, 0.05), equivalent_delay_range_s=None, params=PURE)
    _, info = env.reset(seed=0)
    assert 0.04 <= info["delay_s"] <= 0.05 and info["equivalent_delay_s"] == pytest.approx(info["delay_s"] + 0.005, abs=1e-4)
    with pytest.raises(ValueError, match="equivalent_delay_range_s"):
        make(equivalent_delay_range_s=(0.01, 0.02))  # shorter than the servo loop alone
    with pytest.raises(ValueError, match="servo_freq_range_hz"):
        make(servo_freq_range_hz=(0.0, 9.0))  # 0 would switch the loop off mid-range
    with pytest.raises(ValueError, match="fmax = 0.005 is below the friction at rest"):
        make().reset(seed=0, options={"fmax": 0.005})  # below the whole 0.01-0.06 band
    # The servo loop stays off when the params turn it off (the ranges are not applied).
    _, info = make(params=PURE).reset(seed=0)
    assert info["servo_freq_hz"] == 0.0


def test_reset_options_fix_everything():
    # A 48 ms transport delay on top of the servo loop is beyond the draws' 56 ms: the observation's bound must cover it.
    with pytest.raises(ValueError, match="beyond this env's observation bound.*max_delay_s"):
        make().reset(seed=3, options={"delay_s": 0.048})
    env = make(max_delay_s=0.1)
    _, info = env.reset(seed=3, options={"record": 2, "pga_g": 0.4, "fmax": 0.2, "df": 0.18, "delay_s": 0.048, "tail_s": 1.0})
    assert info["record"] == env.unwrapped.motions[2].name
    assert info["pga_g"] == pytest.approx(0.4)
    assert (info["fmax"], info["df"], info["delay_s"]) == (0.2, 0.18, 0.048)
    with pytest.raises(ValueError, match="unknown reset option `nope`"):
        env.reset(options={"nope": 1})
    with pytest.raises(ValueError, match="delay_s"):
        env.reset(options={"delay_s": -1})
    with pytest.raises(ValueError, match="index out of range"):
        env.reset(options={"record": 99})


def test_observation_is_markov_in_the_delay_line():
    env = make(delay_range_s=(0.048, 0.048), equivalent_delay_range_s=None, params=PURE)
    assert env.observation_space.shape == (6 + 5,)
    env.reset(seed=0, options={"pga_g": 0.3})
    cmds = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6]
    for c in cmds:
        obs, *_ = env.step(np.array([c], np.float32))
    # Most recent first, the last five commands.
    np.testing.assert_allclose(obs[6:], cmds[::-1][:5], rtol=0, atol=1e-7)
    assert obs[5] == pytest.approx(0.53)  # the equivalent delay: 48 ms + half the 10 ms hold


def test_truncation_at_record_plus_tail_and_metrics_in_info():
    env = make(params={"tail_s": 2.0})
    assert env.unwrapped.base_params["control_dt_s"] == 0.005
    obs, info = env.reset(seed=0)
    n = 0
    while True:
        obs, r, term, trunc, info = env.step(np.zeros(1, np.float32))
        n += 1
        assert np.isfinite(obs).all() and np.isfinite(r)
        if term or trunc:
            break
    assert trunc and not term
    assert n == round((20.0 + 2.0) / 0.005)
    m = info["episode_metrics"]
    assert m["energy_balance_error"] < 0.01
    assert m["peak_abs_accel_g"] > 0


def test_stroke_termination_is_penalized_and_finite():
    env = make(params={"stroke_limit_m": 0.005}, pga_g=0.6, stop_at_stroke=True)
    env.reset(seed=1)
    while True:
        obs, r, term, trunc, info = env.step(np.ones(1, np.float32))
        if term or trunc:
            break
    assert term and info["stroke_exceeded"]
    assert r < -100  # the remaining-steps penalty
    assert np.isfinite(obs).all()


def test_stop_at_stroke_off_keeps_the_episode_and_the_flag():
    env = make(params={"stroke_limit_m": 0.005, "tail_s": 0.0}, pga_g=0.6)  # off by default: the deck strikes its stop and goes on
    env.reset(seed=1)
    seen = False
    while True:
        obs, r, term, trunc, info = env.step(np.ones(1, np.float32))
        seen |= bool(info["stroke_exceeded"])
        if term or trunc:
            break
    assert seen and trunc and not term
    assert info["episode_metrics"]["stroke_exceeded"] and np.isfinite(obs).all()
    with pytest.raises(ValueError, match="stop_at_stroke"):
        make(stop_at_stroke="no")


def test_n_pending_is_settable_and_checked():
    env = make(n_pending=9)
    assert env.observation_space.shape == (15,)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (15,)
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="n_pending"):
            make(n_pending=bad)


def test_reward_weights_reject_unknown_and_bad_values():
    with pytest.raises(ValueError, match="unknown reward weight `peak`"):
        make(reward_weights={"peak": 1.0})
    # Refused when the env is made, naming the field, not at the first reset.
    with pytest.raises(ValueError, match="accel_high_power"):
        make(reward_weights={"accel_high_power": 0.0})
    for bad in (np.nan, np.inf, "1", True):
        with pytest.raises(ValueError, match="reward weight `accel` must be a finite number"):
            make(reward_weights={"accel": bad})


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not a finite number"):
        env.step(np.array([bad], np.float32))


def test_out_of_range_action_is_clipped():
    env = make(**NO_RANDOMIZATION, params=IDEAL_ACTUATOR)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0], np.float32))
    assert info["control_force_n"] == pytest.approx(isobridge.default_params()["force_limit_n"])


def test_bad_constructor_arguments_name_the_problem():
    with pytest.raises(ValueError, match="weight_n"):
        make(params={"weight_n": -1.0})
    with pytest.raises(ValueError, match="pga_g"):
        make(pga_g=(0.5, 0.1))
    with pytest.raises(ValueError, match="unknown reward weight"):
        make(reward_weights={"speed": 1.0})
    with pytest.raises(ValueError, match="suite"):
        make(suite="moon")


def test_reward_is_minus_paper_cost():
    # Delay 0, passive action 0: reward = -(w_a (a/g)^2 + w_d (x/stroke)^2) averaged over the period.
    env = make(reward_weights={"accel": 1.0, "disp": 0.0, "force": 0.0}, **NO_RANDOMIZATION, params=IDEAL_ACTUATOR)
    env.reset(seed=0, options={"pga_g": 0.4})
    rs, peaks = [], []
    for _ in range(500):
        _, r, *_rest, info = env.step(np.zeros(1, np.float32))
        rs.append(-r)
        peaks.append(abs(info["abs_accel_m_s2"]) / 9.80665)
    assert min(rs) >= 0
    assert max(rs) <= max(peaks) ** 2 * 1.5 + 1e-6


def test_paper_law_policy_uses_the_paper_gain():
    pol = PaperLaw(100.62)
    assert pol.gain_kg == pytest.approx(1360.7, abs=0.5)
    obs = np.zeros((3, 11), np.float32)
    obs[:, 0] = [0.1, -0.2, 0.0]
    a, _ = pol.predict(obs)
    lim = isobridge.default_params()["force_limit_n"]
    np.testing.assert_allclose(a[:, 0], -1360.7 * 9.80665 * obs[:, 0] / lim, rtol=1e-3)


def _deck_centre_px(img):
    from isobridge.render import DECK, Y_DECK

    row = img[Y_DECK + 5, :, :]
    cols = np.flatnonzero((row == DECK).all(axis=1))
    return (cols.min() + cols.max() + 1) / 2 - 0.5


def test_render_draws_the_bridge_to_scale_beside_its_histories():
    from isobridge.render import HEIGHT, RED, WIDTH, Y_DECK

    env = make(render_mode="rgb_array")
    before = env.unwrapped.render()  # before any reset: the empty schematic
    assert before.shape == (HEIGHT, WIDTH, 3)
    env.reset(seed=0, options={"record": 1})
    stroke = env.unwrapped.base_params["stroke_limit_m"]
    at_rest = env.render()
    assert abs(_deck_centre_px(at_rest) - WIDTH / 2) <= 0.5
    info = {}
    for _ in range(30):  # push the deck with the actuator
        *_, term, trunc, info = env.step(np.full(1, 0.4, np.float32))
        assert not (term or trunc)
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (HEIGHT, WIDTH, 3)
    x = info["rel_disp_m"]
    assert abs(x) > 0.005
    assert _deck_centre_px(img) == pytest.approx(WIDTH / 2 + x * 200 / stroke, abs=1.0)  # to scale: the stroke is 200 px
    for sx in (WIDTH // 2 - 200, WIDTH // 2 + 200):  # the stroke limit's marks
        assert (img[Y_DECK - 30:Y_DECK + 40, sx] == RED).all(axis=1).any()
    assert (img[200:460] != at_rest[200:460]).any()  # the histories grew
    other = make(render_mode="rgb_array")
    other.reset(seed=0, options={"record": 2})
    assert (other.render()[:24] != at_rest[:24]).any()  # the title names the record


def test_vector_env_renders_its_first_row_like_the_single_env():
    v = gym.make_vec(isobridge.ENV_ID, num_envs=3, render_mode="rgb_array", suite="artificial")
    e = make(render_mode="rgb_array")
    v.reset(seed=4)
    e.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(40):
        a = rng.uniform(-0.3, 0.3, (3, 1)).astype(np.float32)
        v.step(a)
        e.step(a[0])
    np.testing.assert_array_equal(v.render(), e.render())
    assert v.unwrapped._batch.history(1) is None  # only the rendered row keeps its histories
    frames = gym.wrappers.RenderCollection(make(render_mode="rgb_array"))
    frames.reset(seed=0)
    for _ in range(5):
        frames.step(np.zeros(1, np.float32))
    assert len(frames.render()) == 6 and frames.metadata["render_fps"] == 100


def test_inloop_paper_law_in_env_matches_simulate():
    for params in ({"tail_s": 1.0}, {"tail_s": 1.0, "delay_s": 0.048, **PURE}, {"tail_s": 1.0, "accel_filter_hz": 20.0}):
        env = make(inloop_q22=100.62, **NO_RANDOMIZATION, params=params)
        env.reset(seed=0, options={"record": 0, "pga_g": 0.416})
        while True:
            *_, term, trunc, info = env.step(np.zeros(1, np.float32))
            if term or trunc:
                break
        ref = isobridge.simulate(env.unwrapped.motions[0], "paper", pga_g=0.416, params=params)
        for k in ("peak_abs_accel_g", "peak_rel_disp_m", "peak_abs_accel_measured_g", "tail_rms_abs_accel_g"):
            assert info["episode_metrics"][k] == ref[k], (params, k)


def test_the_draw_schema_is_the_one_definition():
    import inspect

    from isobridge.draws import DEFAULT_RANGES, DRAWS, NO_RANDOMIZATION, PRESET, actuator_ranges, describe
    from isobridge.params import DEFAULT_ACTUATOR

    sig = inspect.signature(SlidingBridgeEnv.__init__).parameters
    for d in DRAWS:  # every draw is an env argument, its default the schema's (the actuator's draws: its preset's)
        assert sig[d.arg].default == DEFAULT_RANGES[d.arg] == (PRESET if d.per_actuator else d.default), d.arg
    assert set(NO_RANDOMIZATION) == {d.arg for d in DRAWS} - {"pga_g", "scale"}
    env = make(**NO_RANDOMIZATION, pga_g=0.3)
    keys = ("fmax", "df", "delay_s", "servo_freq_hz", "servo_damping_ratio")
    first = env.reset(seed=0)[1]
    for s in (1, 2, 3):  # nothing but the record drawn
        info = env.reset(seed=s)[1]
        assert all(info[k] == first[k] for k in keys)
    assert "0.5-2 ms" in describe() and "0.01-0.06" in describe() and describe({"fmax_range": None}).count("fmax (measured)") == 0
    assert "40-56 ms" in describe(actuator="slow-loop")
    assert DEFAULT_RANGES["equivalent_delay_range_s"] == PRESET and actuator_ranges(DEFAULT_ACTUATOR)["delay_range_s"] == (0.0005, 0.002)
    assert actuator_ranges("slow-loop")["equivalent_delay_range_s"] == (0.040, 0.056)


def test_the_inloop_controller_crosses_as_its_serde_enum():
    import json

    from isobridge import _core

    assert json.loads(_core.paper_controller_json(0.0, 1.0, 22241.1)) == {"kind": "passive"}
    c = json.loads(_core.paper_controller_json(100.62, 1.0, 22241.1))
    assert c["kind"] == "accel_feedback" and c["gain_kg"] == pytest.approx(1360.7, abs=0.5)
    m = isobridge.artificial(0)
    p = json.dumps(isobridge.default_params())
    cfg = _core.default_config_json()
    for bad, needle in (('{"kind": "magic"}', "controller"), ('{"kind": "accel_feedback", "gain_kg": -1}', "gain_kg"), ("[", "controller")):
        with pytest.raises(ValueError, match=needle):
            _core.Episode(p, m.record, bad, cfg, 0)
