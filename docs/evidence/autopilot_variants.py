"""Evidence for docs/interpretation.md: readings of eq. (14)-(17) for a moving waypoint.

The paper leaves ``theta_r, v_r, omega_r`` of the waypoint of eq. (19)-(20) unstated.
Three readings, all with ``theta_r = atan2(v_y, v_x)``, ``omega_r = 0`` and k_way = 197,
on the reduced model over the Table III schedule (plain Python, about 10 s):

* ``literal``: ``v_r = |v_cmd|`` in every row of eq. (14)-(17);
* ``point, eq. (14) as printed``: no longitudinal feed-forward (``v_c1 = k1 e1``) and
  eq. (14) with ``v_r = 0`` in its first row (a fixed reference point);
* ``point, carried waypoint`` (mesc's choice): no longitudinal feed-forward and the true
  error rate of a waypoint carried by the robot, ``e_dot = (w e2, -w e1, -w)``.

Run: ``.venv/bin/python docs/evidence/autopilot_variants.py``.
"""

import math

import numpy as np

from mesc.experiments import table_iii
from mesc.metrics import step_response_metrics
from mesc.params import AutopilotParams


def run(variant: str, dt: float = 0.005, duration: float = 200.0):
    # Under the computed torque of eq. (9) the reduced model is v_dot = u (eq. 10-11); the
    # robot's O(a) terms are left out here.
    ap = AutopilotParams()
    schedule = table_iii()
    starts = np.array(schedule.times)
    x = y = th = v = w = 0.0
    n = int(round(duration / dt))
    out = np.zeros((n, 5))
    for k in range(n):
        t = k * dt
        seg = int(np.searchsorted(starts, t + 1e-9, side="right")) - 1
        vx, vy = schedule.velocities[seg]
        vr = math.hypot(vx, vy)
        thr = math.atan2(vy, vx)
        dx, dy = ap.k_way * dt * vx, ap.k_way * dt * vy
        e1 = math.cos(th) * dx + math.sin(th) * dy
        e2 = -math.sin(th) * dx + math.cos(th) * dy
        e3 = math.atan2(math.sin(thr - th), math.cos(thr - th))
        vr1 = vr if variant == "literal" else 0.0
        vc1 = vr1 * math.cos(e3) + ap.k1 * e1
        vc2 = ap.k2 * vr * e2 + ap.k3 * vr * math.sin(e3)
        if variant == "carried":
            ed = (w * e2, -w * e1, -w)
        else:
            ed = (w * e2 - v + vr1 * math.cos(e3), -w * e1 + vr * math.sin(e3), -w)
        vcd1 = ap.k1 * ed[0] - vr1 * math.sin(e3) * ed[2]
        vcd2 = ap.k2 * vr * ed[1] + ap.k3 * vr * math.cos(e3) * ed[2]
        u1 = vcd1 + ap.k4 * (vc1 - v)
        u2 = vcd2 + ap.k4 * (vc2 - w)
        out[k] = (t, math.cos(th) * v, math.sin(th) * v, vx, vy)

        def f(s, u1=u1, u2=u2):
            return np.array([math.cos(s[2]) * s[3], math.sin(s[2]) * s[3], s[4], u1, u2])

        s = np.array([x, y, th, v, w])
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        x, y, th, v, w = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out, starts


def main() -> None:
    for variant, label in (
        ("literal", "literal"),
        ("point14", "point, eq. (14) as printed"),
        ("carried", "point, carried waypoint"),
    ):
        out, starts = run(variant)
        t = out[:, 0]
        mx = step_response_metrics(t, out[:, 1], out[:, 3], starts)
        my = step_response_metrics(t, out[:, 2], out[:, 4], starts)
        ratio = out[int(19.9 / 0.005), 1] / 1.8
        print(
            f"{label:28s} speed/command {ratio:.4f}  settling x {mx['settling_time_s']:.3f} s, y {my['settling_time_s']:.3f} s"
            f"  MSE x {mx['mse']:.3e}, y {my['mse']:.3e}"
        )


if __name__ == "__main__":
    main()
