"""``cablefx identify``: the cable's mass, EI and GJ from static poses (docs/identification.md).

Two modes:

- ``cablefx identify POSES --out DIR``: fit, write ``DIR/cable.json`` (a cable file for
  ``simulate --cable``) and ``DIR/identify_report.json`` (uncertainties, residuals, wall time);
- ``cablefx identify --simulate-poses FILE``: write the eight designed poses with wrenches from
  the simulator (for ``--cable``, default the default cable) and the stated noise, to see the
  accuracy to expect.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cablefx.cli.numbers import add_number, parse_float, parse_int
from cablefx.cli.options import add_cable, cable_arg
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError

HELP = "Identify the cable's mass, EI and GJ from static poses (least squares over statics)."
REPORT_FILE = "identify_report.json"
CABLE_FILE = "cable.json"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``cablefx identify``."""
    parser.add_argument(
        "poses", nargs="?", metavar="POSES", help="poses file, .json or .npz (keys: docs/"
        "identification.md)",
    )  # fmt: skip
    parser.add_argument("--out", metavar="DIR", help="where cable.json and the report go")
    add_cable(parser, "initial guess and the fixed properties (length, radius, segments); "
              "with --simulate-poses the true cable (default: the default cable)")  # fmt: skip
    parser.add_argument(
        "--fit", default="mass,bend_stiffness,twist_stiffness", metavar="NAMES",
        help="comma-separated cable parameters to fit (default all three: mass,"
        "bend_stiffness,twist_stiffness); the others keep --cable's values",
    )  # fmt: skip
    parser.add_argument(
        "--fixture-offset", action="store_true", help="also fit a translation of the fixture"
    )
    add_number(
        parser,
        "--sigma-force",
        R.FORCE_SIGMA,
        "force noise σ per component (default 0.3)",
        "N",
        default="0.3",
    )
    add_number(
        parser,
        "--sigma-torque",
        R.TORQUE_SIGMA,
        "torque noise σ per component (default 0.03)",
        "NM",
        default="0.03",
    )
    add_number(
        parser,
        "--sigma-marker",
        R.MARKER_SIGMA,
        "marker noise σ per coordinate (default 0.002)",
        "M",
        default="0.002",
    )
    parser.add_argument(
        "--simulate-poses", metavar="FILE",
        help="instead of fitting: write the designed poses with simulated, noisy wrenches",
    )  # fmt: skip
    add_number(parser, "--seed", R.SEED, "noise seed of --simulate-poses", "S")


def run(args: argparse.Namespace) -> int:
    """Run ``cablefx identify``."""
    sigma = {
        "sigma_force": parse_float("--sigma-force", args.sigma_force, R.FORCE_SIGMA),
        "sigma_torque": parse_float("--sigma-torque", args.sigma_torque, R.TORQUE_SIGMA),
    }
    sigma_marker = parse_float("--sigma-marker", args.sigma_marker, R.MARKER_SIGMA)
    spec = cable_arg(args.cable)
    if args.simulate_poses is not None:
        if args.poses is not None or args.out is not None or args.fixture_offset:
            raise ConfigError("--simulate-poses writes poses only: drop POSES, --out and "
                              "--fixture-offset")  # fmt: skip
        return _simulate(args, spec, sigma)
    if args.seed is not None:
        raise ConfigError("--seed needs --simulate-poses")
    if args.poses is None or not args.out:
        raise ConfigError("give POSES and --out DIR (or --simulate-poses FILE)")
    from cablefx.config.jsonio import write_json
    from cablefx.sim.identify import identify
    from cablefx.sim.identify_poses import load_poses

    poses = load_poses(args.poses)
    params = tuple(n.strip() for n in str(args.fit).split(","))
    result = identify(poses, spec, fit_fixture_offset=args.fixture_offset,
                      sigma_marker=sigma_marker, params=params, **sigma)  # fmt: skip
    out = Path(args.out)
    report = {
        **result.report(),
        "poses_file": str(args.poses),
        "n_poses": poses.n_poses,
        "markers": poses.markers is not None,
        "noise_stated": {
            "force_N": sigma["sigma_force"],
            "torque_Nm": sigma["sigma_torque"],
            "marker_m": sigma_marker,
        },  # fmt: skip
    }
    result.spec.save(out / CABLE_FILE)
    write_json(out / REPORT_FILE, report)
    for name, value, sd in zip(result.names, result.values, result.std, strict=True):
        print(f"{name:16s} {value:.5g} ± {sd:.2g}")
    print(f"noise scale s = {result.noise_scale:.3g}; {result.n_solves} static solves, "
          f"{result.wall_s:.1f} s; wrote {out / CABLE_FILE} and {out / REPORT_FILE}")  # fmt: skip
    return 0


def _simulate(args: argparse.Namespace, spec: Any, sigma: dict[str, float]) -> int:
    from cablefx.config.cable import CableSpec
    from cablefx.sim.identify_poses import save_poses, simulate_poses

    seed = parse_int("--seed", args.seed, R.SEED) or 0
    path = Path(args.simulate_poses)
    if path.suffix.lower() not in (".json", ".npz"):
        raise ConfigError(f"--simulate-poses {path} must end in .json or .npz")
    poses = simulate_poses(spec or CableSpec(), seed=seed, **sigma)
    save_poses(path, poses)
    print(f"wrote {poses.n_poses} poses to {path} (σ = {sigma['sigma_force']:g} N, "
          f"{sigma['sigma_torque']:g} N·m, seed {seed})")  # fmt: skip
    return 0
