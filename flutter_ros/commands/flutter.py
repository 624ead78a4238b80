"""``flutter-ros flutter``: linear flutter speed and frequency by eigenvalues and by V-g, in-vacuo frequencies,
and the mass model in effect (Ĵ and the fin's static unbalance S_β, identified or given)."""

from __future__ import annotations

import argparse
import json

import numpy as np

from flutter_ros.commands._config_arg import add_config_argument, load_config
from flutter_ros.model.freeplay import INSIDE
from flutter_ros.model.mass_models import identify_static_unbalance, static_unbalance
from flutter_ros.model.structure import in_vacuo_frequencies
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import FlutterError, eigen_sweep, flutter_point, vg_flutter_point


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``flutter-ros flutter`` to ``parser``."""
    add_config_argument(parser)
    parser.add_argument("--v-max", type=float, default=1000.0, help="highest non-dimensional speed searched")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args: argparse.Namespace) -> int:
    """Run ``flutter-ros flutter`` with the parsed ``args``; returns the exit code."""
    cfg = load_config(args)
    system = AeroelasticSystem(cfg)
    out: dict = {"in_vacuo_frequencies": in_vacuo_frequencies(cfg).tolist(),
                 "frequency_unit": "cycles per unit omega0*t", "speed_unit": "U/(omega0*L)",
                 "mass": _mass_summary(cfg, system)}
    for key, fn in (("eigenvalue", flutter_point), ("vg", vg_flutter_point)):
        try:
            p = fn(system, v_max=args.v_max) if key == "eigenvalue" else fn(system)
            out[key] = {"flutter_speed": p.speed, "flutter_frequency": float(p.frequency)}
        except FlutterError as exc:
            out[key] = {"error": str(exc)}
    speeds = np.array([0.0, 2.0, 13.0, 25.0, 50.0])
    dead = eigen_sweep(system, speeds, region=INSIDE)
    out["dead_band"] = {
        "speeds": speeds.tolist(),
        "max_growth_rate": dead.growth_rate.max(axis=1).tolist(),
        "note": "K_beta = 0 inside the band: V-g is singular there, the eigenvalues still apply",
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    mass = out["mass"]
    j = mass["inertia"]
    print(f"mass model {mass['model']}: fin static unbalance S_beta = {mass['fin_static_unbalance']:.9g} m0 L^2"
          + (f" (identified from mass.flutter_speed = {mass['target_flutter_speed']:g})"
             if mass["model"] == "flutter_speed" else ""))
    print("inertia J^ [m0 L^3] = [" + "; ".join(", ".join(f"{v:.9g}" for v in row) for row in j) + "]")
    f = out["in_vacuo_frequencies"]
    print("in-vacuo natural frequencies: " + ", ".join(f"{v:.4f}" for v in f) + " cycles per unit omega0*t")
    for key, label in (("eigenvalue", "state-matrix eigenvalues"), ("vg", "V-g method")):
        r = out[key]
        if "error" in r:
            print(f"{label:26s}: {r['error']}")
        else:
            print(f"{label:26s}: flutter speed U/(omega0 L) = {r['flutter_speed']:.6f}, "
                  f"frequency = {r['flutter_frequency']:.6f}")
    print("dead band (K_beta = 0), max Re(lambda) at V = "
          + ", ".join(f"{v:g}: {g:+.4g}" for v, g in zip(speeds, out["dead_band"]["max_growth_rate"])))
    return 0


def _mass_summary(cfg, system: AeroelasticSystem) -> dict:
    out = {"model": cfg.mass.model, "inertia": system.inertia.tolist(), "inertia_unit": "m0 L^3",
           "fin_static_unbalance": static_unbalance(cfg), "fin_static_unbalance_unit": "m0 L^2"}
    if cfg.mass.model == "flutter_speed":
        ident = identify_static_unbalance(cfg)
        out["target_flutter_speed"] = cfg.mass.flutter_speed
        out["admissible_fin_static_unbalance"] = list(ident.admissible_unbalance)
    return out
