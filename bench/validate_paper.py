"""Regenerate docs/validation.md and its figures: the paper's results against this model, side by side.

Everything is computed here from the default configuration (the paper's Table 1 with the readings of
docs/model.md; the fin's static unbalance S_β identified from the paper's linear flutter speed 115,
the one published number that depends on it). No other input is adjusted to match the paper. The
paper's numbers are transcribed from its text and figure captions (Figs. 4-11).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py [--cache DIR] [--render-only]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py --maps-only [--cache DIR]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py --lco-only [--cache DIR]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py --smoke [--output FILE]

About 20 seconds on 2 free cores, plus the two response maps of section 9 (speed × α(0) for the rear and
the forward wing, 25 × 477 points each: under a minute each on 2 free cores). ``--cache DIR`` keeps the raw
sweep tables and maps (JSON) there, and ``--render-only`` rewrites the markdown and the figures from them
without integrating again. ``--maps-only`` computes (or reuses from ``--cache``) just the maps, draws their
figures and replaces section 9 of the existing markdown in place; ``--lco-only`` likewise section 10 (every
periodic orbit computed, beside the up and down paths: about a minute). ``--smoke`` runs the whole generation on
a handful of points (seconds of CPU) into bench/results/validate_paper_smoke/ (or ``--output``), never
into docs/, and checks what it wrote.

The pieces are in bench/paper_validation/: ``runs`` (the paper's numbers, the plan, the computation),
``markdown`` and ``wording`` (sections 1-8 and the appendix), ``maps_section`` (section 9); this script is the
command line and the rendering that joins them.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
# its pieces (bench/paper_validation), also when the script is loaded from a path rather than run
sys.path.insert(0, str(Path(__file__).resolve().parent))

from paper_validation.lco_section import LCO_BEGIN, LCO_END, compute_lco, render_lco, splice_lco_section  # noqa: E402
from paper_validation.maps_section import MAPS_BEGIN, MAPS_END, render_maps, splice_maps_section  # noqa: E402
from paper_validation.markdown import _markdown  # noqa: E402
from paper_validation.runs import (  # noqa: E402
    MAP_ALPHAS_DEG,
    MAP_SPEEDS,
    SMOKE_PLAN,
    _forward_configs,
    compute,
    compute_maps,
    load_map,
)
from paper_validation.wording import fig4_figure  # noqa: E402

from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.mass_models import identify_static_unbalance  # noqa: E402
from flutter_ros.model.structure import in_vacuo_frequencies  # noqa: E402
from flutter_ros.model.system import AeroelasticSystem  # noqa: E402
from flutter_ros.studies.figures import save  # noqa: E402
from flutter_ros.studies.flutter import flutter_point  # noqa: E402
from flutter_ros.studies.maps import REGIMES, MapSettings  # noqa: E402
from flutter_ros.studies.sweep import SweepTable  # noqa: E402


def render(cache: Path, output: Path, figures: Path) -> None:
    meta = json.loads((cache / "run.json").read_text())
    tab = {p.stem: SweepTable.from_json(p) for p in cache.glob("*.json") if p.stem != "run"}  # maps/ apart
    cfg = FinConfig()
    ident = identify_static_unbalance(cfg)
    system = AeroelasticSystem(cfg)
    fp = flutter_point(system)
    f_vac = in_vacuo_frequencies(cfg)
    fwd_cfgs = _forward_configs(cfg, ident.static_unbalance)
    fwd_lin = {}
    for name, c in fwd_cfgs.items():
        s = AeroelasticSystem(c)
        p = flutter_point(s)
        fwd_lin[name] = (p, float(s.inertia[0, 1] - s.inertia[1, 1]) / (c.wing.hinge - c.body.pitch_axis),
                         s.inertia)
    figures.mkdir(parents=True, exist_ok=True)
    fig_main = figures / "fig4_frequency_speed.png"
    save(fig4_figure(tab["fig4"], cfg, "Model (Table 1 start, 400 units per point) against the paper's "
                     "Fig. 4 bands (bars on top)", True), fig_main)
    fig_fwd = figures / "fig4_forward_wing.png"
    save(fig4_figure(tab["forward_same_fin"], fwd_cfgs["same_fin"],
                     f"Forward wing (x0 = {fwd_cfgs['same_fin'].wing.x_leading:g}, same fin); bars on top: the "
                     "paper's rear-wing bands", False), fig_fwd)
    md = _markdown(meta, tab, cfg, ident, fp, f_vac, fwd_cfgs, fwd_lin, output, fig_main, fig_fwd)
    if (cache / "maps").is_dir():
        md = splice_maps_section(md, render_maps(cache, output, figures))
    output.write_text(md)
    print(f"wrote {output}, {fig_main}, {fig_fwd}", file=sys.stderr)

def maps_only(cache: Path | None, output: Path, figures: Path, workers: int | None,
              speeds: tuple[float, float, int], alphas_deg: tuple[float, float, int], settings: MapSettings) -> int:
    """Compute the maps (into ``cache``, or a temporary directory) and splice section 9 into ``output``."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = cache or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        run_file = folder / "run.json"
        meta: dict[str, Any] = json.loads(run_file.read_text()) if run_file.exists() else {"timings": {}}
        meta.setdefault("timings", {})
        compute_maps(folder, workers, speeds, alphas_deg, settings, meta)
        section = render_maps(folder, output, figures)
    text = output.read_text() if output.exists() else ""
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(splice_maps_section(text, section))
    print(f"wrote section 9 of {output}", file=sys.stderr)
    return 0

def lco_only(cache: Path | None, output: Path, figures: Path, workers: int | None,
             speeds: tuple[float, float, int] | None = None, path_range: tuple[float, float] | None = None,
             path_duration: float | None = None) -> int:
    """Compute (or reuse from ``cache``) the periodic-orbit diagram and the paths, and splice section 10."""
    kwargs: dict[str, Any] = {}
    if speeds is not None:
        kwargs.update(speeds=speeds, path_range=path_range, path_duration=path_duration)
    diagram, checks, meta = compute_lco(cache, workers, **kwargs)
    section = render_lco(diagram, checks, meta, output, figures)
    text = output.read_text() if output.exists() else ""
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(splice_lco_section(text, section))
    print(f"wrote section 10 of {output}", file=sys.stderr)
    return 0

def _smoke_check(output: Path, figures: Path, cache: Path) -> list[str]:
    """What the smoke run must have produced: every section, the four figures, the regimes physics fixes."""
    problems = []
    md = output.read_text()
    for head in [f"## {k}. " for k in range(1, 11)] + ["## Appendix", MAPS_BEGIN, MAPS_END, LCO_BEGIN, LCO_END]:
        if head not in md:
            problems.append(f"{output} lacks {head!r}")
    for name in ("fig4_frequency_speed.png", "fig4_forward_wing.png", "map_alpha0_rear_wing.png",
                 "map_alpha0_forward_wing.png", "lco_diagram.png", "lco_low_speed.png"):
        path = figures / name
        if not path.exists() or path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
            problems.append(f"{path} is not a PNG")
    rows = {r.speed: r.regime for r in SweepTable.from_json(cache / "fig4.json").results}
    rear = load_map(cache / "maps" / "alpha_rear.json")
    # far below the onset the freeplay response decays; above the linear flutter speed it diverges
    if rows.get(2.0) != "damped" or rows.get(118.0) != "divergent":
        problems.append(f"sweep: V = 2 {rows.get(2.0)}, V = 118 {rows.get(118.0)} (expected damped, divergent)")
    first, last = rear.regime[:, 0], rear.regime[:, -1]
    if not (np.all(first == REGIMES.index("damped")) and np.all(last == REGIMES.index("divergent"))):
        problems.append(f"map: V = {rear.speeds[0]:g} {first.tolist()}, V = {rear.speeds[-1]:g} {last.tolist()} "
                        "(expected all damped, all divergent)")
    return problems

def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", default=None,
                        help="markdown file written [docs/validation.md; --smoke: bench/results/validate_paper_smoke/]")
    parser.add_argument("--figures", default=None,
                        help="directory of the PNG figures [docs/figures; --smoke: beside the markdown]")
    parser.add_argument("--smoke", action="store_true",
                        help="a handful of points and two tiny maps through the same code (seconds); writes only "
                        "under bench/results/ or --output, never docs/")
    parser.add_argument("--cache", default=None, help="keep the raw sweep tables (JSON) here [a temporary directory]")
    parser.add_argument("--render-only", action="store_true", help="render from --cache without integrating")
    parser.add_argument("--maps-only", action="store_true",
                        help="compute (or reuse from --cache) only the two speed × α(0) maps, draw their figures "
                        "and replace section 9 of the existing --output in place")
    parser.add_argument("--lco-only", action="store_true",
                        help="compute (or reuse from --cache) only the periodic-orbit diagram and the up/down paths, "
                        "draw its figures and replace section 10 of the existing --output in place")
    parser.add_argument("--workers", type=int, default=None, help="sweep worker processes [CPU count]")
    parser.add_argument("--continuation-duration", type=float, default=100.0,
                        help="units of ω0·t per point on the up/down paths [100]")
    parser.add_argument("--continuation-range", type=float, nargs=2, default=(10.0, 60.0), metavar=("LO", "HI"),
                        help="speeds of the up/down paths, on the 0.5 grid [10 60: the onset and both chaotic bands]")
    args = parser.parse_args()
    if args.render_only and not args.cache:
        parser.error("--render-only needs --cache")
    if args.smoke:
        return smoke(args)
    output = Path(args.output or REPO / "docs" / "validation.md")
    figures = Path(args.figures or REPO / "docs" / "figures")
    if args.lco_only:
        return lco_only(Path(args.cache) if args.cache else None, output, figures, args.workers)
    if args.maps_only:
        return maps_only(Path(args.cache) if args.cache else None, output, figures, args.workers, MAP_SPEEDS,
                         MAP_ALPHAS_DEG, MapSettings())
    if args.cache:
        cache = Path(args.cache)
        if not args.render_only:
            compute(cache, args.workers, args.continuation_duration, tuple(args.continuation_range))
        render(cache, output, figures)
        lco_only(cache, output, figures, args.workers)
    else:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            compute(Path(tmp), args.workers, args.continuation_duration, tuple(args.continuation_range))
            render(Path(tmp), output, figures)
            lco_only(Path(tmp), output, figures, args.workers)
    return 0

def smoke(args: argparse.Namespace) -> int:
    """The whole generation on :data:`SMOKE_PLAN`, into bench/results/ (or --output), then checked."""
    import shutil
    import tempfile

    output = Path(args.output or REPO / "bench" / "results" / "validate_paper_smoke" / "validation.md").resolve()
    figures = Path(args.figures or output.parent / "figures").resolve()
    docs = (REPO / "docs").resolve()
    if docs in (output.parent, *output.parents) or docs in (figures, *figures.parents):
        raise SystemExit("validate_paper.py --smoke: refusing to write under docs/ (give --output elsewhere)")
    t0 = time.perf_counter()
    cache = Path(args.cache) if args.cache else Path(tempfile.mkdtemp(prefix="validate_paper_smoke_"))
    try:
        compute(cache, args.workers or 1, 40.0, (13.0, 16.0), SMOKE_PLAN)
        output.parent.mkdir(parents=True, exist_ok=True)
        render(cache, output, figures)
        lco_only(cache, output, figures, args.workers or 1, speeds=(20.0, 30.0, 3), path_range=(24.0, 26.0),
                 path_duration=40.0)
        problems = _smoke_check(output, figures, cache)
    finally:
        if not args.cache:
            shutil.rmtree(cache, ignore_errors=True)
    for p in problems:
        print(f"validate_paper smoke: {p}", file=sys.stderr)
    print(f"validate_paper smoke: {'ok' if not problems else 'FAILED'} in {time.perf_counter() - t0:.0f} s, wrote "
          f"{output} and {figures}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
