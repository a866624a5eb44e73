"""The calibration kit's figures: the coupon model, the synthetic round trip, friction, photos, timings.

    python bench/bench_calibration.py [--seeds 20]

1. **Elastica.** The coupon model (:mod:`fabgen.mechanics.elastica`) against an
   independent energy minimum of the coupon (``tests/elastica_reference.py``),
   and the k the fit recovers from that reference's angles up to 1 rad, beside
   what ``q = m g d / k`` and small-angle beam theory would say from them.
2. **Round trip.** The template's coupons, synthetic readings of a printer unlike
   Table I (``tests/calibration_synthetic.py``: ±1 g, ±0.5 degrees, markers ±1
   degree askew, creep with 30-60 s holds), fitted: per level the true and the
   recovered k for seeds 1-3, then mean, sd and worst error over ``--seeds``.
3. **Friction.** mu per channel from synthetic capstan readings (±1 g).
4. **Photos.** Angles read from synthetic photos (tilted camera, blur, noise).
5. **Timings** of ``calibrate coupons`` and ``calibrate fit`` (wall, one run each).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from calibration_synthetic import TRUE_MU, friction_csv, measurement_csv  # noqa: E402
from elastica_reference import tip_angle_rad  # noqa: E402

from fabgen.mechanics.coupon_fit import CouponLoading, fit_coupon  # noqa: E402
from fabgen.mechanics.elastica import LeverLoads, angle_for_stiffness, weight_n  # noqa: E402
from fabgen.pipeline import calibrate_coupons, calibrate_fit, calibrate_friction  # noqa: E402

TRUE_K = {20.0: 3.9, 35.0: 5.6, 50.0: 9.8, 65.0: 17.0, 80.0: 27.5, 100.0: 40.0}
L = 13.0
COUPON = CouponLoading(L, (4.29, 0.254, 0.17), (13.6, 2.0, 0.0), (-0.4, 0.0, 0.0))


def elastica() -> None:
    print("1. elastica: model against an independent energy minimum, k recovered from its angles")
    print(f"{'k':>6} {'arm':>5} {'top g':>6} {'max q (rad)':>11} {'max |dq| (rad)':>14} {'k error':>9}"
          f" {'beam worst':>10} {'mgd worst':>9}")
    for k, arm, top in ((5.0, 10.0, 42.0), (9.0, 40.0, 31.0), (23.0, 20.0, 132.0), (46.0, 20.0, 285.0)):
        masses = np.linspace(0, top, 7)
        force = weight_n(np.column_stack([np.broadcast_to(COUPON.own_mass_g, (7, 3)), masses]))
        along, across = list(COUPON.own_along_mm) + [arm], list(COUPON.own_across_mm) + [0.0]
        reference = np.array([tip_angle_rad(k * L, L, f, along, across) for f in force])
        ours = angle_for_stiffness(k, LeverLoads.of(force, [along] * 7, [across] * 7), L)
        fit = fit_coupon(COUPON, masses, np.full(7, arm), reference)
        loads = COUPON.loads(masses[1:], arm)
        q = reference[1:] - fit.offset_rad
        beam = np.sum(loads.force_n * (loads.along_mm + L / 2), axis=1) / q
        mgd = weight_n(masses[1:]) * arm / (reference[1:] - reference[0])
        print(f"{k:6g} {arm:5g} {top:6g} {reference.max():11.3f} {np.max(np.abs(ours - reference)):14.1e}"
              f" {fit.stiffness_nmm_per_rad / k - 1:+9.1e} {np.max(np.abs(beam / k - 1)):10.1%}"
              f" {np.max(np.abs(mgd / k - 1)):9.1%}")


def round_trip(folder: Path, manifest, seeds: int, work: Path) -> None:
    print("\n2. round trip: true k, recovered k and error per level (N·mm/rad)")
    errors = []
    for seed in range(1, seeds + 1):
        (work / "m.csv").write_text(measurement_csv(manifest, TRUE_K, seed))
        levels = calibrate_fit(work / "m.csv", folder, work / "t.csv", "bench", "2026-03-01").result.levels
        errors.append([lv.stiffness_nmm_per_rad / TRUE_K[lv.infill_pct] - 1 for lv in levels])
        if seed <= 3:
            print(f"seed {seed}: " + "; ".join(f"{lv.infill_pct:g} %: {TRUE_K[lv.infill_pct]:g} -> "
                                               f"{lv.stiffness_nmm_per_rad:.3f} ({errors[-1][i]:+.2%})"
                                               for i, lv in enumerate(levels)))
    e = np.array(errors)
    print(f"over {seeds} seeds, per level " + ", ".join(f"{v:g} %" for v in TRUE_K))
    for name, row in (("mean", e.mean(axis=0)), ("sd", e.std(axis=0)), ("worst", np.abs(e).max(axis=0))):
        print(f"  {name:>5}: " + "  ".join(f"{v:+.2%}" for v in row))


def friction(folder: Path, manifest, work: Path) -> None:
    print("\n3. friction: mu true -> recovered (seeds 0-2)")
    for seed in range(3):
        (work / "f.csv").write_text(friction_csv(manifest, seed))
        results = calibrate_friction(work / "f.csv", folder, work / "mu.csv").result
        print(f"seed {seed}: " + "; ".join(f"{r.channel} {TRUE_MU[r.channel]:g} -> {r.mu:.4f} "
                                           f"({r.mu - TRUE_MU[r.channel]:+.4f})" for r in results))


def photos() -> None:
    try:
        from photo_synthetic import render

        from fabgen.calibration.photo import marker_angles
    except ImportError:
        print("\n4. photos: skipped (pip install 'fabgen[photo]')")
        return
    print("\n4. photos: angle read - true (degrees), per camera tilt")
    tilts = ((0.0, 0.0), (12.0, -8.0), (-15.0, 10.0), (20.0, 15.0))
    worst = 0.0
    for angle in (0.0, 4.0, 17.3, 35.0, 57.3, 72.0):
        row = []
        for tilt in tilts:
            (found,) = marker_angles(render(angle, tilt_deg=tilt, seed=int(angle * 10) + int(tilt[0]) + 100))
            row.append(found.angle_deg - angle)
            worst = max(worst, abs(row[-1]))
        print(f"  {angle:5.1f}: " + "  ".join(f"{v:+.3f}" for v in row))
    print(f"  worst {worst:.3f} degrees (tilts {tilts})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    elastica()
    with tempfile.TemporaryDirectory() as temporary:
        work = Path(temporary)
        start = time.perf_counter()
        folder = work / "coupons"
        manifest = calibrate_coupons(ROOT / "templates" / "soft-sixthfinger.yaml", folder).result.manifest
        coupons_s = time.perf_counter() - start
        (work / "m.csv").write_text(measurement_csv(manifest, TRUE_K, 1))
        start = time.perf_counter()
        calibrate_fit(work / "m.csv", folder, work / "t.csv", "bench", "2026-03-01")
        fit_s = time.perf_counter() - start
        round_trip(folder, manifest, args.seeds, work)
        friction(folder, manifest, work)
        photos()
        print(f"\n5. timings: calibrate coupons {coupons_s:.2f} s (12 coupons, friction block, plates), "
              f"calibrate fit {fit_s:.2f} s ({sum(len(c.steps) for c in manifest.stiffness)} readings)")


if __name__ == "__main__":
    main()
