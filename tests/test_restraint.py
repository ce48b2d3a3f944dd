"""The displacement restraint through the Python front: episodes run to their end, the stop's energy
and contacts are reported, failure never scores better than success, and the admissibility rule
counts the stop."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import isobridge
from isobridge.benchmark import admissible, objective, score


class Push:
    """Push the deck towards its stop: a constant 0.3 of the force limit."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.full((len(obs), 1), 0.3, np.float32)


def test_the_stop_holds_the_deck_and_the_episode_goes_on():
    env = gym.make("isobridge/SlidingBridge-v1", pga_g=0.5)
    env.reset(seed=3, options={"record": 0})
    steps, info, contacts = 0, {}, False
    while True:
        _, reward, terminated, truncated, info = env.step(np.array([0.6], np.float32))
        steps += 1
        assert math.isfinite(reward)
        contacts |= bool(info["stroke_exceeded"])
        if terminated or truncated:
            break
    assert truncated and not terminated, "the episode runs to its end"
    m = info["episode_metrics"]
    assert contacts and m["stop_contacts"] >= 1 and m["energy_restraint_j"] > 0
    assert m["peak_rel_disp_m"] < env.unwrapped.base_params["stroke_limit_m"] + 0.01
    assert m["energy_balance_error"] < 1e-5
    assert steps == env.unwrapped._episode.n_steps
    # Ending at the stroke stays available for training, and is refused where episodes are scored.
    env = gym.make("isobridge/SlidingBridge-v1", pga_g=0.5, stop_at_stroke=True)
    env.reset(seed=3, options={"record": 0})
    while True:
        *_, terminated, truncated, info = env.step(np.array([0.6], np.float32))
        if terminated or truncated:
            break
    assert terminated and info["stroke_exceeded"]
    with pytest.raises(ValueError, match="stop_at_stroke"):
        isobridge.evaluate("passive", suite="validation", env_kwargs={"stop_at_stroke": True}, progress=False)


@pytest.fixture(scope="module")
def push_and_predictor():
    kw = dict(split="validation", seeds=[0], progress=False)
    return isobridge.bench(Push(), **kw), isobridge.bench("predictor", **kw), isobridge.bench("passive", **kw)


def test_pushing_into_the_stop_scores_worse_than_doing_nothing(push_and_predictor):
    push, predictor, passive = push_and_predictor
    assert push["j1"] >= 1.0, push["j1"]
    assert not push["admissible"]
    assert push["stroke_exceeded"] >= 1 and push["stop_engagements"] >= push["stroke_exceeded"]
    assert passive["stroke_exceeded"] == 0 and push["passive_stroke_exceeded"] == 0
    assert objective(push) > objective(predictor) and objective(push) > objective(passive)
    # Every episode ran to its end: the same steps as the passive system's, episode by episode.
    t = push.episodes_table.set_index(["record", "seed"]).steps
    p = passive.episodes_table.set_index(["record", "seed"]).steps
    assert (t.sort_index() == p.sort_index()).all()
    # Per episode too: an episode that struck the stop never scores better than passive.
    struck = push.episodes_table[push.episodes_table.stroke_exceeded]
    assert (struck.J1 > 1.0).all(), struck[["record", "J1"]]


def test_admissibility_counts_stop_engagements_against_passive():
    def table(disp, stops, diverged=None):
        n = len(disp)
        return pd.DataFrame({"record": [f"r{i}" for i in range(n)], "seed": 0, "peak_abs_accel_g": 0.2, "rms_abs_accel_g": 0.05,
                             "peak_rel_disp_m": disp, "stroke_exceeded": stops, "stop_contacts": [int(s) for s in stops],
                             "diverged": diverged or [False] * n})
    passive = table([0.02, 0.03, 0.04], [False, False, False])
    low = table([0.05, 0.06, 0.07], [False, False, False])
    ok = table([0.02, 0.02, 0.02], [False, False, False])
    assert admissible(ok, 0.06, passive) and score(ok, passive, low)["admissible"]
    # Within the displacement limit on average, but one episode struck the stop: not admissible.
    hit = table([0.01, 0.01, 0.31], [False, False, True])
    assert float(hit.peak_rel_disp_m.mean()) < 0.2
    s = score(hit, passive, low)
    assert not s["admissible"] and s["stroke_exceeded"] == 1 and s["stop_engagements"] == 1
    # Where the passive system itself strikes the stop as often, the controller is not blamed for it.
    passive_hit = table([0.02, 0.03, 0.31], [False, False, True])
    assert admissible(hit, 0.2, passive_hit)
    # A diverged episode is never admissible.
    assert not admissible(table([0.02, 0.02, 0.02], [False, False, False], [False, True, False]), 0.06, passive)
    assert objective(s) > 10.0


def test_bench_table_reports_the_stop(push_and_predictor):
    from isobridge.benchmark import table

    push, predictor, passive = push_and_predictor
    text = table([dict(predictor), dict(push), dict(passive)])
    assert "stop struck" in text and "Admissible" in text
    row = next(line for line in text.splitlines() if "| Push |" in line)
    assert f"| {push['stroke_exceeded']} / {push['stop_engagements']} |" in row and "| no |" in row
