"""Writes bench_stair.csv and bench_stair.calibration.csv: a rig log as a data-acquisition
program writes one (comment lines, a blank line, spaces after the commas, CRLF line ends,
fixed decimals), for the tests of the rig-log reader (tests/it/identify.rs, replay.rs).

The damper of the thesis bench (joint output_shaft, far end held by the gage) under a stair
of 0, 4, 7 and 10 V, 0.25 s each, sampled at 2 kHz: the damper speed reaches each plateau
(0.6, 1.8, 3.0 rad/s) with a 30 ms lag, its torque is B_step * omega with B_step from the
thesis's Table 2 for B1H (7.90, 5.38, 4.45 mN.m.s/rad), and the gage reports that torque as
a voltage through the calibration table written beside the log (torque = 0.02 v + 0.001 v^2
at 0, 0.5, ..., 5 V, linear in between). Run: python3 make_bench_stair.py
"""

DT = 5e-4
HOLD = 500
LEVELS = [0.0, 4.0, 7.0, 10.0]
SPEEDS = [0.6, 1.8, 3.0]
B = [7.90e-3, 5.38e-3, 4.45e-3]
CAL = [(0.5 * i, 0.02 * 0.5 * i + 0.001 * (0.5 * i) ** 2) for i in range(11)]


def gage_v(tau):
    """The voltage the calibration table turns into `tau` (inverse of its linear pieces)."""
    for (v0, t0), (v1, t1) in zip(CAL, CAL[1:]):
        if tau <= t1:
            return v0 + (tau - t0) * (v1 - v0) / (t1 - t0)
    raise ValueError(tau)


def main():
    rows = [
        "# thesis damper bench, B1H, far end held by the torque gage",
        "# sampled at 2 kHz; gage in volts, see bench_stair.calibration.csv",
        "",
        "t_s, output_shaft.vin_v, output_shaft.theta1_rad, output_shaft.gage_v",
    ]
    theta = omega = 0.0
    for k in range(4 * HOLD):
        step = k // HOLD
        if k % HOLD == 0 and k > 0:
            rows.append(f"# step to {LEVELS[step]:.0f} V")
        target, b = (0.0, 0.0) if step == 0 else (SPEEDS[step - 1], B[step - 1])
        omega += (target - omega) * (DT / 0.03)
        theta += omega * DT
        rows.append(f"{k * DT:.4f}, {LEVELS[step]:.3f}, {theta:.9f}, {gage_v(b * omega):.9f}")
    with open("bench_stair.csv", "w", newline="") as f:
        f.write("\r\n".join(rows) + "\r\n")
    cal = ["# torque gage calibration sheet", "gage_v, torque_nm"]
    cal += [f"{v:.2f}, {t:.6f}" for v, t in CAL]
    with open("bench_stair.calibration.csv", "w", newline="") as f:
        f.write("\r\n".join(cal) + "\r\n")


main()
