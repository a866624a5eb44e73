"""Pull a built finger's tendon in MuJoCo and plot its fingertip over fabgen's prediction.

    fabgen build templates/soft-sixthfinger.yaml
    python examples/pull_tendon.py out/soft-sixthfinger/sixth/sixth.xml fingertip.png

Needs ``mujoco`` and ``matplotlib`` (``pip install mujoco``). Reads the
finger's MJCF and the ``manifest.json`` beside it; ramps the motor's force
from 0 to the force at the target's fullest sample over ``--ramp`` seconds of
simulated time (``mj_step``, from rest), records the fingertip, and finds
MuJoCo's static equilibrium at each of the manifest's sample forces. The plot
shows, in the finger's frame (mm): the target, fabgen's predicted fingertip
path, MuJoCo's equilibria and the path of the ramped pull (which lags the
equilibria: the finger is damped, not massless).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mjcf", type=Path, help="a finger's <finger>.xml from fabgen build")
    parser.add_argument("png", type=Path, help="where to write the plot")
    parser.add_argument("--ramp", type=float, default=4.0, help="seconds of simulated time to full force")
    args = parser.parse_args()

    import mujoco
    from matplotlib.figure import Figure

    from fabgen.manifest import read_manifest
    from fabgen.simulation import mujoco_statics as ms

    manifest = read_manifest((args.mjcf.parent / "manifest.json").read_bytes(), "manifest.json")
    finger, prediction = manifest.finger, manifest.prediction
    model, data = ms.load(args.mjcf)
    full = float(prediction.force_n[-1])

    # the pull: the force ramps up, then holds for as long again
    ramped = []
    while data.time < 2 * args.ramp:
        ms.set_pull(model, data, finger, full * min(1.0, data.time / args.ramp))
        mujoco.mj_step(model, data)
        if len(ramped) <= data.time * 100:  # 100 samples per simulated second
            ramped.append(ms.finger_state(model, data, finger).fingertip_mm[:2])
    ramped = np.array(ramped)

    # the static equilibrium at each of the manifest's forces, each from the last
    static, qpos = [], None
    for force in prediction.force_n:
        ms.set_pull(model, data, finger, float(force))
        qpos = ms.equilibrium(model, data, qpos).qpos
        static.append(ms.finger_state(model, data, finger).fingertip_mm[:2])
    static = np.array(static)
    predicted = np.array(prediction.fingertip_mm)
    gap = np.linalg.norm(static - predicted, axis=1)

    figure = Figure(figsize=(7.0, 6.0), dpi=100, layout="constrained")
    ax = figure.add_subplot()
    target = np.array(prediction.target_fingertip_mm)
    ax.plot(target[:, 0], target[:, 1], "o", color="0.6", label="target")
    ax.plot(predicted[:, 0], predicted[:, 1], "-", color="#3572b0", linewidth=2,
            label="fabgen's prediction")
    ax.plot(static[:, 0], static[:, 1], "x", color="#d9822b", markersize=8,
            label=f"MuJoCo equilibria (at most {gap.max():.3f} mm off)")
    ax.plot(ramped[:, 0], ramped[:, 1], "--", color="#2a9d4b", label=f"MuJoCo, pulled over {args.ramp:g} s")
    ax.set(xlabel="x (mm)", ylabel="y (mm)", aspect="equal",
           title=f"{manifest.design.name} / {finger}: tendon pulled to {full:.3g} N")
    ax.legend(loc="best")
    figure.savefig(args.png)
    print(f"wrote {args.png}: MuJoCo's equilibria within {gap.max():.3f} mm of fabgen's prediction")


if __name__ == "__main__":
    main()
