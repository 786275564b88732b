"""Navigation benchmark: horizontal error at the end of a GNSS outage of 5, 10, 20 and 30 s, for
the filter with IMU bias estimation and without it, beside what a 1 mg uncorrected bias alone
gives.

Each seed flies formation-like motion from rest on simulated time with the sim's consumer-MEMS
IMU and GNSS (``sim.Imu``, ``sim.Gnss``, seeded per run) and the agent's filters
(``agents.nav.NavFilter`` and ``YawFilter``, fed as ``swarm.runtime`` feeds them): a 9 m/s
track turning slowly, with slot-keeping corrections of +-2 m/s along and across it, launched at
the in-process missions' heading. GNSS is nominal for ``--gnss-before`` seconds, then lost.
The error at the end of a T s outage is the error T s into the longest one (the filter cannot
tell when fixes will return), so each seed flies once per filter:

* ``calibrated``: accelerometer bias (body frame), heading and gyro bias estimated (the
  default filter);
* ``uncalibrated``: the same filter with its bias states disabled
  (``NavParams(estimate_accel_bias=False, estimate_gyro_bias=False)``), the baseline;
* ``1 mg alone``: the analytic error of an uncorrected 1 mg (0.00981 m/s^2) bias, b t^2 / 2.

A second table says, per seed of the calibrated filter, what its error after 20 s is made of:
the true and estimated biases at the outage start (gyro bias, body-frame accelerometer bias),
the heading error then and 20 s on, and the lateral drift the heading error alone explains,
the integral of speed x heading error over the outage (``heading_drift_m``).

Prints markdown tables (median and worst over seeds; per seed), writes JSON; asserts nothing.

    python -m bench.nav_bench [--seeds 10] [--first-seed 0] [--outages 5,10,20,30]
                              [--gnss-before 5]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from bench._cli import description, write_report

ONE_MG_MPS2 = 0.00981
LAUNCH_YAW_RAD = 3.665  # the in-process missions' launch heading
GOAL_20_S_M = 5.0
GOAL_OUTAGE_S = 20.0
VARIANTS = ("calibrated", "uncalibrated")


def formation_cmd(t_s: float) -> tuple[float, float, float]:
    """Velocity command (ENU m/s) of a follower in formation at mission time ``t_s``."""
    hd = -2.6 + 0.06 * t_s
    along = 9.0 + 2.0 * math.sin(2 * math.pi * t_s / 5.0)
    across = 2.0 * math.sin(2 * math.pi * t_s / 7.0 + 1.0)
    c, s = math.cos(hd), math.sin(hd)
    return (along * c - across * s, along * s + across * c, 0.0)


def _filters(calibrated: bool):
    from agents.nav import NavFilter, NavParams, YawFilter

    params = NavParams(estimate_accel_bias=calibrated, estimate_gyro_bias=calibrated)
    nav = NavFilter(0.0, 0.0, 100.0, LAUNCH_YAW_RAD, 0.0, params)
    return nav, YawFilter(LAUNCH_YAW_RAD, estimate_bias=calibrated)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _at_outage_start(nav, yaw, imu, st) -> dict:
    """The filter's biases and heading against the sim's truth (mrad, mrad/s, mg)."""
    bias_mg = 1e3 / sim_gravity()
    return {
        "gyro_bias_true_mradps": round(1e3 * float(imu.gyro_bias_radps[2]), 2),
        "gyro_bias_est_mradps": round(1e3 * (nav.gyro_bias_radps + yaw.gyro_bias_radps), 2),
        "accel_bias_true_mg": [round(bias_mg * float(b), 2) for b in imu.accel_bias_mps2[:2]],
        "accel_bias_est_mg": [round(bias_mg * float(b), 2) for b in nav.accel_bias_body_mps2[:2]],
        "heading_err_start_mrad": round(1e3 * _wrap(nav.yaw_rad - st.yaw_rad), 2),
        "speed_err_start_mps": round(math.hypot(nav.x[2] - st.vx_mps, nav.x[3] - st.vy_mps), 3),
    }


def sim_gravity() -> float:
    import sim

    return sim.GRAVITY_MPS2


def _fuse_fix(nav, yaw, fix, t_s: float) -> None:
    if fix is None:
        nav.update_gnss(t_s, None, 2)
        return
    status = int(fix.status)
    nav.update_gnss(t_s, (fix.x_m, fix.y_m, fix.z_m), status, fix.sigma_m)
    sigma_v_mps = 0.1 if status == 0 else 0.5  # as swarm.runtime fuses the Doppler velocity
    nav.update_velocity((fix.vx_mps, fix.vy_mps), sigma_v_mps)
    if status == 0:
        yaw.update_course(fix.vx_mps, fix.vy_mps, sigma_v_mps)


def outage_errors_m(
    seed: int,
    calibrated: bool,
    gnss_before_s: float,
    outages_s: list[float],
    dt_s: float,
    diagnostics: dict | None = None,
) -> list[float]:
    """Horizontal error (m) after each of ``outages_s`` seconds of outage, one flight.

    ``diagnostics``, when given, is filled with the biases at the outage start and the
    heading's share of the error at the 20 s mark (see the module docstring)."""
    import sim

    t_lost_s = gnss_before_s + max(outages_s)
    sc = sim.scenario("calm", gnss_schedule=((gnss_before_s, t_lost_s + 1.0, "lost"),))
    gnss, imu = sim.Gnss(sc, seed), sim.Imu(seed)
    st = sim.VehicleState(0.0, 0.0, 100.0, yaw_rad=LAUNCH_YAW_RAD)
    limits = sim.VehicleLimits()
    nav, yaw = _filters(calibrated)
    marks_s = sorted(gnss_before_s + o for o in outages_s)
    errs: dict[float, float] = {}
    t_s = 0.0
    while marks_s:
        new = sim.step_vehicle(st, formation_cmd(t_s), limits, dt_s)
        accel = ((new.vx_mps - st.vx_mps) / dt_s, (new.vy_mps - st.vy_mps) / dt_s, 0.0)
        rate = ((new.yaw_rad - st.yaw_rad + math.pi) % (2 * math.pi) - math.pi) / dt_s
        sample = imu.measure(accel, rate, dt_s, yaw_rad=st.yaw_rad)
        yaw.predict(float(sample.gyro_radps[2]), dt_s)
        f_body = np.asarray(sample.accel_mps2) - np.array([0.0, 0.0, sim.GRAVITY_MPS2])
        nav.predict(f_body, yaw.yaw_rad, dt_s)
        in_outage = gnss_before_s - 1e-9 <= t_s < gnss_before_s + GOAL_OUTAGE_S - 1e-9
        st, t_s = new, t_s + dt_s
        _fuse_fix(nav, yaw, gnss.fix(st, t_s), t_s)
        if diagnostics is not None:
            if in_outage and "heading_drift_m" not in diagnostics:
                diagnostics.update(_at_outage_start(nav, yaw, imu, st), heading_drift_m=0.0)
            if in_outage:
                drift_m = math.hypot(st.vx_mps, st.vy_mps) * _wrap(nav.yaw_rad - st.yaw_rad) * dt_s
                diagnostics["heading_drift_m"] += drift_m
                diagnostics["heading_err_end_mrad"] = round(
                    1e3 * _wrap(nav.yaw_rad - st.yaw_rad), 2
                )
        while marks_s and t_s >= marks_s[0] - 1e-9:
            sol = nav.solution(t_s)
            errs[marks_s.pop(0) - gnss_before_s] = math.hypot(sol.x_m - st.x_m, sol.y_m - st.y_m)
    return [errs[o] for o in sorted(outages_s)]


def one_mg_alone_m(outage_s: float) -> float:
    """Position error of an uncorrected 1 mg bias after ``outage_s``: b t^2 / 2."""
    return 0.5 * ONE_MG_MPS2 * outage_s**2


def run(args) -> dict:
    """Fly every seed with both filters; the figures per outage length."""
    outages = sorted(args.outages)
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    per_variant, per_seed = {}, []
    for variant in VARIANTS:
        rows = []
        for k, seed in enumerate(seeds):
            print(f"\r{variant}: seed {k + 1}/{args.seeds}", end="", file=sys.stderr, flush=True)
            diag: dict | None = {"seed": seed} if variant == "calibrated" else None
            errs = outage_errors_m(
                seed, variant == "calibrated", args.gnss_before, outages, 1.0 / args.rate_hz, diag
            )
            rows.append(errs)
            if diag is not None and GOAL_OUTAGE_S in outages:
                diag["heading_drift_m"] = round(diag["heading_drift_m"], 2)
                diag["err_20_s_m"] = round(errs[outages.index(GOAL_OUTAGE_S)], 2)
                per_seed.append(diag)
        print(file=sys.stderr)
        per_variant[variant] = np.array(rows)
    table = []
    for k, outage_s in enumerate(outages):
        row = {"outage_s": outage_s, "one_mg_alone_m": round(one_mg_alone_m(outage_s), 2)}
        for variant in VARIANTS:
            errs = per_variant[variant][:, k]
            row[f"{variant}_median_m"] = round(float(np.median(errs)), 2)
            row[f"{variant}_worst_m"] = round(float(errs.max()), 2)
            row[f"{variant}_per_seed_m"] = [round(float(e), 2) for e in errs]
        table.append(row)
    return {"args": vars(args), "rows": table, "per_seed_at_outage_start": per_seed}


def markdown(result: dict) -> str:
    """The table: error at the end of the outage, median and worst over seeds."""
    n = result["args"]["seeds"]
    lines = [
        f"Horizontal error at the end of a GNSS outage after {result['args']['gnss_before']:g} s "
        f"of GNSS, formation-like flight, {n} seeds (median / worst, m)",
        "",
        "| outage | with bias estimation | without (baseline) | 1 mg bias alone, b t²/2 |",
        "|---:|---:|---:|---:|",
    ]
    for r in result["rows"]:
        cal = f"{r['calibrated_median_m']:.2f} / {r['calibrated_worst_m']:.2f}"
        base = f"{r['uncalibrated_median_m']:.2f} / {r['uncalibrated_worst_m']:.2f}"
        lines.append(f"| {r['outage_s']:g} s | {cal} | {base} | {r['one_mg_alone_m']:.2f} |")
    at_20 = [r for r in result["rows"] if r["outage_s"] == 20.0]
    if at_20:
        worst = at_20[0]["calibrated_worst_m"]
        verdict = "met" if worst <= GOAL_20_S_M else "not met"
        goal = f"Goal <= {GOAL_20_S_M:g} m after 20 s, worst case with bias estimation"
        lines += ["", f"{goal}: {worst:.2f} m ({verdict})."]
    if result["per_seed_at_outage_start"]:
        lines += ["", *_per_seed_lines(result["per_seed_at_outage_start"])]
    return "\n".join(lines)


def _per_seed_lines(per_seed: list[dict]) -> list[str]:
    lines = [
        "With bias estimation, per seed: biases at the outage start (true / estimated), heading "
        "error at its start and 20 s on, the lateral drift that heading error explains "
        "(integral of speed x heading error) and the error after 20 s",
        "",
        "| seed | gyro bias, mrad/s | accel bias x, mg | accel bias y, mg | heading err, mrad "
        "| heading drift | error 20 s |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for d in per_seed:
        ax_t, ay_t = d["accel_bias_true_mg"]
        ax_e, ay_e = d["accel_bias_est_mg"]
        lines.append(
            f"| {d['seed']} | {d['gyro_bias_true_mradps']:.2f} / {d['gyro_bias_est_mradps']:.2f} "
            f"| {ax_t:.2f} / {ax_e:.2f} | {ay_t:.2f} / {ay_e:.2f} "
            f"| {d['heading_err_start_mrad']:.1f} → {d['heading_err_end_mrad']:.1f} "
            f"| {d['heading_drift_m']:.2f} m | {d['err_20_s_m']:.2f} m |"
        )
    return lines


def _outages(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of seconds: {text!r}") from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"outage lengths must be > 0 s: {text!r}")
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.nav_bench", description=description(__doc__)
    )
    parser.add_argument(
        "--seeds", type=int, default=10, help="seeds (IMU and GNSS draws) per filter (default 10)"
    )
    parser.add_argument(
        "--first-seed",
        type=int,
        default=0,
        help="first seed (default 0; the filter's parameters were chosen on seeds 100-139)",
    )
    parser.add_argument(
        "--outages",
        type=_outages,
        default=[5.0, 10.0, 20.0, 30.0],
        help="outage lengths in seconds, comma-separated (default 5,10,20,30)",
    )
    parser.add_argument(
        "--gnss-before",
        type=float,
        default=5.0,
        help="seconds of nominal GNSS from launch before the outage, as in the in-process "
        "mission test (default 5)",
    )
    parser.add_argument(
        "--rate-hz",
        type=float,
        default=25.0,
        help="IMU/physics rate in Hz, the missions' physics_hz (default 25)",
    )
    parser.add_argument(
        "--out",
        default="runs/bench/nav",
        help="directory for nav_bench.json (default runs/bench/nav)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.seeds < 1 or args.rate_hz <= 0 or args.gnss_before <= 0:
        print("nav_bench: --seeds must be >= 1, --rate-hz and --gnss-before > 0", file=sys.stderr)
        return 2
    result = run(args)
    out = write_report(args.out, "nav_bench", markdown(result), result)
    print(f"wrote {out / 'nav_bench.md'} and {out / 'nav_bench.json'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
