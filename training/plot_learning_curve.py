#!/usr/bin/env python3
"""The learning curve of the toy ParT trainings from their logs (train_part.py's validation
lines): held-out mass resolution, median mass shift, AUCs of D and the particle losses
against the events seen, one line per seed; a change of head (`init_from`, dotted) and of
the training data (its files or, since 2026-12-22, its events' fingerprint, dashed: the
held-out events change with them) are marked.

    .venv/bin/python training/plot_learning_curve.py models/part_toy_seed1.log.jsonl \
        models/part_toy_seed2.log.jsonl --out models/part_toy_learning_curve.png \
        --table 64000,250000,1000000,4000000

`--table` also prints, per log, the validation nearest to each of those numbers of events
seen as a Markdown table (the issue's learning-curve points; a point with no validation
within 10 % of it says so, and whether the run got that far).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

PANELS = [
    ("val_mass_half68_gev", "mass resolution: half the central 68 % (GeV)"),
    ("val_mass_median_shift_gev", "median (readout - gen) mass (GeV)"),
    ("val_auc_d_signal_vs_qcd", "AUC of D, signal vs QCD"),
    ("val_auc_d_signal_vs_other", "AUC of D, signal vs ttbar"),
    ("val_particle_loss_signal", "particle loss (held out)"),
    ("val_nll", "138-class NLL (held out)"),
]


TABLE = [
    ("val_mass_half68_gev", "resolution (GeV)", "{:.1f}"),
    ("val_mass_median_shift_gev", "median shift (GeV)", "{:+.1f}"),
    ("val_boson_accuracy_signal", "boson head", "{:.3f}"),
    ("val_auc_d_signal_vs_qcd", "AUC vs QCD", "{:.4f}"),
    ("val_auc_d_signal_vs_other", "AUC vs ttbar + other", "{:.4f}"),
    ("val_nll", "138-class NLL", "{:.3f}"),
]


def print_table(name, lines, points):
    """The validation line nearest to each of `points` events seen, as Markdown rows."""
    print(f"\n{name}\n")
    print("| events seen (nearest validation) | " + " | ".join(t for _, t, _ in TABLE) + " |")
    print("|---" * (len(TABLE) + 1) + "|")
    validations = [line for line in lines if "val_nll" in line]
    if not validations:
        print("| no validation in this log |")
        return
    for point in points:
        line = min(validations, key=lambda v: abs(v["events_seen"] - point))
        if abs(line["events_seen"] - point) > 0.1 * point:
            reached = validations[-1]["events_seen"] >= point
            why = f"nearest validation at {line['events_seen']:,}" if reached else f"not reached: last validation at {validations[-1]['events_seen']:,}"
            print(f"| {point:,}: no validation within 10 % ({why}) |")
            continue
        cells = [fmt.format(line[key]) if key in line else "—" for key, _, fmt in TABLE]
        print(f"| {point:,} ({line['events_seen']:,}) | " + " | ".join(cells) + " |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--table", help="comma-separated numbers of events seen")
    args = ap.parse_args()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for log in args.logs:
        lines = [json.loads(line) for line in Path(log).read_text().splitlines() if line.strip()]
        name = Path(log).name.split(".")[0]
        if args.table:
            print_table(name, lines, [int(p) for p in args.table.split(",")])
        for ax, (key, title) in zip(axes.flat, PANELS):
            pts = [(line["events_seen"], line[key]) for line in lines if key in line]
            if pts:
                ax.plot(*zip(*pts), marker="o", ms=3, label=name)
            ax.set_title(title, fontsize=10)
            ax.set_xlabel("events seen (thousands)")
            ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:.0f}"))
            ax.grid(alpha=0.3)
        for i in range(1, len(lines)):
            for key, style in (("init_from", ":"), ("data", "--"), ("data_fingerprint", "--")):
                # Logs before 2026-12-22 carry no fingerprint: its first appearance is no change.
                if key == "data_fingerprint" and key not in lines[i - 1]:
                    continue
                if lines[i].get(key) != lines[i - 1].get(key):
                    for ax in axes.flat:
                        ax.axvline(lines[i - 1]["events_seen"], color="grey", ls=style, lw=1)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("toy ParT training (dotted: a new head on the trained backbone; dashed: new training data)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
