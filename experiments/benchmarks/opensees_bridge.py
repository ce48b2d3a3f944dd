"""The structural engineer's alternative: the passive sliding bridge in OpenSees (openseespy).

Run by ``bench_accuracy.py`` in an environment of its own (openseespy needs Python >= 3.12; the
project runs on 3.11): it reads a job as JSON on stdin and prints the metrics as JSON on stdout.

The job: ``params`` (isobridge's parameter names and values, SI), ``motions`` (each ``name``,
``dt`` and ``accel`` in m/s^2, already scaled), ``steps`` (the analysis steps, s), ``forms``.

Two forms of the same deck (mass ``W / g``, the recentering spring ``k`` and the damper ``c`` on a
``zeroLength`` beside the bearing, the incline's pull ``-W sin(theta)`` as a constant load, the
table's motion as a ``UniformExcitation``, Newmark's average acceleration with Newton iterations):

``boucwen``: the bearing is a ``zeroLength`` with a ``BoucWen`` material at Wen's parameters (n = 2,
A = 1; OpenSees' ``gamma`` and ``beta`` are eq. (3)'s beta and gamma over ``Y^2``, because its
hysteretic variable has displacement units, ``z = Y y``), and its ``ko = mu(v) N / Y`` is set
before each step from the velocity at the step's start, so the force is ``mu(v) N y``: the same
model as isobridge's, the friction coefficient lagging by one step.

``flatslider``: OpenSees' own ``flatSliderBearing`` with ``frictionModel VelDependent`` (``mu =
fmax - df exp(-a |v|)``) under the deck's weight: a different model of the same bearing, elastic
with one initial stiffness (Wen's at rest, ``(fmax - df) N / Y``) until it slides, where Wen's
loop is smooth.

The metrics are isobridge's: the peak |z''| over every step, the RMS of z'' over the record
(the tail excluded), the peak |x|; each episode is the record then ``tail_s`` of free vibration.
CPU seconds are the process's own (``time.process_time``) per episode.
"""

from __future__ import annotations

import json
import math
import sys
import time

import openseespy.opensees as ops

G = 9.80665


def episode(form: str, p: dict, motion: dict, dt: float) -> dict:
    ops.wipe()
    ops.logFile("/dev/null", "-noEcho")
    m = p["weight_n"] / G
    w = 2 * math.pi / p["period_s"]
    k, c = m * w * w, 2 * p["damping_ratio"] * w * m
    th = math.radians(p["incline_deg"])
    normal, pull = p["weight_n"] * math.cos(th), -p["weight_n"] * math.sin(th)
    fmax, df, a, Y = p["fmax"], p["df"], p["friction_rate_s_per_m"], p["wen_y_m"]
    flat = form == "flatslider"
    if flat:
        ops.model("basic", "-ndm", 2, "-ndf", 3)
        ops.node(1, 0.0, 0.0)
        ops.node(2, 0.0, 0.0)
        ops.fix(1, 1, 1, 1)
        ops.fix(2, 0, 0, 1)
        ops.mass(2, m, m, 0.0)
        ops.frictionModel("VelDependent", 1, fmax - df, fmax, a)
        ops.uniaxialMaterial("Elastic", 1, 1e3 * normal / Y)  # axial: stiff
        ops.uniaxialMaterial("Elastic", 2, 1.0)  # moment: the rotation is fixed
        ops.element("flatSliderBearing", 1, 1, 2, 1, (fmax - df) * normal / Y, "-P", 1, "-Mz", 2, "-orient", 0.0, 1.0, 0.0, -1.0, 0.0, 0.0)
        ops.uniaxialMaterial("Elastic", 3, k, c)
        ops.element("zeroLength", 2, 1, 2, "-mat", 3, "-dir", 1)
        # The weight (and the incline's pull) first, statically; then held.
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        ops.load(2, pull, -p["weight_n"], 0.0)
    else:
        ops.model("basic", "-ndm", 1, "-ndf", 1)
        ops.node(1, 0.0)
        ops.node(2, 0.0)
        ops.fix(1, 1)
        ops.mass(2, m)
        y2 = Y * Y
        ops.uniaxialMaterial("BoucWen", 1, 0.0, (fmax - df) * normal / Y, 2.0, p["wen_beta"] / y2, p["wen_gamma"] / y2, 1.0, 0.0, 0.0, 0.0)
        ops.element("zeroLength", 1, 1, 2, "-mat", 1, "-dir", 1)
        ops.parameter(1, "element", 1, "ko")
        ops.uniaxialMaterial("Elastic", 2, k, c)
        ops.element("zeroLength", 2, 1, 2, "-mat", 2, "-dir", 1)
        ops.timeSeries("Constant", 1)
        ops.pattern("Plain", 1, 1)
        ops.load(2, pull)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.test("NormDispIncr", 1e-12, 50)
    ops.algorithm("Newton")
    if flat:
        ops.integrator("LoadControl", 1.0)
        ops.analysis("Static")
        if ops.analyze(1) != 0:
            raise RuntimeError("flatSliderBearing: the static weight step did not converge")
        ops.loadConst("-time", 0.0)
        ops.wipeAnalysis()
        ops.constraints("Plain")
        ops.numberer("Plain")
        ops.system("FullGeneral")
        ops.test("NormDispIncr", 1e-12, 50)
        ops.algorithm("Newton")
    # As isobridge reads a record: linear between samples, to zero one sample after the last.
    accel = [*motion["accel"], 0.0]
    n_rec = len(accel) - 1
    duration = n_rec * motion["dt"]
    ops.timeSeries("Path", 2, "-dt", motion["dt"], "-values", *accel)
    ops.pattern("UniformExcitation", 2, 1, "-accel", 2)
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    steps = int(round((duration + p["tail_s"]) / dt))
    n_rec_steps = int(duration / dt + 1e-9)

    def ground(t: float) -> float:
        i = t / motion["dt"]
        j = int(i)
        if j >= n_rec:
            return 0.0
        f = i - j
        return accel[j] * (1 - f) + accel[j + 1] * f

    peak_a = peak_x = 0.0
    sum_a2 = 0.0
    t0 = time.process_time()
    for i in range(steps):
        if not flat:
            v = ops.nodeVel(2, 1)
            ops.updateParameter(1, (fmax - df * math.exp(-a * abs(v))) * normal / Y)
        if ops.analyze(1, dt) != 0:
            raise RuntimeError(f"{form}: step {i} at dt {dt} did not converge")
        t = (i + 1) * dt
        z = ops.nodeAccel(2, 1) + ground(t)
        x = ops.nodeDisp(2, 1)
        peak_a, peak_x = max(peak_a, abs(z)), max(peak_x, abs(x))
        if i + 1 <= n_rec_steps:
            sum_a2 += z * z
    cpu = time.process_time() - t0
    return {"peak_abs_accel": peak_a, "rms_abs_accel": math.sqrt(sum_a2 / max(n_rec_steps, 1)), "peak_rel_disp": peak_x,
            "cpu_s": cpu, "bridge_s": steps * dt}


def main() -> None:
    job = json.load(sys.stdin)
    out = []
    for form in job["forms"]:
        for dt in job["steps"]:
            for mo in job["motions"]:
                r = episode(form, job["params"], mo, dt)
                out.append({"form": form, "dt": dt, "motion": mo["name"], **r})
                print(json.dumps(out[-1]), file=sys.stderr)
    ops.wipe()
    json.dump({"opensees": ops.version(), "python": sys.version.split()[0], "rows": out}, sys.stdout)


if __name__ == "__main__":
    main()
