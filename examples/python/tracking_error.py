"""The dual_two_link tracking-error figure from Python, notebook style: run the four controllers of
the paper case with `coop.Simulation(..., trace=True)` and draw e_x, e_y, e_θ with matplotlib.

    pip install ./crates/coop-py matplotlib
    python examples/python/tracking_error.py                  # -> tracking_error.png (60-s runs)
    python examples/python/tracking_error.py --duration 10 --out /tmp/e.png

Each cell below (`# %%`) runs on its own in Jupyter or VS Code.
"""

# %% Setup
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files only; drop this line in a notebook
import matplotlib.pyplot as plt
import numpy as np

import coop

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = REPO / "examples" / "dual_two_link" / "common.toml"
CONTROLLERS = ["ftismc_paper", "ftismc_tuned", "ctc", "pd_g"]

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--duration", type=float, default=None, help="override simulation.duration (s)")
parser.add_argument("--out", default="tracking_error.png", help="figure file (PNG, SVG or PDF by suffix)")
args, _ = parser.parse_known_args()

# %% Run each controller, keeping its traces
traces, summaries = {}, {}
for name in CONTROLLERS:
    overrides = {} if args.duration is None else {"simulation.duration": args.duration}
    scenario = coop.Scenario.load(SCENARIO, controller=name, overrides=overrides)
    sim = coop.Simulation(scenario, trace=True)
    summaries[name] = sim.run()
    traces[name] = sim.trace()
    print(f"{name:13s} RMS ‖e_p‖ = {summaries[name]['rms_error_norm_position']:.3e} m")

# %% The figure: one panel per object axis, all runs
fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
labels = ["e_x (m)", "e_y (m)", "e_θ (rad)"]
for name, tr in traces.items():
    for k, ax in enumerate(axes):
        ax.plot(tr["t"], tr["error"][:, k], label=name, linewidth=1.2)
for ax, label in zip(axes, labels):
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
axes[-1].set_xlabel("time t (s)")
axes[0].legend(loc="upper right", ncol=4, fontsize="small")
fig.suptitle("Tracking error e = x0 − x0d, dual two-link (Van, Ge & Ceglarek, Section 6)")
fig.tight_layout()
fig.savefig(args.out, dpi=120)
print(f"wrote {args.out}")

# %% The same numbers as summary.json, from the traces
for name, tr in traces.items():
    e_p = np.linalg.norm(tr["error"][:, :2], axis=1)
    print(f"{name:13s} RMS ‖e_p‖ from the trace = {np.sqrt(np.mean(e_p**2)):.3e} m")
