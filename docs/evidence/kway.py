"""Evidence for docs/interpretation.md: experiment A with k_way = 197 and 238, both models.

Run: ``.venv/bin/python docs/evidence/kway.py``.
"""

from mesc import AutopilotParams
from mesc.experiments import ExperimentSettings, run_a
from mesc.robot import constraint_residual


def main() -> None:
    for model in ("full", "reduced"):
        for k_way in (197.0, 238.0):
            m, res = run_a(ExperimentSettings(model=model, autopilot=AutopilotParams(k_way=k_way)))
            st = res.states()
            speed = (st["vx"][0, -1, 0] ** 2 + st["vy"][0, -1, 0] ** 2) ** 0.5
            print(
                f"{model:8s} k_way={k_way:g}: settling x {m['settling_time_x_s']:.3f} s, "
                f"y {m['settling_time_y_s']:.3f} s, MSE x {m['mse_x']:.3e}, y {m['mse_y']:.3e}, "
                f"final speed / command = {speed / 1.8:.4f}"
            )
            if model == "full" and k_way == 197.0:
                res_c = constraint_residual(res.state[0, :, 0], res.batch.robot.axle_offset)
                print(f"  full model: max |A(q) q_dot| over 200 s = {abs(res_c).max():.2e} m/s")


if __name__ == "__main__":
    main()
