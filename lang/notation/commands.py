"""CLI: ``laban notate``, ``laban render``, ``laban distance``, ``laban cluster``, ``laban plot``.

Each handler calls one library function; numpy, scipy and cairosvg are imported inside
the handlers only.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("notate", help="notate a skeleton capture (Kinect v2 CSV, or CSV/.npy with --mapping) as a .lab score")
    p.add_argument("capture", metavar="CAPTURE")
    p.add_argument("-o", "--output", metavar="FILE.lab", help="write here (default: print); refuses to overwrite without --force")
    p.add_argument("--method", choices=("total", "parallel", "naive", "stops"), default="total",
                   help="the reference tool's algorithms: key frames at peaks of the wrists' braking energy (total, default), "
                        "at each arm segment's stops, merged (parallel), or every frame (naive); or the project's own: "
                        "stops of the summed segment speed, with the head, torso turns and movement durations (stops)")
    p.add_argument("--mapping", metavar="FILE", help="JSON/TOML mapping of laban joints to the capture's joint names (generic CSV/.npy)")
    p.add_argument("--fps", type=float, help="frame rate when the capture has no usable timestamps")
    p.add_argument("--name", help="score name (default: from the file name)")
    p.add_argument("--sigma", type=float, default=0.1, help="smoothing [s] (default 0.1; --method stops)")
    p.add_argument("--min-gap", type=float, default=0.2, help="shortest time between key frames [s] (default 0.2; --method stops)")
    p.add_argument("--compare", action="store_true", help="report agreement with the reference tool's *.total/parallel/naive.json beside the capture")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file")
    p.set_defaults(handler=cmd_notate)

    p = sub.add_parser("render", help="draw a score as a Labanotation staff (.svg or .png)")
    p.add_argument("score", metavar="FILE.lab|GESTURE")
    p.add_argument("-o", "--output", metavar="FILE.svg|FILE.png", help="write here (default: SVG on stdout)")
    p.add_argument("--name", help="which score of a file holding several")
    p.add_argument("--scale", type=float, default=2.0, help="PNG scale factor (default 2)")
    p.add_argument("--px-per-s", type=float, default=90.0, help="vertical scale [px per second] (default 90)")
    p.set_defaults(handler=cmd_render)

    p = sub.add_parser("distance", help="the published score distance between two scores")
    p.add_argument("a", metavar="A.lab|GESTURE")
    p.add_argument("b", metavar="B.lab|GESTURE")
    _distance_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=cmd_distance)

    p = sub.add_parser("cluster", help="hierarchical clustering of the scores in a folder by score distance")
    p.add_argument("folder", metavar="DIR|FILE.lab", nargs="?", help="folder of .lab files (default: the bundled library)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--k", type=int, help="number of clusters")
    g.add_argument("--threshold", type=float, help="cut the tree at this distance [rad]")
    _distance_args(p)
    p.add_argument("--linkage", choices=("average", "complete", "single", "weighted"), default="average")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(handler=cmd_cluster)

    if "plot" in sub.choices:  # the robot backend registered its own
        return
    p = sub.add_parser("plot", help="plot a compiled gesture's joint trajectories against time (.png/.svg)")
    p.add_argument("score", metavar="FILE.lab|GESTURE")
    p.add_argument("--robot", default="pepper", help="robot to compile for (default pepper)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png|FILE.svg")
    p.add_argument("--name", help="which score of a file holding several")
    p.set_defaults(handler=cmd_plot)


def _distance_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", choices=("resample", "dtw"), default="resample",
                   help="align by resampling both scores to --poses key poses (default) or by dynamic time warping")
    p.add_argument("--poses", type=int, default=16, help="number of resampled key poses (default 16)")


def _warn(diags) -> None:
    from laban.lang.errors import render

    for d in diags:
        print(render(d), file=sys.stderr)


def _usage_error(code: str, msg: str, hint: str | None = None):
    from laban.lang.errors import Diagnostic, LabanError, Severity

    return LabanError(Diagnostic(code, Severity.ERROR, msg, None, hint))


def cmd_notate(args) -> int:
    from laban.compiler.emit import score_to_lab
    from laban.lang.notation.capture import read_capture
    from laban.lang.notation.notate import notate

    out = Path(args.output) if args.output else None
    if out is not None and out.exists() and not args.force:
        raise _usage_error("LAB-I209", f"{out} exists", "pass --force to overwrite it")
    cap = read_capture(args.capture, args.mapping, fps=args.fps)
    n = notate(cap, method=args.method, name=args.name, sigma=args.sigma, min_gap=args.min_gap)
    _warn(n.diagnostics)
    text = score_to_lab(n.score, header=[f"notated from {Path(args.capture).name} by `laban notate --method {args.method}`"])
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text, encoding="utf-8")
        print(f"{out}: {len(n.key_frames)} key frames, {sum(len(v) for v in n.score.columns.values())} symbols, "
              f"{float(n.times[-1]):.2f} s", file=sys.stderr)
    if args.compare:
        from laban.lang.notation.compare import agreement, read_v1_json, sequence_agreement

        base = Path(args.capture)
        found = False
        for alg in ("total", "parallel", "naive"):
            ref = base.with_suffix(f".{alg}.json")
            if ref.exists():
                found = True
                poses = read_v1_json(ref)
                a = agreement(n, poses)
                seq = sequence_agreement(n.key_poses, poses)["mean"]
                print(f"{alg:9s} key frames {a['key_frames']:3d} vs {a['ref_key_frames']:3d}  sequence agreement {seq:.2f}  "
                      f"agreement {a['agreement']:.2f} (ref->ours {a['ref_to_ours']:.2f}, ours->ref {a['ours_to_ref']:.2f}, "
                      f"frames {a['frame']:.2f})", file=sys.stderr)
        if not found:
            print(f"no reference output (*.total.json, ...) beside {base}", file=sys.stderr)
    return 0


def _load(path_or_name: str, name: str | None = None):
    from laban.compiler.pipeline import load_score

    return load_score(path_or_name, name=name)


def cmd_render(args) -> int:
    from laban.lang.notation.render_svg import Layout, score_to_svg, write_picture

    score = _load(args.score, args.name)
    layout = Layout(px_per_s=args.px_per_s)
    if not args.output:
        sys.stdout.write(score_to_svg(score, layout))
        return 0
    p = write_picture(score, args.output, layout, scale=args.scale)
    print(f"wrote {p}", file=sys.stderr)
    return 0


def cmd_distance(args) -> int:
    import math

    from laban.lang.notation.distance import distance

    if args.poses < 2:
        raise _usage_error("LAB-I240", f"--poses must be at least 2, got {args.poses}")
    a, b = _load(args.a), _load(args.b)
    d = distance(a, b, method=args.method, n=args.poses)
    if args.json:
        print(json.dumps({"a": a.name, "b": b.name, "method": args.method, "poses": args.poses if args.method == "resample" else None,
                          "distance_rad": round(d, 6)}))
    else:
        extra = ""
        if args.method == "resample":
            extra = f"  (mean {math.degrees(d / (args.poses * 5)):.1f} deg per segment and pose over {args.poses} poses)"
        print(f"{d:.4f}{extra}")
    return 0


def cmd_cluster(args) -> int:
    from laban.lang.notation.cluster import cluster_scores, load_scores, variant_report
    from laban.lang.notation.distance import distance_matrix

    if args.k is not None and args.k < 1:
        raise _usage_error("LAB-I242", f"--k must be at least 1, got {args.k}")
    if args.poses < 2:
        raise _usage_error("LAB-I240", f"--poses must be at least 2, got {args.poses}")
    folder = args.folder
    if folder is None:
        from laban.stdlib_gestures import LIBRARY_DIR

        folder = LIBRARY_DIR
    scores, diags = load_scores(folder)
    _warn(diags)
    D = distance_matrix(scores, method=args.method, n=args.poses)
    c = cluster_scores(scores, k=args.k, threshold=args.threshold, linkage=args.linkage, matrix=D)
    concepts = {s.name: s.meta.concept for s in scores}
    rep = variant_report(c, concepts, D)
    if args.json:
        out = c.to_json()
        out.update({"method": args.method, "poses": args.poses, "linkage": args.linkage, "variants": rep})
        print(json.dumps(out, indent=2))
        return 0
    for i, cl in enumerate(c.clusters, start=1):
        conc = ", ".join(f"{k} {v}" for k, v in cl.concepts) or "-"
        print(f"cluster {i} ({len(cl.members)}): medoid {cl.medoid}; concepts: {conc}")
        print("  " + " ".join(cl.members))
    print(f"{len(scores)} scores, {len(c.clusters)} clusters ({args.method}, {args.linkage} linkage)")
    if c.purity is not None:
        print(f"concept purity {c.purity:.2f}")
    if rep["variant_pairs_same_cluster"] is not None:
        print(f"variants of one concept in the same cluster: {rep['variant_pairs_same_cluster']:.2f} of pairs "
              f"(chance {rep['chance_pairs_same_cluster']:.2f}); nearest score has the same concept: "
              f"{rep['nearest_neighbour_same_concept']:.2f} (chance {rep['chance_nearest_neighbour']:.2f})")
    return 0


def cmd_plot(args) -> int:
    from laban.lang.notation.plot import plot_gesture

    score = _load(args.score, args.name)
    p = plot_gesture(score, args.robot, args.output)
    # compile diagnostics (slowed moves, unreachable poses) are the backend's to report
    # with `laban compile`; the plot shows their effect.
    print(f"wrote {p}", file=sys.stderr)
    return 0
