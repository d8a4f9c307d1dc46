"""The landing page's picture: the paper's sine (Figs. 2-3) co-simulated by the FMUs, plotted.

    python docs/scripts/make_figure.py            # writes docs/assets/sine_tracking.png
    python docs/scripts/make_figure.py --stop 0.5 --out /tmp/x.png   # a quick variant (the tests)

Two runs of the built-in loop (Reference, PSMC, Plant; FMI 3; Gauss-Seidel; h = 1e-5 s), with
the paper's k = 1e5 and with k = 1, each recorded every 10th step: q against q_d, the tracking
error e1 = q - q_d, and the force u. The FMUs are built on first use (this machine's platform).
Also writes docs/measured/sine_tracking.md: max |e1| after t = 1 s of both runs, from these traces.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def run(k, stop):
    from psmc_cosim.cosim import scenarios
    from psmc_cosim.cosim.master import simulate

    return simulate(scenarios.get("sine").system({"controller.k": k}), stop=stop, step=1e-5, fmi_version=3,
                    record_every=10)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop", type=float, default=4.0)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "assets" / "sine_tracking.png")
    parser.add_argument("--numbers", type=Path, default=None,
                        help="where max |e1| goes (default: docs/measured/sine_tracking.md beside the default figure)")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = {k: run(k, args.stop) for k in (1e5, 1.0)}
    fig, axes = plt.subplots(3, 1, figsize=(8, 6.4), sharex=True, constrained_layout=True)
    ref = runs[1e5]
    axes[0].plot(ref.index, ref["reference.q_d"], color="0.2", lw=2.2, label="q_d (reference)")
    for (k, df), color in zip(runs.items(), ("#1f77b4", "#d62728")):
        label = f"k = {k:g}"
        axes[0].plot(df.index, df["plant.q"], color=color, lw=1.0, label=f"q, {label}")
        axes[1].plot(df.index, df["plant.q"] - df["reference.q_d"], color=color, lw=0.8, label=label)
        axes[2].plot(df.index, df["controller.u"], color=color, lw=0.6, label=label)
    axes[0].set_ylabel("position [m]")
    axes[1].set_ylabel("e1 = q − q_d [m]")
    axes[2].set_ylabel("u [N]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_title("PSMC on the paper's sine (Figs. 2–3): FMUs co-simulated at h = 1e-5 s")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110, metadata={"Software": None})  # no version stamp: reruns give the same bytes
    numbers = args.numbers
    if numbers is None and args.out == parser.get_default("out"):
        numbers = ROOT / "docs" / "measured" / "sine_tracking.md"
    if numbers is not None:
        lines = ["| run | max \\|q − q_d\\| for t ≥ 1 s |", "|---|---|"]
        for k, df in runs.items():
            tail = df[df.index >= 1.0]
            lines.append(f"| k = {k:g} | {abs(tail['plant.q'] - tail['reference.q_d']).max():.3g} m |")
        numbers.parent.mkdir(parents=True, exist_ok=True)
        numbers.write_text("\n".join(lines) + "\n")
    print(f"make_figure: wrote {args.out}" + (f" and {numbers}" if numbers else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
