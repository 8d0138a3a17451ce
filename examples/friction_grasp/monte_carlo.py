#!/usr/bin/env python3
"""Monte Carlo of the friction grasp: the wrench-distribution program (QP) against the
pseudo-inverse with the same mean squeeze.

Runs `coop sweep` on monte_carlo.toml once per variant (each variant's sweep file is written into
OUT/<variant>/sweep.toml: monte_carlo.toml with the variant's keys added to its [set]), then
prints a Markdown table and draws OUT/monte_carlo.png (+ .svg):

    python3 examples/friction_grasp/monte_carlo.py --out runs/friction_mc [--coop PATH]
        [--samples N] [--jobs 2]

Order: every QP variant first; then, for each, the pseudo-inverse whose `simulation.squeeze` is
that QP variant's mean squeeze (defined below), on the same draws.

Definitions (per run, from OUT/<variant>/runs/<run>/summary.json and run.mcap):
- slipped: the largest `max_slip_distance` of the two contacts exceeds SLIP_THRESHOLD (10 µm, the
  hold criterion of the contact plant's analytic test);
- dropped: a `drop` event (every contact open), or the run stopped on a non-finite state (the
  plant's dropped-object NaN: `... is not finite`), or it stopped (ok = false) after a contact
  opened (`contact_lost`);
- feasible (QP): `qp_infeasible_steps` = 0;
- mean squeeze: the time mean, over the run's logged samples (`/contacts`, 50 Hz) where neither
  contact is open, of the mean of the two contacts' normal forces in the plant. The contacts face each other along the cube's x
  axis, so the difference of their normal forces is what accelerates the cube along x and their
  mean is the internal (squeezing) part: for the pseudo-inverse it is the set squeeze (the
  table's last column shows it measured). A variant's mean squeeze is the mean over its runs.
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
SWEEP = HERE / "monte_carlo.toml"
SLIP_THRESHOLD = 1e-5  # m

# The QP variants: least squeeze in the friction cones. The first with the least normal force of
# the contact test (f_min = 3 N) and the cones as the plant's; the second with a 40 % friction
# safety factor on the program's cones and f_min = 1 N; the third with the cones made robust to
# the disturbance the program does not know, bounded by what the sweep draws: amplitudes of at
# most 0.4 N per axis, so ‖F_d‖ = ‖[a sin t, b cos t]‖ ≤ max(a, b) ≤ 0.4 N (docs/system.md,
# "Robust cones").
QP_VARIANTS = [
    (
        "qp_fmin3",
        "QP, f_min = 3 N",
        {
            "distribution.kind": '"qp"',
            "distribution.objective": '"least_squeeze"',
            "distribution.f_min": "3.0",
        },
    ),
    (
        "qp_scale06",
        "QP, f_min = 1 N, friction_scale = 0.6",
        {
            "distribution.kind": '"qp"',
            "distribution.objective": '"least_squeeze"',
            "distribution.f_min": "1.0",
            "distribution.friction_scale": "0.6",
        },
    ),
    (
        "qp_bound04",
        "QP, disturbance_force_bound = 0.4 N",
        {
            "distribution.kind": '"qp"',
            "distribution.objective": '"least_squeeze"',
            "distribution.disturbance_force_bound": "0.4",
        },
    ),
]


def coop_binary(arg):
    if arg:
        return arg
    if os.environ.get("COOP_BIN"):
        return os.environ["COOP_BIN"]
    built = REPO / "target" / "release" / "coop"
    if built.is_file():
        return str(built)
    found = shutil.which("coop")
    if found:
        return found
    sys.exit("no coop binary: pass --coop PATH, set COOP_BIN, or `cargo build --release -p coop-cli`")


def variant_sweep(out_dir, keys, samples):
    """monte_carlo.toml with `keys` set in [set] (later lines win), the scenario path absolute and
    optionally fewer samples; written to out_dir/sweep.toml."""
    text = SWEEP.read_text()
    text = text.replace('scenario = "ctc.toml"', f"scenario = {json.dumps(str(HERE / 'ctc.toml'))}", 1)
    added = "".join(f'"{k}" = {v}\n' for k, v in keys.items())
    # Keys of [set] the variant sets are replaced (TOML refuses a key twice).
    for k in keys:
        text = re.sub(rf'^"{re.escape(k)}" = .*\n', "", text, flags=re.M)
    text = text.replace("[set]\n", "[set]\n" + added, 1)
    if samples is not None:
        text = re.sub(r"^samples = \d+$", f"samples = {samples}", text, count=1, flags=re.M)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "sweep.toml"
    path.write_text(text)
    return path


def run_sweep(coop, sweep, out_dir, jobs):
    t0 = time.monotonic()
    subprocess.run(
        ["nice", "-n", "10", coop, "sweep", str(sweep), "--out", str(out_dir), "--jobs", str(jobs),
         "--log", "--quiet", "--redo"],
        check=True, stdout=subprocess.DEVNULL,
    )
    return time.monotonic() - t0


def mean_normal_force(mcap_path):
    from mcap.reader import make_reader

    total, n = 0.0, 0
    with open(mcap_path, "rb") as f:
        for _, _, msg in make_reader(f).iter_messages(topics=["/contacts"]):
            c = json.loads(msg.data)
            if c["left"]["mode"] < 2 and c["right"]["mode"] < 2:
                total += 0.5 * (c["left"]["normal_force"] + c["right"]["normal_force"])
                n += 1
    return total / n if n else float("nan")


def load_runs(out_dir):
    rows = {}
    for d in sorted((out_dir / "runs").iterdir()):
        s = json.loads((d / "summary.json").read_text())
        if "max_slip_distance" not in s:
            raise SystemExit(f"{d}: no contact summary ({s.get('reason')})")
        reason = s.get("reason") or ""
        kinds = {e["kind"] for e in s.get("events", [])}
        dropped = (
            "drop" in kinds
            or "not finite" in reason
            or (not s["ok"] and s.get("contact_lost") is not None)
        )
        slipped = max(s["max_slip_distance"]) > SLIP_THRESHOLD
        rows[d.name] = {
            "ok": s["ok"],
            "reason": reason,
            "slipped": slipped,
            "dropped": dropped,
            "failed": slipped or dropped,
            "other_stop": (not s["ok"]) and not dropped,
            "rms": s["rms_error_norm_position"],
            "peak_internal": s["max_internal_force"],
            "infeasible": s.get("qp_infeasible_steps"),
            "max_solve_us": s.get("max_qp_solve_us"),
            "squeeze": mean_normal_force(d / "run.mcap"),
        }
    return rows


def draws(out_dir):
    """Per run: (payload mass, mu_left, mu_right) from results.csv."""
    import csv

    with open(out_dir / "results.csv") as f:
        r = list(csv.DictReader(f))
    out = {}
    for row in r:
        m = float(re.search(r"cube_([0-9.]+)\.toml", row["object.file"]).group(1))
        out[row["run"]] = (m, float(row["arms.left.friction"]), float(row["arms.right.friction"]))
    return out


def fmt(x, digits=1):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def summarize(name, label, rows, partner=None):
    runs = list(rows.values())
    n = len(runs)
    feasible = [r for r in runs if r["infeasible"] in (None, 0)]
    held = [r for r in runs if not r["failed"]]
    line = {
        "variant": name,
        "label": label,
        "runs": n,
        "feasible": len(feasible) if runs[0]["infeasible"] is not None else None,
        "slip": sum(r["slipped"] for r in runs),
        "drop": sum(r["dropped"] for r in runs),
        "fail": sum(r["failed"] for r in runs),
        "fail_feasible": sum(r["failed"] for r in feasible),
        "other_stop": sum(r["other_stop"] for r in runs),
        "rms_held_mm": 1e3 * sum(r["rms"] for r in held) / len(held) if held else None,
        "peak_internal_median": sorted(r["peak_internal"] for r in held)[len(held) // 2] if held else None,
        "peak_internal_max": max((r["peak_internal"] for r in held), default=None),
        "squeeze": sum(r["squeeze"] for r in runs) / n,
        "max_solve_us": max((r["max_solve_us"] or 0.0 for r in runs), default=None)
        if runs[0]["max_solve_us"] is not None else None,
    }
    return line


def paired_rms(qp, pinv):
    """RMS tracking error of the runs where neither variant slips or drops (same draws)."""
    both = [k for k in qp if k in pinv and not qp[k]["failed"] and not pinv[k]["failed"]]
    if not both:
        return 0, None, None, None
    a = sum(qp[k]["rms"] for k in both) / len(both)
    b = sum(pinv[k]["rms"] for k in both) / len(both)
    worst = max(abs(qp[k]["rms"] / pinv[k]["rms"] - 1.0) for k in both)
    return len(both), 1e3 * a, 1e3 * b, worst


def figure(path, results, draw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = 9.8
    rows_n = (len(results) + 1) // 2
    fig, axes = plt.subplots(rows_n, 2, figsize=(10, 3.6 * rows_n), sharex=True, sharey=True, squeeze=False)
    for ax, (name, label, rows) in zip(axes.flat, results):
        for key, marker, colour, text in [
            ("held", "o", "tab:green", "held"),
            ("slipped", "x", "tab:orange", "slipped, carried"),
            ("dropped", "v", "tab:red", "dropped"),
        ]:
            xs, ys = [], []
            for run, r in rows.items():
                kind = "dropped" if r["dropped"] else ("slipped" if r["slipped"] else "held")
                if kind != key:
                    continue
                m, ml, mr = draw[run]
                xs.append(m * g / (ml + mr))
                ys.append(r["squeeze"])
            ax.scatter(xs, ys, marker=marker, color=colour, s=16, label=f"{text} ({len(xs)})")
        lim = max(m * g / (ml + mr) for m, ml, mr in draw.values())
        ax.plot([0, lim], [0, lim], color="grey", lw=0.8, ls="--", label="squeeze = m g / (μ₁+μ₂)")
        ax.set_title(label, fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    for ax in axes[-1]:
        ax.set_xlabel("static hold threshold m g / (μ₁ + μ₂) (N)")
    for ax in axes[:, 0]:
        ax.set_ylabel("mean squeeze (N)")
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=120)
    fig.savefig(path.with_suffix(".svg"))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, type=Path, help="output directory (one sub-directory per variant)")
    p.add_argument("--coop", help="the coop binary (default: $COOP_BIN, target/release/coop, or coop on PATH)")
    p.add_argument("--samples", type=int, help="draws per payload (default: monte_carlo.toml's 30)")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    p.add_argument("--json", type=Path, help="also write the table's figures as JSON here")
    a = p.parse_args()
    coop = coop_binary(a.coop)
    t0 = time.monotonic()
    table, figs, pairs, timing = [], [], [], []
    for name, label, keys in QP_VARIANTS:
        out = a.out / name
        timing.append((name, run_sweep(coop, variant_sweep(out, keys, a.samples), out, a.jobs)))
        qp = load_runs(out)
        line = summarize(name, label, qp)
        squeeze = round(line["squeeze"], 3)
        pname = f"pinv_{name}"
        plabel = f"pseudo-inverse, squeeze = {squeeze:.3f} N (the mean of {name})"
        pout = a.out / pname
        timing.append((pname, run_sweep(coop, variant_sweep(pout, {"simulation.squeeze": repr(squeeze)}, a.samples), pout, a.jobs)))
        pinv = load_runs(pout)
        pline = summarize(pname, plabel, pinv)
        table += [line, pline]
        figs += [(name, label, qp), (pname, plabel, pinv)]
        pairs.append((name, pname) + paired_rms(qp, pinv))
    draw = draws(a.out / QP_VARIANTS[0][0])
    figure(a.out / "monte_carlo", figs, draw)
    total = time.monotonic() - t0

    print("| variant | runs | QP feasible (runs) | slipped | dropped | slipped or dropped | of them feasible | RMS ‖e_pos‖ held (mm) | peak internal force held, median / max (N) | mean squeeze (N) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for t in table:
        frac = f"{t['fail']} ({100.0 * t['fail'] / t['runs']:.1f} %)"
        print(
            f"| {t['label']} | {t['runs']} | {t['feasible'] if t['feasible'] is not None else '–'} | {t['slip']} | {t['drop']} | {frac} | "
            f"{t['fail_feasible'] if t['feasible'] is not None else '–'} | {fmt(t['rms_held_mm'], 3)} | "
            f"{fmt(t['peak_internal_median'], 2)} / {fmt(t['peak_internal_max'], 2)} | {fmt(t['squeeze'], 3)} |"
        )
    print()
    print("| pair | runs neither slips | RMS ‖e_pos‖ QP / pseudo-inverse (mm) | difference | largest per-run difference |")
    print("|---|---|---|---|---|")
    for name, pname, k, a_rms, b_rms, worst in pairs:
        diff = "–" if a_rms is None else f"{100.0 * (a_rms / b_rms - 1.0):+.2f} %"
        print(f"| {name} vs {pname} | {k} | {fmt(a_rms, 3)} / {fmt(b_rms, 3)} | {diff} | {fmt(None if worst is None else 100.0 * worst, 2)} % |")
    print()
    others = sum(t["other_stop"] for t in table)
    print(f"Runs stopped for another reason than a drop: {others}. Largest QP solve: "
          + ", ".join(f"{t['variant']} {t['max_solve_us']:.0f} µs" for t in table if t["max_solve_us"] is not None) + ".")
    print("Sweep times: " + ", ".join(f"{n} {s:.0f} s" for n, s in timing) + f"; total {total:.0f} s (--jobs {a.jobs}).")
    print(f"Figure: {a.out / 'monte_carlo.png'}")
    if a.json:
        a.json.write_text(json.dumps({"table": table, "pairs": pairs}, indent=1))


if __name__ == "__main__":
    main()
