"""Build thousands of random designs and count what becomes of them (issue 14 §3).

    python bench/bench_property.py [--designs 1000] [--seed 0] [--show 20]

Every design of tests/property_designs.py is built by `fabgen.pipeline.build` and
sorted into: built and valid; refused before any mesh (exit 2, one line naming the
field); failed after the build, which must be link collisions only (exit 1); and
crashes (anything else: a refusal after a mesh was made, another check failing, a
traceback), which must be 0. Prints the counts, the refusals' most common fields,
and every crash with the design that caused it.
"""

from __future__ import annotations

import argparse
import collections
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import seed as hypothesis_seed  # noqa: E402
from hypothesis.configuration import set_hypothesis_home_dir  # noqa: E402

# as tests/conftest.py: hypothesis would keep its constants cache in .hypothesis/ of the checkout
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="fabgen-hypothesis-"))

from property_designs import KINDS, designs, outcome  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--designs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--show", type=int, default=20, help="crashes to print in full")
    args = parser.parse_args()
    results = []

    @hypothesis_seed(args.seed)
    @settings(max_examples=args.designs, database=None, phases=[Phase.generate], deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(designs())
    def run(case):
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            result = outcome(case, Path(folder))
            results.append((result, time.perf_counter() - start, case))
            if len(results) % 50 == 0:
                counts = collections.Counter(r.kind for r, _, _ in results)
                print(f"  {len(results)} designs: " + ", ".join(f"{counts[k]} {k}" for k in KINDS),
                      file=sys.stderr, flush=True)

    start = time.perf_counter()
    run()
    elapsed = time.perf_counter() - start
    counts = collections.Counter(r.kind for r, _, _ in results)
    print(f"{len(results)} random designs in {elapsed:.0f} s (seed {args.seed})")
    labels = {"built": "built and valid", "refused": "refused before any mesh (exit 2)",
              "collision": "failed after the build: link collisions only (exit 1)",
              "crash": "crashes (must be 0)"}
    for kind in KINDS:
        times = [t for r, t, _ in results if r.kind == kind]
        mean = sum(times) / len(times) if times else 0.0
        print(f"  {labels[kind]:<56} {counts[kind]:5d}   mean {mean:5.2f} s")
    fields = collections.Counter(re.sub(r"\[\d+\]", "[]", r.detail.split(":")[0])
                                 for r, _, _ in results if r.kind == "refused")
    print("most common refusals: " + ", ".join(f"{f} {c}" for f, c in fields.most_common(12)))
    for field, _ in fields.most_common(5):
        example = next(r.detail for r, _, _ in results if r.kind == "refused"
                       and re.sub(r"\[\d+\]", "[]", r.detail.split(":")[0]) == field)
        print(f"  e.g. {example[:200]}")
    exercised = collections.Counter(f for r, _, _ in results for f in r.features)
    print("the built designs include: " + ", ".join(f"{c} with {f}" for f, c in sorted(exercised.items())))
    warned = collections.Counter(w for r, _, _ in results for w in r.warnings)
    print("numpy RuntimeWarnings in builds that went through (the CLI hides them): "
          + (", ".join(f"{w!r} x{c}" for w, c in warned.most_common(5)) or "none"))
    crashes = [(r, case) for r, _, case in results if r.kind == "crash"]
    for r, case in crashes[: args.show]:
        print(f"\nCRASH {r.detail}\n{case.yaml}")
    sys.exit(1 if crashes else 0)


if __name__ == "__main__":
    main()
