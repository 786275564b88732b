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

* ``calibrated``: accelerometer bias (body frame) and gyro bias estimated (the default filter);
* ``uncalibrated``: the same filter with its bias states disabled
  (``NavParams(estimate_accel_bias=False)``, ``YawFilter(estimate_bias=False)``), the baseline;
* ``1 mg alone``: the analytic error of an uncorrected 1 mg (0.00981 m/s^2) bias, b t^2 / 2.

Prints a markdown table (median and worst over seeds), writes JSON; asserts nothing.

    python -m bench.nav_bench [--seeds 10] [--outages 5,10,20,30] [--gnss-before 5]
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

    params = NavParams(estimate_accel_bias=calibrated)
    nav = NavFilter(0.0, 0.0, 100.0, LAUNCH_YAW_RAD, 0.0, params)
    return nav, YawFilter(LAUNCH_YAW_RAD, estimate_bias=calibrated)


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
    seed: int, calibrated: bool, gnss_before_s: float, outages_s: list[float], dt_s: float
) -> list[float]:
    """Horizontal error (m) after each of ``outages_s`` seconds of outage, one flight."""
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
        st, t_s = new, t_s + dt_s
        _fuse_fix(nav, yaw, gnss.fix(st, t_s), t_s)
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
    per_variant = {}
    for variant in VARIANTS:
        rows = []
        for seed in range(args.seeds):
            print(f"\r{variant}: seed {seed + 1}/{args.seeds}", end="", file=sys.stderr, flush=True)
            rows.append(
                outage_errors_m(
                    seed, variant == "calibrated", args.gnss_before, outages, 1.0 / args.rate_hz
                )
            )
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
    return {"args": vars(args), "rows": table}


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
    return "\n".join(lines)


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
