"""coop's controllers on a MuJoCo plant beside coop's own constrained plant.

    python examples/mujoco/run.py                               # dual_two_link, 60 s, three controllers
    python examples/mujoco/run.py --case dual_arm_spatial       # the dual UR5 case, 12 s
    python examples/mujoco/run.py --duration 5 --solref 0.02    # shorter, MuJoCo's default stiffness
    python examples/mujoco/run.py --friction                    # examples/friction_grasp's slip threshold
    python examples/mujoco/run.py --friction-sweep              # what moves FTISMC's threshold on MuJoCo

Needs `pip install ./crates/coop-py mujoco`. Prints one table per case: for each controller the RMS
and max of ‖e_p‖ (the object position error against the reference) on coop's plant and on MuJoCo's,
their relative difference, and MuJoCo's largest grasp constraint violation.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time

import coop

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from coop_mujoco import MujocoOptions, run_mujoco, run_mujoco_contact  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
CASES = {
    "dual_two_link": (REPO / "examples/dual_two_link/common.toml", ["ftismc_tuned", "ctc", "pd_g"]),
    "dual_arm_spatial": (REPO / "examples/dual_arm_spatial/common.toml", ["ftismc", "ctc", "pd_g"]),
}


def progress(text):
    sys.stderr.write(text)
    sys.stderr.flush()


def compare(case, controllers, duration, opts):
    path, default = CASES[case]
    rows = []
    names = controllers or default
    for i, name in enumerate(names, 1):
        overrides = {} if duration is None else {"simulation.duration": duration}
        sc = coop.Scenario.load(path, controller=name, overrides=overrides)
        # Progress on stderr (the tables are stdout's): each run takes seconds to tens of seconds.
        start = time.monotonic()
        progress(f"{case} {i}/{len(names)} {name}: coop's plant, {sc.duration:g} s simulated ...")
        ours = coop.Simulation(sc).run()
        progress(f" {time.monotonic() - start:.1f} s; MuJoCo ...")
        start = time.monotonic()
        theirs = run_mujoco(sc, opts)
        progress(f" {time.monotonic() - start:.1f} s\n")
        rows.append((name, sc.duration, ours, theirs))
    return rows


def table(case, rows, opts):
    out = [
        f"{case} on MuJoCo {__import__('mujoco').__version__} (integrator {opts.integrator}, "
        f"{opts.substeps} step(s) per control period, solref {opts.solref[0]:g} s) beside coop's constrained plant",
        "",
        "| controller   | T (s) | coop RMS ‖e_p‖ | MuJoCo RMS ‖e_p‖ | MuJoCo vs coop | coop max ‖e_p‖ | MuJoCo max ‖e_p‖ | MuJoCo grasp violation | ok (coop / MuJoCo) |",
        "|--------------|-------|----------------|------------------|----------------|----------------|------------------|------------------------|--------------------|",
    ]
    for name, T, ours, theirs in rows:
        rel = theirs["rms_error_norm_position"] / ours["rms_error_norm_position"] - 1.0
        ok = f"{'yes' if ours['ok'] else 'NO'} / {'yes' if theirs['ok'] else 'NO'}"
        out.append(
            f"| {name:<12} | {T:5.1f} | {ours['rms_error_norm_position']:14.4e} | "
            f"{theirs['rms_error_norm_position']:16.4e} | {100 * rel:+12.4f} % | "
            f"{ours['max_error_norm_position']:14.4e} | {theirs['max_error_norm_position']:16.4e} | "
            f"{theirs['max_constraint_violation']:20.2e} m | {ok:<18} |"
        )
    order_coop = [r[0] for r in sorted(rows, key=lambda r: r[2]["rms_error_norm_position"])]
    order_mj = [r[0] for r in sorted(rows, key=lambda r: r[3]["rms_error_norm_position"])]
    out += [
        "",
        f"ordering by RMS ‖e_p‖: coop {' < '.join(order_coop)}; MuJoCo {' < '.join(order_mj)}"
        + (" (the same)" if order_coop == order_mj else " (DIFFERENT)"),
    ]
    return "\n".join(out)


FRICTION = REPO / "examples/friction_grasp"
FRICTION_CONTROLLERS = ["ftismc_tuned", "ctc", "pd_g"]
# MuJoCo's contact parameters: its defaults, and as stiff as the grasps' equality constraints.
CONTACT_SETTINGS = [
    ("defaults", {}),
    ("stiff", {"contact_solref": (0.002, 1.0), "contact_solimp": (0.99, 0.999, 0.001, 0.5, 2.0)}),
]


def friction_scenario(controller, squeeze, duration):
    overrides = {"simulation.squeeze": squeeze}
    if duration is not None:
        overrides["simulation.duration"] = duration
    return coop.Scenario.load(FRICTION / f"{controller}.toml", overrides=overrides)


def coop_run(controller, squeeze, duration):
    return coop.Simulation(friction_scenario(controller, squeeze, duration)).run()


def coop_drops(controller, squeeze, duration):
    s = coop_run(controller, squeeze, duration)
    return any(e["kind"] == "drop" for e in s["events"]) or not s["ok"]


def mujoco_run(controller, squeeze, duration, opts):
    return run_mujoco_contact(friction_scenario(controller, squeeze, duration), opts)


def threshold(drops, lo=1.0, hi=6.0, tol=0.01):
    """The squeeze between dropping and carrying, by bisection on [lo, hi] (drops at lo, carries at
    hi: checked), to `tol`; returns the midpoint of the last bracket."""
    if not drops(lo) or drops(hi):
        raise SystemExit(f"no threshold in [{lo}, {hi}]: drops({lo}) = {drops(lo)}, drops({hi}) = {drops(hi)}")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if drops(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def friction_compare(controllers, duration, opts):
    """examples/friction_grasp on coop's contact plant and on MuJoCo's (each tip a sphere touching
    the cube's box, condim 3, elliptic cones, the same μ): the squeeze threshold between dropping
    and carrying the cube, and MuJoCo's creep where it carries."""
    import mujoco

    out = [
        f"examples/friction_grasp (mu = 0.5) on MuJoCo {mujoco.__version__} (integrator {opts.integrator}, "
        f"{opts.substeps} step(s) per control period, tip spheres of {1e3 * opts.tip_radius:g} mm) beside coop's contact plant",
        "",
        "| controller | coop threshold (N) | MuJoCo, contact defaults (N) | vs coop | MuJoCo, stiff contacts (N) | vs coop | max slip at 4 N, coop / MuJoCo defaults / stiff (mm) | at 6 N (mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for i, name in enumerate(controllers or FRICTION_CONTROLLERS, 1):
        progress(f"friction {i}: {name} ...")
        ours = threshold(lambda f: coop_drops(name, f, duration))
        cells = [f"{ours:.3f}"]
        creep = {}
        for label, keys in CONTACT_SETTINGS:
            o = dataclasses.replace(opts, **keys)
            theirs = threshold(lambda f: mujoco_run(name, f, duration, o)["dropped"] is not None)
            cells += [f"{theirs:.3f}", f"{100 * (theirs / ours - 1):+.1f} %"]
            creep[label] = {f: max(mujoco_run(name, f, duration, o)["max_slip_distance"]) for f in (4.0, 6.0)}
        progress(" done\n")
        creep["coop"] = {f: max(coop_run(name, f, duration)["max_slip_distance"]) for f in (4.0, 6.0)}
        c4, c6 = (" / ".join(f"{1e3 * creep[k][f]:.3f}" for k in ("coop", "defaults", "stiff")) for f in (4.0, 6.0))
        out.append(f"| {name} | " + " | ".join(cells) + f" | {c4} | {c6} |")
    T = duration if duration is not None else coop.Scenario.load(FRICTION / "ctc.toml").duration
    out += ["", f"{T:g}-s runs; threshold by bisection on [1, 6] N to 0.01 N (the midpoint of the last bracket); "
            "max slip: the largest of the two tips' slip along the faces"]
    return "\n".join(out)


# The contact settings of `--friction-sweep`: (label, MujocoOptions fields), MuJoCo's default
# contacts first, then stiffer time constants (solref[0], s) and impedances (solimp), a finer
# timestep (substeps per 1-ms control period, for time constants below 2 ms: MuJoCo raises a
# solref[0] below two timesteps to that) and MuJoCo's noslip post-processing (no creep).
STIFF_IMP = (0.99, 0.999, 0.001, 0.5, 2.0)
SWEEP_SETTINGS = [
    ("solref 0.02, solimp 0.9/0.95 (MuJoCo's defaults)", {}),
    ("solref 0.01, solimp 0.9/0.95", {"contact_solref": (0.01, 1.0)}),
    ("solref 0.005, solimp 0.9/0.95", {"contact_solref": (0.005, 1.0)}),
    ("solref 0.002, solimp 0.9/0.95", {"contact_solref": (0.002, 1.0)}),
    ("solref 0.02, solimp 0.99/0.999", {"contact_solimp": STIFF_IMP}),
    ("solref 0.005, solimp 0.99/0.999", {"contact_solref": (0.005, 1.0), "contact_solimp": STIFF_IMP}),
    ("solref 0.002, solimp 0.99/0.999 (--friction's stiff)", {"contact_solref": (0.002, 1.0), "contact_solimp": STIFF_IMP}),
    ("solref 0.002, solimp 0.99/0.999, 4 substeps", {"contact_solref": (0.002, 1.0), "contact_solimp": STIFF_IMP, "substeps": 4}),
    ("solref 0.0005, solimp 0.99/0.999, 4 substeps", {"contact_solref": (0.0005, 1.0), "contact_solimp": STIFF_IMP, "substeps": 4}),
    ("solref 0.002, solimp 0.99/0.999, noslip 10", {"contact_solref": (0.002, 1.0), "contact_solimp": STIFF_IMP, "noslip_iterations": 10}),
]
SWEEP_SQUEEZE = [2.8, 2.9, 3.0, 3.1, 3.2, 3.3, 3.4]


def friction_sweep(controller, duration, opts):
    """What moves MuJoCo's squeeze threshold for `controller` (default ftismc_tuned): the
    threshold under each of SWEEP_SETTINGS beside coop's, then, squeeze by squeeze around it,
    each plant's largest slip and whether it dropped the cube."""
    import mujoco

    name = controller or "ftismc_tuned"
    progress(f"sweep {name}: coop ...")
    ours = threshold(lambda f: coop_drops(name, f, duration))
    out = [
        f"examples/friction_grasp {name} (mu = 0.5) on MuJoCo {mujoco.__version__} (integrator {opts.integrator}, "
        f"tip spheres of {1e3 * opts.tip_radius:g} mm): the squeeze threshold by contact setting; coop's is {ours:.3f} N",
        "",
        "| MuJoCo contacts | threshold (N) | vs coop | max slip at 4 N (mm) |",
        "|---|---|---|---|",
    ]
    for label, keys in SWEEP_SETTINGS:
        progress(f" [{label}]")
        o = dataclasses.replace(opts, **keys)
        theirs = threshold(lambda f: mujoco_run(name, f, duration, o)["dropped"] is not None)
        creep = max(mujoco_run(name, 4.0, duration, o)["max_slip_distance"])
        out.append(f"| {label} | {theirs:.3f} | {100 * (theirs / ours - 1):+.1f} % | {1e3 * creep:.3f} |")
    out += ["", squeeze_table(name, duration, opts)]
    progress(" done\n")
    T = duration if duration is not None else coop.Scenario.load(FRICTION / "ctc.toml").duration
    out += ["", f"{T:g}-s runs; threshold by bisection on [1, 6] N to 0.01 N; MuJoCo drops: every contact open "
            f"for 20 ms or a tip 45 mm from its start; coop drops: its `drop` event"]
    return "\n".join(out)


def squeeze_table(name, duration, opts):
    """Squeeze by squeeze around FTISMC's threshold (SWEEP_SQUEEZE): coop's and MuJoCo's (stiff
    and default contacts) largest slip of each contact and when the cube was dropped."""
    stiff = dataclasses.replace(opts, contact_solref=(0.002, 1.0), contact_solimp=STIFF_IMP)
    out = [
        "| squeeze (N) | coop: max slip left / right (mm), dropped | MuJoCo stiff: max slip left / right (mm), dropped (s) | MuJoCo defaults: the same |",
        "|---|---|---|---|",
    ]
    for f in SWEEP_SQUEEZE:
        progress(f" {f}")
        c = coop_run(name, f, duration)
        cd = next((e["t"] for e in c["events"] if e["kind"] == "drop"), None)
        cells = [" / ".join(f"{1e3 * d:.1f}" for d in c["max_slip_distance"]) + (f", {cd:.3f}" if cd is not None else ", held")]
        for o in (stiff, opts):
            m = mujoco_run(name, f, duration, o)
            cells.append(" / ".join(f"{1e3 * d:.1f}" for d in m["max_slip_distance"]) +
                         (f", {m['dropped']:.3f}" if m["dropped"] is not None else ", held"))
        out.append(f"| {f:.1f} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--case", choices=sorted(CASES), action="append", help="default: dual_two_link")
    p.add_argument("--controller", action="append", help="controller entries (default: the case's three)")
    p.add_argument("--duration", type=float, help="override simulation.duration (s)")
    p.add_argument("--integrator", default="RK4", choices=["RK4", "Euler", "implicit", "implicitfast"])
    p.add_argument("--substeps", type=int, default=1, help="MuJoCo steps per control period")
    p.add_argument("--solref", type=float, default=0.002, help="grasp constraints' time constant (s)")
    p.add_argument(
        "--mujoco-defaults",
        action="store_true",
        help="MuJoCo's own defaults instead: Euler, solref 0.02 s, solimp 0.9 0.95 0.001",
    )
    p.add_argument(
        "--friction",
        action="store_true",
        help="examples/friction_grasp's contact grasps: the squeeze threshold on coop's plant and on MuJoCo's",
    )
    p.add_argument(
        "--friction-sweep",
        action="store_true",
        help="what moves MuJoCo's friction-grasp threshold: contact stiffness, timestep, noslip (one controller)",
    )
    a = p.parse_args(argv)
    if a.substeps < 1:
        p.error("--substeps must be at least 1")
    if a.solref <= 0:
        p.error("--solref must be positive")
    opts = MujocoOptions(integrator=a.integrator, substeps=a.substeps, solref=(a.solref, 1.0))
    if a.mujoco_defaults:
        opts = MujocoOptions(
            integrator="Euler", substeps=a.substeps, solref=(0.02, 1.0), solimp=(0.9, 0.95, 0.001, 0.5, 2.0)
        )
    if a.friction:
        print(friction_compare(a.controller, a.duration, opts))
        return
    if a.friction_sweep:
        if a.controller and len(a.controller) > 1:
            p.error("--friction-sweep takes one --controller")
        print(friction_sweep(a.controller[0] if a.controller else None, a.duration, opts))
        return
    for case in a.case or ["dual_two_link"]:
        rows = compare(case, a.controller, a.duration, opts)
        print(table(case, rows, opts))
        print()


if __name__ == "__main__":
    main()
