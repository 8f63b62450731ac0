#!/usr/bin/env python3
"""Checks our stable poses against trimesh's compute_stable_poses, an independent
implementation of the same quasi-static model (land on a hull facet with the probability of its
solid angle from the centre of mass, topple until stable).

For every generated mesh (rpo scene draw), every pose of ours with probability >= 5 % must be a
pose of trimesh's on the same facet (the same down direction in the object frame, within 1
degree), with probabilities within 0.05, and every trimesh pose >= 5 % must be one of ours.

Usage: scripts/check_stable_poses.py [--rpo PATH] [--count N] [--seed S] [--shapes LIST]
Needs: pip install trimesh numpy scipy networkx
"""

import argparse
import json
import subprocess
import sys

import numpy as np
import trimesh

MIN_PROBABILITY = 0.05
MAX_PROBABILITY_ERROR = 0.05
SAME_FACET_DEG = 1.0


def trimesh_poses(vertices, triangles=None):
    """(down direction in the object frame, probability) of trimesh's stable poses. A mesh that
    is not convex rests on its hull about its own centre of mass (trimesh's, from its
    triangles), not the hull's."""
    hull = trimesh.convex.convex_hull(np.asarray(vertices))
    centre = hull.center_mass
    if triangles is not None:
        mesh = trimesh.Trimesh(np.asarray(vertices), np.asarray(triangles), process=False)
        assert mesh.is_watertight, "a generated mesh is closed"
        centre = mesh.center_mass
    transforms, probs = trimesh.poses.compute_stable_poses(
        hull, center_mass=centre, sigma=0.0, n_samples=1
    )
    out = []
    for t, p in zip(transforms, probs):
        # The transform puts the object on the plane z = 0: world -z in the object frame.
        down = t[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        out.append((down / np.linalg.norm(down), float(p)))
    return out


def merged(poses):
    """Poses on one facet (trimesh may list coplanar triangles apart) summed."""
    out = []
    for down, p in poses:
        for k, (d, q) in enumerate(out):
            if np.degrees(np.arccos(np.clip(np.dot(d, down), -1, 1))) < SAME_FACET_DEG:
                out[k] = (d, q + p)
                break
        else:
            out.append((down, p))
    return out


def match(ours, theirs):
    """Failures, as lines."""
    failures = []
    for label, a, b in (("ours", ours, theirs), ("trimesh's", theirs, ours)):
        for down, p in a:
            if p < MIN_PROBABILITY:
                continue
            near = [
                q
                for d, q in b
                if np.degrees(np.arccos(np.clip(np.dot(d, down), -1, 1))) < SAME_FACET_DEG
            ]
            if not near:
                failures.append(f"{label} pose down {np.round(down, 3)} p={p:.3f} has no match")
            elif abs(near[0] - p) > MAX_PROBABILITY_ERROR:
                failures.append(
                    f"{label} pose down {np.round(down, 3)}: p={p:.3f} vs {near[0]:.3f}"
                )
    return failures


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rpo", default="target/release/rpo", help="the rpo binary")
    ap.add_argument("--count", type=int, default=6, help="meshes per family")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--shapes",
        default="prisms,frusta,pyramids,ellipsoids,capsules,random_hulls,l_shapes,t_shapes,"
        "bottles,mugs",
        help="families (mesh ones: cylinders are analytic here, trimesh needs a mesh)",
    )
    args = ap.parse_args()
    draws = json.loads(
        subprocess.run(
            [args.rpo, "scene", "draw", "--shapes", args.shapes, "--count", str(args.count),
             "--seed", str(args.seed)],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    rows, failed = {}, 0
    for d in draws:
        ours = [(np.asarray(p["down"]), p["probability"]) for p in d["stable_poses"]]
        theirs = merged(trimesh_poses(d["vertices"], d.get("triangles")))
        failures = match(ours, theirs)
        errors = [
            abs(p - q)
            for down, p in ours
            for e, q in theirs
            if p >= MIN_PROBABILITY
            and np.degrees(np.arccos(np.clip(np.dot(e, down), -1, 1))) < SAME_FACET_DEG
        ]
        row = rows.setdefault(d["family"], [0, 0, 0.0])
        row[0] += 1
        row[1] += not failures
        row[2] = max(row[2], max(errors, default=0.0))
        if failures:
            failed += 1
            print(f"MISMATCH {d['family']} {d['params']}:", file=sys.stderr)
            for f in failures:
                print(f"  {f}", file=sys.stderr)
    print(f"| family | meshes | agree | largest probability difference (poses >= {MIN_PROBABILITY:.0%}) |")
    print("|---|---|---|---|")
    for family, (n, ok, worst) in rows.items():
        print(f"| {family} | {n} | {ok} | {worst:.4f} |")
    total = sum(r[0] for r in rows.values())
    print(f"{total - failed} of {total} meshes agree with trimesh {trimesh.__version__}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
