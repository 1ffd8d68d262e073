"""Your own controller: an LQG design in python-control, run in MuJoCo's quarter car.

    python examples/own_controller.py

The plant is exported with the names of the signals the loop measures
(``travel``, ``body_vel``, ...), so the design plugs straight back in.
"""
import control
import numpy as np

from suspension_sim import api

plant = api.plant("thesis-quarter")                        # the thesis active car: the strut carries the load
measured = ["travel", "body_vel"]
G = plant.to_statespace(outputs=measured)                  # inputs [w, u], outputs named as the loop's signals

# LQR on the states (ride and travel), a Kalman filter from the two measured signals
A, B = plant.A, plant.B2
Q = np.diag([1e4, 1e4, 1.0, 10.0])
K, _, _ = control.lqr(A, B, Q, np.array([[1e-6]]))
C = G.C
L, _, _ = control.lqe(A, np.eye(4), C, np.diag([1e-6, 1e-6, 1e-2, 1e-2]), 1e-8 * np.eye(len(measured)))
# observer-based compensator: xh' = (A - B K - L C) xh + L y,  u = -K xh
lqg = control.ss(A - B @ K - L @ C, L, -K, np.zeros((1, len(measured))), inputs=measured, outputs=["u"])

controller = api.lti(lqg, unit="N", sign=1, name="lqg")    # sign +1: a positive u pushes the body up
result = api.run("quarter_step_lqr_20", controller=controller, log="quarter_lqg.mcap")
print(f"linear closed loop checked at {len(result.closed_loop_radii)} points: spectral radius "
      f"<= {max(result.closed_loop_radii):.6f}")
for m in result.metrics[:3]:
    print(f"{m.label:45s} peak body acceleration {m.peak_body_acceleration:6.3f} m/s^2, "
          f"peak travel {m.peak_travel * 1000:5.1f} mm")
print(f"log: {result.log}")
