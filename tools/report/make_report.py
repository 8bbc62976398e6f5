#!/usr/bin/python3
# SPDX-License-Identifier: MIT
# Turns facewire-eval's JSON into a self-contained HTML report with PNG plots.
"""Write DIR/index.html (and its plots and sample frames) from an eval JSON.

Usage: /usr/bin/python3 tools/report/make_report.py --json EVAL.json --out DIR

Every section is optional: a field missing from the JSON skips its section.
Paths in the JSON ("samples") are relative to the JSON's directory; the
images are copied into DIR so that the report stands on its own.
"""

import argparse
import html
import json
import math
import os
import shutil
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)

# The paper's numbers the tables are read against (see docs / METHOD.md).
PAPER_TABLE3A = {  # |F(Int3) - F(Key)| / F(Key), in %
    "mse1": 0.995, "mse4": 1.738, "mse9": 1.907, "d_energy": 2.866,
    "d_correlation": 0.002, "d_contrast": 0.664, "d_homogeneity": 0.005,
}
PAPER_TABLE4 = {  # Int4 vs input: mean, std
    "mse1": (4.9450, 2.6169), "mse4": (0.8971, 0.4582), "mse9": (0.1234, 0.0772),
    "d_energy": (0.0006, 0.0007), "d_correlation": (0.0006, 0.0006),
    "d_contrast": (0.0016, 0.0013), "d_homogeneity": (0.0005, 0.0004),
}
PAPER_VOLUME = {3.0: 0.37, 4.0: 0.30}  # threshold (px) -> share of frames sent
PAPER_KEYFRAME_DECISION_US = 428.0

TEXTURE_METRICS = [
    ("mse1", "MSE1"), ("mse4", "MSE4"), ("mse9", "MSE9"),
    ("d_energy", "ΔEnergy"), ("d_correlation", "ΔCorrelation"),
    ("d_contrast", "ΔContrast"), ("d_homogeneity", "ΔHomogeneity"),
]
QUALITY_METRICS = [
    ("psnr_db", "PSNR RGB (dB)"), ("psnr_y_db", "PSNR-Y (dB)"),
    ("psnr_face_db", "face PSNR (dB)"), ("psnr_face_y_db", "face PSNR-Y (dB)"), ("ssim", "SSIM"),
]
MODE_NAMES = [("key", "key (every frame's landmarks)"),
              ("interp", "interp (keyframes + interpolation)"),
              ("baseline", "baseline (repeat base frame)")]
SAMPLE_KINDS = ["input", "key", "interp", "baseline"]

CSS = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1150px; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.8em; }
table { border-collapse: collapse; margin: 0.6em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.7em; text-align: right; }
th { background: #f0f0f0; }
td.name, th.name { text-align: left; }
td.paper { background: #f7f3e8; }
td.bad { color: #a00; }
p.note { color: #555; font-size: 0.92em; max-width: 60em; }
img.plot { max-width: 100%; border: 1px solid #ddd; margin: 0.3em 0; }
div.row { display: flex; flex-wrap: wrap; gap: 0.5em; }
div.row img.plot { width: 370px; }
.frames td, .frames th { text-align: center; vertical-align: top; }
.frames img { width: 240px; height: auto; display: block; }
dl.kv { display: grid; grid-template-columns: max-content auto; gap: 0.15em 1em; }
dl.kv dt { font-weight: bold; } dl.kv dd { margin: 0; }
"""


def esc(value):
    return html.escape(str(value), quote=True)


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def num(v, digits=3):
    """A number for a table cell; '–' for missing, '∞' for infinite PSNR."""
    if not is_number(v):
        return "–"
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if isinstance(v, int):
        return f"{v:,}"
    if v != 0 and abs(v) < 10 ** -digits:
        return f"{v:.{digits}g}"
    return f"{v:.{digits}f}"


def mean_std(mean, std, digits=4):
    if not is_number(mean):
        return "–"
    return f"{num(mean, digits)} ({num(std, digits)})" if is_number(std) else num(mean, digits)


def relative_loss(interp, key):
    """|F(interp) - F(key)| / F(key) in %, the paper's Table 3 measure."""
    if not (is_number(interp) and is_number(key)) or key == 0:
        return None
    return abs(interp - key) / abs(key) * 100.0


def duration_seconds(doc):
    if is_number(doc.get("duration_s")) and doc["duration_s"] > 0:
        return doc["duration_s"]
    frames, fps = doc.get("frames"), doc.get("fps")
    if is_number(frames) and is_number(fps) and fps > 0 and frames > 0:
        return frames / fps
    return None


def facewire_rates(doc):
    """(total kbps, keyframe-only kbps) of the interp mode, or Nones."""
    mode = doc.get("modes", {}).get("interp", {})
    dur = duration_seconds(doc)
    wire = mode.get("wire_bytes", {})
    total = wire.get("total")
    total_kbps = mode.get("total_kbps")
    if not is_number(total_kbps):
        total_kbps = total * 8 / dur / 1000 if is_number(total) and dur else None
    key_kbps = mode.get("keyframe_kbps")
    if not is_number(key_kbps):
        kb = wire.get("keyframes")
        key_kbps = kb * 8 / dur / 1000 if is_number(kb) and dur else None
    return total_kbps, key_kbps


class Page:
    def __init__(self):
        self.parts = []

    def add(self, text):
        self.parts.append(text)

    def table(self, header, rows, cls=None):
        """rows: lists of cells; a cell is text or (text, css class). Text is escaped."""
        attr = f' class="{esc(cls)}"' if cls else ""
        out = [f"<table{attr}>", "<thead><tr>"]
        for i, h in enumerate(header):
            attr = ' class="name"' if i == 0 else ""
            out.append(f"<th{attr}>{esc(h)}</th>")
        out.append("</tr></thead><tbody>")
        for row in rows:
            out.append("<tr>")
            for i, cell in enumerate(row):
                text, c = cell if isinstance(cell, tuple) else (cell, "name" if i == 0 else None)
                attr = f' class="{esc(c)}"' if c else ""
                out.append(f"<td{attr}>{esc(text)}</td>")
            out.append("</tr>")
        out.append("</tbody></table>")
        self.add("".join(out))

    def image(self, src, alt):
        self.add(f'<p><img class="plot" src="{esc(src)}" alt="{esc(alt)}"></p>')

    def note(self, text):
        self.add(f'<p class="note">{esc(text)}</p>')

    def html(self, title):
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                f"<title>{esc(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
                + "\n".join(self.parts) + "\n</body>\n</html>\n")


def section_header(page, doc):
    page.add(f"<h1>facewire evaluation: {esc(os.path.basename(str(doc.get('input', '(unknown input)'))))}</h1>")
    items = []
    if "input" in doc:
        items.append(("input", doc["input"]))
    if is_number(doc.get("width")) and is_number(doc.get("height")):
        items.append(("size", f"{doc['width']}×{doc['height']}"))
    if is_number(doc.get("fps")):
        items.append(("fps", num(doc["fps"], 2)))
    if is_number(doc.get("frames")):
        dur = duration_seconds(doc)
        items.append(("frames", f"{doc['frames']}" + (f" ({dur:.1f} s)" if dur else "")))
    for k, v in doc.get("settings", {}).items():
        items.append((f"setting: {k}", v))
    faces = doc.get("faces")
    if isinstance(faces, dict):
        items.append(("faces found / missing", f"{faces.get('found', '–')} / {faces.get('missing', '–')}"))
        if "base_frame" in faces:
            items.append(("base (texture) frame", faces["base_frame"]))
    if doc.get("truncated"):
        items.append(("truncated", doc.get("truncated_reason", "yes")))
    page.add('<dl class="kv">' + "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in items) + "</dl>")


def section_table3(page, doc):
    modes = doc.get("modes", {})
    key, interp = modes.get("key"), modes.get("interp")
    if not (isinstance(key, dict) and isinstance(interp, dict)):
        return
    rows = []
    for m, label in TEXTURE_METRICS:
        if m not in key and m not in interp:
            continue
        loss = relative_loss(interp.get(m), key.get(m))
        rows.append([label, num(key.get(m), 4), num(interp.get(m), 4),
                     num(loss, 3), (num(PAPER_TABLE3A[m], 3), "paper")])
    if not rows:
        return
    page.add("<h2>Quality loss of interpolation (Table 3a analogue)</h2>")
    page.table(["metric", "F(key)", "F(interp)", "loss % (facewire)", "loss % (paper, Int3 vs Key)"], rows)
    page.note("Loss = |F(interp) − F(key)| / F(key) × 100. Each F is the mean over frames of the metric "
              "against the input; 'key' reconstructs every frame from its own landmarks, 'interp' from "
              "keyframes only. The paper's values are from its Table 3a (threshold 3).")


def section_table4(page, doc):
    modes = doc.get("modes", {})
    interp = modes.get("interp")
    if not isinstance(interp, dict):
        return
    key = modes.get("key") if isinstance(modes.get("key"), dict) else {}
    rows = []
    for m, label in TEXTURE_METRICS:
        if m not in interp:
            continue
        pm, ps = PAPER_TABLE4[m]
        rows.append([label, mean_std(interp.get(m), interp.get("std", {}).get(m)),
                     mean_std(key.get(m), key.get("std", {}).get(m)),
                     (mean_std(pm, ps), "paper")])
    if not rows:
        return
    page.add("<h2>Reconstruction vs input (Table 4 analogue)</h2>")
    page.table(["metric", "interp: mean (std)", "key: mean (std)", "paper Int4: mean (std)"], rows)
    page.note("Mean and per-frame standard deviation of each metric between the reconstructed and the "
              "input frame. The paper's numbers come from its own clips and images; they show the scale, "
              "not a target for this clip.")


def section_volume(page, doc):
    modes = doc.get("modes", {})
    rows = []
    dur = duration_seconds(doc)
    sources = [(label, modes.get(name)) for name, label in MODE_NAMES[:2]]
    sources.append((MODE_NAMES[2][1], doc.get("baseline")))
    for label, m in sources:
        if not isinstance(m, dict) or not any(k in m for k in ("volume_ratio", "wire_bytes", "keyframes")):
            continue
        wire = m.get("wire_bytes", {})
        total = wire.get("total")
        kbps = m.get("total_kbps")
        if not is_number(kbps):
            kbps = total * 8 / dur / 1000 if is_number(total) and dur else None
        rows.append([label, num(m.get("keyframes")), num(m.get("volume_ratio"), 3),
                     num(wire.get("texture")), num(wire.get("keyframes")), num(total),
                     num(kbps, 2), num(m.get("keyframe_kbps"), 2)])
    if not rows:
        return
    page.add("<h2>Volume and bits</h2>")
    page.table(["mode", "keyframes", "volume ratio V", "texture bytes", "keyframe bytes",
                "total bytes", "total kbit/s", "keyframe kbit/s"], rows)
    thr = doc.get("settings", {}).get("threshold")
    paper = "; ".join(f"V = {v:.2f} at threshold {t:g} px" for t, v in sorted(PAPER_VOLUME.items()))
    page.note(f"Paper: {paper} (N = 5). This run: threshold {thr if thr is not None else '–'}. "
              "Total kbit/s spreads the one-off base texture over the clip's duration; keyframe kbit/s is "
              "the steady-state rate once the texture has arrived.")


def section_quality(page, doc):
    modes = doc.get("modes", {})
    sources = [(label, modes.get(name)) for name, label in MODE_NAMES[:2]]
    sources.append((MODE_NAMES[2][1], doc.get("baseline")))
    rows = []
    for label, m in sources:
        if not isinstance(m, dict):
            continue
        std = m.get("std", {})
        rows.append([label] + [mean_std(m.get(k), std.get(k), 3 if k != "ssim" else 4)
                               for k, _ in QUALITY_METRICS])
    if not rows:
        return
    page.add("<h2>PSNR and SSIM</h2>")
    page.table(["mode"] + [label + " mean (std)" for _, label in QUALITY_METRICS], rows)


def section_timing(page, doc):
    timing = doc.get("timing")
    if not isinstance(timing, dict) or not timing:
        return
    labels = {
        "analysis_ms_per_frame": ("landmark analysis", "ms / frame", None),
        "keyframe_decision_ns": ("keyframe decision", "ns / frame",
                                 f"paper: {PAPER_KEYFRAME_DECISION_US:g} µs on a Core 2 6420"),
        "reconstruct_ms_per_frame": ("reconstruction", "ms / frame", None),
        "analysis_track_ms_per_frame": ("landmarks, tracked frames", "ms / frame", None),
        "analysis_detect_ms_per_frame": ("landmarks, frames with detection", "ms / frame", None),
        "detector_runs": ("face detector runs", "", None),
    }
    rows = []
    for k, v in timing.items():
        label, unit, paper = labels.get(k, (k, "", None))
        rows.append([label, num(v, 3) if not isinstance(v, int) else num(v), unit,
                     (paper or "", "paper" if paper else None)])
    page.add("<h2>Timing</h2>")
    page.table(["stage", "value", "unit", "reference"], rows)


def plot_per_frame(doc, out_dir):
    pf = doc.get("per_frame")
    if not isinstance(pf, dict):
        return None
    series = [("psnr_face_key", "key", "C0"), ("psnr_face_interp", "interp", "C1"),
              ("psnr_face_baseline", "baseline", "C7")]
    present = [(k, l, c) for k, l, c in series if isinstance(pf.get(k), list) and pf[k]]
    if not present:
        return None
    fig, ax = plt.subplots(figsize=(11, 3.8), dpi=100)
    for k, label, colour in present:
        ys = [v if is_number(v) and math.isfinite(v) else float("nan") for v in pf[k]]
        ax.plot(range(len(ys)), ys, label=label, color=colour, linewidth=1.2)
    kf = pf.get("keyframe")
    if isinstance(kf, list) and kf:
        idx = [i for i, f in enumerate(kf) if f]
        ref = next((pf[k] for k in ("psnr_face_interp", "psnr_face_key") if isinstance(pf.get(k), list)), None)
        if ref is not None:
            ys = [ref[i] if i < len(ref) and is_number(ref[i]) else float("nan") for i in idx]
            ax.plot(idx, ys, linestyle="none", marker="o", markersize=3.5, color="C3",
                    label=f"keyframes ({len(idx)})")
        for i in idx:
            ax.axvline(i, color="C3", alpha=0.08, linewidth=1)
    ax.set_xlabel("frame")
    ax.set_ylabel("face PSNR (dB)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    name = "per_frame_psnr_face.png"
    fig.savefig(os.path.join(out_dir, name))
    plt.close(fig)
    return name


def plot_sweep(doc, out_dir):
    sweep = doc.get("sweep")
    if not isinstance(sweep, list) or not sweep:
        return []
    plots = [("volume_ratio", "volume ratio V (share of frames sent)", "sweep_volume_ratio.png"),
             ("mse1", "MSE1 (interp vs input)", "sweep_mse1.png"),
             ("psnr_face_db", "face PSNR (dB)", "sweep_psnr_face.png")]
    mode = str(doc.get("settings", {}).get("threshold_mode", "px"))
    px = mode in ("px", "pixels")
    by_n = {}
    for row in sweep:
        if isinstance(row, dict) and is_number(row.get("threshold")):
            by_n.setdefault(row.get("lookahead"), []).append(row)
    out = []
    for key, ylabel, name in plots:
        if not any(is_number(r.get(key)) for rows in by_n.values() for r in rows):
            continue
        fig, ax = plt.subplots(figsize=(4.6, 3.4), dpi=100)
        for n in sorted(by_n, key=lambda v: (v is None, v)):
            rows = sorted((r for r in by_n[n] if is_number(r.get(key))), key=lambda r: r["threshold"])
            if rows:
                ax.plot([r["threshold"] for r in rows], [r[key] for r in rows], marker="o",
                        label=f"N = {n}")
        if key == "volume_ratio" and px:
            ts = sorted(PAPER_VOLUME)
            ax.plot(ts, [PAPER_VOLUME[t] for t in ts], linestyle="none", marker="*", markersize=12,
                    color="k", label="paper (N = 5)")
        ax.set_xlabel("threshold (px)" if px else "threshold (fraction of inter-ocular distance)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, name))
        plt.close(fig)
        out.append((name, ylabel))
    return out


def plot_rate_quality(doc, out_dir):
    codecs = [c for c in doc.get("codecs", []) if isinstance(c, dict)]
    ok = [c for c in codecs if c.get("ok", True) and is_number(c.get("actual_kbps"))
          and is_number(c.get("psnr_y_db"))]
    total_kbps, key_kbps = facewire_rates(doc)
    fw_psnr = doc.get("modes", {}).get("interp", {}).get("psnr_y_db")
    have_fw = is_number(fw_psnr) and (total_kbps or key_kbps)
    if not ok and not have_fw:
        return None
    markers = ["o", "s", "^", "D", "v", "P", "X", "<", ">", "h"]
    encoders = sorted({str(c.get("encoder", "?")) for c in ok})
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    for i, enc in enumerate(encoders):
        pts = sorted(((c["actual_kbps"], c["psnr_y_db"]) for c in ok if str(c.get("encoder", "?")) == enc))
        ax.plot([p[0] for p in pts], [p[1] for p in pts], linestyle="none",
                marker=markers[i % len(markers)], markersize=7, label=enc, alpha=0.85)
    xs = [c["actual_kbps"] for c in ok]
    if have_fw:
        if total_kbps:
            ax.plot([total_kbps], [fw_psnr], marker="*", markersize=16, color="C3", linestyle="none",
                    label="facewire interp (total, incl. base texture)")
            xs.append(total_kbps)
        if key_kbps:
            ax.plot([key_kbps], [fw_psnr], marker="*", markersize=16, markerfacecolor="none",
                    color="C3", linestyle="none", label="facewire interp (keyframes only)")
            xs.append(key_kbps)
    if xs and min(xs) > 0 and max(xs) / min(xs) > 8:
        ax.set_xscale("log")
    ax.set_xlabel("actual bit rate (kbit/s)")
    ax.set_ylabel("PSNR-Y (dB)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    name = "rate_quality.png"
    fig.savefig(os.path.join(out_dir, name))
    plt.close(fig)
    return name


# The rate sweep's measures, in the JSON's field names: (field, label, higher is better).
SWEEP_MEASURES = [
    ("psnr_y_db", "PSNR-Y (dB)", True),
    ("ssim_y", "SSIM-Y", True),
    ("psnr_face_db", "face PSNR (dB)", True),
    ("gmsd", "GMSD (lower is better)", False),
    ("brisque", "BRISQUE (lower is better)", False),
    ("landmark_error_iod", "landmark error, % IOD (lower is better)", False),
    ("iris_error_iod", "iris error, % IOD (lower is better)", False),
    ("fps", "frames per second delivered", True),
]
SWEEP_SYSTEMS = ["facewire", "libx264", "libsvtav1", "libaom"]
OTHER_COLOURS = ["C0", "C1", "C2", "C4", "C5", "C6"]  # C3 (red) is facewire's alone


def sweep_points(doc):
    """The rate_sweep entries that ran, grouped by system, each sorted by target rate."""
    out = {}
    for p in doc.get("rate_sweep", []) or []:
        if not isinstance(p, dict) or not p.get("ok", True) or not is_number(p.get("actual_kbps")):
            continue
        out.setdefault(str(p.get("system", "?")), []).append(p)
    for pts in out.values():
        pts.sort(key=lambda p: (p.get("target_kbps") or 0))
    order = [s for s in SWEEP_SYSTEMS if s in out] + sorted(s for s in out if s not in SWEEP_SYSTEMS)
    return [(s, out[s]) for s in order]


def plot_rate_sweep(doc, out_dir):
    """One plot per measure against actual kbit/s, one curve per system; returns [(file, label)]."""
    systems = sweep_points(doc)
    if not systems:
        return []
    markers = ["*", "o", "s", "^", "v", "D"]
    made = []
    for field, label, _ in SWEEP_MEASURES:
        curves = []
        for system, pts in systems:
            xy = [(p["actual_kbps"], p[field]) for p in pts if is_number(p.get(field))]
            if xy:
                curves.append((system, xy))
        if not curves:
            continue
        fig, ax = plt.subplots(figsize=(5.2, 3.6), dpi=100)
        for i, (system, xy) in enumerate(curves):
            ax.plot([x for x, _ in xy], [y for _, y in xy], marker=markers[i % len(markers)],
                    markersize=9 if system == "facewire" else 6, label=system,
                    color="C3" if system == "facewire" else OTHER_COLOURS[i % len(OTHER_COLOURS)])
        xs = [x for _, xy in curves for x, _ in xy]
        if xs and min(xs) > 0 and max(xs) / min(xs) > 4:
            ax.set_xscale("log", base=2)
        ax.set_xlabel("actual bit rate, everything included (kbit/s)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        name = f"rate_sweep_{field}.png"
        fig.savefig(os.path.join(out_dir, name))
        plt.close(fig)
        made.append((name, label))
    return made


def section_rate_sweep(page, doc, plots):
    systems = sweep_points(doc)
    failed = [p for p in doc.get("rate_sweep", []) or [] if isinstance(p, dict) and not p.get("ok", True)]
    if not systems and not failed:
        return
    page.add("<h2>Rate sweep: facewire and codecs at the same total rates</h2>")
    if plots:
        page.add('<div class="row">' + "".join(
            f'<img class="plot" src="{esc(name)}" alt="{esc(label)} vs actual bit rate, one curve per system">'
            for name, label in plots) + "</div>")
    rows = []
    for system, pts in systems:
        for p in pts:
            v = p.get("variant", {}) if isinstance(p.get("variant"), dict) else {}
            size = f"{v['width']}×{v['height']}" if is_number(v.get("width")) and is_number(v.get("height")) else "–"
            rows.append([system, num(p.get("target_kbps"), 1), num(p.get("actual_kbps"), 2),
                         ("yes", None) if p.get("within_budget") else ("over", "bad"), size,
                         num(p.get("fps"), 2), num(p.get("psnr_y_db"), 2), num(p.get("ssim_y"), 3),
                         num(p.get("psnr_face_db"), 2), num(p.get("gmsd"), 3), num(p.get("brisque"), 1),
                         num(p.get("landmark_error_iod"), 2), num(p.get("iris_error_iod"), 2)])
    for p in failed:
        rows.append([str(p.get("system", "?")), num(p.get("target_kbps"), 1), "–",
                     ("failed: " + str(p.get("error", "?")), "bad")] + ["–"] * 9)
    page.table(["system", "target kbit/s", "actual kbit/s", "within budget", "size", "fps", "PSNR-Y",
                "SSIM-Y", "face PSNR", "GMSD", "BRISQUE", "landmarks % IOD", "iris % IOD"], rows)
    ref = doc.get("rate_sweep_reference", {})
    if isinstance(ref, dict) and is_number(ref.get("brisque")):
        page.note(f"BRISQUE of the input itself: {num(ref['brisque'], 1)}. Sizes: facewire's texture as sent, "
                  "the codecs' encoded picture. Rates count every byte each system sends over the clip "
                  "(facewire: SESSION, texture, keyframes, BYE; codecs: the elementary stream), without "
                  "UDP/IP headers.")


def section_codecs(page, doc):
    codecs = [c for c in doc.get("codecs", []) if isinstance(c, dict)]
    if not codecs:
        return
    rows = []
    for c in codecs:
        size = f"{c['width']}×{c['height']}" if is_number(c.get("width")) and is_number(c.get("height")) else "–"
        good = c.get("ok", True)
        rows.append([str(c.get("encoder", "?")), size, num(c.get("fps"), 1), num(c.get("target_kbps"), 1),
                     num(c.get("actual_kbps"), 2), num(c.get("psnr_y_db"), 2), num(c.get("ssim"), 4),
                     num(c.get("psnr_face_db"), 2), num(c.get("mse1"), 3),
                     ("ok", None) if good else ("failed: " + str(c.get("error", "?")), "bad")])
    page.table(["encoder", "size", "fps", "target kbit/s", "actual kbit/s", "PSNR-Y", "SSIM",
                "face PSNR", "MSE1", "status"], rows)


def copy_samples(doc, json_dir, out_dir):
    """Copies the sample frames under out_dir/frames; returns rows of (frame, {kind: relpath or None})."""
    samples = [s for s in doc.get("samples", []) if isinstance(s, dict)]
    rows = []
    for s in samples:
        frame = s.get("frame")
        cells = {}
        for kind in SAMPLE_KINDS:
            rel = s.get(kind)
            if not isinstance(rel, str) or not rel:
                cells[kind] = None
                continue
            src = rel if os.path.isabs(rel) else os.path.join(json_dir, rel)
            ext = os.path.splitext(rel)[1] or ".png"
            tag = f"{int(frame):06d}" if is_number(frame) else os.path.splitext(os.path.basename(rel))[0]
            dest_rel = f"frames/{tag}_{kind}{ext}"
            dest = os.path.join(out_dir, dest_rel)
            if not os.path.isfile(src):
                cells[kind] = None
                continue
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            if os.path.abspath(src) != os.path.abspath(dest):
                shutil.copyfile(src, dest)
            cells[kind] = dest_rel
        rows.append((frame, cells))
    return rows


def section_samples(page, rows):
    if not rows:
        return
    page.add("<h2>Side-by-side frames</h2>")
    out = ['<table class="frames"><thead><tr><th class="name">frame</th>']
    out += [f"<th>{esc(k)}</th>" for k in SAMPLE_KINDS]
    out.append("</tr></thead><tbody>")
    for frame, cells in rows:
        out.append(f'<tr><td class="name">{esc(num(frame))}</td>')
        for kind in SAMPLE_KINDS:
            rel = cells.get(kind)
            if rel:
                out.append(f'<td><a href="{esc(rel)}"><img src="{esc(rel)}" '
                           f'alt="{esc(kind)} frame {esc(num(frame))}"></a></td>')
            else:
                out.append("<td>(missing)</td>")
        out.append("</tr>")
    out.append("</tbody></table>")
    page.add("".join(out))


def build(doc, json_dir, out_dir):
    os.makedirs(out_dir, exist_ok=True)
    page = Page()
    section_header(page, doc)
    section_table3(page, doc)
    section_table4(page, doc)
    section_volume(page, doc)
    section_quality(page, doc)
    section_timing(page, doc)

    per_frame = plot_per_frame(doc, out_dir)
    if per_frame:
        page.add("<h2>Face PSNR per frame</h2>")
        page.image(per_frame, "face PSNR per frame, keyframes marked")
        page.note("Red dots and faint red lines mark keyframes.")

    sweep = plot_sweep(doc, out_dir)
    if sweep:
        page.add("<h2>Threshold sweep (Fig. 6 analogue)</h2>")
        page.add('<div class="row">' + "".join(
            f'<img class="plot" src="{esc(name)}" alt="{esc(label)} vs threshold, one line per lookahead N">'
            for name, label in sweep) + "</div>")
        page.note("One line per lookahead N; stars are the paper's volume ratios (N = 5, pixel thresholds).")

    rate = plot_rate_quality(doc, out_dir)
    if rate or doc.get("codecs"):
        page.add("<h2>Rate and quality against conventional codecs</h2>")
        if rate:
            page.image(rate, "PSNR-Y vs actual bit rate per codec variant, with facewire")
        total_kbps, key_kbps = facewire_rates(doc)
        if total_kbps or key_kbps:
            page.note(f"facewire interp: {num(total_kbps, 2)} kbit/s in total (wire bytes × 8 / clip "
                      f"duration, base texture included), {num(key_kbps, 2)} kbit/s for keyframes alone. "
                      "PSNR rewards pixel-aligned blur; look at the frames too.")
        section_codecs(page, doc)

    section_rate_sweep(page, doc, plot_rate_sweep(doc, out_dir))

    section_samples(page, copy_samples(doc, json_dir, out_dir))

    title = f"facewire report: {os.path.basename(str(doc.get('input', 'eval')))}"
    with open(os.path.join(out_dir, "index.html"), "w", encoding="utf-8") as f:
        f.write(page.html(title))
    return os.path.join(out_dir, "index.html")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, help="facewire-eval output")
    ap.add_argument("--out", required=True, help="directory to write index.html and plots into")
    args = ap.parse_args(argv)
    try:
        with open(args.json, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        print(f"make_report: cannot read {args.json}: {e}", file=sys.stderr)
        return 1
    if not isinstance(doc, dict):
        print(f"make_report: {args.json} is not a JSON object", file=sys.stderr)
        return 1
    index = build(doc, os.path.dirname(os.path.abspath(args.json)), args.out)
    print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main())
