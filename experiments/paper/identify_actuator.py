"""Identify the actuator's delay as the paper did: white-noise commands, the force they produce.

The env is driven through its gymnasium API, one command per control period, with band-limited
(0-20 Hz) Gaussian white-noise commands, the table at rest. The load cells' force (observation 4, as
the load cells read it: through their filter where the actuator has one)
and the command that reached the actuator (the action plus, when the spring is virtual, the
virtual spring's ``-k x`` that the computer adds) give the H1 estimate of the force/command
frequency response (Welch, 10.24 s segments). The equivalent delay is minus the slope of its
unwrapped phase against angular frequency over 0.5-5 Hz (least squares with an intercept): the
number the paper reports as "48 ms, measured in the white-noise tests".

Writes ``experiments/results/paper/identify_actuator.{md,csv,png}``. Usage:
    python experiments/paper/identify_actuator.py [--set NAME=VALUE ...] [--seconds 300] [--json]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any, Mapping

import gymnasium as gym
import numpy as np
from scipy import signal

import isobridge
from isobridge.env import NO_RANDOMIZATION, equivalent_delay_s
from isobridge.params import ACTUATORS, G, actuator_fields, make_params

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import ROOT  # noqa: E402

BAND_HZ = (0.5, 5.0)
NOISE_STD = 0.08  # of the force limit: small-signal, far from the limit
NOISE_CUTOFF_HZ = 20.0


def identify(params: Mapping[str, float] | None = None, seconds: float = 300.0, seed: int = 0, std: float = NOISE_STD) -> dict[str, Any]:
    """Run the white-noise test (commands of std ``std`` of the force limit) on the env with
    ``params``; returns the identified delay (s), the model's equivalent delay, and the frequency
    response (frequency, gain, phase, coherence)."""
    p = make_params(params)
    dt = p["control_dt_s"]
    n = int(round(seconds / dt))
    quiet = isobridge.Motion("quiet table", dt, np.zeros(n + 1))
    env = gym.make("isobridge/SlidingBridge-v1", suite=[quiet], pga_g=None, params=dict(p, tail_s=0.0), stop_at_stroke=False,
                   **NO_RANDOMIZATION)
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, NOISE_CUTOFF_HZ, fs=1.0 / dt, output="sos")
    actions = signal.sosfilt(sos, rng.standard_normal(n))
    actions *= std / actions.std()
    obs, _ = env.reset(seed=seed)
    limit, stroke = p["force_limit_n"], p["stroke_limit_m"]
    k_virtual = (p["weight_n"] / G) * (2 * math.pi / p["period_s"]) ** 2 if p["spring_through_actuator"] == 1 else 0.0
    command = np.zeros(n)
    force = np.zeros(n)
    for i in range(n):
        # Paired at the command's instant: the force the load cells read then, and what the computer sends.
        force[i] = obs[4] * limit
        command[i] = actions[i] * limit - k_virtual * obs[1] * stroke
        obs, _, terminated, truncated, _ = env.step(np.array([actions[i]], dtype=np.float32))
        if terminated or truncated:
            raise RuntimeError(f"the white-noise test ended early at step {i} (terminated={terminated})")
    env.close()
    nper = int(round(10.24 / dt))
    f, pxx = signal.welch(command, fs=1.0 / dt, nperseg=nper)
    _, pxy = signal.csd(command, force, fs=1.0 / dt, nperseg=nper)
    _, coh = signal.coherence(command, force, fs=1.0 / dt, nperseg=nper)
    h1 = pxy / pxx
    phase = np.unwrap(np.angle(h1))
    band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
    w = 2 * math.pi * f[band]
    slope, intercept = np.polyfit(w, phase[band], 1)
    return {"identified_delay_s": float(-slope), "phase_intercept_rad": float(intercept), "model_equivalent_delay_s": equivalent_delay_s(p),
            "transport_delay_s": p["delay_s"], "servo_freq_hz": p["servo_freq_hz"], "servo_damping_ratio": p["servo_damping_ratio"],
            "actuator_lag_s": p["actuator_lag_s"], "spring_through_actuator": p["spring_through_actuator"],
            "load_cell_filter_hz": p["load_cell_filter_hz"], "valve_overlap_n": p["valve_overlap_n"], "control_dt_s": dt,
            "frequency_hz": f, "gain": np.abs(h1), "phase_rad": phase, "coherence": coh, "seconds": seconds}


VARIANTS = {
    **{f"`{name}` preset": actuator_fields(name) for name in ACTUATORS if name != "ideal"},
    "18 ms delay + 30 ms lag": {**actuator_fields("pure-delay"), "delay_s": 0.018, "actuator_lag_s": 0.030},
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable): one run of these params")
    ap.add_argument("--seconds", type=float, default=300.0, help="length of the white-noise test, s (default 300)")
    ap.add_argument("--json", action="store_true", help="print the identified delays as JSON")
    ap.add_argument("--out", default=str(ROOT / "experiments/results/paper"))
    args = ap.parse_args(argv)
    if not (math.isfinite(args.seconds) and args.seconds >= 30):
        ap.error(f"--seconds must be >= 30 (10.24 s segments), got {args.seconds}")
    variants: dict[str, dict[str, float]] = dict(VARIANTS)
    if args.set:
        over: dict[str, float] = {}
        for item in args.set:
            name, eq, value = item.partition("=")
            if not eq:
                ap.error(f"--set expects NAME=VALUE, got {item!r}")
            try:
                over[name] = float(value)
            except ValueError:
                ap.error(f"--set {name}: {value!r} is not a number")
        variants = {"given parameters": over}
    try:
        results = {name: identify(v, args.seconds) for name, v in variants.items()}
    except ValueError as e:
        print(f"identify_actuator: error: {e}", file=sys.stderr)
        return 2
    summary = {name: {k: v for k, v in r.items() if not isinstance(v, np.ndarray)} for name, r in results.items()}
    if args.json:
        print(json.dumps(summary, indent=2))
    if args.set:
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "identify_actuator.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["actuator", "frequency_hz", "gain", "phase_rad", "coherence"])
        for name, r in results.items():
            sel = (r["frequency_hz"] > 0) & (r["frequency_hz"] <= 20)
            for row in zip(r["frequency_hz"][sel], r["gain"][sel], r["phase_rad"][sel], r["coherence"][sel]):
                wr.writerow([name, *(f"{x:.6g}" for x in row)])
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for name, r in results.items():
        sel = (r["frequency_hz"] > 0.1) & (r["frequency_hz"] <= 20)
        fq = r["frequency_hz"][sel]
        a1.plot(fq, r["gain"][sel], lw=1.2, label=name)
        line, = a2.plot(fq, np.degrees(r["phase_rad"][sel]), lw=1.2, label=f"{name}: {1000 * r['identified_delay_s']:.1f} ms")
        a2.plot(fq, np.degrees(r["phase_intercept_rad"] - 2 * math.pi * fq * r["identified_delay_s"]), ls=":", color=line.get_color(), lw=1)
    for ax in (a1, a2):
        ax.axvspan(*BAND_HZ, color="0.92", zorder=0)
    a1.set_ylabel("|force / command| (dimensionless)")
    a2.set_ylabel("phase (deg)")
    a2.set_xlabel("frequency (Hz)")
    a2.legend(fontsize=7, title="identified delay (phase slope, 0.5-5 Hz, shaded)", title_fontsize=7)
    a1.legend(fontsize=7)
    fig.suptitle("White-noise identification of the actuator through the gym API")
    fig.tight_layout()
    fig.savefig(out / "identify_actuator.png", dpi=120)
    plt.close(fig)
    lines = ["# White-noise identification of the actuator", "",
             f"Generated by `experiments/paper/identify_actuator.py`: {args.seconds:.0f} s of band-limited (0-{NOISE_CUTOFF_HZ:g} Hz) white-noise "
             f"commands (std {NOISE_STD:g} of the force limit) through the gymnasium API, the table at rest; H1 estimate of force / command "
             f"(Welch, 10.24 s segments); delay = minus the phase slope over {BAND_HZ[0]}-{BAND_HZ[1]} Hz. The paper measured 48 ms this way.", "",
             "| actuator | computer (ms) | transport delay (ms) | servo (Hz, damping) | lag (ms) | load cells (Hz) | identified delay (ms) | model's equivalent delay (ms) | gain at 1 / 5 Hz | coherence 0.5-5 Hz (min) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        f = r["frequency_hz"]
        g_at = lambda x: float(np.interp(x, f, r["gain"]))  # noqa: E731
        band = (f >= BAND_HZ[0]) & (f <= BAND_HZ[1])
        servo = f"{r['servo_freq_hz']:g}, {r['servo_damping_ratio']:g}" if r["servo_freq_hz"] > 0 else "none"
        lc = f"{r['load_cell_filter_hz']:g}" if r["load_cell_filter_hz"] > 0 else "none"
        lines.append(f"| {name} | {1000 * r['control_dt_s']:g} | {1000 * r['transport_delay_s']:.1f} | {servo} | {1000 * r['actuator_lag_s']:.0f} | {lc} | "
                     f"{1000 * r['identified_delay_s']:.1f} | "
                     f"{1000 * r['model_equivalent_delay_s']:.1f} | {g_at(1.0):.3f} / {g_at(5.0):.3f} | {r['coherence'][band].min():.3f} |")
    lines += ["", "The model's equivalent delay (`isobridge.env.equivalent_delay_s`) is the same phase slope of the closed-form response, with "
              "the hold's average delay of half a control period. Sampled at the control instants, a pure delay is a whole number of periods: "
              "the identification then sees ceil(delay / period) periods (50 ms for 48 ms), while a smooth actuator's response is "
              "identified as its continuous phase.", ""]
    (out / "identify_actuator.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
