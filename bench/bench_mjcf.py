"""How far MuJoCo is from fabgen's statics, per template and hinges per flexure; and what it costs.

    python bench/bench_mjcf.py [--hinges 1 2 4 8 16]

Builds every template and a design with switched joints 3 and 5 (as
tests/test_mjcf.py does), writes its MJCF at each hinge count and finds
MuJoCo's static equilibrium at five tendon forces up to the one the finger
needs at its fullest sample. Prints, per design and hinge count, the worst
joint-angle error (summed hinge angles against fabgen's joint angles), the
worst fingertip error and the worst tendon-travel error.

Then, at 8 hinges on the first synergy, the two choices of
fabgen.simulation.model against their alternatives: hinges left free (no
coupling) and face sites on the faces (no inset); and the costs: the MJCF of a
finger (text), a MuJoCo step, and the simulated time to settle below 1e-6 rad/s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from fabgen.design import MountSpec, SimulationSpec  # noqa: E402
from fabgen.manifest import read_manifest  # noqa: E402
from fabgen.pipeline import build  # noqa: E402
from fabgen import simulation  # noqa: E402
from fabgen.simulation import finger_mjcf  # noqa: E402
from fabgen.simulation import model as sim_model  # noqa: E402
from fabgen.simulation import mujoco_statics as ms  # noqa: E402
from test_mjcf import levels, switched_design  # noqa: E402


def designs(folder: Path) -> dict:
    paths = {p.stem: p for p in sorted((ROOT / "templates").glob("*.yaml"))}
    paths["switched"] = switched_design(folder)
    out = {}
    for name, path in paths.items():
        result = build(path, folder / "out", report=False)
        (finger,) = [d for d in sorted(result.out_dir.iterdir()) if d.is_dir()]
        out[name] = (finger, read_manifest((finger / "manifest.json").read_bytes(), finger.name))
    return out


def measure(finger: Path, manifest, hinges: int, name: str = "bench.xml"):
    path = finger / name
    path.write_bytes(finger_mjcf(manifest, SimulationSpec(hinges_per_flexure=hinges), MountSpec()))
    model, data = ms.load(path)
    return ms.agreement(model, data, manifest, levels(manifest))


def row(label: str, result) -> str:
    return (f"| {label} | {result.worst_joint_rad:.2g} | {result.worst_fingertip_mm:.2g} | "
            f"{100 * result.worst_travel:.2g} % |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hinges", type=int, nargs="+", default=[1, 2, 4, 8])
    args = parser.parse_args()
    import mujoco

    with tempfile.TemporaryDirectory() as tmp:
        built = designs(Path(tmp))
        print("| design | hinges | worst joint (rad) | fingertip (mm) | travel |")
        print("|---|---|---|---|---|")
        for name, (finger, manifest) in built.items():
            for n in args.hinges:
                print(row(f"{name} | {n}", measure(finger, manifest, n)))
        finger, manifest = built["soft-sixthfinger"]
        print("\nsoft-sixthfinger at 8 hinges, the model's choices against their alternatives:\n")
        print("| model | worst joint (rad) | fingertip (mm) | travel |")
        print("|---|---|---|---|")
        print(row("coupled hinges, inset face sites (fabgen)", measure(finger, manifest, 8)))
        with mock.patch.object(sim_model, "site_inset_mm", lambda l, n: 0.0):
            print(row("coupled hinges, sites on the faces", measure(finger, manifest, 8)))
        for n in (8, 32):
            with mock.patch.object(simulation, "finger_model", _uncoupled(sim_model.finger_model)):
                print(row(f"free hinges ({n}), inset face sites", measure(finger, manifest, n)))
        costs(finger, manifest, mujoco)


def _uncoupled(make):
    def uncoupled(*args, **kwargs):
        import dataclasses

        return dataclasses.replace(make(*args, **kwargs), couplings=())
    return uncoupled


def costs(finger: Path, manifest, mujoco) -> None:
    spec = SimulationSpec()
    samples = []
    for _ in range(21):
        start = time.perf_counter()
        finger_mjcf(manifest, spec, MountSpec())
        samples.append(time.perf_counter() - start)
    print(f"\nMJCF text of the 7-module finger: {1000 * statistics.median(samples):.2f} ms (median of 21)")
    model, data = ms.load(_write(finger, manifest, spec))
    ms.set_pull(model, data, manifest.finger, levels(manifest)[-1])
    start = time.perf_counter()
    settled = ms.settle(model, data, speed=1e-6, max_time_s=30.0)
    wall = time.perf_counter() - start
    steps = settled / model.opt.timestep
    print(f"MuJoCo: {model.nv} dofs, {model.neq} couplings; a step {1e6 * wall / steps:.0f} µs; "
          f"settles below 1e-6 rad/s in {settled:.2f} s simulated ({wall:.2f} s wall)")


def _write(finger: Path, manifest, spec) -> Path:
    path = finger / "bench-costs.xml"
    path.write_bytes(finger_mjcf(manifest, spec, MountSpec()))
    return path


if __name__ == "__main__":
    main()
