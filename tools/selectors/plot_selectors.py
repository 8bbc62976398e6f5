#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Plots and tables of facewire-selector-sweep JSON files (docs/keyframe-selection.md).

usage: plot_selectors.py OUT_DIR SWEEP.json...   (writes OUT_DIR/*.png, prints markdown tables)
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def name(d):
    base = os.path.splitext(os.path.basename(d["input"]))[0]
    return base + (f" x{d['frame_step']}" if d.get("frame_step", 1) != 1 else "")


def load(paths):
    out = []
    for p in paths:
        with open(p) as f:
            out.append(json.load(f))
    return out


def runs(d, selector, **match):
    return [r for r in d["runs"] if r["selector"] == selector and all(r.get(k) == v for k, v in match.items())]


def curve(ax, rs, metric, label, style):
    rs = sorted(rs, key=lambda r: r["V"])
    ax.plot([r["V"] for r in rs], [r[metric] for r in rs], style, label=label, markersize=4)


def plot_error_vs_v(ds, metric, ylabel, path):
    n = len(ds)
    cols = 3
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, d in zip([a for row in axes for a in row], ds):
        for N, style in ((3, "v:"), (5, "o-"), (7, "^:")):
            curve(ax, runs(d, "paper", lookahead=N), metric, f"paper N={N}", style + "C0")
        curve(ax, runs(d, "even"), metric, "even", "s-C1")
        for L, c in ((5, "C2"), (10, "C3"), (30, "C4")):
            curve(ax, runs(d, "error-bounded", lookahead=L, unit="px"), metric, f"error-bounded L={L}", "d-" + c)
        ax.set_title(name(d), fontsize=9)
        ax.set_xlabel("V (keyframes / frames)")
        ax.set_ylabel(ylabel)
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    for ax in [a for row in axes for a in row][n:]:
        ax.axis("off")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_latency(ds, path, eps=2.0):
    fig, ax = plt.subplots(figsize=(6, 4))
    for d in ds:
        rs = sorted(runs(d, "error-bounded", unit="px", max_error=eps), key=lambda r: r["lookahead"])
        ms = [r["lookahead"] * 1000.0 / d["fps"] for r in rs]
        ax.plot(ms, [r["V"] for r in rs], "o-", label=name(d), markersize=4)
    ax.set_xlabel("lookahead (ms; the receiver's playout delay follows it)")
    ax.set_ylabel(f"V at a {eps:g} px bound")
    ax.set_xscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def mean(xs):
    xs = list(xs)
    return sum(xs) / len(xs) if xs else float("nan")


def tables(ds):
    print("### Equal V (error-bounded at the smallest bound with no more keyframes; even at the same count)\n")
    print("| clip | N | thr px | V paper / even / bounded | max px paper / even / bounded | p99 px paper / even / bounded | bound px |")
    print("|---|---|---|---|---|---|---|")
    for d in ds:
        for r in d["equal_v"]:
            if r["lookahead"] != 5 or r["threshold_px"] != 4:
                continue
            p, e, b = r["paper"], r["even"], r["error_bounded"]
            print(f"| {name(d)} | 5 | 4 | {p['V']:.3f} / {e['V']:.3f} / {b['V']:.3f} | "
                  f"{p['max_px']:.2f} / {e['max_px']:.2f} / {b['max_px']:.2f} | "
                  f"{p['p99_px']:.2f} / {e['p99_px']:.2f} / {b['p99_px']:.2f} | {b['max_error_px']:.2f} |")
    print()
    print("### Mean over clips, every paper setting (equal V, same lookahead)\n")
    print("| N | thr px | V paper | V even | V bounded | max px paper / even / bounded | p99 px paper / even / bounded |"
          " max %IOD paper / even / bounded |")
    print("|---|---|---|---|---|---|---|---|")
    keys = sorted({(r["lookahead"], r["threshold_px"]) for d in ds for r in d["equal_v"]})
    for N, thr in keys:
        rows = [r for d in ds for r in d["equal_v"] if r["lookahead"] == N and r["threshold_px"] == thr]
        m = {s: {k: mean(r[s][k] for r in rows) for k in ("V", "max_px", "p99_px", "max_iod_pct")}
             for s in ("paper", "even", "error_bounded")}
        print(f"| {N} | {thr:g} | {m['paper']['V']:.3f} | {m['even']['V']:.3f} | {m['error_bounded']['V']:.3f} | "
              f"{m['paper']['max_px']:.2f} / {m['even']['max_px']:.2f} / {m['error_bounded']['max_px']:.2f} | "
              f"{m['paper']['p99_px']:.2f} / {m['even']['p99_px']:.2f} / {m['error_bounded']['p99_px']:.2f} | "
              f"{m['paper']['max_iod_pct']:.2f} / {m['even']['max_iod_pct']:.2f} / {m['error_bounded']['max_iod_pct']:.2f} |")
    print()
    print("### Equal maximum error (bound = the paper's max; even: the longest period <= N within it)\n")
    print("| N | thr px | paper max px | V paper | V even | V bounded (L=N) | V bounded L=10 | L=15 | L=30 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for N, thr in keys:
        rows = [r for d in ds for r in d["equal_max_error"] if r["lookahead"] == N and r["threshold_px"] == thr]

        def longer(r, L):
            xs = [x for x in r["error_bounded_longer"] if x["lookahead"] == L]
            return xs[0]["V"] if xs else float("nan")

        print(f"| {N} | {thr:g} | {mean(r['target_max_px'] for r in rows):.2f} | {mean(r['paper']['V'] for r in rows):.3f} | "
              f"{mean(r['even']['V'] for r in rows):.3f} | {mean(r['error_bounded']['V'] for r in rows):.3f} | "
              f"{mean(longer(r, 10) for r in rows):.3f} | {mean(longer(r, 15) for r in rows):.3f} | "
              f"{mean(longer(r, 30) for r in rows):.3f} |")
    print()
    print("### Equal V at the paper's default (N = 5, 4 px), longer lookaheads allowed\n")
    print("| clip | V | max px paper | bounded L=5 | L=7 | L=10 | L=15 | L=30 | p99 px paper | bounded L=5 | L=10 | L=30 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for d in ds:
        for r in d["equal_v"]:
            if r["lookahead"] != 5 or r["threshold_px"] != 4:
                continue
            lon = {x["lookahead"]: x for x in r["error_bounded_longer"]}
            g = lambda L, k: lon[L][k] if L in lon else float("nan")  # noqa: E731
            print(f"| {name(d)} | {r['paper']['V']:.3f} | {r['paper']['max_px']:.2f} | {r['error_bounded']['max_px']:.2f} | "
                  f"{g(7, 'max_px'):.2f} | {g(10, 'max_px'):.2f} | {g(15, 'max_px'):.2f} | {g(30, 'max_px'):.2f} | "
                  f"{r['paper']['p99_px']:.2f} | {r['error_bounded']['p99_px']:.2f} | {g(10, 'p99_px'):.2f} | {g(30, 'p99_px'):.2f} |")
    print()
    print("### Error-bounded sweep, mean over clips (px bound)\n")
    print("| L | latency ms (30 fps) | bound px | V | mean px | p99 px | max px | max %IOD | keyframe kbit/s | frames over bound |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    combos = sorted({(r["lookahead"], r["max_error"]) for d in ds for r in runs(d, "error-bounded", unit="px")})
    for L, eps in combos:
        rs = [r for d in ds for r in runs(d, "error-bounded", unit="px", lookahead=L, max_error=eps)]
        print(f"| {L} | {L * 1000 / 30:.0f} | {eps:g} | {mean(r['V'] for r in rs):.3f} | {mean(r['mean_px'] for r in rs):.2f} | "
              f"{mean(r['p99_px'] for r in rs):.2f} | {mean(r['max_px'] for r in rs):.2f} | {mean(r['max_iod_pct'] for r in rs):.2f} | "
              f"{mean(r['keyframe_kbps'] for r in rs):.2f} | {sum(r['frames_over_bound'] for r in rs)} |")
    print()


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    out = argv[1]
    os.makedirs(out, exist_ok=True)
    ds = load(argv[2:])
    plot_error_vs_v(ds, "max_px", "max point error (px)", os.path.join(out, "selectors_max_vs_v.png"))
    plot_error_vs_v(ds, "p99_px", "p99 point error (px)", os.path.join(out, "selectors_p99_vs_v.png"))
    plot_latency(ds, os.path.join(out, "selectors_latency.png"))
    tables(ds)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
