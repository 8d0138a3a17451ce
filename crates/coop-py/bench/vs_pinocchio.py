"""Cost of one binding call, coop's against Pinocchio's Python binding, on the Panda (7 joints).

    pip install ./crates/coop-py pin
    python crates/coop-py/bench/vs_pinocchio.py [--calls 20000] [--rounds 9]

Both libraries get the same chain (panda_link0 -> panda_hand; Pinocchio's model reduced to it with
buildReducedModel, the fingers locked at 0, as tests/fixtures/generate.py builds the fixtures) and
the same float64 arrays. Each round times `--calls` calls of every (library, algorithm) in turn,
interleaved, so that the host's load affects all alike; the table gives the median over rounds of
the time per call in microseconds, and coop / Pinocchio. First the results are checked to agree.
"""

import argparse
import pathlib
import statistics
import time

import numpy as np
import pinocchio as pin

import coop

REPO = pathlib.Path(__file__).resolve().parents[3]
URDF = REPO / "robots" / "panda.urdf"


def pinocchio_chain():
    full = pin.buildModelFromUrdf(str(URDF))
    tip = full.frames[full.getFrameId("panda_hand", pin.BODY)].parentJoint
    on_path = set(full.supports[tip])
    lock = [j for j in range(1, full.njoints) if j not in on_path]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    return model, model.createData()


def per_call_us(f, calls):
    t0 = time.perf_counter_ns()
    for _ in range(calls):
        f()
    return (time.perf_counter_ns() - t0) / calls / 1000.0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--calls", type=int, default=20000)
    p.add_argument("--rounds", type=int, default=9)
    a = p.parse_args()

    chain = coop.Chain.from_urdf(URDF, "panda_link0", "panda_hand")
    model, data = pinocchio_chain()
    assert list(model.names)[1:] == chain.joint_names, (list(model.names), chain.joint_names)
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.uniform(-1, 1, 7) for _ in range(3))

    np.testing.assert_allclose(chain.rnea(q, qd, qdd), pin.rnea(model, data, q, qd, qdd), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(chain.crba(q), pin.crba(model, data, q), rtol=1e-9, atol=1e-9)

    cases = {
        ("rnea", "coop"): lambda: chain.rnea(q, qd, qdd),
        ("rnea", "pinocchio"): lambda: pin.rnea(model, data, q, qd, qdd),
        ("crba", "coop"): lambda: chain.crba(q),
        ("crba", "pinocchio"): lambda: pin.crba(model, data, q),
    }
    samples = {k: [] for k in cases}
    for _ in range(a.rounds):
        for k, f in cases.items():
            samples[k].append(per_call_us(f, a.calls))
    print(f"Panda (7 joints), {a.rounds} rounds x {a.calls} calls, median µs per call (min–max over rounds)")
    print(f"coop {coop.__version__}, Pinocchio {pin.__version__}, numpy {np.__version__}")
    print()
    print("| algorithm | coop.Chain | pinocchio | coop / pinocchio |")
    print("|---|---|---|---|")
    for algo in ("rnea", "crba"):
        c, pn = samples[(algo, "coop")], samples[(algo, "pinocchio")]
        mc, mp = statistics.median(c), statistics.median(pn)
        print(
            f"| {algo} | {mc:.3f} ({min(c):.3f}–{max(c):.3f}) | {mp:.3f} ({min(pn):.3f}–{max(pn):.3f}) "
            f"| {mc / mp:.2f} |"
        )


if __name__ == "__main__":
    main()
