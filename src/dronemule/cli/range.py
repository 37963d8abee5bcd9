"""``dronemule optimize-range``: the communication range r* that minimises the weighted
energy of UAV and sensors (paper, section V), with the curve, its plot and the plan at r*.

Argparse around :func:`~dronemule.energy.rangeopt.optimize_range` with a planner from
:func:`~dronemule.energy.rangeopt.range_planner`, and :class:`~dronemule.mission.mission.Mission`
for the plan at r*.
"""

from __future__ import annotations

import argparse
from typing import Any


def register(sub: Any) -> None:
    """Add the ``optimize-range`` sub-command."""
    p = sub.add_parser("optimize-range", help="find the energy-optimal communication range r*",
                       description="Sweep the sensors' common range r, plan the flight at each "
                       "(warm-started so D(r) never rises), and minimise C(r) = lambda E_s + "
                       "E_uav over [r_uav*, r_s*].")
    from .common import add_deployment_args

    add_deployment_args(p, need_range=False)
    p.add_argument("--snr-db", type=float, default=None, metavar="S",
                   help="target SNR in dB (default 6)")
    p.add_argument("--weight", "--lambda", dest="weight", type=float, default=None,
                   metavar="LAMBDA", help="weight of the sensors' energy (default 1e6)")
    p.add_argument("--sensor-term", choices=("per_sensor", "sum"), default=None,
                   help="cost counts one sensor's energy (per_sensor, the paper's equation) or "
                        "the sum over the N sensors")
    p.add_argument("--data-bits", type=float, default=None, metavar="B",
                   help="bits per sensor upload (default 4e5)")
    p.add_argument("--eta", type=float, default=None, help="path-loss exponent (default 2.5)")
    p.add_argument("--bandwidth", type=float, default=None, metavar="HZ",
                   help="signal bandwidth W in Hz (default 125e3)")
    p.add_argument("--p-max-dbm", type=float, default=None, help="sensor max power (18.5 dBm)")
    p.add_argument("--e-max", type=float, default=None, metavar="J",
                   help="UAV battery energy E_max (default 213444 J)")
    p.add_argument("--d-max", type=float, default=None, metavar="M",
                   help="UAV range D_max for c = E_max / D_max (default 30000 m)")
    p.add_argument("--uav-model", choices=("linear", "rotary"), default=None,
                   help="UAV energy: linear c D - c0 (default) or rotary-wing propulsion")
    p.add_argument("--speed-mps", "--speed", dest="speed_mps", type=float, default=None,
                   metavar="M/S",
                   help="cruise speed in m/s (default the scenario's, 60 km/h = 16.67 m/s), as "
                        "dronemule plan --speed-mps")
    p.add_argument("--speed-kmh", type=float, default=None, metavar="KM/H",
                   help="deprecated: the cruise speed in km/h (use --speed-mps)")
    p.add_argument("--scenario", default=None, metavar="FILE.toml",
                   help="TOML with [radio], [uav], [cost] tables; options above override it")
    p.add_argument("--method", choices=("paper", "exact", "best"), default="best")
    p.add_argument("--candidates", "-K", type=int, default=16, metavar="K")
    p.add_argument("--iterations", type=int, default=300, metavar="N",
                   help="route-search iterations per range for --method best (default 300; "
                        "deterministic)")
    p.add_argument("--grid", type=int, default=41, metavar="N", help="coarse grid size (41)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--output", "-o", required=True, metavar="DIR")
    p.set_defaults(func=run)


def speed_kmh_of(args: argparse.Namespace) -> float | None:
    """The scenario's ``speed_kmh`` of ``--speed-mps`` (or of the deprecated ``--speed-kmh``,
    with a warning); None when neither is given, both given is an error."""
    from ..errors import InputError
    from .common import positive, warn

    mps, kmh = getattr(args, "speed_mps", None), getattr(args, "speed_kmh", None)
    if mps is not None and kmh is not None:
        raise InputError("give --speed-mps or the deprecated --speed-kmh, not both",
                         field="speed-mps")
    positive("speed-mps", mps)
    positive("speed-kmh", kmh)
    if kmh is not None:
        warn("--speed-kmh is deprecated: use --speed-mps (m/s; "
             f"{kmh:g} km/h = {kmh / 3.6:.4g} m/s)")
        return float(kmh)
    return None if mps is None else 3.6 * float(mps)


def _scenario(args: argparse.Namespace) -> Any:
    """The scenario of ``--scenario`` with the options' overrides (checked)."""
    from ..energy.model import CostParams, RadioParams, Scenario, UavParams, load_scenario

    sc = load_scenario(args.scenario) if args.scenario else Scenario()
    radio = sc.radio.to_dict()
    uav = sc.uav.to_dict()
    cost = sc.cost.to_dict()
    for key, val in (("snr_target_db", args.snr_db), ("bits", args.data_bits),
                     ("eta", args.eta), ("bandwidth_hz", args.bandwidth),
                     ("p_max_dbm", args.p_max_dbm)):
        if val is not None:
            radio[key] = val
    for key, val in (("e_max_j", args.e_max), ("d_max_m", args.d_max),
                     ("model", args.uav_model), ("speed_kmh", speed_kmh_of(args))):
        if val is not None:
            uav[key] = val
    if args.weight is not None:
        cost["lam"] = args.weight
    if args.sensor_term is not None:
        cost["sensor_term"] = args.sensor_term
    return Scenario(RadioParams.from_dict(radio, table="radio"),
                    UavParams.from_dict(uav, table="uav"), CostParams.from_dict(cost, table="cost"),
                    sc.extra)


def run(args: argparse.Namespace) -> int:
    """Run ``optimize-range``; returns the exit code (3 when no range is feasible)."""
    from ..mission.range_mission import optimize_and_write
    from .common import load_from_args, positive, prepare_output_dir, warn

    positive("iterations", args.iterations)
    positive("grid", args.grid)
    scenario = _scenario(args)
    if args.altitude == "auto" or getattr(args, "dem", None) is not None:
        from ..errors import InputError

        raise InputError("optimize-range plans on flat ground: give a numeric --altitude and "
                         "no --dem", field="altitude")
    # ranges are swept, so the file's own ranges are placeholders (altitude is the minimum)
    dep = load_from_args(args, range_m=max(float(args.altitude), 0.0))
    out = prepare_output_dir(args.output)
    rr, mission = optimize_and_write(dep, out, scenario=scenario, method=args.method,
                                     iterations=args.iterations, candidates=args.candidates,
                                     seed=args.seed, grid=args.grid)
    problem = mission.problem
    if mission.a1_flagged:
        warn(f"assumption A1: {mission.a1_flagged} of {problem.n} sensors are in range for "
             f"less than {mission.upload.need_m:.1f} m at r* (see 'a1' in plan.json)")
    print(f"r* = {rr.r_star_m:,.1f} m in [{rr.r_uav_min_m:,.1f}, {rr.r_s_max_m:,.1f}] m; "
          f"D = {rr.distance_m:,.1f} m, E_uav = {rr.e_uav_j:,.0f} J, "
          f"E_s = {rr.e_sensors_j:.4g} J, cost = {rr.cost_j:,.0f} J; wrote {out}/")
    return 0
